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

from . import ledger
from .angles import fast_atan2
from .compiled import inline_kernel, kernel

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


@kernel
def turning_angle(ax, ay, bx, by, cx, cy):
    """Signed angle (rad) from arm a->b to arm b->c; 0 for a straight triple."""
    d1x = bx - ax
    d1y = by - ay
    d2x = cx - bx
    d2y = cy - by
    return fast_atan2(d1x * d2y - d1y * d2x, d1x * d2x + d1y * d2y)


@kernel
def wrapped(angle):
    """Angle mapped to (-pi, pi]."""
    if angle > np.pi:
        return angle - 2.0 * np.pi
    if angle <= -np.pi:
        return angle + 2.0 * np.pi
    return angle


@kernel
def arm_rate(pos, vel, tail, head, l_sq):
    """Angular velocity (1/s) of the arm tail -> head."""
    return (
        (pos[head, 0] - pos[tail, 0]) * (vel[head, 1] - vel[tail, 1])
        - (pos[head, 1] - pos[tail, 1]) * (vel[head, 0] - vel[tail, 0])
    ) / l_sq


@inline_kernel
def add_arm_forces(force, a, b, c, scale_a, scale_c, d1x, d1y, d2x, d2y):
    """Forces scale_a (d1y, -d1x) on a and scale_c (d2y, -d2x) on c, their negative sum on b
    (eq. 2.4): the moment's forces normal to the arms d1 = r_b - r_a, d2 = r_c - r_b."""
    fax = scale_a * d1y
    fay = -scale_a * d1x
    fcx = scale_c * d2y
    fcy = -scale_c * d2x
    force[a, 0] += fax
    force[a, 1] += fay
    force[c, 0] += fcx
    force[c, 1] += fcy
    force[b, 0] -= fax + fcx
    force[b, 1] -= fay + fcy


@kernel
def apply_bending(triples, pos, vel, force, ledger_acc, dt):
    """Add elastic (2.3, 2.4) and viscous (2.5) bending forces; book the dissipation.

    With arms d1 = r_b - r_a and d2 = r_c - r_b, the elastic moment M acts on a as
    (M/|d1|^2) (d1y, -d1x) and on c as (M/|d2|^2) (d2y, -d2x) (F = -M dtheta/dr); each arm's
    angular velocity omega about b is resisted by c_a h^2/(12 a0) omega normal to the arm.
    Along a chain the right arm of one triple is the left arm of the next: its length and
    rotation rate are carried over instead of computed twice."""
    dissipated = 0.0
    previous_right = -1
    l2_sq = 1.0
    l2 = 1.0
    omega2 = 0.0
    for k in range(triples.centre.size):
        a = triples.left[k]
        b = triples.centre[k]
        c = triples.right[k]
        d1x = pos[b, 0] - pos[a, 0]
        d1y = pos[b, 1] - pos[a, 1]
        d2x = pos[c, 0] - pos[b, 0]
        d2y = pos[c, 1] - pos[b, 1]
        if previous_right == b and triples.centre[k - 1] == a:
            l1_sq, l1, omega1 = l2_sq, l2, omega2
        else:
            l1_sq = d1x * d1x + d1y * d1y
            l1 = np.sqrt(l1_sq)
            omega1 = arm_rate(pos, vel, a, b, l1_sq)
        l2_sq = d2x * d2x + d2y * d2y
        l2 = np.sqrt(l2_sq)
        omega2 = arm_rate(pos, vel, b, c, l2_sq)
        previous_right = c
        theta = fast_atan2(d1x * d2y - d1y * d2x, d1x * d2x + d1y * d2y)
        moment = triples.moment_stiffness[k] * wrapped(theta - triples.rest_angle[k])
        coefficient = triples.rotation_damping[k]
        # arm b->a is -d1: its rate about b equals that of link a->b
        scale_a = moment / l1_sq - coefficient * omega1 / l1
        scale_c = moment / l2_sq + coefficient * omega2 / l2
        dissipated += coefficient * (omega1 * omega1 * l1 + omega2 * omega2 * l2)
        add_arm_forces(force, a, b, c, scale_a, scale_c, d1x, d1y, d2x, d2y)
    ledger_acc[ledger.DISSIPATED_BENDING] += dissipated * dt


@kernel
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
