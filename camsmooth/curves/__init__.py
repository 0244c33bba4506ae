"""Curves through keys, evaluated exactly or fast, with their derivatives.

``jets``       exact first to third derivatives of slerp chains (angular velocity, ...)
``sbezier``    Shoemake's spherical Bezier orientation curve with Bessel tangents
``c2``         the C2 variant: the same segments, control points solved for continuous
               angular acceleration
``kinds``      the two curves by name (``bezier``, ``c2``)
``hermite``    cubic Hermite positions on the same knots (Bessel, PCHIP or spline tangents)
``polyfast``   piecewise polynomial tables that sample the curves at 1e-10 rad
``arclength``  constant-speed re-timing (the paper's open question)
``path``       :class:`PosePath`: orientation and position together, sampled into poses
"""
