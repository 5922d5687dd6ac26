"""Four-wheel steady-state cornering model (planned).

This package will hold the load-transfer chassis model, the lateral-acceleration fixed point, yaw-moment
diagrams, stability and control derivatives and the steady-state friction coefficient used by the point-mass
solver. It may import `tyre` only.
"""
