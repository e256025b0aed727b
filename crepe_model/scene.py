"""Scene files: load, validate and resolve a creping scene (TOML) into SI dataclasses.

A scene has the tables ``[web]``, ``[adhesive]``, ``[blade]``, ``[process]`` (required),
``[self_contact]`` (present, even empty, means self-contact is on) and ``[numerics]``.
Every quantity is a plain SI number or a ``"<number> <unit>"`` string, converted once here.
All validation happens before anything runs; the first problem raises one :class:`SceneError`
naming the source, the ``[table] key``, the value given and what is expected.

The accepted keys are declared in :data:`SCHEMA` (key -> dimension, default, range check);
cross-key rules and defaults that depend on other values live in :func:`_build_scene`.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import numbers
import os
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import numpy as np

from crepe_model.errors import SceneError, warn
from crepe_model.units import (
    ANGLE,
    DIMENSIONLESS,
    describe_dimension,
    example_unit,
    format_like,
    format_si,
    format_value,
    is_bare_number,
    rounded_down,
    rounded_up,
    shown_length,
    si_unit,
    to_si,
)

__all__ = [
    "SCHEMA",
    "AdhesionVariationSpec",
    "AdhesiveSpec",
    "BasisWeightVariationSpec",
    "BladeSpec",
    "FormingFabricSpec",
    "LayersSpec",
    "NumericsSpec",
    "PlasticitySpec",
    "ProcessSpec",
    "ResolvedScene",
    "Scene",
    "SelfContactSpec",
    "TensileTestSpec",
    "WebSpec",
    "load_scene",
    "parse_override_args",
    "resolved_dict",
    "scene_from_dict",
    "scene_hash",
    "sheet_from_basis_weight",
]


# --------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class PlasticitySpec:
    """Bilinear elasto-plastic web with kinematic hardening (Sec. 3.2, Fig. 3.1)."""

    plastic_modulus: float  # E2, Pa, 0 <= E2 <= E1
    yield_stress: float  # sigma_y, Pa
    sublayers: int = 20  # n of eqs. 3.2-3.5


@dataclass(frozen=True)
class WebSpec:
    """The paper web (SI units)."""

    thickness: float  # h, m
    density: float  # rho, kg/m^3
    youngs_modulus: float  # E, Pa
    length: float  # L0, m
    viscosity: float = 20.0  # mu, Pa s, >= 0
    width: float = 1.0  # w, m
    basis_weight: float | None = None  # kg/m^2, only if the scene gave it
    plasticity: PlasticitySpec | None = None  # [web.plasticity]; None = elastic web


@dataclass(frozen=True)
class AdhesionVariationSpec:
    """Sinusoidal adhesion along the machine direction, eq. 4.1 (SI units, phase in rad)."""

    wavelength: float  # lambda_a, m
    phase: float = 0.0  # rad, at the web's leading end


@dataclass(frozen=True)
class AdhesiveSpec:
    """Bilinear cohesive law of the Yankee coating (SI units). With ``variation`` the two
    energies are the maxima G_max of eq. 4.1."""

    mode_I_energy: float  # G_IC, N/m  # noqa: N815
    mode_II_energy: float  # G_IIC, N/m  # noqa: N815
    strength: float  # sigma_c = tau_c, Pa
    critical_separation: float  # delta_c, m
    variation: AdhesionVariationSpec | None = None  # [adhesive.variation]; None = uniform


@dataclass(frozen=True)
class BladeSpec:
    """Creping blade (SI units, angle in rad)."""

    angle: float  # creping angle, rad, in (0, pi)
    contact_stiffness: float  # k_c, N/m
    initial_gap: float  # m, web leading end to blade tip at t = 0
    friction: float = 0.3  # Coulomb coefficient
    edge_length: float = 3.5e-3  # m


@dataclass(frozen=True)
class ProcessSpec:
    """Machine speeds; ratio and reel speed are both None for a free leading end."""

    yankee_speed: float  # V_in, m/s
    creping_ratio: float | None = None  # (V_in - V_out) / V_in in [0, 1)
    reel_speed: float | None = None  # V_out, m/s


@dataclass(frozen=True)
class SelfContactSpec:
    """Web-web contact (SI units)."""

    stiffness: float  # k_s, N
    critical_distance: float  # d_c, m, < h


@dataclass(frozen=True)
class NumericsSpec:
    """Discretisation and output settings."""

    record_interval: float  # s
    snapshot_interval: float  # s
    particles: int = 601  # N >= 3
    time_step: float | None = None  # s; None = automatic
    duration: float = 100e-6  # s
    seed: int = 0


@dataclass(frozen=True)
class FormingFabricSpec:
    """Wire mark of the forming fabric (Sec. 4.2, Fig. 4.3): the web starts as the sinusoid
    y = A0 (1 - cos(2 pi x / lambda0 + phase)), x upstream of its leading end, and is free of
    bending moment in that shape (rest angles from the geometry)."""

    amplitude: float  # A0, m
    wavelength: float  # lambda0, m
    phase: float = 0.0  # rad, at the web's leading end


@dataclass(frozen=True)
class BasisWeightVariationSpec:
    """Alternating low and high basis-weight regions of equal length (Sec. 4.3, Fig. 4.10)
    around the web's mean basis weight; thickness and density follow from each region's
    basis weight by the web's empirical relation."""

    ratio: float  # BW2 / BW1 >= 1
    length: float  # l, length of each region, m
    offset: float = 0.0  # m of the pattern before the leading end (0: it starts low)


@dataclass(frozen=True)
class LayersSpec:
    """A multi-layer web (Sec. 3.7.1, Fig. 3.9): ``count`` identical layers of the [web]'s
    thickness, stacked h apart; only the bottom one adheres to the Yankee; neighbouring layers
    are joined particle by particle by the elastic bonds of eq. 3.7."""

    bond_stiffness: float  # k_bond, N/m
    bond_critical_separation: float  # delta_c_int, m: the opening |d - d0| at which it fails
    count: int = 3


@dataclass(frozen=True)
class TensileTestSpec:
    """Relaxation and virtual tensile test of the creped sheet (Secs. 3.4-3.5)."""

    stop_stress_ratio: float = 0.3  # stop at this fraction of sigma_y
    pulling_speed: float | None = None  # m/s, end displacement rate; None = automatic
    quasi_static_tolerance: float = 0.02  # the automatic speed: largest change on halving
    relaxation_time: float = 100e-6  # s, chunk of damped relaxation (repeated until at rest)
    points: int = 200  # samples of the stress-strain curve


