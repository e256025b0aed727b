"""Elasto-plastic web: bilinear law with kinematic hardening (Sec. 3.2.1, Fig. 3.1) for the
axial links (eq. 3.1) and, through n sublayers, for bending (eqs. 3.2-3.6).

Each link carries a stress sigma and a back stress alpha; each bending triple carries them
for every sublayer j at z_j = (j - (1+n)/2) h/n (eq. 3.3). Strains enter as increments: the
sublayer strain is eps_j = eps_mean - z_j kappa (eq. 3.2), with eps_mean the mean strain of the
two arms and kappa = (theta - theta0)/a0 the curvature on the rest length (the small-angle
form of eq. 3.4 that the elastic engine uses too), theta followed through its increments.
The return mapping keeps |sigma - alpha| <= sigma_y with the hardening modulus
H = E1 E2/(E1 - E2), so the slope after yield is E2 and reverse loading yields at sigma_y
below the shifted centre (Bauschinger). E2 = E1 is elastic.

The moment is M = sum_j (-sigma_j z_j w h/n) (eq. 3.5) plus the elastic bending of each
sublayer about its own centre, E1 kappa w h^3/(12 n^2), which makes an unyielded section
bend exactly as the elastic engine (the midpoint sum alone gives k_b (1 - 1/n^2)). The
forces are M/|arm| normal to each arm (eq. 3.6), as in :mod:`bending`; the viscous parts of
eqs. 2.2 and 2.5 are unchanged.

Energy: the work of the plastic stresses is integrated (trapezoidal in the strain
increment); the elastic part 1/2 sigma^2/E1 per volume and 1/2 M^2 a0/k_b per triple is stored;
the rest is plastic dissipation (hardening energy included).
"""

from collections import namedtuple

import numpy as np

from . import ledger
from .axial import COLLAPSE, add_tension, link_geometry
from .bending import (
    add_run_forces,
    arm_turning_angle,
    measure_arms,
    run_slices,
    set_arm_forces,
    wrapped,
)
from .compiled import inline_kernel, kernel, vector_kernel

Plasticity = namedtuple(
    "Plasticity",
    "link_modulus link_stress_share link_back_share link_yield link_section link_volume "
    "link_stress link_back link_strain "
    "sublayer_z sublayer_area triple_modulus triple_stress_share triple_back_share triple_yield "
    "triple_self_moment "
    "triple_rest triple_moment_stiffness sublayer_stress sublayer_back triple_strain "
    "triple_curvature triple_moment triple_mean_increment triple_curvature_increment "
    "triple_first_moment",
)
Plasticity.__doc__ = """Per link: E1, the return shares (:func:`return_shares`), sigma_y, w h,
w h a0 and the state (sigma, alpha, strain); per triple: the sublayer positions z_j and areas
w h/n, E1, the return shares, sigma_y, the sublayers' own bending stiffness, a0, k_b/a0, and
the state (sigma_j, alpha_j, mean strain, curvature, moment); the sublayer arrays are (n, T),
sublayer-major, so that one sublayer of every triple is updated in one vectorised loop;
scratch per triple: the step's strain and curvature increments and sum_j sigma_j z_j."""


STATE_UNITS = {
    "link_stress": "Pa", "link_back": "Pa", "link_strain": "1", "link_plastic_strain": "1",
    "sublayer_z": "m", "sublayer_stress": "Pa", "sublayer_back": "Pa", "triple_strain": "1",
    "triple_curvature": "1/m", "triple_moment": "N m",
}
"""The plastic state a run keeps (per link (L,), per triple (T,), per triple and sublayer (T, n))
with its units: stress sigma and back stress alpha, strain, the plastic strain eps - sigma/E1
of each link, and each triple's sublayer positions, stresses, mean strain, curvature, moment."""


def state_arrays(plastic: Plasticity) -> dict[str, np.ndarray]:
    """Copies of the state of :data:`STATE_UNITS` (the history a creped sheet carries)."""
    arrays = {name: np.array(getattr(plastic, name)) for name in STATE_UNITS
              if name != "link_plastic_strain"}
    for name in ("sublayer_z", "sublayer_stress", "sublayer_back"):
        arrays[name] = np.ascontiguousarray(arrays[name].T)  # (T, n): one row per triple
    arrays["link_plastic_strain"] = plastic.link_strain - plastic.link_stress / (
        plastic.link_modulus)
    return arrays


