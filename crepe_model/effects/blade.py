"""The doctor blade: rigid-wall penalty contact, eq. 2.11, with Coulomb friction and a finite
edge. (The Yankee surface pushes the web back through the adhesive layer in compression,
:mod:`crepe_model.effects.cohesive`.)

The blade is rigid and each contact involves one particle, so the penalty normal force
k_c d_p is integrated implicitly (backward Euler on that particle's normal coordinate): the
force is k_c times the penetration at the end of the step. The law is eq. 2.11 unchanged;
the implicit treatment makes the stiff penalty (k_c = 1000 k_a by default) unconditionally
stable, so it does not limit the time step. Coulomb friction |f_t| <= mu_f |f_n| is applied in
the same update and can stop, but never reverse, the sliding velocity in a step.

Coordinates: the Yankee surface is the line y = 0 moving at V_in along +x; the blade face runs
from its tip on the Yankee along u = (-cos delta, sin delta) for edge_length; its outward
normal n = (-sin delta, -cos delta) points into the pocket. A particle behind the face
(n . (r - tip) < 0) with u . (r - tip) <= edge_length is in contact.
"""

from collections import namedtuple

import numpy as np

from .compiled import inline_kernel, kernel

Blade = namedtuple(
    "Blade", "tip direction normal edge_length stiffness friction max_penetration"
)
Blade.__doc__ = """Blade: tip (2,), face direction u (2,), normal n (2,), edge length (m),
k_c (N/m),
mu_f, and a length-1 array recording the deepest penetration seen (m)."""

def blade_geometry(angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Face direction u and pocket normal n for a creping angle delta (rad)."""
    direction = np.array([-np.cos(angle), np.sin(angle)])
    normal = np.array([-np.sin(angle), -np.cos(angle)])
    return direction, normal


def make_blade(tip: tuple[float, float] | np.ndarray, angle: float, edge_length: float,
               stiffness: float, friction: float) -> Blade:
    """Blade with its tip at ``tip`` on the Yankee surface."""
    direction, normal = blade_geometry(angle)
    return Blade(
        np.asarray(tip, dtype=np.float64), direction, normal, float(edge_length),
        float(stiffness), float(friction), np.zeros(1),
    )


@inline_kernel
def implicit_normal_force(stiffness, penetration, normal_velocity, mass, dt):
    """Penalty force k d at the end of the step (backward Euler), >= 0 (N)."""
    predicted = penetration - dt * normal_velocity
    if predicted <= 0.0:
        return 0.0
    return stiffness * predicted / (1.0 + stiffness * dt * dt / mass)


@inline_kernel
def blade_contact(blade, i, pos, vel, mass, dt):
    """Blade penalty (2.11) with Coulomb friction on particle i (after its explicit update).

    Returns the x-force of the blade on the particle (N), the normal work (J), the friction
    loss (J) and the penetration at the end of the step (m)."""
    tx = blade.direction[0]
    ty = blade.direction[1]
    nx = blade.normal[0]
    ny = blade.normal[1]
    rx = pos[i, 0] - blade.tip[0]
    ry = pos[i, 1] - blade.tip[1]
    if rx * tx + ry * ty > blade.edge_length:
        return 0.0, 0.0, 0.0, 0.0
    penetration = -(rx * nx + ry * ny)
    v_n = vel[i, 0] * nx + vel[i, 1] * ny
    f_n = implicit_normal_force(blade.stiffness, penetration, v_n, mass[i], dt)
    if f_n <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    vel[i, 0] += dt * f_n * nx / mass[i]
    vel[i, 1] += dt * f_n * ny / mass[i]
    v_t = vel[i, 0] * tx + vel[i, 1] * ty
    f_t = min(blade.friction * f_n, mass[i] * abs(v_t) / dt)
    if v_t > 0.0:
        f_t = -f_t
    vel[i, 0] += dt * f_t * tx / mass[i]
    vel[i, 1] += dt * f_t * ty / mass[i]
    work = f_n * (vel[i, 0] * nx + vel[i, 1] * ny) * dt
    lost = -f_t * (vel[i, 0] * tx + vel[i, 1] * ty) * dt
    return f_n * nx + f_t * tx, work, lost, f_n / blade.stiffness


@kernel
def blade_energy(blade, pos, free):
    """Penalty energy k_c d^2 / 2 stored in the blade contacts of free particles (J)."""
    energy = 0.0
    for i in range(pos.shape[0]):
        if not (free[i, 0] and free[i, 1]):
            continue
        rx = pos[i, 0] - blade.tip[0]
        ry = pos[i, 1] - blade.tip[1]
        depth = -(rx * blade.normal[0] + ry * blade.normal[1])
        along = rx * blade.direction[0] + ry * blade.direction[1]
        if depth > 0.0 and along <= blade.edge_length:
            energy += 0.5 * blade.stiffness * depth * depth
    return energy