@dataclass(frozen=True)
class Scene:
    """A fully resolved, validated scene. ``source`` and ``given`` (the scene as the user
    gave it: the raw nested dict after the overrides, before the defaults; None for one made
    from a resolved dict) are not part of equality."""

    web: WebSpec
    adhesive: AdhesiveSpec
    blade: BladeSpec
    process: ProcessSpec
    numerics: NumericsSpec
    self_contact: SelfContactSpec | None = None
    tensile_test: TensileTestSpec | None = None
    forming_fabric: FormingFabricSpec | None = None
    basis_weight_variation: BasisWeightVariationSpec | None = None
    layers: LayersSpec | None = None
    source: str = field(default="<dict>", compare=False)
    given: dict | None = field(default=None, compare=False, repr=False)

    @property
    def layer_count(self) -> int:
        """Layers of the web: [layers] count, 1 without the table (Sec. 3.7.1)."""
        return self.layers.count if self.layers is not None else 1

    @property
    def particle_count(self) -> int:
        """Particles of the whole web: [numerics] particles in each layer."""
        return self.numerics.particles * self.layer_count

    @property
    def rest_spacing(self) -> float:
        """a0 = L0 / (N - 1), m."""
        return self.web.length / (self.numerics.particles - 1)

    @property
    def axial_stiffness(self) -> float:
        """k_a = E w h / a0, N/m."""
        return self.web.youngs_modulus * self.web.width * self.web.thickness / self.rest_spacing


# --------------------------------------------------------------------------- schema

INTEGER = "integer"
"""Pseudo-dimension of integer keys (no units, no floats, no booleans)."""

LENGTH = "[length]"
DENSITY = "[mass]/[length]**3"
AREAL_MASS = "[mass]/[length]**2"
VISCOSITY = "[mass]/[length]/[time]"
SPEED = "[length]/[time]"
PER_LENGTH = "[mass]/[time]**2"  # N/m = J/m^2: fracture energies, stiffnesses
FORCE = "[mass]*[length]/[time]**2"
PRESSURE = "[mass]/[length]/[time]**2"
TIME = "[time]"


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()
"""Default marker: the key must be given."""

Check = Callable[[float], str | None]
"""Range check on the SI value: returns the reason it fails, or None."""


def _positive(value: float) -> str | None:
    return None if value > 0 else "must be > 0"


def _non_negative(value: float) -> str | None:
    return None if value >= 0 else "must be >= 0"


def _unit_interval(value: float) -> str | None:
    return None if 0 <= value < 1 else "must be in [0, 1)"


BASIS_WEIGHT_RATIO_MAX = 10.0
"""Largest BW2/BW1: beyond it the low region holds almost no fibres (the thesis's ratios are
1-3), and h = BW + 20 um gives it a density near 0 and a stiff, light, unstable web."""


def _basis_weight_ratio(value: float) -> str | None:
    if 1.0 <= value <= BASIS_WEIGHT_RATIO_MAX:
        return None
    return (f"must be in [1, {BASIS_WEIGHT_RATIO_MAX:g}] (the high region's basis weight over "
            "the low's; beyond that the low region has almost no fibres)")


def _phase(value: float) -> str | None:
    if abs(value) <= 2.0 * math.pi:
        return None
    return f"must be within [-360, 360] deg (got {math.degrees(value):.6g} deg)"


def _angle(value: float) -> str | None:
    if 0 < value < math.pi:
        return None
    return f"must be in (0, 180) deg (got {math.degrees(value):.6g} deg)"


def _at_least(minimum: int) -> Check:
    def check(value: float) -> str | None:
        return None if value >= minimum else f"must be an integer >= {minimum}"

    return check


RELAXATION_TIME_MAX = 0.01


def _relaxation_time(value: float) -> str | None:
    if 0.0 <= value <= RELAXATION_TIME_MAX:
        return None
    return (f"must be in [0, {RELAXATION_TIME_MAX * 1e3:g} ms] (a chunk, simulated up to 20 "
            "times; the creped sheets relax within 0.1-2 ms)")


SUBLAYERS_MAX = 1000


def _sublayers(value: float) -> str | None:
    if 2 <= value <= SUBLAYERS_MAX:
        return None
    return (f"must be an integer in [2, {SUBLAYERS_MAX}] (the thesis takes 20; the sublayer "
            "stresses of eqs. 3.2-3.6 converge long before, and each adds a stress update to "
            "every link and step)")


def _meant_with_unit(raw: object, spec: Field) -> str:
    """For a bare number out of range that would be in range in the unit of the messages'
    example, or else of ``typical`` (``angle = 90``, read as 90 rad; ``creping_ratio = 20``,
    a fraction of 20): a hint that it was read in SI; else empty."""
    if not is_bare_number(raw) or spec.dimension == INTEGER:
        return ""
    unit = example_unit(spec.dimension) or (spec.typical.unit if spec.typical else None)
    if not unit or spec.check(to_si(f"{raw} {unit}", spec.dimension, "value")) is not None:
        return ""
    return f'; {_read_bare(spec.dimension)}: did you mean "{raw} {unit}"?'


def _read_bare(dimension: str) -> str:
    """How a bare number is read: "a bare number is in m" ("... is a plain fraction")."""
    unit = si_unit(dimension)
    return f"a bare number is {f'in {unit}' if unit else 'a plain fraction'}"


@dataclass(frozen=True)
class Typical:
    """Where a key's SI value lies in tissue making, and the unit a bare number outside it
    was most likely meant in (None: no guess)."""

    low: float
    high: float
    unit: str | None


@dataclass(frozen=True)
class Field:
    """One scene key: its dimension, its default (REQUIRED, None = absent/derived, or a
    value) and a range check on the SI value. ``auto`` also accepts the string "auto".
    A bare number outside ``typical`` is warned of (a unit left out)."""

    dimension: str
    default: object = None
    check: Check | None = None
    auto: bool = False
    typical: Typical | None = None
    in_axial_stiffness: bool = False  # also "1000 k_a": a multiple of k_a = E w h / a0


@dataclass(frozen=True)
class AxialStiffnessMultiple:
    """A stiffness given as a multiple of the axial stiffness k_a = E w h / a0
    (``"1000 k_a"``), resolved once the web and a0 are known."""

    factor: float


_AXIAL_STIFFNESS_RE = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*\*?\s*k_a\s*$")


def in_newton_per_metre(value: float | AxialStiffnessMultiple | None, default_factor: float,
                        axial_stiffness: float) -> float:
    """A stiffness key's SI value: as given, a multiple of k_a, or its default multiple."""
    if value is None:
        return default_factor * axial_stiffness
    if isinstance(value, AxialStiffnessMultiple):
        return value.factor * axial_stiffness
    return value


def untypical_bare_number(raw: object, value: float, spec: Field) -> str | None:
    """Why a bare number, read in SI, looks like a unit left out (``thickness = 50``: 50 m),
    with the value it would have in the likely unit; None if it is not bare or is typical
    (0 where 0 is allowed is typical)."""
    typical = spec.typical
    if typical is None or not is_bare_number(raw) or value == 0.0:
        return None
    if typical.low <= value <= typical.high:
        return None
    unit = typical.unit or si_unit(spec.dimension)
    scale = to_si(f"1 {unit}", spec.dimension, "unit")
    reason = (f"{_read_bare(spec.dimension)}, so this is "
              f"{format_si(value, spec.dimension)}; it is usually "
              f"{typical.low / scale:g}-{typical.high / scale:g} {unit}")
    if typical.unit is not None and typical.low <= value * scale <= typical.high:
        reason += f': did you mean "{raw} {typical.unit}"?'
    return reason


