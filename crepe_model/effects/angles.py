"""A fast, accurate atan2 for the bending kernels (libm's costs about 11 ns a call there).

Cephes' atan on the reduced argument t = min(|x|, |y|) / max(|x|, |y|) in [0, 1]: above
0.66 the further reduction (t - 1)/(t + 1), then a (4, 5) rational approximation; within a
few ulp of ``numpy.arctan2`` (tests/test_forces.py checks it). Every branch is a select, so
a loop calling it can be vectorised."""

import numpy as np

from .compiled import inline_kernel

P0, P1, P2, P3, P4 = (-8.750608600031904122785e-1, -1.615753718733365076637e1,
                      -7.500855792314704667340e1, -1.228866684490136173410e2,
                      -6.485021904942025371773e1)
Q0, Q1, Q2, Q3, Q4 = (2.485846490142306297962e1, 1.650270098316988542046e2,
                      4.328810604912902668951e2, 4.853903996359136964868e2,
                      1.945506571482613964425e2)
MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)


@inline_kernel
def atan_unit(t):
    """atan(t) for 0 <= t <= 1."""
    large = t > 0.66
    offset = 0.25 * np.pi if large else 0.0
    extra = 0.5 * MOREBITS if large else 0.0
    x = (t - 1.0) / (t + 1.0) if large else t
    z = x * x
    p = (((P0 * z + P1) * z + P2) * z + P3) * z + P4
    q = ((((z + Q0) * z + Q1) * z + Q2) * z + Q3) * z + Q4
    return offset + (x * z * p / q + extra + x)


@inline_kernel
def fast_atan2(y, x):
    """atan2(y, x) in (-pi, pi]; 0 at the origin."""
    ax = abs(x)
    ay = abs(y)
    largest = max(ax, ay)
    angle = atan_unit(min(ax, ay) / largest if largest > 0.0 else 0.0)
    angle = 0.5 * np.pi - angle if ay > ax else angle
    angle = np.pi - angle if x < 0.0 else angle
    return -angle if y < 0.0 else angle
