"""A fast, accurate atan2 for the bending kernel (libm's costs about 11 ns a call there).

Cephes' atan: reduction to |x| <= 0.66 and a (4, 5) rational approximation; within
a few ulp of ``numpy.arctan2`` (tests/test_forces.py checks it)."""

import numpy as np

from .compiled import kernel

P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
     -1.228866684490136173410e2, -6.485021904942025371773e1)
Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
     4.853903996359136964868e2, 1.945506571482613964425e2)
MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)
TAN_3PI_8 = 2.41421356237309504880


@kernel
def atan_nonnegative(x):
    """atan(x) for x >= 0."""
    offset = 0.0
    extra = 0.0
    if x > TAN_3PI_8:
        offset = 0.5 * np.pi
        extra = MOREBITS
        x = -1.0 / x
    elif x > 0.66:
        offset = 0.25 * np.pi
        extra = 0.5 * MOREBITS
        x = (x - 1.0) / (x + 1.0)
    z = x * x
    p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4]
    q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4]
    return offset + (x * z * p / q + extra + x)


@kernel
def fast_atan2(y, x):
    """atan2(y, x) in (-pi, pi]; 0 at the origin."""
    ax = abs(x)
    ay = abs(y)
    if ax == 0.0 and ay == 0.0:
        return 0.0
    angle = atan_nonnegative(ay / ax) if ax >= ay else 0.5 * np.pi - atan_nonnegative(ax / ay)
    if x < 0.0:
        angle = np.pi - angle
    return angle if y >= 0.0 else -angle
