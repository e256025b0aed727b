"""Validation cases against the thesis's analytical results.

``max-force``: the first-stage maximum creping force against eq. 2.23 (Sec. 2.3.3, Fig. 2.9).
``buckle-delamination``: buckle-driven delamination of a compressed film, Appendix A: the
equilibrium maximum deflection against zeta = h sqrt(4/3 (eps0/eps_E - 1)) with
eps_E = pi^2 h^2 / (12 b^2) from the arrested delamination half-length b. The formula
assumes a rigid clamp at the front; the film here rests on the adhesive layer's elastic
foundation (k_f = sigma_c/delta_c = E/h), so b is the damage front (first undamaged bond)
plus the foundation length (EI/k_f)^(1/4) = h/12^(1/4). The report also gives the error
with the bare damage front.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .analysis import ALPHA_THESIS, analyse, fitted_alpha, maximum_creping_force
from .effects.axial import make_axial_links
from .effects.bending import make_bending_triples
from .effects.cohesive import make_cohesive_links
from .effects.plasticity import make_plasticity
from .effects.relaxation import BackgroundDamping
from .errors import CrepeError, warn
from .integrator import Particles
from .scene import SCHEMA, SUBLAYERS_MAX, Scene, scene_from_dict, untypical_bare_number
from .simulate import internal_forces, run_scene, run_system
from .system import ChainProperties, ParticleSystem, chain_elements
from .timestep import choose_time_step, stability_limit
from .units import ANGLE, DIMENSIONLESS, to_si, ureg

Progress = Callable[[int, int], None] | None
"""``progress(done, total)`` of a case's run, or None."""


@dataclass
class ValidationReport:
    """Measured against reference, with the relative error and the verdict."""

    case: str
    measured: float
    reference: float
    tolerance: float
    details: dict = field(default_factory=dict)
    quantity: str = ""  # what is measured, e.g. "first-stage maximum creping force"
    unit: str = ""  # its unit (SI), "" for a ratio
    detail_units: dict = field(default_factory=dict)  # detail key -> its unit (SI)
    further_errors: tuple[str, ...] = ()  # detail keys: relative errors held to the tolerance

    @property
    def relative_error(self) -> float:
        """|measured - reference| / |reference|."""
        return abs(self.measured - self.reference) / abs(self.reference)

    @property
    def passed(self) -> bool:
        """Within tolerance, and so is every further error."""
        errors = [self.relative_error, *(self.details[key] for key in self.further_errors)]
        return bool(all(error <= self.tolerance for error in errors))

    def as_dict(self) -> dict:
        """JSON form: measured, reference, relative_error, passed, and the details."""
        return {
            "case": self.case, "quantity": self.quantity, "unit": self.unit,
            "measured": self.measured, "reference": self.reference,
            "relative_error": self.relative_error, "tolerance": self.tolerance,
            "passed": self.passed, **self.details, "units": self.detail_units,
        }


@dataclass(frozen=True)
class Parameter:
    """One ``--param`` of a case: its default and allowed range, in the unit shown."""

    default: float
    low: float = 0.0  # excluded unless ``low_included``
    high: float = math.inf  # excluded
    unit: str = ""
    integer: bool = False
    low_included: bool = False
    meaning: str = ""  # for a ratio: of what, e.g. "b0 / h"
    scene_key: str = ""  # the scene key of this quantity, whose usual range a bare SI number
    # far outside is warned of (thickness=50 is 50 m), as in a scene file

    def allowed(self) -> str:
        """The allowed values, as in "an integer >= 3" or "in (0, 180) deg"."""
        unit = f" {self.unit}" if self.unit else ""
        kind = "an integer " if self.integer else ""
        if self.high == math.inf:
            return f"{kind}{'>=' if self.low_included else '>'} {self.low:g}{unit}"
        opening = "[" if self.low_included else "("
        if self.integer:  # the largest integer below high is allowed
            return f"{kind}in {opening}{self.low:g}, {math.ceil(self.high) - 1:g}]{unit}"
        return f"{kind}in {opening}{self.low:g}, {self.high:g}){unit}"

    def read(self, name: str, raw: str) -> float:
        """A ``--param`` value in the unit shown: a bare number is in that unit; a number with
        a unit (``"1200 m/min"``, ``"50 um"``) is converted to it."""
        try:
            value = float(raw)
        except ValueError:
            pass
        else:
            self.warn_if_untypical(name, raw, value)
            return value
        dimension = ANGLE if self.unit == "deg" else (
            str(ureg.Quantity(1, self.unit).dimensionality) if self.unit else DIMENSIONLESS)
        shown = f"--param {name}"
        return (to_si(raw, dimension, shown)
                / to_si(f"1 {self.unit}" if self.unit else 1.0, dimension, shown))

    def warn_if_untypical(self, name: str, raw: str, value: float) -> None:
        """Warn of a bare number far outside its scene key's usual range (a unit left out)."""
        if not self.scene_key:
            return
        table, key = self.scene_key.rsplit(".", 1)
        reason = untypical_bare_number(raw, value, SCHEMA[table].fields[key])
        if reason is not None:
            warn(f"--param {name}={raw}: {reason}")

    def problem(self, value: float) -> str | None:
        """Why ``value`` is refused, or None."""
        if not math.isfinite(value):
            return f"must be a finite number {self.allowed()}"
        above = value >= self.low if self.low_included else value > self.low
        if (above and value < self.high) and not (self.integer and value != int(value)):
            return None
        return f"must be {self.allowed()}"


