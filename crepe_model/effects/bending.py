"""Bending of particle triples (i-1)-(i)-(i+1): elastic bending (2.3, 2.4), viscous bending (2.5).

Elastic bending: the restoring moment M = (k_b / a0)(theta - theta0), with k_b = E w h^3 / 12
and theta the turning angle between the two arms (theta = pi - gamma of eq. 2.3). It acts on
the outer particles as forces M / |arm| perpendicular to each arm and on the centre particle
as their negative sum (eq. 2.4). This is eq. 2.3 with the lever arm of each side taken as
that arm's own length, which makes the force the exact gradient of U = k_b (theta-theta0)^2
/ (2 a0) and keeps the torque balance when the two arms are strained differently (eq. 2.3
as printed, with one strain for both arms, is not conservative; the two agree to O(strain)).

Viscous bending (eq. 2.5, as the thesis defines it): each arm's angular velocity omega
about the centre particle is resisted by |f_v| = c_a omega h^2 / (12 a0), perpendicular to
the arm; the centre particle takes the negative sum.
"""

from collections import namedtuple

import numpy as np
from numba import njit

from . import ledger

BendingTriples = namedtuple(
    "BendingTriples", "left centre right moment_stiffness rotation_damping rest_angle"
)
BendingTriples.__doc__ = """Triples: k_b/a0 (N m), c_a h^2/(12 a0) (N s) and the rest
turning angle (rad)."""


def make_bending_triples(
    left: np.ndarray, centre: np.ndarray, right: np.ndarray,
    moment_stiffness: np.ndarray, rotation_damping: np.ndarray, rest_angle: np.ndarray,
) -> BendingTriples:
    """Pack triple arrays (contiguous, typed) for the kernels."""
    as_int = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    as_float = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    return BendingTriples(
        as_int(left), as_int(centre), as_int(right),
        as_float(moment_stiffness), as_float(rotation_damping), as_float(rest_angle),
    )


@njit(cache=True)
def turning_angle(ax, ay, bx, by, cx, cy):
    """Signed angle (rad) from arm a->b to arm b->c; 0 for a straight triple."""
    d1x = bx - ax
    d1y = by - ay
    d2x = cx - bx
    d2y = cy - by
    return np.arctan2(d1x * d2y - d1y * d2x, d1x * d2x + d1y * d2y)


@njit(cache=True)
def wrapped(angle):
    """Angle mapped to (-pi, pi]."""
    if angle > np.pi:
        return angle - 2.0 * np.pi
    if angle <= -np.pi:
        return angle + 2.0 * np.pi
    return angle


@njit(cache=True)
def add_moment(triples, k, moment, pos, force):
    """Apply a bending moment M on triple k as forces M/|arm| normal to each arm (2.3, 2.4)."""
    a = triples.left[k]
    b = triples.centre[k]
    c = triples.right[k]
    d1x = pos[b, 0] - pos[a, 0]
    d1y = pos[b, 1] - pos[a, 1]
    d2x = pos[c, 0] - pos[b, 0]
    d2y = pos[c, 1] - pos[b, 1]
    s1 = moment / (d1x * d1x + d1y * d1y)
    s2 = moment / (d2x * d2x + d2y * d2y)
    # F = -M dtheta/dr; dtheta/dr_a = perp(d1)/|d1|^2, dtheta/dr_c = perp(d2)/|d2|^2
    fax = s1 * d1y
    fay = -s1 * d1x
    fcx = s2 * d2y
    fcy = -s2 * d2x
    force[a, 0] += fax
    force[a, 1] += fay
    force[c, 0] += fcx
    force[c, 1] += fcy
    force[b, 0] -= fax + fcx
    force[b, 1] -= fay + fcy


@njit(cache=True)
def add_arm_drag(coefficient, centre, tip, pos, vel, force):
    """Eq. 2.5 on one arm: resist its angular velocity about the centre; return the power lost."""
    qx = pos[tip, 0] - pos[centre, 0]
    qy = pos[tip, 1] - pos[centre, 1]
    q2 = qx * qx + qy * qy
    omega = (qx * (vel[tip, 1] - vel[centre, 1]) - qy * (vel[tip, 0] - vel[centre, 0])) / q2
    # |f| = c omega along the arm's direction of rotation perp(q)/|q|
    scale = -coefficient * omega / np.sqrt(q2)
    fx = -scale * qy
    fy = scale * qx
    force[tip, 0] += fx
    force[tip, 1] += fy
    force[centre, 0] -= fx
    force[centre, 1] -= fy
    return coefficient * omega * omega * np.sqrt(q2)


@njit(cache=True)
def apply_bending(triples, pos, vel, force, ledger_acc, dt):
    """Add elastic (2.3, 2.4) and viscous (2.5) bending forces; book the dissipation."""
    dissipated = 0.0
    for k in range(triples.centre.size):
        a = triples.left[k]
        b = triples.centre[k]
        c = triples.right[k]
        theta = turning_angle(pos[a, 0], pos[a, 1], pos[b, 0], pos[b, 1], pos[c, 0], pos[c, 1])
        moment = triples.moment_stiffness[k] * wrapped(theta - triples.rest_angle[k])
        add_moment(triples, k, moment, pos, force)
        coefficient = triples.rotation_damping[k]
        if coefficient > 0.0:
            dissipated += add_arm_drag(coefficient, b, a, pos, vel, force)
            dissipated += add_arm_drag(coefficient, b, c, pos, vel, force)
    ledger_acc[ledger.DISSIPATED_BENDING] += dissipated * dt


@njit(cache=True)
def bending_energy(triples, pos):
    """Bending energy sum (k_b/a0)(theta - theta0)^2 / 2 (J)."""
    energy = 0.0
    for k in range(triples.centre.size):
        a = triples.left[k]
        b = triples.centre[k]
        c = triples.right[k]
        theta = turning_angle(pos[a, 0], pos[a, 1], pos[b, 0], pos[b, 1], pos[c, 0], pos[c, 1])
        delta = wrapped(theta - triples.rest_angle[k])
        energy += 0.5 * triples.moment_stiffness[k] * delta * delta
    return energy


def bending_stiffness_rows(
    triples: BendingTriples, rest_length: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Gershgorin row sums (stiffness, damping) across the sheet; rest_length per particle."""
    stiffness = np.zeros(n)
    damping = np.zeros(n)
    a2 = rest_length[triples.centre] ** 2
    a1 = rest_length[triples.centre]
    np.add.at(stiffness, triples.centre, 8.0 * triples.moment_stiffness / a2)
    for ends in (triples.left, triples.right):
        np.add.at(stiffness, ends, 4.0 * triples.moment_stiffness / a2)
        # each arm is a transverse dashpot c/a0 between centre and tip: row sum 2c/a0 at both
        np.add.at(damping, ends, 2.0 * triples.rotation_damping / a1)
        np.add.at(damping, triples.centre, 2.0 * triples.rotation_damping / a1)
    return stiffness, damping
