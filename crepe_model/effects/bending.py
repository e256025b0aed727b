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
from .axial import consecutive_runs
from .compiled import inline_kernel, kernel, vector_kernel

BendingTriples = namedtuple(
    "BendingTriples",
    "left centre right moment_stiffness rotation_damping rest_angle runs "
    "arm_x arm_y arm_inverse arm_spin left_x left_y right_x right_y",
)
BendingTriples.__doc__ = """Triples (i-1, i, i+1): k_b/a0 (N m), c_a h^2/(12 a0) (N s) and the rest
turning angle (rad). runs (R, 3): [first triple, stop, first particle] of each stretch of
consecutive triples along a chain; the rest is scratch the kernel fills every step: per arm
(the R + len(centre) links of the runs, run r's arms from index start + r) its vector,
1/length and angular velocity; per triple the forces on its outer particles (x, y)."""


def make_bending_triples(
    left: np.ndarray, centre: np.ndarray, right: np.ndarray,
    moment_stiffness: np.ndarray, rotation_damping: np.ndarray, rest_angle: np.ndarray,
) -> BendingTriples:
    """Pack triple arrays (contiguous, typed) for the kernels, with their scratch. The
    triples must be chain triples (i-1, i, i+1)."""
    as_int = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    as_float = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    left, centre, right = as_int(left), as_int(centre), as_int(right)
    if np.any(centre != left + 1) or np.any(right != left + 2):
        raise ValueError("bending triples must be consecutive particles (i-1, i, i+1)")
    runs = consecutive_runs(left)
    arms = left.size + runs.shape[0]
    return BendingTriples(
        left, centre, right,
        as_float(moment_stiffness), as_float(rotation_damping), as_float(rest_angle),
        runs, np.zeros(arms), np.zeros(arms), np.zeros(arms), np.zeros(arms),
        *(np.zeros(left.size) for _ in range(4)),
    )


@kernel
def turning_angle(ax, ay, bx, by, cx, cy):
    """Signed angle (rad) from arm a->b to arm b->c; 0 for a straight triple."""
    d1x = bx - ax
    d1y = by - ay
    d2x = cx - bx
    d2y = cy - by
    return fast_atan2(d1x * d2y - d1y * d2x, d1x * d2x + d1y * d2y)


@inline_kernel
def wrapped(angle):
    """Angle mapped to (-pi, pi] (from (-2 pi, 2 pi])."""
    angle = angle - 2.0 * np.pi if angle > np.pi else angle
    return angle + 2.0 * np.pi if angle <= -np.pi else angle


@vector_kernel
def measure_arms(pos, vel, arm_x, arm_y, arm_inverse, arm_spin):
    """Vector, 1/length and angular velocity of the arms 0 -> 1, 1 -> 2, ... of a run of
    particles (slices: indices from 0 need no wrap-around checks)."""
    for m in range(arm_x.size):
        dx = pos[m + 1, 0] - pos[m, 0]
        dy = pos[m + 1, 1] - pos[m, 1]
        inverse = 1.0 / np.sqrt(dx * dx + dy * dy)
        arm_x[m] = dx
        arm_y[m] = dy
        arm_inverse[m] = inverse
        arm_spin[m] = (
            dx * (vel[m + 1, 1] - vel[m, 1]) - dy * (vel[m + 1, 0] - vel[m, 0])
        ) * inverse * inverse


@inline_kernel
def arm_turning_angle(k, arm_x, arm_y):
    """Signed angle (rad) from arm k to arm k + 1 of a run (triple k)."""
    d1x = arm_x[k]
    d1y = arm_y[k]
    d2x = arm_x[k + 1]
    d2y = arm_y[k + 1]
    return fast_atan2(d1x * d2y - d1y * d2x, d1x * d2x + d1y * d2y)