def defaults(parameters: dict[str, Parameter]) -> dict[str, float]:
    """The default value of every parameter of a case."""
    return {name: parameter.default for name, parameter in parameters.items()}


MAX_FORCE_PARAMETERS = {
    # Fig. 2.9: h 50 um, rho 300, mu 20, G_IC = G_IIC = 200 N/m; L0 and N as Fig. 2.6;
    # sigma_c = strength_ratio E (0.01, Sec. 2.2.2)
    "youngs_modulus": Parameter(100e6, unit="Pa", scene_key="web.youngs_modulus"),
    "thickness": Parameter(50e-6, unit="m", scene_key="web.thickness"),
    "density": Parameter(300.0, unit="kg/m3", scene_key="web.density"),
    "viscosity": Parameter(20.0, unit="Pa s", low_included=True),
    "mode_II_energy": Parameter(200.0, unit="N/m"),
    "yankee_speed": Parameter(20.0, unit="m/s", scene_key="process.yankee_speed"),
    "length": Parameter(10e-3, unit="m", scene_key="web.length"),
    "particles": Parameter(601, 3, integer=True, low_included=True),
    "angle": Parameter(90.0, 0.0, 180.0, "deg"), "strength_ratio": Parameter(0.01, 0.0, 1.0),
}


def check_bilinear_law(case: str, name: str, energy: float, strength: float, critical: float,
                       minimum: str) -> None:
    """Refuse an adhesion energy whose bilinear law has delta_m = 2 G / sigma_c <= delta_c
    (eq. 2.6: the softening branch needs delta_m > delta_c); ``minimum`` says what is needed,
    in the case's own parameters."""
    maximum = 2.0 * energy / strength
    if maximum <= critical:
        raise CrepeError(
            f"validate {case}: {name} gives delta_m = 2 G / sigma_c = {maximum * 1e6:.3g} um, not "
            f"above the cohesive layer's delta_c = 0.01 h = {critical * 1e6:.3g} um: the "
            f"bilinear law (eq. 2.6) needs delta_m > delta_c; {minimum}")


def max_force_scene(params: dict[str, float]) -> Scene:
    """The single-fold scene of Fig. 2.9, run until the first-stage plateau is reached."""
    p = {**defaults(MAX_FORCE_PARAMETERS), **params}
    strength = p["strength_ratio"] * p["youngs_modulus"]
    needed = 0.005 * strength * p["thickness"]
    check_bilinear_law(
        "max-force", f"mode_II_energy = {p['mode_II_energy']:g} N/m", p["mode_II_energy"],
        strength, 0.01 * p["thickness"],
        f"mode_II_energy must be > {needed:.3g} N/m at strength_ratio {p['strength_ratio']:g}, "
        f"youngs_modulus {p['youngs_modulus']:g} Pa and thickness {p['thickness']:g} m")
    # the web reaches the blade after its initial gap (2 a0) at V_in; the leading bond fails
    # after a slip of delta_m = 2 G / sigma_c at V_in; then buckling
    contact = 2.0 * p["length"] / (int(p["particles"]) - 1) / p["yankee_speed"]
    plateau = 2.0 * p["mode_II_energy"] / strength / p["yankee_speed"]
    return scene_from_dict({
        "web": {k: p[k] for k in ("thickness", "density", "youngs_modulus", "viscosity",
                                  "length")},
        "adhesive": {"mode_I_energy": p["mode_II_energy"], "mode_II_energy": p["mode_II_energy"],
                     "strength": strength},
        "blade": {"angle": f"{p['angle']} deg"},
        "process": {"yankee_speed": p["yankee_speed"]},
        "numerics": {"particles": int(p["particles"]), "duration": contact + 1.6 * plateau + 5e-6,
                     "record_interval": 0.1e-6, "snapshot_interval": 2e-6},
    }, source="max-force", in_si=True)


