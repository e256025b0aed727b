"""Explicit time-step safety: the stability limit of the semi-implicit Euler step (eqs.
2.16-2.18; the thesis checks its ~1 ns step against the wave and contact time scales,
Sec. 2.2.5).

For each particle and each direction (along the sheet: axial links and cohesive shear;
across it: bending, cohesive opening and self-contact) the Gershgorin row sums give a
stiffness K and a damping C bounding the largest eigenvalues of the linearised system. A
damped oscillator under symplectic Euler is stable for dt < (2/omega)(sqrt(1+zeta^2) - zeta),
omega = sqrt(K/m), zeta = C/(2 m omega) (2/omega for zeta = 0, 2m/C for zeta >> 1). The
limit is the smallest over particles and directions. The blade penalty is integrated
implicitly (:mod:`crepe_model.effects.blade`) and does not limit the step.
``time_step = "auto"`` takes SAFETY times the limit (for a plastic web, the limit with links
shortened to PLASTIC_COMPRESSION a0), and also keeps a particle moving at the fastest web
speed from crossing more than a quarter of the self-contact distance per step. A run whose
energy balance breaks down is stopped (:mod:`crepe_model.simulate`).
"""

import sys
from dataclasses import dataclass

import numpy as np

from .effects.axial import axial_stiffness_rows
from .effects.bending import bending_stiffness_rows
from .effects.cohesive import cohesive_stiffness_rows
from .effects.interlayer import interlayer_stiffness_rows
from .effects.self_contact import self_contact_stiffness_rows
from .errors import SceneError, warn
from .scene import INT64
from .system import ParticleSystem

SAFETY = 0.7
NEAR_LIMIT = 0.8
"""A given step above this fraction of the initial stability limit is warned about: on the
Fig. 2.10 scene 0.88 x the limit blew up at 7 us, 0.74 x (the thesis's 1 ns) ran through."""


@dataclass(frozen=True)
class StepLimit:
    """The stability limit (s), the direction that sets it, the particle where it is set and
    the element that sets it there (a key of SET_BY)."""

    limit: float
    direction: str
    particle: int
    element: str = ""

    @property
    def where(self) -> str:
        """Where and by what the limit is set, for messages."""
        by = f", by the {self.element} ({SET_BY[self.element]})" if self.element else ""
        return f"{self.direction} at particle {self.particle}{by}"


SET_BY = {  # element -> the scene keys that set its stiffness (or damping)
    "axial links": "[web] youngs_modulus and the spacing a0 = length / (particles - 1)",
    "bending triples": "[web] youngs_modulus, thickness and the spacing a0",
    "cohesive zone": "[adhesive] strength and critical_separation",
    "self-contact": "[self_contact] stiffness and critical_distance",
    "inter-layer bonds": "[layers] bond_stiffness",
    "viscous damping": "[web] viscosity",
}