@inline_kernel
def set_arm_forces(k, moment, coefficient, arm_x, arm_y, arm_inverse, arm_spin, left_x, left_y,
                   right_x, right_y):
    """The forces of moment M on the outer particles of triple k (arms k, k + 1; eq. 2.4) and
    the viscous bending c omega of each arm (eq. 2.5); returns their dissipation rate (W).
    Arm b->a is -d1: its rate about b equals that of link a->b."""
    d1x = arm_x[k]
    d1y = arm_y[k]
    d2x = arm_x[k + 1]
    d2y = arm_y[k + 1]
    inverse1 = arm_inverse[k]
    inverse2 = arm_inverse[k + 1]
    omega1 = arm_spin[k]
    omega2 = arm_spin[k + 1]
    scale_a = (moment * inverse1 - coefficient * omega1) * inverse1
    scale_c = (moment * inverse2 + coefficient * omega2) * inverse2
    left_x[k] = scale_a * d1y
    left_y[k] = -scale_a * d1x
    right_x[k] = scale_c * d2y
    right_y[k] = -scale_c * d2x
    return coefficient * (omega1 * omega1 / inverse1 + omega2 * omega2 / inverse2)


@vector_kernel
def arm_forces(
    moment_stiffness, rotation_damping, rest_angle, arm_x, arm_y, arm_inverse, arm_spin,
    left_x, left_y, right_x, right_y,
):
    """Eqs. 2.3-2.5 on a run of consecutive triples, triple k having arms k and k + 1:
    stores the forces on their outer particles; returns their viscous dissipation rate (W).
    (Called on slices: indices from 0 let the loop vectorise.)"""
    dissipated = 0.0
    for k in range(moment_stiffness.size):
        theta = arm_turning_angle(k, arm_x, arm_y)
        moment = moment_stiffness[k] * wrapped(theta - rest_angle[k])
        dissipated += set_arm_forces(k, moment, rotation_damping[k], arm_x, arm_y, arm_inverse,
                                     arm_spin, left_x, left_y, right_x, right_y)
    return dissipated


@inline_kernel
def run_slices(runs, r):
    """Slices of run r of consecutive triples: its particles, its arms and its triples."""
    start = runs[r, 0]
    stop = runs[r, 1]
    first = runs[r, 2]
    return (slice(first, first + stop - start + 2), slice(start + r, stop + r + 1),
            slice(start, stop))


@vector_kernel
def add_run_forces(force, left_x, left_y, right_x, right_y):
    """Add each triple's forces to its particles k, k + 2 and minus their sum to k + 1 (eq.
    2.4), on a run of particles (slices)."""
    for k in range(left_x.size):
        force[k, 0] += left_x[k]
        force[k, 1] += left_y[k]
        force[k + 2, 0] += right_x[k]
        force[k + 2, 1] += right_y[k]
        force[k + 1, 0] -= left_x[k] + right_x[k]
        force[k + 1, 1] -= left_y[k] + right_y[k]


@kernel
def apply_bending(triples, pos, vel, force, ledger_acc, dt):
    """Add elastic (2.3, 2.4) and viscous (2.5) bending forces; book the dissipation.

    With arms d1 = r_b - r_a and d2 = r_c - r_b, the elastic moment M acts on a as
    (M/|d1|^2) (d1y, -d1x) and on c as (M/|d2|^2) (d2y, -d2x) (F = -M dtheta/dr); each arm's
    angular velocity omega about b is resisted by c_a h^2/(12 a0) omega normal to the arm.
    Per run of consecutive triples: every arm is measured once, then every triple's forces
    (both loops vectorise), then they are added to the particles, b taking minus the sum."""
    dissipated = 0.0
    for r in range(triples.runs.shape[0]):
        particles, arms, run = run_slices(triples.runs, r)
        measure_arms(pos[particles], vel[particles], triples.arm_x[arms], triples.arm_y[arms],
                     triples.arm_inverse[arms], triples.arm_spin[arms])
        dissipated += arm_forces(
            triples.moment_stiffness[run], triples.rotation_damping[run],
            triples.rest_angle[run], triples.arm_x[arms], triples.arm_y[arms],
            triples.arm_inverse[arms], triples.arm_spin[arms], triples.left_x[run],
            triples.left_y[run], triples.right_x[run], triples.right_y[run],
        )
        add_run_forces(force[particles], triples.left_x[run], triples.left_y[run],
                       triples.right_x[run], triples.right_y[run])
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