@dataclass(frozen=True)
class Table:
    """One scene table."""

    fields: dict[str, Field]
    required: bool = False


SPEEDS = Typical(0.1, 60.0, "m/min")
"""Yankee and reel speeds: 6-3600 m/min."""
INTERVALS = Typical(1e-12, 1e-3, "us")
"""Record and snapshot intervals."""
SEPARATIONS = Typical(1e-9, 1e-3, "um")
"""Critical separations and distances (adhesive, self-contact, inter-layer bonds)."""
ENERGIES = Typical(1e-2, 1e4, None)
"""Fracture energies of the Yankee coating, N/m (the thesis's: 10-300 N/m)."""
PATTERN_LENGTHS = Typical(1e-6, 0.1, "um")
"""Wavelengths of the Chapter 4 patterns (wire mark, adhesion)."""

SCHEMA: dict[str, Table] = {
    "web": Table(
        required=True,
        fields={
            # or from basis_weight
            "thickness": Field(LENGTH, None, _positive, typical=Typical(1e-6, 5e-3, "um")),
            # or from basis_weight
            "density": Field(DENSITY, None, _positive, typical=Typical(10.0, 3000.0, "g/cm^3")),
            "basis_weight": Field(AREAL_MASS, None, _positive,
                                  typical=Typical(1e-3, 0.5, "g/m^2")),
            "youngs_modulus": Field(PRESSURE, REQUIRED, _positive,
                                    typical=Typical(1e5, 1e11, "MPa")),
            "viscosity": Field(VISCOSITY, 20.0, _non_negative),
            "length": Field(LENGTH, REQUIRED, _positive, typical=Typical(1e-4, 1.0, "mm")),
            "width": Field(LENGTH, 1.0, _positive),
        },
    ),
    "web.plasticity": Table(
        fields={
            "plastic_modulus": Field(PRESSURE, REQUIRED, _non_negative,
                                     typical=Typical(1e4, 1e11, "MPa")),  # <= youngs_modulus
            "yield_stress": Field(PRESSURE, REQUIRED, _positive, typical=Typical(1e4, 1e9, "MPa")),
            "sublayers": Field(INTEGER, 20, _sublayers),
        },
    ),
    "adhesive": Table(
        required=True,
        fields={
            "mode_I_energy": Field(PER_LENGTH, REQUIRED, _positive, typical=ENERGIES),
            "mode_II_energy": Field(PER_LENGTH, REQUIRED, _positive, typical=ENERGIES),
            # default 0.01 E
            "strength": Field(PRESSURE, None, _positive, typical=Typical(1e3, 1e9, "MPa")),
            "critical_separation": Field(LENGTH, None, _positive,
                                         typical=SEPARATIONS),  # default 0.01 h
        },
    ),
    "adhesive.variation": Table(
        fields={
            # lambda_a of eq. 4.1
            "wavelength": Field(LENGTH, REQUIRED, _positive, typical=PATTERN_LENGTHS),
            "phase": Field(ANGLE, 0.0, _phase),
        },
    ),
    "blade": Table(
        required=True,
        fields={
            "angle": Field(ANGLE, REQUIRED, _angle),
            "friction": Field(DIMENSIONLESS, 0.3, _non_negative),
            "edge_length": Field(LENGTH, 3.5e-3, _positive, typical=Typical(1e-5, 0.1, "mm")),
            "contact_stiffness": Field(PER_LENGTH, None, _positive,  # default 1000 k_a
                                       in_axial_stiffness=True),
            "initial_gap": Field(LENGTH, None, _non_negative),  # default 2 a0
        },
    ),
    "process": Table(
        required=True,
        fields={
            "yankee_speed": Field(SPEED, REQUIRED, _positive, typical=SPEEDS),
            "creping_ratio": Field(DIMENSIONLESS, None, _unit_interval,
                                   typical=Typical(0.0, 1.0, "%")),  # its range: a bare 20 is 20 %
            "reel_speed": Field(SPEED, None, _positive, typical=SPEEDS),
        },
    ),
    "self_contact": Table(
        fields={
            "stiffness": Field(FORCE, None, _positive),  # default E a0 w
            # default h / 50
            "critical_distance": Field(LENGTH, None, _positive, typical=SEPARATIONS),
        },
    ),
    "tensile_test": Table(
        fields={
            "stop_stress_ratio": Field(DIMENSIONLESS, 0.3, _positive),
            "pulling_speed": Field(SPEED, None, _positive, auto=True),
            "quasi_static_tolerance": Field(DIMENSIONLESS, 0.02, _positive),
            "relaxation_time": Field(TIME, 100e-6, _relaxation_time),
            "points": Field(INTEGER, 200, _at_least(20)),
        },
    ),
    "forming_fabric": Table(
        fields={
            # A0
            "amplitude": Field(LENGTH, REQUIRED, _non_negative, typical=Typical(1e-8, 1e-3, "um")),
            # lambda0
            "wavelength": Field(LENGTH, REQUIRED, _positive, typical=PATTERN_LENGTHS),
            "phase": Field(ANGLE, 0.0, _phase),
        },
    ),
    "basis_weight_variation": Table(
        fields={
            "ratio": Field(DIMENSIONLESS, REQUIRED, _basis_weight_ratio),  # BW2 / BW1
            "length": Field(LENGTH, REQUIRED, _positive,  # l, each region
                            typical=Typical(1e-5, 1.0, "mm")),
            "offset": Field(LENGTH, 0.0, _non_negative),
        },
    ),
    "layers": Table(
        fields={
            "count": Field(INTEGER, 3, _at_least(2)),
            "bond_stiffness": Field(PER_LENGTH, None, _positive,  # default 0.1 k_a
                                    typical=Typical(1e3, 1e13, None), in_axial_stiffness=True),
            "bond_critical_separation": Field(LENGTH, None, _positive,
                                              typical=SEPARATIONS),  # default 0.25 h
        },
    ),
    "numerics": Table(
        fields={
            "particles": Field(INTEGER, 601, _at_least(3)),
            "time_step": Field(TIME, None, _positive, auto=True,
                               typical=Typical(1e-14, 1e-6, "ns")),
            "duration": Field(TIME, 100e-6, _positive, typical=Typical(1e-8, 0.1, "us")),
            # default duration / 2000
            "record_interval": Field(TIME, None, _positive, typical=INTERVALS),
            # default duration / 100
            "snapshot_interval": Field(TIME, None, _positive, typical=INTERVALS),
            "seed": Field(INTEGER, 0, _at_least(0)),
        },
    ),
}
"""Accepted tables and keys (the public scene-file interface)."""

RESOLVED_LENGTHS = (
    ("forming_fabric", "wavelength", 4),
    ("adhesive.variation", "wavelength", 4),
    ("basis_weight_variation", "length", 2),
)
"""Length scales of the Chapter 4 inhomogeneities and the fewest particle spacings a0 each
must span: a sinusoid needs 4 points a period, a region of one basis weight 2 particles."""

INT64 = 2**63
"""A 64-bit integer's bound: the largest integer key, and the steps a run can count."""