def critical_step(stiffness: np.ndarray, damping: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Per-particle stability limit of a damped oscillator under symplectic Euler (s); a
    scene far out of range (a mass of 0) gives 0 or NaN, refused by the caller, not warned of."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        omega = np.sqrt(np.maximum(stiffness, 1e-300) / mass)
        zeta = damping / (2.0 * mass * omega)
        return 2.0 / omega * (np.sqrt(1.0 + zeta**2) - zeta)


PLASTIC_COMPRESSION = 0.5
"""Link length, as a fraction of a0, that the automatic step of a plastic web allows for:
past yield a soft web shortens far more than an elastic one, and the bending stiffness of a
triple grows as (a0/l)^3 (its dashpots as a0/l) as its arms shorten."""


def stability_limit(system: ParticleSystem, compression: float = 1.0) -> StepLimit:
    """The largest stable explicit time step, for links shortened to ``compression`` a0."""
    n = system.particles.mass.size
    zero = np.zeros(n)
    axial_k, axial_c = axial_stiffness_rows(system.axial, n)
    # element -> (stiffness along, stiffness across); the damping rows are summed apart
    parts = {"axial links": (axial_k, zero)}
    along_c, across_c = axial_c, zero
    if system.bending is not None:
        bending_k, bending_c = bending_stiffness_rows(system.bending, system.spacing, n)
        parts["bending triples"] = (zero, bending_k / compression**3)
        across_c = bending_c / compression
    if system.cohesive is not None:
        rows = cohesive_stiffness_rows(system.cohesive, n)
        parts["cohesive zone"] = (rows, rows)
    if system.self_contact is not None:
        parts["self-contact"] = (zero, self_contact_stiffness_rows(system.self_contact, n))
    if system.bonds is not None:
        rows = interlayer_stiffness_rows(system.bonds, system.particles.pos)
        parts["inter-layer bonds"] = (rows, rows)
    mass = system.particles.mass
    if system.background is not None:
        along_c = along_c + system.background.rate * mass
        across_c = across_c + system.background.rate * mass
    best = StepLimit(np.inf, "", -1)
    for side, direction, c in ((0, "along the sheet", along_c), (1, "across the sheet", across_c)):
        k = sum(part[side] for part in parts.values())
        steps = critical_step(k, c, mass)
        i = int(np.argmin(steps))
        if steps[i] < best.limit:
            stiffest = max(parts, key=lambda name: parts[name][side][i])
            damped = c[i] > 2.0 * np.sqrt(k[i] * mass[i])  # zeta > 1: 2 m / C sets it
            best = StepLimit(float(steps[i]), direction, i,
                             "viscous damping" if damped else stiffest)
    return best


def automatic_step(system: ParticleSystem) -> tuple[float, str]:
    """The step of ``time_step = "auto"`` and what sets it."""
    plastic = system.plastic is not None
    dt = SAFETY * stability_limit(system, PLASTIC_COMPRESSION if plastic else 1.0).limit
    reason = (f"{SAFETY} x the limit with links shortened to {PLASTIC_COMPRESSION} a0, as a "
              "yielding web's can be" if plastic else f"{SAFETY} x the limit")
    if system.self_contact is not None:
        fastest = max(system.substrate_speed, 1e-12)
        crossing = 0.25 * system.self_contact.critical_distance / fastest
        if crossing < dt:
            dt, reason = crossing, ("a quarter of the self-contact distance per step at the "
                                    "web's speed")
    return dt, reason


def choose_time_step(system: ParticleSystem, requested: float | None,
                     source: str = "", duration: float = 0.0) -> tuple[float, StepLimit]:
    """The step to run: SAFETY x limit for ``None`` ("auto"), else ``requested`` if stable
    (a SceneError naming the scene file ``source`` if not, or if the automatic step is below
    the normal floats or too small to count the steps of ``duration`` (s) in 64 bits: the
    run is refused before its first step)."""
    limit = stability_limit(system)
    if requested is None:
        dt, reason = automatic_step(system)
        where = f"{source + ': ' if source else ''}[numerics] time_step = \"auto\" would be "
        if not dt >= sys.float_info.min:  # 0, subnormal or NaN: no step can integrate it
            raise SceneError(
                f"{where}{dt:.4g} s ({reason}; the limit {limit.limit:.4g} s is set "
                f"{limit.where}), too small for a float: a value of the scene many orders of "
                "magnitude out of its physical range makes it so; check [web] thickness, "
                "density, youngs_modulus and length and the keys named")
        if not duration / dt < INT64:
            raise SceneError(
                f"{where}{dt:.4g} s ({reason}; the limit is set {limit.where}): "
                f"[numerics] duration / time_step = {duration / dt:.3g} steps, more than the "
                f"{INT64:.3g} (2^63) a run can count; a value of the scene far out "
                "of its physical range makes it so")
        return dt, limit
    if requested > limit.limit:
        raise SceneError(
            f"{source + ': ' if source else ''}[numerics] time_step = {requested:.4g} s is "
            f"above the stability limit {limit.limit:.4g} s of this scene (set {limit.where}); "
            f"use a step below the limit or time_step = \"auto\" ({SAFETY} x limit)"
        )
    if requested > NEAR_LIMIT * limit.limit:
        warn(
            f"{source + ': ' if source else ''}[numerics] time_step = {requested:.4g} s is "
            f"{requested / limit.limit:.0%} of the stability limit {limit.limit:.4g} s of the "
            f"initial state: links shortened at the blade lower it as the crepe forms, and a "
            f"run this close to it can go unstable (\"auto\" takes {SAFETY} x limit)")
    return requested, limit