def validate_max_force(params: dict[str, float], progress: Progress = None) -> ValidationReport:
    """First-stage maximum creping force against eq. 2.23 with the thesis's alpha = 0.7."""
    scene = max_force_scene(params)
    result = run_scene(scene, progress=progress)
    measured = analyse(result).first_stage_force_max
    web = scene.web
    args = (web.youngs_modulus, web.thickness, scene.adhesive.mode_II_energy, web.density,
            scene.process.yankee_speed)
    return ValidationReport(
        "max-force", measured, maximum_creping_force(*args), 0.10,
        {"alpha_fitted": fitted_alpha(measured, *args), "alpha_reference": ALPHA_THESIS,
         "adhesion_term": maximum_creping_force(*args, alpha=0.0),
         "inertia_term": maximum_creping_force(*args, alpha=1.0)
         - maximum_creping_force(*args, alpha=0.0),
         "wall_time": result.wall_time},
        "first-stage maximum creping force F_m (eq. 2.23)", "N/m",
        {"adhesion_term": "N/m", "inertia_term": "N/m", "wall_time": "s"},
    )


BUCKLE_PARAMETERS = {
    # Fig. A.2: eps0 0.02, b0 = 10 h, L0 = 100 h, G_IC = 0.8 Gamma0, G_IIC = 10 G_IC
    "strain": Parameter(0.02, 0.0, 1.0, meaning="the film's misfit strain eps0"),
    "half_width": Parameter(10.0, meaning="b0 / h, the initial delamination's half-width"),
    "length": Parameter(100.0, meaning="L0 / h"),
    "particles": Parameter(501, 3, integer=True, low_included=True),
    "mode_I": Parameter(0.8, meaning="G_IC / Gamma0, Gamma0 the film's energy release rate"),
    "mode_ratio": Parameter(10.0, meaning="G_IIC / G_IC"),
}
FILM = {"thickness": 50e-6, "youngs_modulus": 1e9, "density": 1000.0}


def check_buckle_geometry(p: dict[str, float]) -> None:
    """Refuse a film that cannot buckle, has no bonded part or too few particles in b0."""
    half_width, length = p["half_width"], p["length"]
    if half_width >= 0.5 * length:
        raise CrepeError(
            f"validate buckle-delamination: half_width = {half_width:g} (b0/h) must be < "
            f"length/2 = {0.5 * length:g}: the film must stay bonded beyond the pre-delaminated "
            "zone")
    buckling = math.pi**2 / (12.0 * half_width**2)
    if p["strain"] <= buckling:
        raise CrepeError(
            f"validate buckle-delamination: strain = {p['strain']:g} must exceed the buckling "
            f"strain pi^2/(12 (b0/h)^2) = {buckling:.4g} of half_width {half_width:g}: below it "
            "the film stays flat (Appendix A)")
    spacings = 2.0 * half_width / length * (p["particles"] - 1)
    if spacings < 4.0:
        raise CrepeError(
            f"validate buckle-delamination: particles = {p['particles']:g} puts "
            f"{spacings:.3g} particle spacings across the pre-delaminated zone 2 b0; at least 4 "
            f"are needed (particles >= {math.ceil(2.0 * length / half_width) + 1})")


