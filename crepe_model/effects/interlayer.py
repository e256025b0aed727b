"""Inter-layer bonds of a multi-layer web, eq. 3.7 (Sec. 3.7.1).

A bond joins a particle of one layer to the particle above it in the next layer, at the
initial separation delta0 (the layer spacing h). It is an elastic spring along the pair,
f = k_bond (delta - delta0), that fails for good once delta - delta0 exceeds the critical
separation delta_c_int: the thesis's AFM-based law (the force drops to zero at once, no
softening). Its stored energy at that instant is booked as dissipated (bond fracture).
Compression is carried by the spring too while the bond holds, and by self-contact after.
"""

from collections import namedtuple

import numpy as np

from . import ledger
from .compiled import kernel

InterlayerBonds = namedtuple(
    "InterlayerBonds", "lower upper rest_length stiffness critical_separation broken"
)
InterlayerBonds.__doc__ = """Bonds lower-upper: rest length delta0 (m), k_bond (N/m), critical
separation beyond delta0 (m), broken flags (uint8)."""


def make_interlayer_bonds(
    lower: np.ndarray, upper: np.ndarray, rest_length: np.ndarray, stiffness: float,
    critical_separation: float,
) -> InterlayerBonds:
    """Pack the bond arrays (contiguous, typed) for the kernels."""
    n = len(lower)
    return InterlayerBonds(
        np.ascontiguousarray(lower, dtype=np.int64),
        np.ascontiguousarray(upper, dtype=np.int64),
        np.ascontiguousarray(rest_length, dtype=np.float64),
        np.full(n, float(stiffness)), np.full(n, float(critical_separation)),
        np.zeros(n, dtype=np.uint8),
    )


@kernel
def apply_interlayer(bonds, pos, force, ledger_acc):
    """Add the bond forces (3.7); break bonds stretched past delta_c_int, booking their
    stored energy as bond fracture."""
    released = 0.0
    for k in range(bonds.lower.size):
        if bonds.broken[k]:
            continue
        i = bonds.lower[k]
        j = bonds.upper[k]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        length = np.sqrt(dx * dx + dy * dy)
        stretch = length - bonds.rest_length[k]
        if stretch > bonds.critical_separation[k]:
            bonds.broken[k] = 1
            released += 0.5 * bonds.stiffness[k] * stretch * stretch
            continue
        tension = bonds.stiffness[k] * stretch / length
        force[i, 0] += tension * dx
        force[i, 1] += tension * dy
        force[j, 0] -= tension * dx
        force[j, 1] -= tension * dy
    ledger_acc[ledger.DISSIPATED_INTERLAYER] += released


@kernel
def interlayer_energy(bonds, pos):
    """Elastic energy k_bond (delta - delta0)^2 / 2 of the intact bonds (J)."""
    energy = 0.0
    for k in range(bonds.lower.size):
        if bonds.broken[k]:
            continue
        dx = pos[bonds.upper[k], 0] - pos[bonds.lower[k], 0]
        dy = pos[bonds.upper[k], 1] - pos[bonds.lower[k], 1]
        stretch = np.sqrt(dx * dx + dy * dy) - bonds.rest_length[k]
        energy += 0.5 * bonds.stiffness[k] * stretch * stretch
    return energy


def interlayer_stiffness_rows(bonds: InterlayerBonds, n: int) -> np.ndarray:
    """Gershgorin row sums of the bonds per particle (N/m), in either direction."""
    rows = np.zeros(n)
    for ends in (bonds.lower, bonds.upper):
        np.add.at(rows, ends, 2.0 * bonds.stiffness)
    return rows


def broken_fraction(bonds: InterlayerBonds) -> float:
    """Share of the inter-layer bonds that have failed (Sec. 3.7.3: >= 25% is sheet explosion)."""
    return float(np.count_nonzero(bonds.broken)) / max(bonds.broken.size, 1)
