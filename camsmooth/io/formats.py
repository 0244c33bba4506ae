"""The names of the trajectory formats camsmooth reads and writes (see :mod:`camsmooth.io`).

Kept apart from the readers so that the command line's ``--help`` can list them without
importing numpy.
"""

READ_FORMATS = ("tum", "euroc", "kitti", "json", "colmap", "nerfstudio", "transforms", "ns-cameras", "bag")
WRITE_FORMATS = ("tum", "euroc", "kitti", "json", "colmap", "nerfstudio", "transforms", "blender")
FORMATS = WRITE_FORMATS  # the output formats (the CLI's --format)