_REL_TOL = 1e-9  # agreement required when a derived value is restated (see _build_scene)
_INT_RE = re.compile(r"^\s*[+-]?\d+\s*$")


# --------------------------------------------------------------------------- public API


PULL_PARTICLE_STEPS_MAX = 1e12
"""A given pulling speed whose pull would take more particle-steps than this (half a day and
more at tens of ns each) is refused: a slow lab speed typed in (below about 0.7 mm/min on the
Fig. 3.7 scene)."""


def fastest_pulling_speed(stop_stress: float, youngs_modulus: float, density: float) -> float:
    """The speed at which the stress wave a grip sends into a straight stretch of sheet,
    sqrt(E rho) V (rho c V, c = sqrt(E/rho)), reaches the stop stress by itself (m/s)."""
    return stop_stress / math.sqrt(youngs_modulus * density)


def pull_speed_problem(speed: float, stop_stress_ratio: float, web: WebSpec, particles: int,
                       creping_ratio: float) -> str | None:
    """Why a given tensile-test pulling speed cannot give a tensile test, or None. Too fast:
    at or above :func:`fastest_pulling_speed`. Too slow: the pull, about
    (creping ratio + stop strain) x L0 long, on steps no longer than the axial limit a0/c,
    would take more than PULL_PARTICLE_STEPS_MAX particle-steps."""
    stop_stress = stop_stress_ratio * web.plasticity.yield_stress
    fastest = fastest_pulling_speed(stop_stress, web.youngs_modulus, web.density)
    if speed >= fastest:
        return (f"must be below {fastest:.3g} m/s: at {speed:.3g} m/s the stress wave the grip "
                "sends into a straight stretch of the sheet, sqrt(E rho) V, already reaches the "
                f"stop stress ({stop_stress / 1e6:.3g} MPa): an impact, not a tensile test. "
                'pulling_speed = "auto" finds a quasi-static speed')
    wave_speed = math.sqrt(web.youngs_modulus / web.density)
    spacing = web.length / (particles - 1)
    travel = (creping_ratio + stop_stress / web.youngs_modulus) * web.length
    particle_steps = particles * travel / speed * wave_speed / spacing
    if particle_steps <= PULL_PARTICLE_STEPS_MAX:
        return None
    slowest = speed * particle_steps / PULL_PARTICLE_STEPS_MAX
    return (f"too slow: a pull of about {travel * 1e3:.3g} mm at {speed:.3g} m/s would take "
            f"at least {particle_steps:.2g} particle-steps (on steps no longer than the axial "
            f"limit a0/c = {spacing / wave_speed:.3g} s), more than the "
            f"{PULL_PARTICLE_STEPS_MAX:.0e} a test may take (11 h at 40 ns each); give at least "
            f"{slowest:.3g} m/s. The simulated sheet is quasi-static at m/s speeds, far above "
            'a lab tester\'s mm/min: pulling_speed = "auto" shows it')


FloatOrArray = TypeVar("FloatOrArray", float, np.ndarray)
"""A number, or an array of them (the result is of the same kind)."""


def sheet_from_basis_weight(basis_weight: FloatOrArray
                            ) -> tuple[FloatOrArray, FloatOrArray]:
    """Thickness (m) and density (kg/m^3) of a sheet of basis weight BW (kg/m^2): the
    thesis's empirical relation h[um] = BW[g/m^2] + 20, rho = BW / h (Secs. 3.6.3, 4.3.1:
    12 g/m2 -> 32 um, 375 kg/m3; 18 g/m2 -> 38 um, 474 kg/m3). Works on arrays too."""
    thickness = (basis_weight * 1e3 + 20.0) * 1e-6
    return thickness, basis_weight / thickness



def load_scene(path: str | Path, overrides: Mapping[str, object] | None = None) -> Scene:
    """Load, validate and resolve a scene file; ``overrides`` maps "table.key" to raw values."""
    if isinstance(path, Mapping):
        raise SceneError("load_scene: expected a scene file path (a str or Path), got a dict; "
                         "scene_from_dict(data, overrides=...) loads a scene dict")
    if not isinstance(path, str | os.PathLike):
        raise SceneError("load_scene: expected a scene file path (a str or Path), got "
                         f"{format_value(path)} ({type(path).__name__})")
    return scene_from_dict(read_toml(Path(path), "scene file"), source=str(path),
                           overrides=overrides)


