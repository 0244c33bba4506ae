"""Curves through keys, evaluated exactly or fast, with their derivatives.

``jets``       exact first to third derivatives of slerp chains (angular velocity, ...)
``sbezier``    Shoemake's spherical Bezier orientation curve with Bessel tangents
``hermite``    cubic Hermite positions on the same knots (Bessel or PCHIP tangents)
``polyfast``   piecewise polynomial tables that sample the curves at 1e-10 rad
``arclength``  constant-speed re-timing (the paper's open question)
``path``       :class:`PosePath`: orientation and position together, sampled into poses
"""
