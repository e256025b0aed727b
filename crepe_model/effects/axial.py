"""Axial visco-elastic links between neighbouring particles, eqs. 2.1 and 2.2."""

from collections import namedtuple

import numpy as np

from . import ledger
from .compiled import inline_kernel, kernel

AxialLinks = namedtuple("AxialLinks", "first second rest_length stiffness damping")
AxialLinks.__doc__ = """Links i-j: rest length a0 (m), k_a = E w h / a0 (N/m),
c_a = mu w h / a0 (N s/m)."""


def make_axial_links(
    first: np.ndarray, second: np.ndarray, rest_length: np.ndarray,
    stiffness: np.ndarray, damping: np.ndarray,
) -> AxialLinks:
    """Pack link arrays (contiguous, typed) for the kernels."""
    return AxialLinks(
        np.ascontiguousarray(first, dtype=np.int64),
        np.ascontiguousarray(second, dtype=np.int64),
        np.ascontiguousarray(rest_length, dtype=np.float64),
        np.ascontiguousarray(stiffness, dtype=np.float64),
        np.ascontiguousarray(damping, dtype=np.float64),
    )


COLLAPSE = 0.25  # a link shorter than this fraction of its rest length has collapsed


@inline_kernel
def link_geometry(pos, vel, i, j):
    """Length, unit vector (ex, ey) and extension rate of the link i -> j."""
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    length = np.sqrt(dx * dx + dy * dy)
    ex = dx / length
    ey = dy / length
    rate = (vel[j, 0] - vel[i, 0]) * ex + (vel[j, 1] - vel[i, 1]) * ey
    return length, ex, ey, rate


@inline_kernel
def add_tension(force, i, j, tension, ex, ey):
    """Equal and opposite forces along the link (eq. 2.1)."""
    force[i, 0] += tension * ex
    force[i, 1] += tension * ey
    force[j, 0] -= tension * ex
    force[j, 1] -= tension * ey


@kernel
def apply_axial(links, pos, vel, force, ledger_acc, dt):
    """Add elastic (2.1) and dashpot (2.2) forces; book the dashpot dissipation.

    Returns the index of a collapsed link (shorter than COLLAPSE a0), or -1."""
    collapsed = -1
    dissipated = 0.0
    for k in range(links.first.size):
        i = links.first[k]
        j = links.second[k]
        length, ex, ey, rate = link_geometry(pos, vel, i, j)
        if length < COLLAPSE * links.rest_length[k]:
            collapsed = k
        tension = links.stiffness[k] * (length - links.rest_length[k]) + links.damping[k] * rate
        add_tension(force, i, j, tension, ex, ey)
        dissipated += links.damping[k] * rate * rate
    ledger_acc[ledger.DISSIPATED_AXIAL] += dissipated * dt
    return collapsed


@kernel
def axial_energy(links, pos):
    """Elastic strain energy sum k_a (l - a0)^2 / 2 (J)."""
    energy = 0.0
    for k in range(links.first.size):
        i = links.first[k]
        j = links.second[k]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        stretch = np.sqrt(dx * dx + dy * dy) - links.rest_length[k]
        energy += 0.5 * links.stiffness[k] * stretch * stretch
    return energy


def axial_stiffness_rows(links: AxialLinks, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gershgorin row sums (stiffness, damping) of the links per particle, along the sheet."""
    stiffness = np.zeros(n)
    damping = np.zeros(n)
    for ends in (links.first, links.second):
        np.add.at(stiffness, ends, 2.0 * links.stiffness)
        np.add.at(damping, ends, 2.0 * links.damping)
    return stiffness, damping
