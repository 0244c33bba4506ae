"""Rotations and their algebra: the lowest layer, knowing nothing of files or curves.

``quaternion``  unit quaternions (w, x, y, z), Hamilton product, slerp, log/exp, angles
``rotations``   matrices, rotation vectors and Euler angles <-> quaternions (Shepperd)
``lift``        one consistent hemisphere for a quaternion sequence (Shoemake 3.4), its signs
``aim``         unit directions and ``look_at``: the orientation of a camera looking at a point
``ordering``    a short tour over unordered views (COLMAP models without time)
"""