def check_buckle_law(p: dict[str, float]) -> None:
    """Refuse mode_I and mode_ratio whose bilinear laws have delta_m <= delta_c (eq. 2.6):
    delta_m / delta_c = 10^4 eps0^2 G/Gamma0 with sigma_c = 0.01 E, delta_c = 0.01 h."""
    h, e_mod, strain = FILM["thickness"], FILM["youngs_modulus"], p["strain"]
    gamma0 = e_mod * h * strain**2 / 2.0
    least = 1e-4 / strain**2  # the G/Gamma0 at which delta_m = delta_c
    check_bilinear_law("buckle-delamination", f"mode_I = {p['mode_I']:g}",
                       p["mode_I"] * gamma0, 0.01 * e_mod, 0.01 * h,
                       f"mode_I must be > {least:.3g} at strain {strain:g}")
    check_bilinear_law("buckle-delamination",
                       f"mode_ratio = {p['mode_ratio']:g} (with mode_I = {p['mode_I']:g})",
                       p["mode_ratio"] * p["mode_I"] * gamma0, 0.01 * e_mod, 0.01 * h,
                       f"mode_ratio must be > {least / p['mode_I']:.3g} at strain {strain:g} "
                       f"and mode_I {p['mode_I']:g}")


def buckle_system(p: dict[str, float]) -> tuple[ParticleSystem, float]:
    """Compressed film clamped at both ends, bonded outside |x| < b0 (Fig. A.1)."""
    h, e_mod, rho = FILM["thickness"], FILM["youngs_modulus"], FILM["density"]
    n = int(p["particles"])
    a0 = p["length"] * h / (n - 1)
    gamma0 = e_mod * h * p["strain"] ** 2 / 2.0
    g1 = p["mode_I"] * gamma0
    x = (np.arange(n) - (n - 1) / 2.0) * a0 * (1.0 - p["strain"])
    b0 = p["half_width"] * h * (1.0 - p["strain"])
    pos = np.zeros((n, 2))
    pos[:, 0] = x
    inside = np.abs(x) < b0
    # first-mode clamped imperfection of 1% h inside the pre-delaminated zone
    pos[inside, 1] = 0.01 * h * np.cos(0.5 * np.pi * x[inside] / b0) ** 2
    mass = np.full(n, rho * h * a0)
    free = np.ones((n, 2), dtype=np.uint8)
    free[[0, -1]] = 0
    props = ChainProperties(np.full(n, h), np.full(n, rho), np.full(n, e_mod), np.zeros(n),
                            a0, 1.0)
    links, triples = chain_elements(props)
    nodes = pos.copy()
    nodes[:, 1] = 0.0
    cohesive = make_cohesive_links(
        np.arange(n), nodes, a0, 0.01 * e_mod, 0.01 * h, g1, p["mode_ratio"] * g1, 0.0,
        broken=inside.astype(np.uint8),
    )
    # beam of length 2 b0 clamped: first bending mode omega = (4.73/2b0)^2 sqrt(EI/(rho A))
    omega = (4.73 / (2.0 * b0)) ** 2 * np.sqrt(e_mod * h**2 / (12.0 * rho))
    system = ParticleSystem(
        Particles(pos, np.zeros((n, 2)), np.zeros((n, 2)), mass, free),
        make_axial_links(*links), make_bending_triples(*triples), cohesive, None, None, None,
        BackgroundDamping(omega), None, np.full(n, a0), 1.0, float(np.sqrt(e_mod / rho)), 0.0,
    )
    return system, omega


def foundation_length(thickness: float) -> float:
    """(EI/k_f)^(1/4) with k_f = sigma_c/delta_c = E/h: the root-rotation length of a film on
    the cohesive layer's elastic foundation, h / 12^(1/4) (beam on an elastic foundation)."""
    return thickness / 12.0**0.25


def deflection_reference(strain: float, thickness: float, half_width: float) -> float:
    """zeta = h sqrt(4/3 (eps0/eps_E - 1)), eps_E = pi^2 h^2 / (12 b^2); 0 below buckling."""
    ratio = strain / (np.pi**2 * thickness**2 / (12.0 * half_width**2))
    return thickness * np.sqrt(4.0 / 3.0 * (ratio - 1.0)) if ratio > 1.0 else 0.0


