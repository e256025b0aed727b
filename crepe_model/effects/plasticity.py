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
from .angles import fast_atan2
from .axial import COLLAPSE, add_tension, link_geometry
from .bending import add_arm_forces, arm_rate, wrapped
from .compiled import inline_kernel, kernel, vector_kernel

Plasticity = namedtuple(
    "Plasticity",
    "link_modulus link_hardening link_yield link_section link_volume "
    "link_stress link_back link_strain "
    "sublayer_z sublayer_area triple_modulus triple_hardening triple_yield triple_self_moment "
    "triple_rest triple_moment_stiffness sublayer_stress sublayer_back triple_strain "
    "triple_curvature triple_moment",
)
Plasticity.__doc__ = """Per link: E1, H, sigma_y, w h, w h a0 and the state (sigma, alpha, strain);
per triple: the sublayer positions z_j and areas w h/n, E1, H, sigma_y, the sublayers' own
bending stiffness, a0, k_b/a0, and the state (sigma_j, alpha_j (T, n), mean strain,
curvature, moment)."""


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
    arrays["link_plastic_strain"] = plastic.link_strain - plastic.link_stress / (
        plastic.link_modulus)
    return arrays


def hardening_modulus(youngs: np.ndarray, plastic: np.ndarray) -> np.ndarray:
    """H = E1 E2 / (E1 - E2); infinite (elastic) where E2 = E1."""
    youngs = np.asarray(youngs, dtype=float)
    plastic = np.asarray(plastic, dtype=float)
    gap = youngs - plastic
    return np.where(gap > 0.0, youngs * plastic / np.where(gap > 0.0, gap, 1.0), np.inf)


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
        f64(link_modulus), hardening_modulus(link_modulus, link_plastic), f64(link_yield),
        f64(width * link_thickness), f64(width * link_thickness * spacing),
        np.zeros(links), np.zeros(links), np.zeros(links),
        # z_j and areas per triple (thickness may vary along the web): (T, n)
        np.ascontiguousarray(h[:, None] * fraction[None, :]),
        f64(width * h / sublayers),
        f64(triple_modulus), hardening_modulus(triple_modulus, triple_plastic), f64(triple_yield),
        f64(triple_modulus * width * h**3 / (12.0 * sublayers**2)),
        np.full(triples, float(spacing)),
        f64(triple_modulus * width * h**3 / (12.0 * spacing)),
        np.zeros((triples, sublayers)), np.zeros((triples, sublayers)),
        np.zeros(triples), np.zeros(triples), np.zeros(triples),
    )


@inline_kernel
def kinematic_update(stress, back, increment, modulus, hardening, yield_stress):
    """Return mapping of the bilinear law with kinematic hardening: (sigma, alpha)."""
    trial = stress + modulus * increment
    excess = abs(trial - back) - yield_stress
    if excess <= 0.0 or hardening == np.inf:
        return trial, back
    direction = 1.0 if trial > back else -1.0
    slip = excess / (modulus + hardening)
    return trial - modulus * slip * direction, back + hardening * slip * direction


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
            plastic.link_hardening[k], plastic.link_yield[k],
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
def update_sublayers(stress, back, z, k, mean_increment, curvature_increment, modulus,
                     hardening, yield_stress):
    """The return mapping of :func:`kinematic_update` on the sublayers of triple k (row k of
    the (T, n) state; eq. 3.2 strains), branch-free so that it vectorises (the row is indexed,
    not sliced: a slice per triple would cost a reference count). Returns sum sigma_j z_j."""
    yielding = hardening < np.inf  # H = inf (E2 = E1) never yields
    stress_share = modulus / (modulus + hardening) if yielding else 0.0
    back_share = hardening / (modulus + hardening) if yielding else 0.0
    first_moment = 0.0
    for j in range(z.shape[1]):
        trial = stress[k, j] + modulus * (mean_increment - z[k, j] * curvature_increment)
        relative = trial - back[k, j]
        excess = max(abs(relative) - yield_stress, 0.0)
        direction = 1.0 if relative > 0.0 else -1.0
        stress[k, j] = trial - stress_share * excess * direction
        back[k, j] += back_share * excess * direction
        first_moment += stress[k, j] * z[k, j]
    return first_moment


@kernel
def apply_plastic_bending(triples, plastic, pos, vel, force, ledger_acc, dt):
    """Elasto-plastic bending (eqs. 3.2-3.6) with viscous bending (2.5); book the work.

    The moment (eq. 3.5) is the sublayers' own bending plus -sum sigma_j z_j w h/n."""
    dissipated = 0.0
    work = 0.0
    # the state arrays, taken out of the tuple once: a field read per call costs a reference
    # count on each array
    sublayer_stress = plastic.sublayer_stress
    sublayer_back = plastic.sublayer_back
    sublayer_z = plastic.sublayer_z
    for k in range(triples.centre.size):
        a = triples.left[k]
        b = triples.centre[k]
        c = triples.right[k]
        d1x = pos[b, 0] - pos[a, 0]
        d1y = pos[b, 1] - pos[a, 1]
        d2x = pos[c, 0] - pos[b, 0]
        d2y = pos[c, 1] - pos[b, 1]
        l1_sq = d1x * d1x + d1y * d1y
        l2_sq = d2x * d2x + d2y * d2y
        l1 = np.sqrt(l1_sq)
        l2 = np.sqrt(l2_sq)
        rest = plastic.triple_rest[k]
        theta = fast_atan2(d1x * d2y - d1y * d2x, d1x * d2x + d1y * d2y)
        # the turning angle is followed through its increments, so that a plastic hinge
        # folding past 180 deg does not jump from +pi to -pi
        previous = triples.rest_angle[k] + plastic.triple_curvature[k] * rest
        curvature = plastic.triple_curvature[k] + wrapped(theta - previous) / rest
        mean_strain = 0.5 * (l1 + l2) / rest - 1.0
        curvature_increment = curvature - plastic.triple_curvature[k]
        mean_increment = mean_strain - plastic.triple_strain[k]
        plastic.triple_curvature[k] = curvature
        plastic.triple_strain[k] = mean_strain
        first_moment = update_sublayers(
            sublayer_stress, sublayer_back, sublayer_z, k, mean_increment, curvature_increment,
            plastic.triple_modulus[k], plastic.triple_hardening[k], plastic.triple_yield[k],
        )
        moment = (plastic.triple_self_moment[k] * curvature
                  - first_moment * plastic.sublayer_area[k])
        work += 0.5 * (plastic.triple_moment[k] + moment) * curvature_increment * rest
        plastic.triple_moment[k] = moment
        coefficient = triples.rotation_damping[k]
        omega1 = arm_rate(pos, vel, a, b, l1_sq)
        omega2 = arm_rate(pos, vel, b, c, l2_sq)
        scale_a = moment / l1_sq - coefficient * omega1 / l1
        scale_c = moment / l2_sq + coefficient * omega2 / l2
        dissipated += coefficient * (omega1 * omega1 * l1 + omega2 * omega2 * l2)
        add_arm_forces(force, a, b, c, scale_a, scale_c, d1x, d1y, d2x, d2y)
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
