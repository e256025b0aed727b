"""Inter-layer bonds of a multi-layer web, eq. 3.7 (Sec. 3.7.1).

A bond joins particle i of one layer to the particle above it in the next layer, initially
delta0 = h away. Its separation is measured in the lower layer's local frame: with u_i, n_i
the unit tangent and normal of the lower layer's chord r_{i+1} - r_{i-1} (one-sided at the
ends), the bond's opening is e = d - (a u_i + b n_i), d = r_upper - r_i, where (a, b) is d at
rest in that frame ((0, h) on a flat web). The bond is elastic, U = k_bond |e|^2 / 2
(eq. 3.7: f = k_bond (delta_int - delta0)), and fails for good once |e| exceeds the critical
separation delta_c_int: the thesis's AFM-based law, no softening. The stored energy at that
instant is booked as dissipated (bond fracture). U is invariant under rigid motions, so the
forces on the four particles (both ends and the two chord particles) sum to zero with zero
net moment; the shear part couples the layers in bending, so an intact stack bends as one
sheet and the bonds open where the folds are sharpest.
"""

from collections import namedtuple

import numpy as np

from . import ledger
from .compiled import inline_kernel, kernel

InterlayerBonds = namedtuple(
    "InterlayerBonds",
    "lower upper before after rest_along rest_normal stiffness critical_separation broken",
)
InterlayerBonds.__doc__ = """Bonds lower-upper; before/after: the lower layer's particles whose
chord gives the local frame; the rest separation along and normal to it (m), k_bond (N/m),
critical opening |e| (m), broken flags (uint8)."""


def make_interlayer_bonds(
    lower: np.ndarray, upper: np.ndarray, before: np.ndarray, after: np.ndarray,
    pos: np.ndarray, stiffness: float, critical_separation: float,
) -> InterlayerBonds:
    """Bonds at rest in the configuration ``pos``; arrays contiguous and typed for the kernels."""
    n = len(lower)
    chord = pos[after] - pos[before]
    u = chord / np.hypot(*chord.T)[:, None]
    d = pos[upper] - pos[lower]
    as_int = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    return InterlayerBonds(
        as_int(lower), as_int(upper), as_int(before), as_int(after),
        np.ascontiguousarray(d[:, 0] * u[:, 0] + d[:, 1] * u[:, 1]),
        np.ascontiguousarray(d[:, 1] * u[:, 0] - d[:, 0] * u[:, 1]),
        np.full(n, float(stiffness)), np.full(n, float(critical_separation)),
        np.zeros(n, dtype=np.uint8),
    )


@inline_kernel
def bond_opening(bonds, k, pos):
    """Opening e = d - (a u + b n) (2 values), the unit tangent u (2 values) and |t|."""
    tx = pos[bonds.after[k], 0] - pos[bonds.before[k], 0]
    ty = pos[bonds.after[k], 1] - pos[bonds.before[k], 1]
    length = np.sqrt(tx * tx + ty * ty)
    ux = tx / length
    uy = ty / length
    a = bonds.rest_along[k]
    b = bonds.rest_normal[k]
    ex = pos[bonds.upper[k], 0] - pos[bonds.lower[k], 0] - a * ux + b * uy
    ey = pos[bonds.upper[k], 1] - pos[bonds.lower[k], 1] - a * uy - b * ux
    return ex, ey, ux, uy, length


@kernel
def apply_interlayer(bonds, pos, force, ledger_acc):
    """Add the bond forces -grad U (3.7); break bonds opened past delta_c_int, booking their
    stored energy as bond fracture."""
    released = 0.0
    for k in range(bonds.lower.size):
        if bonds.broken[k]:
            continue
        ex, ey, ux, uy, length = bond_opening(bonds, k, pos)
        opening2 = ex * ex + ey * ey
        stiffness = bonds.stiffness[k]
        if opening2 > bonds.critical_separation[k] ** 2:
            bonds.broken[k] = 1
            released += 0.5 * stiffness * opening2
            continue
        fx = stiffness * ex  # -dU/dd, on the upper particle
        fy = stiffness * ey
        force[bonds.upper[k], 0] -= fx
        force[bonds.upper[k], 1] -= fy
        force[bonds.lower[k], 0] += fx
        force[bonds.lower[k], 1] += fy
        # the frame: n = J u, J (x, y) = (-y, x); dU/du = -k (a e + b J^T e) = g, and
        # dU/dt = (I - u u^T) g / |t|: the after particle feels -dU/dt, the before one +dU/dt
        a = bonds.rest_along[k]
        b = bonds.rest_normal[k]
        gx = -stiffness * (a * ex + b * ey) / length
        gy = -stiffness * (a * ey - b * ex) / length
        along = gx * ux + gy * uy
        gx -= along * ux
        gy -= along * uy
        force[bonds.after[k], 0] -= gx
        force[bonds.after[k], 1] -= gy
        force[bonds.before[k], 0] += gx
        force[bonds.before[k], 1] += gy
    ledger_acc[ledger.DISSIPATED_INTERLAYER] += released


@kernel
def interlayer_energy(bonds, pos):
    """Elastic energy k_bond |e|^2 / 2 of the intact bonds (J)."""
    energy = 0.0
    for k in range(bonds.lower.size):
        if bonds.broken[k]:
            continue
        ex, ey, _, _, _ = bond_opening(bonds, k, pos)
        energy += 0.5 * bonds.stiffness[k] * (ex * ex + ey * ey)
    return energy


def interlayer_stiffness_rows(bonds: InterlayerBonds, pos: np.ndarray) -> np.ndarray:
    """Gershgorin row sums of the bonds' Hessian k J^T J per particle (N/m), in either
    direction; J = (I, -I, -delta0 dn/dt, delta0 dn/dt) for the upper, lower, after and before
    particles, |dn/dt| = 1/|t|: 2 k (1 + c) for the pair and 2 k c (1 + c) for the chord
    particles, c = |(a, b)| / |t|."""
    rows = np.zeros(pos.shape[0])
    chord = np.hypot(*(pos[bonds.after] - pos[bonds.before]).T)
    c = np.hypot(bonds.rest_along, bonds.rest_normal) / chord
    for ends in (bonds.lower, bonds.upper):
        np.add.at(rows, ends, 2.0 * bonds.stiffness * (1.0 + c))
    for ends in (bonds.before, bonds.after):
        np.add.at(rows, ends, 2.0 * bonds.stiffness * c * (1.0 + c))
    return rows


def broken_fraction(bonds: InterlayerBonds) -> float:
    """Share of the inter-layer bonds that have failed (Sec. 3.7.3: >= 25% is sheet explosion)."""
    return float(np.count_nonzero(bonds.broken)) / max(bonds.broken.size, 1)