def arrested_half_width(position: np.ndarray, bonded: np.ndarray) -> float:
    """Half the distance between the innermost bonded particles on either side."""
    middle = position.shape[0] // 2
    left = np.nonzero(bonded[:middle])[0]
    right = np.nonzero(bonded[middle:])[0]
    if not left.size or not right.size:
        raise CrepeError("buckle-delamination: the film debonded completely; no arrest")
    return 0.5 * (position[middle + right[0], 0] - position[left[-1], 0])


def validate_buckle_delamination(params: dict[str, float],
                                  progress: Progress = None) -> ValidationReport:
    """Appendix A: equilibrium deflection against the Euler-buckled clamped plate."""
    p = {**defaults(BUCKLE_PARAMETERS), **params}
    check_buckle_geometry(p)
    check_buckle_law(p)
    system, omega = buckle_system(p)
    scene = max_force_scene({})  # carries units only; the system is built above
    dt, limit = choose_time_step(system, None)
    duration = 15.0 * 2.0 * np.pi / omega  # the kinetic energy is < 1e-15 of its peak by then
    result = run_system(system, scene, duration, dt, limit, duration / 400, duration / 40,
                        progress)
    h = FILM["thickness"]
    links = system.cohesive
    undamaged = (
        (links.broken == 0) & (links.peak_n <= links.critical_separation)
        & (links.peak_t <= links.critical_separation)
    )
    front = arrested_half_width(result.final_position, undamaged)
    failed = arrested_half_width(result.final_position, result.final_bonded)
    effective = front + foundation_length(h)
    measured = float(result.final_position[:, 1].max())
    kinetic = result.energies["kinetic"]
    return ValidationReport(
        "buckle-delamination", measured / h,
        deflection_reference(p["strain"], h, effective) / h, 0.05,
        {"half_width_initial": p["half_width"],
         "half_width_failed_bonds": failed / h,
         "half_width_damage_front": front / h,
         "half_width_effective": effective / h,
         "relative_error_at_damage_front": abs(
             measured / deflection_reference(p["strain"], h, front) - 1.0),
         "residual_kinetic_fraction": float(kinetic[-1] / max(kinetic.max(), 1e-300)),
         "wall_time": result.wall_time, "particles": int(p["particles"])},
        "maximum deflection of the buckle over the thickness, zeta/h (Appendix A)", "h",
        {"half_width_initial": "h", "half_width_failed_bonds": "h",
         "half_width_damage_front": "h", "half_width_effective": "h", "wall_time": "s"},
    )


CANTILEVER_PARAMETERS = {
    # Appendix B: h 1 mm, w 1 m, L 12.5 mm, N 201, E1 10 GPa, E2 2 GPa, sigma_y 10 MPa,
    # rho 3000, n 20; tip deflection in steps of h/100
    "length": Parameter(12.5e-3, unit="m", scene_key="web.length"),
    "thickness": Parameter(1e-3, unit="m", scene_key="web.thickness"),
    "youngs_modulus": Parameter(10e9, unit="Pa", scene_key="web.youngs_modulus"),
    "plastic_modulus": Parameter(2e9, unit="Pa", low_included=True,  # <= youngs_modulus
                                 scene_key="web.plasticity.plastic_modulus"),
    "yield_stress": Parameter(10e6, unit="Pa", scene_key="web.plasticity.yield_stress"),
    "particles": Parameter(201, 3, integer=True, low_included=True),
    "sublayers": Parameter(20, 2, SUBLAYERS_MAX + 1, integer=True, low_included=True),
    "density": Parameter(3000.0, unit="kg/m3"), "max_deflection": Parameter(0.6e-3, unit="m"),
    "increments": Parameter(60, 1, integer=True, low_included=True),
    "hold": Parameter(1.5, meaning="periods of the first mode each increment is held"),
}


ELASTIC_FIT = 0.8
"""The elastic slope is fitted to the deflections below this fraction of the yield deflection."""


def yield_deflection(p: dict[str, float]) -> float:
    """Tip deflection at which the root's outer fibre yields, 2 sigma_y L^2 / (3 E1 h) (m)."""
    return 2.0 / 3.0 * p["yield_stress"] * p["length"] ** 2 / (p["youngs_modulus"] * p["thickness"])


