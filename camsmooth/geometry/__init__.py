"""Rotations and their algebra: the lowest layer, knowing nothing of files or curves.

``quaternion``  unit quaternions (w, x, y, z), Hamilton product, slerp, log/exp, angles
``rotations``   matrices, rotation vectors and Euler angles <-> quaternions (Shepperd)
``lift``        one consistent hemisphere for a quaternion sequence (Shoemake 3.4)
``ordering``    a short tour over unordered views (COLMAP models without time)
"""