def return_shares(youngs: np.ndarray, plastic: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How a yield excess is shared by the return mapping (Fig. 3.1): E1/(E1 + H) = 1 - E2/E1
    comes off the stress and H/(E1 + H) = E2/E1 goes to the back stress, with the hardening
    modulus H = E1 E2/(E1 - E2); both 0 where E2 = E1 (elastic, never yields)."""
    youngs = np.asarray(youngs, dtype=float)
    plastic = np.asarray(plastic, dtype=float)
    yields = plastic < youngs
    return (np.where(yields, 1.0 - plastic / youngs, 0.0),
            np.where(yields, plastic / youngs, 0.0))


def make_plasticity(
    link_modulus: np.ndarray, link_plastic: np.ndarray, link_yield: np.ndarray,
    link_thickness: np.ndarray, triple_modulus: np.ndarray, triple_plastic: np.ndarray,
    triple_yield: np.ndarray, triple_thickness: np.ndarray, spacing: float, width: float,
    sublayers: int,
) -> Plasticity:
    """Plastic state for the links and triples of a web, all stress free."""
    f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    links = link_modulus.size
    triples = triple_modulus.size
    fraction = (np.arange(1, sublayers + 1) - (1 + sublayers) / 2.0) / sublayers
    h = f64(triple_thickness)
    return Plasticity(
        f64(link_modulus), *return_shares(link_modulus, link_plastic), f64(link_yield),
        f64(width * link_thickness), f64(width * link_thickness * spacing),
        np.zeros(links), np.zeros(links), np.zeros(links),
        # z_j and areas per triple (thickness may vary along the web): (n, T)
        np.ascontiguousarray(fraction[:, None] * h[None, :]),
        f64(width * h / sublayers),
        f64(triple_modulus), *return_shares(triple_modulus, triple_plastic),
        f64(triple_yield),
        f64(triple_modulus * width * h**3 / (12.0 * sublayers**2)),
        np.full(triples, float(spacing)),
        f64(triple_modulus * width * h**3 / (12.0 * spacing)),
        np.zeros((sublayers, triples)), np.zeros((sublayers, triples)),
        *(np.zeros(triples) for _ in range(6)),
    )


@inline_kernel
def kinematic_update(stress, back, increment, modulus, stress_share, back_share, yield_stress):
    """Return mapping of the bilinear law with kinematic hardening (Fig. 3.1, eq. 3.1):
    (sigma, alpha) after a strain increment, the excess over sigma_y shared as
    :func:`return_shares` says. Branch-free, so that loops calling it vectorise."""
    trial = stress + modulus * increment
    relative = trial - back
    excess = max(abs(relative) - yield_stress, 0.0)
    direction = 1.0 if relative > 0.0 else -1.0
    return (trial - stress_share * excess * direction,
            back + back_share * excess * direction)


@kernel
def apply_plastic_axial(links, plastic, pos, vel, force, ledger_acc, dt):
    """Axial force sigma w h (eq. 3.1) plus the dashpot (2.2); book the plastic work.

    Returns the index of a collapsed link (shorter than COLLAPSE a0), or -1."""
    collapsed = -1
    dissipated = 0.0
    work = 0.0
    for k in range(links.first.size):
        i = links.first[k]
        j = links.second[k]
        length, ex, ey, rate = link_geometry(pos, vel, i, j)
        if length < COLLAPSE * links.rest_length[k]:
            collapsed = k
        strain = (length - links.rest_length[k]) / links.rest_length[k]
        increment = strain - plastic.link_strain[k]
        old = plastic.link_stress[k]
        stress, back = kinematic_update(
            old, plastic.link_back[k], increment, plastic.link_modulus[k],
            plastic.link_stress_share[k], plastic.link_back_share[k], plastic.link_yield[k],
        )
        plastic.link_stress[k] = stress
        plastic.link_back[k] = back
        plastic.link_strain[k] = strain
        work += 0.5 * (old + stress) * increment * plastic.link_volume[k]
        tension = stress * plastic.link_section[k] + links.damping[k] * rate
        add_tension(force, i, j, tension, ex, ey)
        dissipated += links.damping[k] * rate * rate
    ledger_acc[ledger.DISSIPATED_AXIAL] += dissipated * dt
    ledger_acc[ledger.WORK_PLASTIC] += work
    return collapsed


@vector_kernel
def bending_increments(arm_x, arm_y, arm_inverse, rest_angle, triple_rest, curvature,
                       strain, curvature_increment, mean_increment):
    """Eqs. 3.2-3.4 on a run of triples (triple k has arms k, k + 1): the curvature
    kappa = (theta - theta0)/a0 and the mean strain of the two arms, and their increments
    over the step. The turning angle is followed through its increments, so that a plastic
    hinge folding past 180 deg does not jump from +pi to -pi."""
    for k in range(rest_angle.size):
        theta = arm_turning_angle(k, arm_x, arm_y)
        rest = triple_rest[k]
        previous = rest_angle[k] + curvature[k] * rest
        increment = wrapped(theta - previous) / rest
        mean_strain = 0.5 * (1.0 / arm_inverse[k] + 1.0 / arm_inverse[k + 1]) / rest - 1.0
        curvature_increment[k] = increment
        mean_increment[k] = mean_strain - strain[k]
        curvature[k] += increment
        strain[k] = mean_strain


@vector_kernel
def update_sublayers(stress, back, z, run, mean_increment, curvature_increment, modulus,
                     stress_share, back_share, yield_stress, first_moment):
    """The return mapping of :func:`kinematic_update` for every sublayer of a run of triples
    (the columns ``run`` of the (n, T) state; eq. 3.2 strains eps_mean - z kappa), branch-free so
    that the loop over the triples vectorises; first_moment gets sum_j sigma_j z_j."""
    first_moment[:] = 0.0
    for j in range(z.shape[0]):
        update_sublayer(stress[j, run], back[j, run], z[j, run],
                        mean_increment, curvature_increment, modulus, stress_share, back_share,
                        yield_stress, first_moment)


@vector_kernel
def update_sublayer(stress, back, z, mean_increment, curvature_increment, modulus,
                    stress_share, back_share, yield_stress, first_moment):
    """One sublayer of a run of triples (see :func:`update_sublayers`)."""
    for k in range(modulus.size):
        stress[k], back[k] = kinematic_update(
            stress[k], back[k], mean_increment[k] - z[k] * curvature_increment[k], modulus[k],
            stress_share[k], back_share[k], yield_stress[k],
        )
        first_moment[k] += stress[k] * z[k]


@vector_kernel
def plastic_arm_forces(self_moment, area, first_moment, curvature, curvature_increment,
                       triple_rest, moment, rotation_damping, arm_x, arm_y, arm_inverse,
                       arm_spin, left_x, left_y, right_x, right_y):
    """The moment of eq. 3.5 (the sublayers' own bending plus -sum sigma_j z_j w h/n) and its
    forces on the outer particles (eq. 3.6) with viscous bending (2.5), on a run of triples.
    Returns (plastic work of the moments (J), viscous dissipation rate (W))."""
    work = 0.0
    dissipated = 0.0
    for k in range(moment.size):
        new = self_moment[k] * curvature[k] - first_moment[k] * area[k]
        work += 0.5 * (moment[k] + new) * curvature_increment[k] * triple_rest[k]
        moment[k] = new
        dissipated += set_arm_forces(k, new, rotation_damping[k], arm_x, arm_y, arm_inverse,
                                     arm_spin, left_x, left_y, right_x, right_y)
    return work, dissipated


@kernel
def apply_plastic_bending(triples, plastic, pos, vel, force, ledger_acc, dt):
    """Elasto-plastic bending (eqs. 3.2-3.6) with viscous bending (2.5); book the work.

    Per run of consecutive triples, as :func:`bending.apply_bending`: the arms, then the
    curvature and strain increments, the sublayers (one vectorised loop per sublayer), the
    moments and their forces, and the forces added to the particles."""
    work = 0.0
    dissipated = 0.0
    for r in range(triples.runs.shape[0]):
        particles, arms, run = run_slices(triples.runs, r)
        measure_arms(pos[particles], vel[particles], triples.arm_x[arms], triples.arm_y[arms],
                     triples.arm_inverse[arms], triples.arm_spin[arms])
        bending_increments(
            triples.arm_x[arms], triples.arm_y[arms], triples.arm_inverse[arms],
            triples.rest_angle[run], plastic.triple_rest[run], plastic.triple_curvature[run],
            plastic.triple_strain[run], plastic.triple_curvature_increment[run],
            plastic.triple_mean_increment[run],
        )
        update_sublayers(
            plastic.sublayer_stress, plastic.sublayer_back, plastic.sublayer_z, run,
            plastic.triple_mean_increment[run],
            plastic.triple_curvature_increment[run], plastic.triple_modulus[run],
            plastic.triple_stress_share[run], plastic.triple_back_share[run],
            plastic.triple_yield[run],
            plastic.triple_first_moment[run],
        )
        run_work, run_dissipated = plastic_arm_forces(
            plastic.triple_self_moment[run], plastic.sublayer_area[run],
            plastic.triple_first_moment[run], plastic.triple_curvature[run],
            plastic.triple_curvature_increment[run], plastic.triple_rest[run],
            plastic.triple_moment[run], triples.rotation_damping[run], triples.arm_x[arms],
            triples.arm_y[arms], triples.arm_inverse[arms], triples.arm_spin[arms],
            triples.left_x[run], triples.left_y[run], triples.right_x[run],
            triples.right_y[run],
        )
        work += run_work
        dissipated += run_dissipated
        add_run_forces(force[particles], triples.left_x[run], triples.left_y[run],
                       triples.right_x[run], triples.right_y[run])
    ledger_acc[ledger.DISSIPATED_BENDING] += dissipated * dt
    ledger_acc[ledger.WORK_PLASTIC] += work


@kernel
def plastic_stored_energy(plastic):
    """(elastic energy of the links, of the triples) (J): 1/2 sigma^2 V/E1, 1/2 M^2 a0/k_b."""
    axial = 0.0
    for k in range(plastic.link_stress.size):
        axial += 0.5 * plastic.link_stress[k] ** 2 / plastic.link_modulus[k] * (
            plastic.link_volume[k])
    bending = 0.0
    for k in range(plastic.triple_moment.size):
        bending += 0.5 * plastic.triple_moment[k] ** 2 / plastic.triple_moment_stiffness[k]
    return axial, bending