def check_cantilever_sampling(p: dict[str, float]) -> None:
    """Refuse E2 > E1, and increments too coarse for one to fall in the elastic range."""
    if p["plastic_modulus"] > p["youngs_modulus"]:
        raise CrepeError(
            f"validate cantilever: plastic_modulus = {p['plastic_modulus']:g} Pa must be <= "
            f"youngs_modulus ({p['youngs_modulus']:g} Pa): the hardening slope E2 of Fig. 3.1 "
            "cannot exceed the elastic one")
    rise = p["max_deflection"] / p["increments"]
    elastic = ELASTIC_FIT * yield_deflection(p)
    if rise >= elastic * (1.0 - 1e-6):  # a first step at the edge leaves none to fit
        raise CrepeError(
            f"validate cantilever: increments = {p['increments']:g} deflects the tip "
            f"{rise * 1e3:.4g} mm a step (max_deflection / increments), past the elastic range the "
            f"slope is fitted in ({ELASTIC_FIT:g} x the yield deflection 2 sigma_y L^2 / (3 E1 h) "
            f"= {elastic * 1e3:.4g} mm); give increments >= "
            f"{math.floor(p['max_deflection'] / elastic * (1.0 + 1e-6)) + 1}")


def cantilever_system(p: dict[str, float]) -> tuple[ParticleSystem, float]:
    """A cantilever clamped at x = 0 (the root and a ghost particle at -a0 held) (Fig. B.1)."""
    n = int(p["particles"])
    length, h, rho = p["length"], p["thickness"], p["density"]
    a0 = length / (n - 1)
    count = n + 1  # the ghost particle behind the root clamps the slope
    pos = np.zeros((count, 2))
    pos[:, 0] = (np.arange(count) - 1) * a0
    free = np.ones((count, 2), dtype=np.uint8)
    free[[0, 1]] = 0  # the clamp
    free[-1, 1] = 0  # the tip: deflection prescribed, free to move along the beam
    full = lambda value: np.full(count, float(value))  # noqa: E731
    props = ChainProperties(full(h), full(rho), full(p["youngs_modulus"]), full(0.0), a0, 1.0)
    links, triples = chain_elements(props)
    e1, e2, sy = p["youngs_modulus"], p["plastic_modulus"], p["yield_stress"]
    plastic = make_plasticity(
        full(e1)[1:], full(e2)[1:], full(sy)[1:], full(h)[1:], full(e1)[2:], full(e2)[2:],
        full(sy)[2:], full(h)[2:], a0, 1.0, int(p["sublayers"]),
    )
    inertia = h**3 / 12.0
    omega = 3.516 * np.sqrt(e1 * inertia / (rho * h * length**4))  # first cantilever mode
    system = ParticleSystem(
        Particles(pos, np.zeros((count, 2)), np.zeros((count, 2)), np.full(count, rho * h * a0),
                  free),
        make_axial_links(*links), make_bending_triples(*triples), None, None, None, None,
        BackgroundDamping(2.0 * omega), plastic, np.full(count, a0), 1.0,
        float(np.sqrt(e1 / rho)), 0.0,
    )
    return system, omega


def elastoplastic_moment(curvature: np.ndarray, p: dict[str, float]) -> np.ndarray:
    """Bending moment per width (N m/m) of a rectangular section of the bilinear law of
    Fig. 3.1 bent monotonically to ``curvature`` (1/m): elastic core |z| < eps_y/kappa, the
    rest on the hardening branch sigma_y + E2 (eps - eps_y) (the continuum of eqs. 3.2-3.5)."""
    e1, e2, sy = p["youngs_modulus"], p["plastic_modulus"], p["yield_stress"]
    half, yield_strain = 0.5 * p["thickness"], p["yield_stress"] / p["youngs_modulus"]
    kappa = np.asarray(curvature, dtype=np.float64)
    core = np.minimum(half, yield_strain / np.maximum(kappa, 1e-300))
    return 2.0 * (e1 * kappa * core**3 / 3.0 + (sy - e2 * yield_strain) * (half**2 - core**2) / 2.0
                  + e2 * kappa * (half**3 - core**3) / 3.0)