def read_toml(path: Path, what: str) -> dict:
    """A TOML file's tables; a SceneError naming the file (as ``what``) if it is missing,
    unreadable or not TOML."""
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise SceneError(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise SceneError(f"{path}: a directory, not a {what}") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: the {what} is not UTF-8 text ({exc.reason})") from None
    except ValueError as exc:  # a TOMLDecodeError, or an integer of over 4300 digits
        raise SceneError(f"{path}: invalid TOML: {exc}") from None


def scene_from_dict(
    data: Mapping[str, object],
    source: str = "<dict>",
    overrides: Mapping[str, object] | None = None,
    in_si: bool = False,
) -> Scene:
    """Validate and resolve a raw scene dict (as parsed from TOML) into a :class:`Scene`.
    ``in_si``: the numbers are SI by construction (a resolved scene, or one the library
    builds from checked values), so none is warned of as a unit left out. Overrides of a
    :class:`ResolvedScene` dict are refused: its derived defaults would stay stale."""
    check_overrides(overrides)
    if not isinstance(data, Mapping):
        raise SceneError(f"{source}: a scene must be a table of tables, got {format_value(data)}")
    resolved = isinstance(data, ResolvedScene)
    if resolved and overrides:
        raise SceneError(
            f"{source}: overrides {dict(overrides)} cannot be applied to a resolved scene dict "
            "(its defaults, such as critical_separation = 0.01 h, are filled in and would not "
            "follow); override the run's given_scene (crepe_model.load_run(DIR).given_scene) "
            "or the scene file instead")
    data = plain(data)
    loader = _Loader(source, warn_of_bare_numbers=not (in_si or resolved))
    for key, value in (overrides or {}).items():
        loader.apply_override(data, key, plain(value))
    loader.drop_replaced(data)
    loader.check_structure(data)
    values = loader.convert(data)
    scene = loader.build_scene(values, data)
    return scene if resolved else dataclasses.replace(scene, given=plain(data))


def check_overrides(overrides: object) -> None:
    """Refuse ``overrides`` that are not None or a mapping of dotted keys to values."""
    if overrides is not None and not isinstance(overrides, Mapping):
        raise SceneError(f"overrides = {overrides!r}: expected a mapping of dotted scene keys "
                         'to values, e.g. {"blade.angle": "90 deg"}')


def plain(value: object) -> object:
    """A copy of a scene value (or a table, or a list of values) with numpy's scalars and
    arrays as Python's (``np.float32(0.25)`` -> 0.25, ``np.int64(61)`` -> 61, an array -> a
    list): a script's values from numpy load, hash and store as the numbers of a file."""
    if isinstance(value, Mapping):
        return {key: plain(item) for key, item in value.items()}
    if isinstance(value, np.ndarray | np.generic):
        value = value.tolist()  # Python's numbers, nested lists for an array
    if isinstance(value, list | tuple):
        return [plain(item) for item in value]
    return copy.deepcopy(value)


class ResolvedScene(dict):
    """A resolved scene dict (:func:`resolved_dict`, ``load_run(DIR).scene``): every default
    filled in, so :func:`scene_from_dict` refuses overrides of it (a derived default such as
    critical_separation = 0.01 h would not follow a new thickness)."""


def resolved_dict(scene: Scene) -> ResolvedScene:
    """Plain nested dict of the resolved scene (SI numbers, defaults filled, None omitted),
    marked as a :class:`ResolvedScene`.

    ``scene_from_dict(resolved_dict(s)) == s`` holds for every loaded scene.
    """
    tables: dict[str, object] = {
        "web": scene.web,
        "adhesive": scene.adhesive,
        "blade": scene.blade,
        "process": scene.process,
        "self_contact": scene.self_contact,
        "tensile_test": scene.tensile_test,
        "forming_fabric": scene.forming_fabric,
        "basis_weight_variation": scene.basis_weight_variation,
        "layers": scene.layers,
        "numerics": scene.numerics,
    }
    result = ResolvedScene()
    for name, spec in tables.items():
        if spec is None:
            continue
        result[name] = {
            key: value for key, value in dataclasses.asdict(spec).items() if value is not None
        }
    return result


HASHED_DIGITS = 12


def hashed_value(value: object) -> object:
    """A resolved value as the scene hash reads it: floats to :data:`HASHED_DIGITS`
    significant digits, so that one quantity in two spellings (``"50 um"`` is
    4.9999999999999996e-05 m, ``"0.05 mm"`` 5e-05 m) is one scene."""
    if isinstance(value, float):
        return float(f"{value:.{HASHED_DIGITS}g}")
    if isinstance(value, dict):
        return {key: hashed_value(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [hashed_value(item) for item in value]
    return value


def scene_hash(scene: Scene) -> str:
    """First 16 hex digits of the sha256 of the canonical JSON of :func:`resolved_dict`, its
    floats to 12 significant digits (:func:`hashed_value`)."""
    text = json.dumps(hashed_value(resolved_dict(scene)), sort_keys=True,
                      separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def parse_override_args(items: Iterable[str], option: str = "--set",
                        form: str = "table.key=value") -> dict[str, object]:
    """Parse CLI-style ``"table.key=value"`` strings into an overrides dict (errors name the
    ``option`` and the ``form`` it expects).

    The value is read as a TOML value if possible (``0.3``, ``601``, ``"90 deg"``), otherwise
    kept as a bare string (``90 deg``), which the loader then parses like a quoted one.
    """
    overrides: dict[str, object] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SceneError(f"{option} {item!r}: expected {form}")
        if key in overrides:
            raise SceneError(f"{option} {key}: given twice; give it once (the last one was "
                             f"{item!r})")
        raw = raw.strip()
        try:
            overrides[key] = tomllib.loads(f"v = {raw}")["v"]
        except ValueError:  # not TOML (or an integer of over 4300 digits): a bare string
            overrides[key] = raw
    return overrides


# --------------------------------------------------------------------------- loader


def _table_content(data: Mapping, name: str) -> object:
    """The content of a (possibly dotted, nested) table, or None when absent."""
    node: object = data
    for part in name.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node

_MISSING = object()


def _is_value_key(path: tuple[str, ...]) -> bool:
    """Whether ``path`` names a key of a scene table (web.plasticity.yield_stress), not a
    table: an override cannot set a key inside it, even where the scene leaves it out."""
    table = SCHEMA.get(".".join(path[:-1]))
    return table is not None and path[-1] in table.fields


ALTERNATIVES = {  # (table, key) -> the keys that give the same quantity another way
    ("process", "creping_ratio"): ("reel_speed",),
    ("process", "reel_speed"): ("creping_ratio",),
    ("web", "basis_weight"): ("thickness", "density"),
    ("web", "thickness"): ("basis_weight",),
    ("web", "density"): ("basis_weight",),
}


class _Loader:
    """Validation state: the source label and which keys came from overrides."""

    def __init__(self, source: str, warn_of_bare_numbers: bool = True) -> None:
        self.source = source
        self.overridden: dict[tuple[str, ...], str] = {}
        self.warn_of_bare_numbers = warn_of_bare_numbers

    # ---- messages

    def _label(self, *paths: tuple[str, ...]) -> str:
        for path in paths:
            for i in range(len(path), 0, -1):
                dotted = self.overridden.get(path[:i])
                if dotted is not None:
                    return f"{self.source} (override {dotted})"
        return self.source

    def error(
        self,
        table: str,
        key: str | None,
        reason: str,
        value: object = _MISSING,
        related: Iterable[str] = (),
    ) -> SceneError:
        """SceneError ``source: [table] key = value: reason``.

        ``related`` keys of the same table only matter for naming an override in the label.
        """
        nested = tuple(table.split("."))
        path = nested if key is None else (*nested, key)
        where = f"[{table}]" if key is None else f"[{table}] {key}"
        if value is not _MISSING:
            where += f" = {format_value(value)}"
        label = self._label(path, *((*nested, other) for other in related))
        return SceneError(f"{label}: {where}: {reason}")

    # ---- overrides

    def apply_override(self, data: dict, dotted: object, value: object) -> None:
        """Set ``data[table][key] = value`` for ``dotted = "table.key"``; an optional table
        set to true is switched on with its defaults, set to false left out."""
        if not isinstance(dotted, str) or not all(part.strip() for part in dotted.split(".")):
            raise SceneError(f"{self.source}: override {dotted!r}: expected a key 'table.key'")
        path = tuple(part.strip() for part in dotted.split("."))
        self.overridden[path] = dotted
        if isinstance(value, bool) and ".".join(path) in SCHEMA:
            self.switch_table(data, path, value)
            return
        if len(path) == 1:
            if not isinstance(value, Mapping):
                raise SceneError(
                    f"{self.source}: override {dotted} = {format_value(value)}: a table name "
                    "needs a table value (e.g. {}, or true to switch it on with its defaults, "
                    "false to leave it out); use 'table.key' to set one key"
                )
            target = data.setdefault(path[0], {})
            if not isinstance(target, dict):
                raise self.error(path[0], None, "is not a table, cannot override it")
            target.update(copy.deepcopy(dict(value)))
            return
        node = data
        for depth, part in enumerate(path[:-1]):
            node = node.setdefault(part, {})
            if not isinstance(node, dict) or _is_value_key(path[: depth + 1]):
                where = ".".join(path[: depth + 1])
                raise SceneError(
                    f"{self.source}: override {dotted}: {where} is a value, not a table"
                )
        if isinstance(value, Mapping) and isinstance(node.get(path[-1]), dict):
            node[path[-1]].update(copy.deepcopy(dict(value)))  # a table: merged, as at the top
            return
        node[path[-1]] = copy.deepcopy(value)

    def switch_table(self, data: dict, path: tuple[str, ...], on: bool) -> None:
        """An optional table (an effect) switched on (true: as given, or with its defaults)
        or off (false: left out, whatever the file gives)."""
        name = ".".join(path)
        if SCHEMA[name].required:
            raise self.error(name, None, "is required; it cannot be left out", on)
        parent = data
        for part in path[:-1]:
            parent = parent.setdefault(part, {})
            if not isinstance(parent, dict):
                raise self.error(part, None, "is not a table, cannot override it")
        if on:
            parent.setdefault(path[-1], {})
        else:
            parent.pop(path[-1], None)

    def drop_replaced(self, data: dict) -> None:
        """An override of one of two alternative ways to give a quantity replaces the file's
        other way (``--set process.creping_ratio=0.3`` on a scene with a reel_speed); the
        two given together by overrides are still refused as not both."""
        for (table, key), rivals in ALTERNATIVES.items():
            if (table, key) not in self.overridden or not isinstance(data.get(table), dict):
                continue
            for rival in rivals:
                if (table, rival) not in self.overridden:
                    data[table].pop(rival, None)

    # ---- structure

    def check_structure(self, data: dict) -> None:
        """Refuse unknown tables and keys, and missing required tables."""
        allowed_tables = ", ".join(name for name in SCHEMA if "." not in name)
        if "base" in data and ("vary" in data or "tie" in data):
            raise SceneError(
                f"{self.source}: a sweep file (base = {format_value(data['base'])} with [vary]), "
                "not a scene: run it with 'crepe sweep FILE' ('--dry-run' lists its points and "
                "their cost), or give its base scene"
            )
        for name, content in data.items():
            table = SCHEMA.get(name)
            if table is None:
                if isinstance(content, Mapping):
                    raise self.error(name, None, f"unknown table; allowed tables: {allowed_tables}")
                raise SceneError(
                    f"{self._label((name,))}: {name} = {format_value(content)}: unknown "
                    f"top-level key; a scene holds only the tables {allowed_tables}"
                )
            if not isinstance(content, Mapping):
                raise SceneError(
                    f"{self._label((name,))}: {name} = {format_value(content)}: "
                    f"[{name}] must be a table"
                )
            for key, value in content.items():
                if f"{name}.{key}" in SCHEMA:
                    self._check_subtable(f"{name}.{key}", value)
                    continue
                if key not in table.fields:
                    allowed = ", ".join(table.fields)
                    raise self.error(name, key, f"unknown key; allowed keys: {allowed}", value)
        for name, table in SCHEMA.items():
            if table.required and name not in data:
                raise SceneError(f"{self.source}: [{name}]: missing required table")

    def _check_subtable(self, name: str, content: object) -> None:
        """A nested table such as [web.plasticity]: a table with known keys only."""
        if not isinstance(content, Mapping):
            raise SceneError(
                f"{self._label(tuple(name.split('.')))}: {name} = {format_value(content)}: "
                f"[{name}] must be a table"
            )
        fields = SCHEMA[name].fields
        for key, value in content.items():
            if key not in fields:
                allowed = ", ".join(fields)
                raise self.error(name, key, f"unknown key; allowed keys: {allowed}", value)

    # ---- conversion of single values

    def convert(self, data: dict) -> dict[str, dict[str, float | int | None]]:
        """Convert every given value to SI, check its range, fill static defaults."""
        values: dict[str, dict[str, float | int | None]] = {}
        for name, table in SCHEMA.items():
            content = _table_content(data, name)
            if content is None and not table.required and name != "numerics":
                continue  # optional feature table absent -> feature off
            content = content or {}
            converted: dict[str, float | int | None] = {}
            for key, spec in table.fields.items():
                if key in content:
                    converted[key] = self._convert_one(name, key, spec, content[key])
                elif spec.default is REQUIRED:
                    raise self.error(
                        name,
                        key,
                        f"missing required key (expected {describe_dimension(spec.dimension)})",
                    )
                else:
                    converted[key] = spec.default  # type: ignore[assignment]
            values[name] = converted
        return values

    def _convert_one(self, table: str, key: str, spec: Field,
                     raw: object) -> float | int | AxialStiffnessMultiple | None:
        if spec.auto and isinstance(raw, str) and raw.strip().lower() == "auto":
            return None
        multiple = (_AXIAL_STIFFNESS_RE.match(raw)
                    if spec.in_axial_stiffness and isinstance(raw, str) else None)
        if multiple:
            factor = float(multiple.group(1))
            if factor <= 0:
                raise self.error(table, key, "must be > 0", raw)
            return AxialStiffnessMultiple(factor)
        if spec.dimension == INTEGER:
            value: float | int = self._to_int(table, key, raw)
        else:
            value = self._to_si(table, key, spec, raw)
        if spec.check is not None:
            reason = spec.check(value)
            if reason is not None:
                raise self.error(table, key, reason + _meant_with_unit(raw, spec), raw)
        untypical = untypical_bare_number(raw, value, spec) if self.warn_of_bare_numbers else None
        if untypical is not None:
            warn(str(self.error(table, key, untypical, raw)))
        return value

    def _to_si(self, table: str, key: str, spec: Field, raw: object) -> float:
        """``raw`` in SI; the error of a stiffness key adds that k_a multiples are read."""
        try:
            return to_si(raw, spec.dimension, f"[{table}] {key}",
                         self._label((*table.split("."), key)))
        except SceneError as error:
            if not spec.in_axial_stiffness:
                raise
            raise SceneError(f'{error}; a multiple of k_a = E w h / a0 ("1000 k_a") is read '
                             "too") from None

    def _to_int(self, table: str, key: str, raw: object) -> int:
        """An integer, or a number without a fraction (1e9, "1e3"), below 2^63."""
        if isinstance(raw, numbers.Integral) and not isinstance(raw, bool):
            value = int(raw)
        elif isinstance(raw, str) and _INT_RE.match(raw):
            value = int(raw)
        elif is_bare_number(raw) and float(raw).is_integer():
            value = int(float(raw))
        else:
            raise self.error(table, key, "expected an integer (no fraction, no unit)", raw)
        if abs(value) >= INT64:
            raise self.error(table, key, f"must be an integer below 2^63 ({INT64:.3g})", raw)
        return value

    # ---- cross-key rules and derived defaults

    def build_scene(self, values: dict, data: dict) -> Scene:
        """Apply the rules that involve several keys and fill value-dependent defaults."""
        raw = {name: dict(_table_content(data, name) or {}) for name in SCHEMA}
        numerics = self._numerics(values["numerics"], raw["numerics"])
        web = self._web(values["web"], raw["web"])
        if "web.plasticity" in values:
            web = dataclasses.replace(web, plasticity=self._plasticity(
                values["web.plasticity"], raw["web.plasticity"], web))
        a0 = web.length / (numerics.particles - 1)
        axial_stiffness = web.youngs_modulus * web.width * web.thickness / a0
        adhesive = self._adhesive(values["adhesive"], raw["adhesive"], web)
        if "adhesive.variation" in values:
            adhesive = dataclasses.replace(
                adhesive, variation=AdhesionVariationSpec(**values["adhesive.variation"]))
        forming_fabric = None
        if "forming_fabric" in values:
            forming_fabric = FormingFabricSpec(**values["forming_fabric"])
        for table, key, spacings in RESOLVED_LENGTHS:
            if table in values:
                self._check_resolved(table, key, spacings, values[table][key], raw, web, numerics)
        if forming_fabric is not None:
            self._check_wire_mark(forming_fabric, raw, web)
        basis_weight_variation = None
        if "basis_weight_variation" in values:
            if web.basis_weight is None:
                raise self.error(
                    "basis_weight_variation", None,
                    "needs [web] basis_weight: the regions' basis weights are set around it",
                )
            basis_weight_variation = BasisWeightVariationSpec(**values["basis_weight_variation"])
            self._warn_of_one_region(basis_weight_variation, raw, web)

        v = values["blade"]
        v["contact_stiffness"] = in_newton_per_metre(v["contact_stiffness"], 1000.0,
                                                     axial_stiffness)
        if v["initial_gap"] is None:
            v["initial_gap"] = 2.0 * a0
        blade = BladeSpec(**v)
        self._check_blade_edge(blade, raw["blade"], web)

        process = self._process(values["process"], raw["process"])

        self_contact = None
        if "self_contact" in values:
            self_contact = self._self_contact(values["self_contact"], raw["self_contact"], web, a0)
        tensile_test = None
        if "tensile_test" in values:
            if web.plasticity is None:
                raise self.error(
                    "tensile_test", None,
                    "needs [web.plasticity]: the test stops at stop_stress_ratio x yield_stress",
                )
            tensile_test = self._tensile_test(values["tensile_test"], raw["tensile_test"], web,
                                              numerics, process)
        layers = None
        if "layers" in values:
            layers = self._layers(values["layers"], web, axial_stiffness, tensile_test)
        return Scene(
            web=web,
            adhesive=adhesive,
            blade=blade,
            process=process,
            numerics=numerics,
            self_contact=self_contact,
            tensile_test=tensile_test,
            forming_fabric=forming_fabric,
            basis_weight_variation=basis_weight_variation,
            layers=layers,
            source=self.source,
        )

    def _warn_of_one_region(self, variation: BasisWeightVariationSpec, raw: dict,
                            web: WebSpec) -> None:
        """A region as long as the web leaves the web at one basis weight (Sec. 4.3)."""
        if variation.length < web.length:
            return
        warn(str(self.error(
            "basis_weight_variation", "length",
            f"not shorter than the web ([web] length = {shown_length(web.length)}): the whole "
            "web is one region, of one basis weight, not the mean basis weight around which the "
            "regions alternate", raw["basis_weight_variation"]["length"])))

    def _check_resolved(self, table: str, key: str, spacings: int, length: float, raw: dict,
                        web: WebSpec, numerics: NumericsSpec) -> None:
        """An inhomogeneity's length scale must span ``spacings`` particle spacings a0, or the
        particles cannot follow it (the pattern would alias)."""
        a0 = web.length / (numerics.particles - 1)
        if length >= spacings * a0 * (1.0 - _REL_TOL):
            return
        needed = math.ceil(spacings * web.length / length * (1.0 - _REL_TOL)) + 1
        least = rounded_up(spacings * a0, 1e-8)  # 0.01 um, enough as printed
        raise self.error(
            table, key,
            f"shorter than {spacings} particle spacings (a0 = {shown_length(a0)}: [numerics] "
            f"particles = {numerics.particles} over [web] length = {shown_length(web.length)}), "
            f"too short for the particles to follow; give at least {shown_length(least)}, or "
            f"particles >= {needed}",
            raw[table].get(key, length),
        )

    def _check_wire_mark(self, fabric: FormingFabricSpec, raw: dict, web: WebSpec) -> None:
        """The web can follow the wire mark (Sec. 4.2) only if its crests, of radius
        lambda0^2 / (4 pi^2 A0), are no tighter than half the web's thickness: a tighter
        crest folds the web through itself (the start would blow up)."""
        if fabric.amplitude == 0.0:
            return
        radius = fabric.wavelength**2 / (4.0 * math.pi**2 * fabric.amplitude)
        if radius >= 0.5 * web.thickness * (1.0 - _REL_TOL):
            return
        most = rounded_down(fabric.wavelength**2 / (2.0 * math.pi**2 * web.thickness), 1e-8)
        least = rounded_up(math.pi * math.sqrt(2.0 * fabric.amplitude * web.thickness), 1e-8)
        bare = [key for key in ("amplitude", "wavelength")
                if isinstance(raw["forming_fabric"].get(key), numbers.Real)
                and not isinstance(raw["forming_fabric"].get(key), bool)]
        read_as = (f" ({' and '.join(bare)} given as a bare number: read in m, e.g. "
                   '"10 um" for 10 um)' if bare else "")
        raise self.error(
            "forming_fabric", "amplitude",
            f"with wavelength = {shown_length(fabric.wavelength)} the wire mark's crests have "
            f"a radius lambda0^2/(4 pi^2 A0) = {shown_length(radius)}, tighter than half the "
            f"web's thickness ({shown_length(0.5 * web.thickness)}): the web cannot follow "
            f"it; give amplitude <= {shown_length(most)}, or wavelength >= "
            f"{shown_length(least)}{read_as}", raw["forming_fabric"].get("amplitude"),
            related=("wavelength",))

    def _check_blade_edge(self, blade: BladeSpec, raw: dict, web: WebSpec) -> None:
        """A blade face no longer than the sheet is thick lets the web pass over it."""
        if blade.edge_length <= web.thickness:
            given = raw.get("edge_length", blade.edge_length)
            raise self.error(
                "blade", "edge_length",
                f"must be > the web thickness ({format_like(web.thickness, LENGTH, given)}), or "
                "the web passes over the blade", given,
            )

    def _numerics(self, v: dict, raw: dict) -> NumericsSpec:
        duration = v["duration"]
        for key, divisor in (
            ("time_step", None),
            ("record_interval", 2000),
            ("snapshot_interval", 100),
        ):
            if v[key] is None:
                if divisor is not None:
                    v[key] = duration / divisor
            elif v[key] > duration:
                raise self.error("numerics", key,
                                 f"must be <= duration ({format_like(duration, TIME, raw[key])})",
                                 raw[key], related=("duration",))
        if v["time_step"] is not None and not duration / v["time_step"] < INT64:
            raise self.error(
                "numerics", "time_step",
                f"duration ({format_si(duration, TIME)}) / time_step = "
                f"{duration / v['time_step']:.3g} steps, more than the {INT64:.3g} (2^63) a "
                "run can count", raw["time_step"], related=("duration",))
        return NumericsSpec(**v)

    def _web(self, v: dict, raw: dict) -> WebSpec:
        if v["basis_weight"] is not None:
            thickness, density = sheet_from_basis_weight(v["basis_weight"])
            given = [k for k in ("thickness", "density") if v[k] is not None]
            consistent = len(given) == 2 and all(
                math.isclose(v[k], ref, rel_tol=_REL_TOL)
                for k, ref in (("thickness", thickness), ("density", density))
            )
            if given and not consistent:
                key = given[0]
                raise self.error(
                    "web",
                    key,
                    "give either basis_weight or thickness and density, not both (basis_weight "
                    f"= {format_value(raw['basis_weight'])} implies thickness = "
                    f"{format_si(thickness, LENGTH)} and density = {format_si(density, DENSITY)} "
                    "via h[um] = BW[g/m^2] + 20, rho = BW / h)",
                    raw[key],
                    related=("basis_weight", "thickness", "density"),
                )
            if not given:
                v["thickness"], v["density"] = thickness, density
        else:
            for key in ("thickness", "density"):
                if v[key] is None:
                    expected = describe_dimension(SCHEMA["web"].fields[key].dimension)
                    raise self.error(
                        "web",
                        key,
                        f"missing required key (expected {expected}); "
                        "give thickness and density, or basis_weight instead of both",
                    )
        return WebSpec(**v)

    def _adhesive(self, v: dict, raw: dict, web: WebSpec) -> AdhesiveSpec:
        strength_default = v["strength"] is None
        if strength_default:
            v["strength"] = 0.01 * web.youngs_modulus
        separation_default = v["critical_separation"] is None
        if separation_default:
            v["critical_separation"] = 0.01 * web.thickness
        delta_c, sigma = v["critical_separation"], v["strength"]
        for mode, energy_key in (("I", "mode_I_energy"), ("II", "mode_II_energy")):
            delta_m = 2.0 * v[energy_key] / sigma
            if delta_c < delta_m:
                continue
            if strength_default:
                sigma_text = "(0.01 * youngs_modulus)"
            else:
                sigma_text = f"strength ({format_value(raw['strength'])})"
            rule = (
                f"2 * {energy_key} / {sigma_text} = {format_si(delta_m, LENGTH)} "
                f"(the bilinear mode-{mode} law needs delta_c < delta_m = 2 G / sigma_c); "
                "lower critical_separation or raise the strength or energy"
            )
            related = ("strength", energy_key)
            if separation_default:
                reason = (
                    f"defaults to 0.01 * thickness = {format_si(delta_c, LENGTH)}, "
                    f"which is not < {rule}"
                )
                raise self.error("adhesive", "critical_separation", reason, related=related)
            raise self.error(
                "adhesive",
                "critical_separation",
                f"must be < {rule}",
                raw["critical_separation"],
                related=related,
            )
        return AdhesiveSpec(**v)

    def _process(self, v: dict, raw: dict) -> ProcessSpec:
        v_in, ratio, reel = v["yankee_speed"], v["creping_ratio"], v["reel_speed"]
        if reel is not None and reel > v_in:
            raise self.error(
                "process",
                "reel_speed",
                f"must be > 0 and <= yankee_speed ({format_like(v_in, SPEED, raw['reel_speed'])})"
                " so that the creping ratio is in [0, 1)",
                raw["reel_speed"],
                related=("yankee_speed",),
            )
        if ratio is not None and reel is not None:
            implied = v_in * (1.0 - ratio)
            if not math.isclose(reel, implied, rel_tol=_REL_TOL, abs_tol=_REL_TOL * v_in):
                raise self.error(
                    "process",
                    "reel_speed",
                    "give either creping_ratio or reel_speed, not both (creping_ratio = "
                    f"{format_value(raw['creping_ratio'])} implies reel_speed = "
                    f"{format_si(implied, SPEED)})",
                    raw["reel_speed"],
                    related=("creping_ratio", "yankee_speed"),
                )
        elif ratio is not None:
            v["reel_speed"] = v_in * (1.0 - ratio)
        elif reel is not None:
            v["creping_ratio"] = (v_in - reel) / v_in
        return ProcessSpec(**v)

    def _plasticity(self, v: dict, raw: dict, web: WebSpec) -> PlasticitySpec:
        if v["yield_stress"] >= web.youngs_modulus:
            raise self.error(
                "web.plasticity", "yield_stress",
                f"must be below youngs_modulus ({format_si(web.youngs_modulus, PRESSURE)}): "
                "the yield strain sigma_y / E1 would be 1 or more (paper yields at about 1%)",
                raw["yield_stress"], related=("youngs_modulus",),
            )
        if v["plastic_modulus"] > web.youngs_modulus:
            raise self.error(
                "web.plasticity", "plastic_modulus",
                f"must be <= youngs_modulus ({format_si(web.youngs_modulus, PRESSURE)}): the "
                "bilinear law hardens at E2 <= E1 after yield",
                raw["plastic_modulus"], related=("youngs_modulus",),
            )
        return PlasticitySpec(**v)

    def _tensile_test(self, v: dict, raw: dict, web: WebSpec, numerics: NumericsSpec,
                      process: ProcessSpec) -> TensileTestSpec:
        """The test must be able to end: a perfectly plastic web (E2 = 0) carries no more than
        sigma_y; and a given pulling speed must be a tensile test (:func:`pull_speed_problem`)."""
        plasticity = web.plasticity
        if plasticity.plastic_modulus == 0.0 and v["stop_stress_ratio"] >= 1.0:
            raise self.error(
                "tensile_test", "stop_stress_ratio",
                "must be < 1 with [web.plasticity] plastic_modulus = 0: a perfectly plastic "
                "web carries no more than the yield stress, so the test could never stop",
                raw.get("stop_stress_ratio", v["stop_stress_ratio"]),
            )
        if v["pulling_speed"] is not None:
            problem = pull_speed_problem(v["pulling_speed"], v["stop_stress_ratio"], web,
                                         numerics.particles, process.creping_ratio or 0.0)
            if problem:
                raise self.error("tensile_test", "pulling_speed", problem, raw["pulling_speed"])
        return TensileTestSpec(**v)

    def _layers(self, v: dict, web: WebSpec, axial_stiffness: float,
                tensile_test: TensileTestSpec | None) -> LayersSpec:
        if tensile_test is not None:
            raise self.error(
                "layers", None,
                "cannot be combined with [tensile_test] yet: the virtual tensile test pulls a "
                "single-layer sheet; remove one of the two tables",
            )
        v["bond_stiffness"] = in_newton_per_metre(v["bond_stiffness"], 0.1,  # Sec. 3.7.2
                                                  axial_stiffness)
        if v["bond_critical_separation"] is None:
            v["bond_critical_separation"] = 0.25 * web.thickness
        return LayersSpec(**v)

    def _self_contact(self, v: dict, raw: dict, web: WebSpec, a0: float) -> SelfContactSpec:
        if v["stiffness"] is None:
            v["stiffness"] = web.youngs_modulus * a0 * web.width
        if v["critical_distance"] is None:
            v["critical_distance"] = web.thickness / 50.0
        elif v["critical_distance"] >= web.thickness:
            raise self.error(
                "self_contact",
                "critical_distance",
                "must be < the web thickness "
                f"({format_like(web.thickness, LENGTH, raw['critical_distance'])})",
                raw["critical_distance"],
            )
        return SelfContactSpec(**v)
