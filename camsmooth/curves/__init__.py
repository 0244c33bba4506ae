"""Curves through keys, evaluated exactly or fast, with their derivatives.

``jets``       exact first to third derivatives of slerp chains (angular velocity, ...)
``sbezier``    Shoemake's spherical Bezier orientation curve with Bessel tangents
``c2``         the C2 variant: the same segments, control points solved for continuous
               angular acceleration
``kinds``      the two curves by name (``bezier``, ``c2``)
``hermite``    cubic Hermite positions on the same knots (Bessel, PCHIP or spline tangents)
``polyfast``   piecewise polynomial tables that sample the curves at 1e-10 rad
``chebyshev``  Chebyshev-Lobatto interpolation on intervals, refined by halving
``speed``      the path's speed (rotation, position or both), cheap to evaluate
``arclength``  the arc-length table and its inverse (the paper's open question)
``retiming``   :class:`Retiming`: the output clock along a path (duration, ease, constant speed)
``path``       :class:`PosePath`: orientation and position together, sampled into poses
"""