def elastoplastic_curvature(moment: np.ndarray, p: dict[str, float]) -> np.ndarray:
    """The curvature (1/m) that carries ``moment`` (N m/m, below the plastic moment if
    E2 = 0): :func:`elastoplastic_moment` inverted by bisection."""
    low = np.zeros_like(moment)
    high = moment / (p["youngs_modulus"] * p["thickness"] ** 3 / 12.0)  # the elastic curvature
    while np.any(short := elastoplastic_moment(high, p) < moment):
        high = np.where(short, 2.0 * high, high)
    for _ in range(64):
        middle = 0.5 * (low + high)
        below = elastoplastic_moment(middle, p) < moment
        low, high = np.where(below, middle, low), np.where(below, high, middle)
    return 0.5 * (low + high)


def elastoplastic_tip_deflection(load: float, span: float, p: dict[str, float]) -> float:
    """Tip deflection (m) of the elasto-plastic cantilever of ``span`` under the end load
    ``load`` (N/m), small deflections: delta = integral of kappa(P (L - x)) (L - x) dx."""
    arm = np.linspace(span, 0.0, 2001)  # L - x from the root to the tip
    integrand = elastoplastic_curvature(load * arm, p) * arm
    return float(np.sum(0.5 * (integrand[1:] + integrand[:-1])) * span / (arm.size - 1))


def elastoplastic_load(deflection: np.ndarray, span: float, p: dict[str, float]) -> np.ndarray:
    """End loads (N/m) of the elasto-plastic beam at the tip ``deflection`` (m); with E2 = 0,
    the collapse load M_p / L past the collapse (a hinge at the root): Appendix B's
    reference past yield, where the thesis compares with Abaqus (Fig. B.2). The elastic
    beam's load bounds it from above."""
    inertia = p["thickness"] ** 3 / 12.0
    most = 1.05 * 3.0 * p["youngs_modulus"] * inertia / span**3 * float(deflection.max())
    collapse, hinge = math.inf, math.nan
    if p["plastic_modulus"] == 0.0:  # no load above the plastic moment sigma_y h^2/4
        hinge = p["yield_stress"] * p["thickness"] ** 2 / 4.0 / span
        most = min(most, hinge * (1.0 - 1e-9))
        # reached at 20/9 of first yield's tip deflection; past it a hinge at the root turns
        # at that load (the root's curvature is singular, beyond the trapezoidal integral)
        collapse = 20.0 / 9.0 * yield_deflection({**p, "length": span})
    loads = np.linspace(0.0, most, 400)
    tips = np.array([elastoplastic_tip_deflection(load, span, p) for load in loads])
    return np.where(deflection <= collapse, np.interp(deflection, tips, loads), hinge)


def tip_reaction(system: ParticleSystem) -> float:
    """The force (N) that holds the tip at its deflection, from the internal forces there."""
    return float(-internal_forces(system)[-1, 1])


