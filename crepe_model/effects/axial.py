"""Axial visco-elastic links between neighbouring particles, eqs. 2.1 and 2.2."""

from collections import namedtuple

import numpy as np

from . import ledger
from .compiled import inline_kernel, kernel, vector_kernel

AxialLinks = namedtuple(
    "AxialLinks", "first second rest_length stiffness damping runs tension_x tension_y"
)
AxialLinks.__doc__ = """Links i-j: rest length a0 (m), k_a = E w h / a0 (N/m),
c_a = mu w h / a0 (N s/m). runs (R, 3): [first link, stop, first particle] of each stretch of
consecutive links (i, i + 1) along a chain; tension_x, tension_y: per-link scratch the kernel
fills every step (the force of link k on its first particle, N)."""


def make_axial_links(
    first: np.ndarray, second: np.ndarray, rest_length: np.ndarray,
    stiffness: np.ndarray, damping: np.ndarray,
) -> AxialLinks:
    """Pack link arrays (contiguous, typed) for the kernels, with their scratch. The links
    must be chain links (i, i + 1)."""
    first = np.ascontiguousarray(first, dtype=np.int64)
    second = np.ascontiguousarray(second, dtype=np.int64)
    if np.any(second != first + 1):
        raise ValueError("axial links must join consecutive particles (i, i + 1)")
    return AxialLinks(
        first, second,
        np.ascontiguousarray(rest_length, dtype=np.float64),
        np.ascontiguousarray(stiffness, dtype=np.float64),
        np.ascontiguousarray(damping, dtype=np.float64),
        consecutive_runs(first), np.zeros(first.size), np.zeros(first.size),
    )


def consecutive_runs(first: np.ndarray) -> np.ndarray:
    """[first element, stop, first particle] of each run of elements whose first particles
    follow one another (chain links here, chain triples in bending)."""
    breaks = np.flatnonzero(np.diff(first) != 1) + 1
    starts = np.concatenate([[0], breaks]).astype(np.int64)
    stops = np.concatenate([breaks, [first.size]]).astype(np.int64)
    return np.column_stack([starts, stops, first[starts] if first.size else starts])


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


@vector_kernel
def run_tensions(pos, vel, rest_length, stiffness, damping, tension_x, tension_y):
    """Eqs. 2.1-2.2 on a run of links m -> m + 1 (slices: indices from 0 let the loop
    vectorise): stores each link's force on its first particle; returns the dashpots'
    dissipation rate (W) and how many of its links are shorter than COLLAPSE a0 (a count, as
    a min-reduction would keep the loop from vectorising)."""
    dissipated = 0.0
    collapsed = 0.0
    for m in range(rest_length.size):
        dx = pos[m + 1, 0] - pos[m, 0]
        dy = pos[m + 1, 1] - pos[m, 1]
        length = np.sqrt(dx * dx + dy * dy)
        inverse = 1.0 / length
        rate = ((vel[m + 1, 0] - vel[m, 0]) * dx + (vel[m + 1, 1] - vel[m, 1]) * dy) * inverse
        tension = stiffness[m] * (length - rest_length[m]) + damping[m] * rate
        tension_x[m] = tension * dx * inverse
        tension_y[m] = tension * dy * inverse
        dissipated += damping[m] * rate * rate
        collapsed += 1.0 if length < COLLAPSE * rest_length[m] else 0.0
    return dissipated, collapsed


@vector_kernel
def add_run_tensions(force, tension_x, tension_y):
    """Equal and opposite link forces (eq. 2.1) on a run of particles (slices): particle m
    takes link m's pull and minus link m - 1's."""
    last = tension_x.size
    force[0, 0] += tension_x[0]
    force[0, 1] += tension_y[0]
    for m in range(1, last):
        force[m, 0] += tension_x[m] - tension_x[m - 1]
        force[m, 1] += tension_y[m] - tension_y[m - 1]
    force[last, 0] -= tension_x[last - 1]
    force[last, 1] -= tension_y[last - 1]


@kernel
def first_collapsed(links, pos, start, stop):
    """The first link of links[start:stop] shorter than COLLAPSE a0, or -1."""
    for k in range(start, stop):
        dx = pos[links.second[k], 0] - pos[links.first[k], 0]
        dy = pos[links.second[k], 1] - pos[links.first[k], 1]
        if np.sqrt(dx * dx + dy * dy) < COLLAPSE * links.rest_length[k]:
            return k
    return -1


@kernel
def apply_axial(links, pos, vel, force, ledger_acc, dt):
    """Add elastic (2.1) and dashpot (2.2) forces; book the dashpot dissipation.

    Per run of consecutive links: every link's force in one vectorised loop, then added to
    the run's particles. Returns the index of a collapsed link (shorter than COLLAPSE a0)
    or -1."""
    collapsed = -1
    dissipated = 0.0
    for r in range(links.runs.shape[0]):
        start = links.runs[r, 0]
        stop = links.runs[r, 1]
        first = links.runs[r, 2]
        particles = slice(first, first + stop - start + 1)
        run = slice(start, stop)
        rate, short = run_tensions(
            pos[particles], vel[particles], links.rest_length[run], links.stiffness[run],
            links.damping[run], links.tension_x[run], links.tension_y[run],
        )
        dissipated += rate
        add_run_tensions(force[particles], links.tension_x[run], links.tension_y[run])
        if short > 0.0 and collapsed < 0:
            collapsed = first_collapsed(links, pos, start, stop)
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