def validate_cantilever(params: dict[str, float], progress: Progress = None) -> ValidationReport:
    """Appendix B: load-deflection of an end-loaded elasto-plastic cantilever, quasi-static
    under displacement control; before yield against P = 3 E I delta / L^3 (within 3%), and
    past first yield against the elasto-plastic beam (:func:`elastoplastic_load`, within 3%).

    Each increment raises the tip over half a period of the first mode, then holds it for
    ``hold`` periods under critical damping of that mode (dynamic relaxation), and reads the
    load that holds the tip."""
    p = {**defaults(CANTILEVER_PARAMETERS), **params}
    check_cantilever_sampling(p)
    system, omega = cantilever_system(p)
    limit = stability_limit(system)
    dt = 0.7 * limit.limit  # the cantilever's links hardly shorten: no plastic allowance
    scene = max_force_scene({})  # carries units only; the system is built above
    period = 2.0 * np.pi / omega
    steps = int(p["increments"])
    rise = p["max_deflection"] / steps
    deflection, load = [0.0], [0.0]
    wall = 0.0
    for _ in range(steps):
        system.particles.vel[-1, 1] = rise / (0.5 * period)
        wall += run_system(system, scene, 0.5 * period, dt, limit, period, period).wall_time
        system.particles.vel[-1, 1] = 0.0
        hold = p["hold"] * period
        wall += run_system(system, scene, hold, dt, limit, hold, hold).wall_time
        deflection.append(float(system.particles.pos[-1, 1]))
        load.append(tip_reaction(system))
        if progress is not None:
            progress(len(load) - 1, steps)
    deflection, load = np.array(deflection), np.array(load)
    e1, h, length = p["youngs_modulus"], p["thickness"], p["length"]
    # the two held particles fix the slope of the segment between them, i.e. at its middle:
    # the discrete beam is clamped half a spacing behind the root
    span = length + 0.5 * length / (int(p["particles"]) - 1)
    stiffness = 3.0 * e1 * h**3 / 12.0 / span**3
    elastic = (deflection > 0) & (deflection < ELASTIC_FIT * yield_deflection(p))
    slope = float(load[elastic] @ deflection[elastic] / (deflection[elastic] @ deflection[elastic]))
    reference_load = elastoplastic_load(deflection, span, p)
    yielded = deflection > yield_deflection(p)
    plastic_error = (float(np.max(np.abs(load[yielded] / reference_load[yielded] - 1.0)))
                     if yielded.any() else 0.0)  # 0: nothing past yield to compare
    return ValidationReport(
        "cantilever", slope, stiffness, 0.03,
        {"yield_deflection": yield_deflection(p),
         "relative_error_with_length_L": abs(slope / (3.0 * e1 * h**3 / 12.0 / length**3) - 1),
         "load_at_max_over_elastic": float(load[-1] / (stiffness * deflection[-1])),
         "plastic_branch_relative_error": plastic_error,
         "deflection": deflection.tolist(), "load": load.tolist(),
         "elastoplastic_load": reference_load.tolist(), "wall_time": wall, "time_step": dt},
        "elastic tip stiffness per width P/delta (P = 3 E I delta / L^3, Appendix B); past "
        "first yield, the largest relative error of the load against the elasto-plastic beam "
        "(plastic_branch_relative_error) is held to the same tolerance",
        "N/m^2", {"yield_deflection": "m", "deflection": "m", "load": "N/m",
                  "elastoplastic_load": "N/m", "wall_time": "s", "time_step": "s"},
        further_errors=("plastic_branch_relative_error",),
    )


PLOTTED_CASES = ("cantilever",)
"""The cases with a curve for ``crepe validate --plot`` (Fig. B.2)."""

CASES: dict[str, tuple[Callable[[dict, Progress], ValidationReport], dict[str, Parameter]]] = {
    "max-force": (validate_max_force, MAX_FORCE_PARAMETERS),
    "buckle-delamination": (validate_buckle_delamination, BUCKLE_PARAMETERS),
    "cantilever": (validate_cantilever, CANTILEVER_PARAMETERS),
}


def parameters_help() -> str:
    """Every case's parameters with their defaults and allowed values (``crepe validate -h``)."""
    lines = ["parameters (--param KEY=VALUE: a number in the unit shown, or with a unit, e.g. "
             '"yankee_speed=1200 m/min"):']
    for case, (_, parameters) in CASES.items():
        lines.append(f"  {case}:")
        lines += [f"    {name} = {p.default:g} ({p.allowed()}"
                  f"{'; ' + p.meaning if p.meaning else ''})" for name, p in parameters.items()]
    return "\n".join(lines)


def run_validation(case: str, params: dict[str, float | str],
                   progress: Progress = None) -> ValidationReport:
    """Run a named case; unknown cases or parameters are user errors. A value is a number in
    the parameter's unit, or a string with a unit of its dimension. ``progress(done, total)``
    follows the steps (the cantilever: its increments)."""
    if case not in CASES:
        raise CrepeError(f"unknown validation case {case!r}; choose from {sorted(CASES)}")
    function, parameters = CASES[case]
    unknown = sorted(set(params) - set(parameters))
    if unknown:
        raise CrepeError(
            f"validate {case}: unknown parameter(s) {unknown}; allowed: {sorted(parameters)}"
        )
    values = {}
    for name, raw in params.items():
        value = parameters[name].read(name, raw) if isinstance(raw, str) else float(raw)
        problem = parameters[name].problem(value)
        if problem:
            unit = parameters[name].unit
            converted = (f" ({value:g} {unit})" if isinstance(raw, str) and unit
                         and raw.strip() != f"{value:g}" else "")
            shown = raw.strip() if converted else f"{value:g}"
            raise CrepeError(f"validate {case}: --param {name}={shown}{converted} {problem}")
        values[name] = value
    return function(values, progress)
