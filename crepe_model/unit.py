"""The CrepingUnit: the particle model as a plant unit. Process setpoints in, the
quasi-steady creping response out (creping force, crepe wavelength and amplitude, stretch and
initial modulus of the creped sheet), for the FMU in ``fmu_src/`` and the ``crepe unit``
command. No FMI here: :class:`CrepingUnit` is a plain object the slave adapts.

Time semantics: creping is microseconds, a plant step milliseconds to seconds. The response
to the setpoints held over a step is the quasi-steady response of a particle-model run at
those setpoints (creping, relaxation, tensile test; :func:`crepe_model.sweep.run_point`).
The reel-side outputs (wavelength, amplitude, stretch, initial modulus: properties of the
sheet) appear ``reel_delay`` seconds after the blade-side ones (creping forces).

Fidelity 0 interpolates a response table (:mod:`crepe_model.response_table`); 1-3 run the
particle model live, at the resolutions of :data:`FIDELITIES`, for each new setpoint
(quantized to :data:`RESOLUTION`), caching results per instance.
"""

import base64
import bisect
import copy
import hashlib
import math
import sys
import traceback
from array import array
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources

from .fmi import (
    ForeignStateError,
    Variable,
    clamp_inputs,
    moment,
    range_problems,
    start_values,
    time_slack,
    within,
)

MIN_PER_S = 60.0
DEG = math.pi / 180.0
ABOVE_ZERO = sys.float_info.min
"""The smallest (normal) double above 0: the declared minimum of an input that must be > 0
(FMI 2.0 bounds are inclusive)."""

VARIABLES: tuple[Variable, ...] = (
    # inputs: the valid box is Table 1.1 of the thesis (creping ratio from 15% as in Table 3.1)
    # ``accepted``: the physical range (outside it a step is discarded), declared as FMI
    # min/max; a speed below 10 m/min is a machine stop
    Variable("yankee_speed", "input", "Yankee (creping) speed V_in (below 10 m/min the "
             "Yankee is stopped: model_status 5)", "m/s", "m/min",
             start=1200 / MIN_PER_S, minimum=900 / MIN_PER_S, maximum=3000 / MIN_PER_S,
             nominal=20.0, accepted=(0.0, None)),
    Variable("creping_ratio", "input", "creping ratio (V_in - V_reel)/V_in, below 1", "1",
             "%", start=0.2, minimum=0.15, maximum=0.40, nominal=0.2,
             accepted=(0.0, math.nextafter(1.0, 0.0))),
    Variable("creping_angle", "input", "creping (blade) angle delta, in (0, 180) deg", "rad",
             "deg", start=80 * DEG, minimum=70 * DEG, maximum=100 * DEG, nominal=1.4,
             accepted=(ABOVE_ZERO, math.nextafter(math.pi, 0.0))),
    Variable("adhesion_energy", "input",
             "adhesive mode-I fracture energy G_IC (G_IIC = mode_ratio x G_IC), > 0", "N/m",
             start=25.0, minimum=20.0, maximum=200.0, nominal=50.0,
             accepted=(ABOVE_ZERO, None)),
    Variable("basis_weight", "input",
             "web basis weight BW (h[um] = BW[g/m2] + 20, rho = BW/h), > 0", "kg/m2", "g/m2",
             start=0.020, minimum=0.015, maximum=0.025, nominal=0.02,
             accepted=(ABOVE_ZERO, None)),
    # parameters
    Variable("youngs_modulus", "parameter", "web Young's modulus E1", "Pa", "MPa",
             start=1e9, minimum=1e8, maximum=1e10, nominal=1e9),
    Variable("plastic_modulus", "parameter", "web plastic (hardening) modulus E2 <= E1",
             "Pa", "MPa", start=1e8, minimum=1e6, maximum=1e10, nominal=1e8),
    Variable("yield_stress", "parameter", "web yield stress sigma_y", "Pa", "MPa",
             start=3e7, minimum=1e6, maximum=3e8, nominal=3e7),
    Variable("viscosity", "parameter", "web viscosity mu (Sec. 2.2.1)", "Pa.s",
             start=20.0, minimum=0.0, maximum=1e3, nominal=20.0),
    Variable("mode_ratio", "parameter", "G_IIC / G_IC", "1",
             start=1.0, minimum=0.1, maximum=10.0, nominal=1.0),
    Variable("fidelity", "parameter",
             "0 table (interpolated), 1 fast, 2 standard, 3 reference (particle model live)",
             start=0, minimum=0, maximum=3, integer=True),
    Variable("reel_delay", "parameter",
             "transport time from blade to reel, delays the reel-side outputs", "s",
             start=0.0, minimum=0.0, maximum=3600.0, nominal=1.0),
    # outputs
    Variable("creping_force", "output", "mean creping force per width (blade side)", "N/m",
             nominal=500.0),
    Variable("creping_force_peak", "output", "peak creping force per width (blade side)",
             "N/m", nominal=1500.0),
    Variable("crepe_wavelength", "output", "dominant crepe wavelength (reel side; 0 if no "
             "crepe formed)", "m", "mm", nominal=1e-3),
    Variable("crepe_amplitude", "output", "crepe amplitude (reel side; 0 if no crepe formed)",
             "m", "um", nominal=1e-4),
    Variable("stretch", "output", "stretch of the creped sheet, tensile strain at "
             "0.3 sigma_y (reel side)", "1", "%", nominal=0.3),
    Variable("initial_modulus", "output", "initial tensile modulus of the creped sheet "
             "(reel side)", "Pa", "MPa", nominal=5e6),
    Variable("model_status", "output", "of the blade-side outputs (reel_status: of the "
             "reel-side ones): 0 computed at these inputs, 1 interpolated, 2 inputs clamped "
             "to the valid range (table mode: to the table's window), 3 no crepe formed, "
             "4 refused (see the log): a parameter is not allowed, no outputs until reset; or "
             "a start input is impossible, no outputs until a step with possible inputs; "
             "5 Yankee stopped (below 10 m/min): nothing creped, every output 0",
             minimum=0, maximum=5, integer=True),
    # appended: the value references of the variables above stay as they were
    Variable("reel_status", "output", "of the reel-side outputs (wavelength, amplitude, "
             "stretch, initial modulus): the model_status of the evaluation they show, "
             "reel_delay after the blade side (codes as model_status; hold a controller fed "
             "by them while it is 3, 4 or 5)", minimum=0, maximum=5, integer=True),
)
BY_NAME = {v.name: v for v in VARIABLES}
INPUTS = tuple(v.name for v in VARIABLES if v.causality == "input")
PARAMETERS = tuple(v.name for v in VARIABLES if v.causality == "parameter")
MATERIAL = ("youngs_modulus", "plastic_modulus", "yield_stress", "viscosity", "mode_ratio")
BLADE_SIDE = ("creping_force", "creping_force_peak")
REEL_SIDE = ("crepe_wavelength", "crepe_amplitude", "stretch", "initial_modulus")
RESPONSE = BLADE_SIDE + REEL_SIDE

COMPUTED, INTERPOLATED, CLAMPED, NO_CREPE, REFUSED, STOPPED = 0, 1, 2, 3, 4, 5

STOPPED_SPEED = 10.0 / MIN_PER_S
"""A Yankee slower than this (10 m/min) is stopped, as in a sheet break or a shutdown:
nothing is creped, and every output is 0 (model_status STOPPED) until it runs again."""

RESOLUTION = {  # live fidelities run the model once per cell of this grid (SI)
    "yankee_speed": 5.0 / MIN_PER_S,  # 5 m/min
    "creping_ratio": 0.005,
    "creping_angle": 0.5 * DEG,
    "adhesion_energy": 1.0,
    "basis_weight": 1e-4,  # 0.1 g/m2
}

RANGE_TOLERANCE = 1e-12
"""Relative slack at the ends of an input's range: a value read back from JSON or converted
from display units may land a rounding step outside its range."""


def in_range(value: float, low: float, high: float) -> bool:
    """low <= value <= high within RANGE_TOLERANCE."""
    return within(value, low, high, RANGE_TOLERANCE)


def covers_valid_range(name: str, low: float, high: float) -> bool:
    """Whether [low, high] (SI) reaches both ends of the input's valid range."""
    v = BY_NAME[name]
    return in_range(v.minimum, low, high) and in_range(v.maximum, low, high)


PHYSICAL = {  # the accepted ranges in words: outside them a step is discarded
    "yankee_speed": ">= 0 m/min (below 10 m/min it is stopped)",
    "creping_ratio": "in [0 %, 100 %)",
    "creping_angle": "in (0, 180) deg",
    "adhesion_energy": "> 0 N/m",
    "basis_weight": "> 0 g/m2",
}


def physical(v: Variable, value: float) -> bool:
    """Whether an input's value is finite and in its accepted range (the declared one)."""
    low, high = v.declared_range
    return (math.isfinite(value) and (low is None or value >= low)
            and (high is None or value <= high))


NO_CREPE_AMPLITUDE = 0.25
"""A crepe has formed when its amplitude is at least this fraction of the web thickness."""


@dataclass(frozen=True)
class Fidelity:
    """Discretisation of a live evaluation (the base scene is data/creping_unit.toml)."""

    name: str
    particles: int
    sublayers: int
    contact_stiffness_factor: float  # self-contact stiffness as a multiple of E a0 w
    pulling_speed: float  # m/s
    curve_points: int

    def overrides(self, material: dict[str, float], basis_weight: float,
                  web_length: float) -> dict[str, float | int]:
        """The scene keys of this discretisation. The pull is at ``pulling_speed`` or, for a
        web so soft or weak that it would be an impact there, at half the fastest speed the
        scene allows (:func:`crepe_model.scene.pull_speed_problem`)."""
        from .scene import fastest_pulling_speed, sheet_from_basis_weight

        youngs_modulus = material["youngs_modulus"]
        spacing = web_length / (self.particles - 1)
        _, density = sheet_from_basis_weight(basis_weight)
        fastest = fastest_pulling_speed(STOP_STRESS_RATIO * material["yield_stress"],
                                        youngs_modulus, density)
        return {
            "numerics.particles": self.particles,
            "web.plasticity.sublayers": self.sublayers,
            "self_contact.stiffness": self.contact_stiffness_factor * youngs_modulus * spacing,
            "tensile_test.pulling_speed": min(self.pulling_speed, 0.5 * fastest),
            "tensile_test.points": self.curve_points,
        }


FIDELITIES = {
    1: Fidelity("fast", 121, 10, 0.1, 2.0, 60),
    2: Fidelity("standard", 201, 20, 1.0, 0.5, 200),
    3: Fidelity("reference", 401, 20, 1.0, 0.25, 200),
}
TABLE, FAST, STANDARD, REFERENCE = 0, 1, 2, 3
WEB_LENGTH = 4e-3  # m, the web of data/creping_unit.toml
STOP_STRESS_RATIO = 0.3  # [tensile_test] stop_stress_ratio of data/creping_unit.toml
UNIT_SCENE = "creping_unit.toml"


class UnitInputError(ValueError):
    """An input or parameter the model cannot take (named, with its value and range)."""


def base_scene_path() -> str:
    return str(resources.files("crepe_model") / "data" / UNIT_SCENE)


def scene_overrides(inputs: dict[str, float], material: dict[str, float],
                    fidelity: int) -> dict[str, float | int]:
    """The scene keys (SI numbers) of a setpoint, on top of data/creping_unit.toml."""
    adhesion = inputs["adhesion_energy"]
    return {
        "process.yankee_speed": inputs["yankee_speed"],
        "process.creping_ratio": inputs["creping_ratio"],
        "blade.angle": inputs["creping_angle"],
        "adhesive.mode_I_energy": adhesion,
        "adhesive.mode_II_energy": material["mode_ratio"] * adhesion,
        "web.basis_weight": inputs["basis_weight"],
        "web.youngs_modulus": material["youngs_modulus"],
        "web.plasticity.plastic_modulus": material["plastic_modulus"],
        "web.plasticity.yield_stress": material["yield_stress"],
        "web.viscosity": material["viscosity"],
        **FIDELITIES[fidelity].overrides(material, inputs["basis_weight"], WEB_LENGTH),
    }


def response_of(summary: dict, basis_weight: float) -> tuple[dict[str, float], bool]:
    """The unit's outputs from a run summary, and whether a crepe formed (an amplitude of
    at least NO_CREPE_AMPLITUDE of the web thickness, h[um] = BW[g/m2] + 20)."""
    from .scene import sheet_from_basis_weight

    amplitude = summary.get("amplitude") or 0.0
    wavelength = summary.get("wavelength") or 0.0
    thickness, _ = sheet_from_basis_weight(basis_weight)
    formed = bool(wavelength > 0.0 and amplitude >= NO_CREPE_AMPLITUDE * thickness)
    response = {
        "creping_force": float(summary["creping_force_mean"]),
        "creping_force_peak": float(summary["creping_force_max"]),
        "crepe_wavelength": float(wavelength) if formed else 0.0,
        "crepe_amplitude": float(amplitude) if formed else 0.0,
        "stretch": float(summary.get("stretch") or 0.0),
        "initial_modulus": float(summary.get("initial_modulus") or 0.0),
    }
    return response, formed


def evaluate(inputs: dict[str, float], material: dict[str, float],
             fidelity: int) -> tuple[dict[str, float], bool]:
    """Run the particle model at a setpoint (creping, relaxation, tensile test)."""
    from .sweep import run_point

    summary = run_point(base_scene_path(), scene_overrides(inputs, material, fidelity))
    return response_of(summary, inputs["basis_weight"])


def default_material() -> dict[str, float]:
    return {name: float(BY_NAME[name].start) for name in MATERIAL}


def check_parameters(values: dict[str, float | int]) -> None:
    """Refuse parameters outside their declared range (UnitInputError names the first,
    :func:`crepe_model.fmi.range_problem`) and material parameters that do not fit
    together."""
    problems = range_problems(VARIABLES, values)
    if problems:
        raise UnitInputError(problems[0])
    shown = {name: BY_NAME[name].shown(values[name])
             for name in ("plastic_modulus", "yield_stress", "youngs_modulus")}
    if values["plastic_modulus"] > values["youngs_modulus"]:
        raise UnitInputError(
            f"parameter plastic_modulus = {shown['plastic_modulus']} exceeds youngs_modulus = "
            f"{shown['youngs_modulus']} (E2 <= E1 is required)")
    if values["yield_stress"] >= values["youngs_modulus"]:
        raise UnitInputError(
            f"parameter yield_stress = {shown['yield_stress']} is not below youngs_modulus = "
            f"{shown['youngs_modulus']} (a yield strain sigma_y / E1 of 1 or more)")


def check_inputs(values: dict[str, float], window: dict[str, tuple[float, float]] | None = None
                 ) -> tuple[dict[str, float], dict[str, str]]:
    """Inputs clamped to the valid box, or to the part of it a response table covers
    (``window``: (lowest, highest) of each input), and a warning per clamped input (by
    name). Raises UnitInputError for a non-finite or physically impossible value (outside
    the input's accepted range, :func:`physical`)."""
    ranges = {}
    for name in INPUTS:
        v = BY_NAME[name]
        value = float(values[name])
        if not physical(v, value):
            given = v.shown(value)
            if v.display_unit:  # a value set in the display unit shows as a huge one
                given += f" (set as {v.as_set(value)})"
            raise UnitInputError(f"input {name} = {given} is not physical: the model needs a "
                                 f"value {PHYSICAL[name]}")
        low, high = window[name] if window else (v.minimum, v.maximum)
        low, high = max(low, v.minimum), min(high, v.maximum)
        where = "the valid range"
        if not covers_valid_range(name, low, high):
            where = ("the response table's window (fidelity 0; fidelity >= 1 runs the "
                     "particle model over the valid range)")
        ranges[name] = (low, high, where)
    # a value a rounding step (RANGE_TOLERANCE) beyond an end is that end, not warned of
    return clamp_inputs(VARIABLES, values, ranges, RANGE_TOLERANCE)


def bare_number_warning(name: str, raw: object, value: float) -> str | None:
    """Why a bare number set for the input or parameter ``name`` (read in SI, ``value``)
    looks like a unit left out (``yankee_speed=1500``: 1500 m/s), as a scene file warns of
    one (:func:`crepe_model.scene.untypical_bare_number`): outside the variable's valid
    range, where the same number in its display unit lies inside it; None otherwise (a value
    with a unit, one in the range, one that would be off the range in either unit, or a
    variable without a display unit)."""
    from .cli import UNIT_DIMENSIONS
    from .scene import Field, Typical, untypical_bare_number
    from .units import is_bare_number, to_si

    v = BY_NAME[name]
    if not v.display_unit or not is_bare_number(raw):
        return None
    dimension = UNIT_DIMENSIONS[v.unit]
    meant = float(raw) * to_si(f"1 {v.display_unit}", dimension, name)
    if not v.minimum <= meant <= v.maximum:
        return None
    typical = Typical(v.minimum, v.maximum, v.display_unit)
    return untypical_bare_number(raw, value, Field(dimension, typical=typical))


def quantized(inputs: dict[str, float]) -> dict[str, float]:
    """The inputs rounded to the live-evaluation grid RESOLUTION."""
    return {name: round(inputs[name] / RESOLUTION[name]) * RESOLUTION[name] for name in INPUTS}


def code_identity() -> dict[str, str]:
    """The code a unit runs: the crepe_model version and the hash of every module
    (:func:`crepe_model.results.code_hash`)."""
    from . import __version__
    from .results import code_hash

    return {"crepe_model": __version__, "code": code_hash()}


ORIGIN_FILE = "origin.json"
"""In an FMU's resources (written by build_fmu.py): :func:`code_identity` of the code it was
built from, so that the FMU need not import the code-hashing (numba) modules."""


def table_digest(table_file: str | None) -> str:
    """SHA-256 (16 hex digits) of a response table file (the packaged one by default)."""
    from .response_table import table_path

    with open(table_file or table_path(), "rb") as table:
        return hashlib.sha256(table.read()).hexdigest()[:16]


def unit_origin(table_file: str | None, code: dict[str, str] | None = None,
                guid: str | None = None) -> dict:
    """What produces a unit's states: its code (``code``, default :func:`code_identity`),
    the response table (digest and material) and, in an FMU, its GUID."""
    from .response_table import table_material

    origin = {**(code or code_identity()), "material": table_material(table_file),
              "table": table_digest(table_file)}
    return origin | ({"guid": guid} if guid else {})


ORIGIN_FIELDS = (("crepe_model", "crepe_model version"), ("code", "code hash"),
                 ("material", "response table's material"), ("table", "response table"),
                 ("guid", "FMU GUID"))


def origin_difference(saved: object, own: dict) -> str | None:
    """Why a state saved by ``saved`` cannot be restored by a unit of origin ``own``: the
    first recorded field that differs (a GUID only if both record one); None if none."""
    if not isinstance(saved, dict):
        return ("the state records no origin (saved by another version of crepe_model); "
                f"this unit is crepe_model {own['crepe_model']}")
    for key, what in ORIGIN_FIELDS:
        if key == "guid" and not (key in saved and key in own):
            continue
        theirs, mine = saved.get(key), own.get(key)
        if theirs == mine:
            continue
        if key == "material" and isinstance(theirs, dict):
            changed = [name for name in mine if theirs.get(name) != mine[name]]
            theirs, mine = shown_material(theirs, changed), shown_material(mine, changed)
        else:
            theirs, mine = repr(theirs), repr(mine)
        return f"the state was saved with {what} {theirs}; this unit has {mine}"
    return None


def shown_material(material: dict, names: list[str]) -> str:
    """The ``names`` of a material in display units ("youngs_modulus = 1000 MPa")."""
    return ", ".join(f"{name} = {BY_NAME[name].shown(material[name])}"
                     if isinstance(material.get(name), int | float)
                     else f"{name} = {material.get(name)!r}" for name in names)


def packed(column: array) -> str:
    """An array's numbers as base64 text of their little-endian bytes (exact)."""
    if sys.byteorder == "big" and column.itemsize > 1:
        column = array(column.typecode, column)
        column.byteswap()
    return base64.b64encode(column.tobytes()).decode("ascii")


def unpacked(typecode: str, text: str) -> array:
    """The array :func:`packed` wrote; ValueError for text that is not one."""
    column = array(typecode)
    column.frombytes(base64.b64decode(text.encode("ascii"), validate=True))
    if sys.byteorder == "big" and column.itemsize > 1:
        column.byteswap()
    return column


class DelayLine:
    """The reel delay line: a record (time, reel-side outputs, status) at each change of the
    reel side, oldest first. Only the records within reel_delay of the last step are kept,
    but those are all needed: an input changing at every 1 ms step for a reel_delay of
    3600 s is 3.6e6 records. So they are kept as flat columns of numbers (41 bytes a
    record, no object per record): a copy for an FMU state copies three arrays, and the
    serialised form is their bytes, not a JSON number per value."""

    def __init__(self, times: array | None = None, outputs: array | None = None,
                 statuses: array | None = None) -> None:
        self.times = times if times is not None else array("d")
        self.outputs = outputs if outputs is not None else array("d")  # REEL_SIDE per record
        self.statuses = statuses if statuses is not None else array("b")
        self.head = 0  # the records before it are dropped (removed in bulk, see drop_before)
        if not len(self.outputs) == len(REEL_SIDE) * len(self.times) == len(
                REEL_SIDE) * len(self.statuses):
            raise ValueError(f"a delay line of {len(self.times)} times, {len(self.outputs)} "
                             f"outputs and {len(self.statuses)} statuses; {len(REEL_SIDE)} "
                             "outputs and one status per time are required")

    def __len__(self) -> int:
        return len(self.times) - self.head

    def append(self, time: float, outputs: list[float], status: int) -> None:
        self.times.append(time)
        self.outputs.extend(outputs)
        self.statuses.append(status)

    def oldest(self) -> tuple[list[float], int]:
        """The outputs and status of the oldest record kept."""
        width = len(REEL_SIDE)
        return (self.outputs[self.head * width:(self.head + 1) * width].tolist(),
                self.statuses[self.head])

    def ends_with(self, outputs: list[float], status: int) -> bool:
        """Whether the newest record has these outputs and status."""
        return (len(self) > 0 and self.statuses[-1] == status
                and self.outputs[-len(REEL_SIDE):].tolist() == outputs)

    def drop_before(self, cutoff: float) -> None:
        """Drop the records superseded at ``cutoff``: all but the last one made before it
        (and the later ones)."""
        if self.head + 1 >= len(self.times) or self.times[self.head + 1] >= cutoff:
            return  # nothing superseded (most steps)
        self.head = bisect.bisect_left(self.times, cutoff, self.head + 1) - 1
        if self.head > 1024 and 2 * self.head > len(self.times):  # amortised: O(1) a record
            del self.times[:self.head]
            del self.outputs[:len(REEL_SIDE) * self.head]
            del self.statuses[:self.head]
            self.head = 0

    def copy(self) -> "DelayLine":
        """The kept records, in arrays of their own."""
        return DelayLine(self.times[self.head:],
                         self.outputs[len(REEL_SIDE) * self.head:], self.statuses[self.head:])

    def to_json(self) -> dict[str, str]:
        """The kept records, JSON-ready and exact (:func:`packed` columns)."""
        line = self.copy() if self.head else self  # a snapshot's copy keeps no dropped ones
        return {"times": packed(line.times), "outputs": packed(line.outputs),
                "statuses": packed(line.statuses)}

    @classmethod
    def from_json(cls, data: dict[str, str]) -> "DelayLine":
        """The delay line :meth:`to_json` wrote; ValueError (or KeyError, TypeError) for
        data that is not one."""
        return cls(unpacked("d", data["times"]), unpacked("d", data["outputs"]),
                   unpacked("b", data["statuses"]))


class CrepingUnit:
    """The unit's state: values of every variable, the live-result cache and the reel
    delay line. ``initialize`` after setting parameters, then ``step`` per communication
    step. Both return their messages as ``(level, text)``, level in {"warning", "error"};
    a parameter or input they cannot take raises UnitInputError, which the FMU and the CLI
    word for their users."""

    def __init__(self, evaluator: Callable | None = None, table_file: str | None = None,
                 origin: Callable[[], dict] | None = None) -> None:
        from .response_table import table_material

        self.evaluator = evaluator  # None: evaluate() in this process
        self.table_file = table_file  # None: the packaged response table
        self.origin_source = origin or (lambda: unit_origin(table_file))
        self.known_origin: dict | None = None  # found at the first state saved or restored
        # the material parameters start at the table's: a unit starts in table mode
        self.values: dict[str, float | int] = start_values(VARIABLES) | table_material(table_file)
        self.cache: dict[str, list] = {}  # key of (quantized inputs, material, fidelity)
        self.history = DelayLine()
        self.problem = ""  # a parameter error: every step is refused until initialised again
        self.table = None
        self.last_interpolation: tuple = (None, {}, False)  # (inputs, response, formed)
        self.inputs: dict[str, float] = {}  # the clamped inputs of the last step
        self.clamped: dict[str, float] = {}  # inputs clamped at the last step: to (warned of)
        self.stopped = False  # the Yankee was stopped at the last step (warned of)

    # ------------------------------------------------------------------ state
    def origin(self) -> dict:
        """What produced this unit's states (:func:`unit_origin`), found once."""
        if self.known_origin is None:
            self.known_origin = self.origin_source()
        return self.known_origin

    def snapshot(self) -> dict:
        """Everything needed to resume, with its origin: a copy in memory, as an FMU state
        holds it (the delay line a :class:`DelayLine` copy); :meth:`state` is its JSON-ready
        form."""
        return copy.deepcopy({"origin": self.origin(), "values": self.values,
                              "cache": self.cache, "problem": self.problem,
                              "clamped": self.clamped, "stopped": self.stopped}
                             ) | {"history": self.history.copy()}

    @staticmethod
    def json_ready(snapshot: dict) -> dict:
        """A :meth:`snapshot` as JSON-ready data (the delay line :meth:`DelayLine.to_json`);
        data that is JSON-ready already (a state read back) as it is."""
        history = snapshot.get("history")
        if not isinstance(history, DelayLine):
            return snapshot
        return snapshot | {"history": history.to_json()}

    def state(self) -> dict:
        """Everything needed to resume (a JSON-ready copy), with its origin."""
        return self.json_ready(self.snapshot())

    def restore(self, state: dict) -> None:
        """Resume from :meth:`state` or :meth:`snapshot` (``values`` is updated in place: the
        FMI getters and setters hold it). A state of another origin (code, table, material,
        FMU build) is refused with ForeignStateError naming what differs, the unit unchanged:
        its live-result cache is never served by other code."""
        difference = origin_difference(state.get("origin"), self.origin())
        if difference:
            raise ForeignStateError(difference)
        history = state["history"]
        history = (history.copy() if isinstance(history, DelayLine)
                   else DelayLine.from_json(history))
        state = copy.deepcopy({key: state[key]
                               for key in ("values", "cache", "problem", "clamped", "stopped")})
        self.values.clear()
        self.values.update(state["values"])
        self.cache = state["cache"]
        self.history = history
        self.problem = state["problem"]
        self.clamped = state["clamped"]
        self.stopped = state["stopped"]

    # ------------------------------------------------------------------ evaluation
    def material(self) -> dict[str, float]:
        return {name: float(self.values[name]) for name in MATERIAL}

    def response(self, inputs: dict[str, float]) -> tuple[dict[str, float], int]:
        """Outputs and status at (clamped) inputs, from the table or a live run."""
        fidelity = int(self.values["fidelity"])
        if fidelity == TABLE:
            key = tuple(inputs.values())
            if self.last_interpolation[0] != key:  # plant inputs often hold for many steps
                self.last_interpolation = (key, *self.loaded_table().interpolate(inputs))
            _, response, formed = self.last_interpolation
            return dict(response), INTERPOLATED if formed else NO_CREPE
        setpoint = quantized(inputs)
        key = repr((sorted(setpoint.items()), sorted(self.material().items()), fidelity))
        if key not in self.cache:
            response, formed = (self.evaluator or evaluate)(setpoint, self.material(), fidelity)
            self.cache[key] = [response, formed]
        response, formed = self.cache[key]
        return dict(response), COMPUTED if formed else NO_CREPE

    def loaded_table(self):
        """The response table of fidelity 0, read once."""
        if self.table is None:
            from .response_table import load_table

            self.table = load_table(self.table_file)
        return self.table

    def window(self) -> dict[str, tuple[float, float]] | None:
        """Where the inputs are clamped to, beyond the valid box: the table's window in table
        mode."""
        return self.loaded_table().window if int(self.values["fidelity"]) == TABLE else None

    def initialize(self, time: float) -> list[tuple[str, str]]:
        """Check the parameters and compute the outputs at the start values. A parameter
        error refuses the unit (see :meth:`refuse`) and raises UnitInputError, as does an
        input error (the unit is not refused for that; model_status reads REFUSED until a
        step with possible inputs)."""
        self.history, self.clamped, self.stopped = DelayLine(), {}, False
        try:
            check_parameters(self.values)
            self.check_table_material()
        except UnitInputError as exc:
            self.refuse(str(exc))
            raise
        self.problem = ""
        try:
            _, messages = self.step(time, 0.0)
        except UnitInputError:
            self.mark_refused()  # no outputs yet: not "computed"
            raise
        return messages

    def refuse(self, problem: str) -> None:
        """Refuse every step until reset, for ``problem``; the outputs say so (REFUSED)."""
        self.problem = problem
        self.mark_refused()

    def mark_refused(self) -> None:
        """Both statuses read REFUSED: neither side has outputs."""
        self.values["model_status"] = self.values["reel_status"] = REFUSED

    def check_table_material(self) -> None:
        if int(self.values["fidelity"]) != TABLE:
            return
        from .response_table import load_table

        self.table = load_table(self.table_file)
        for name, value in self.table.material.items():
            if not math.isclose(float(self.values[name]), value, rel_tol=1e-9):
                given, made_for = BY_NAME[name].shown_beside(float(self.values[name]), value)
                raise UnitInputError(
                    f"parameter {name} = {given}: the response table (fidelity 0) was "
                    f"computed for {name} = {made_for}; set fidelity >= 1 to run the "
                    f"particle model at other material parameters")

    def step(self, time: float, step_size: float) -> tuple[bool, list[tuple[str, str]]]:
        """Outputs at time + step_size for the inputs held over the step. UnitInputError when
        the unit is refused or the inputs are impossible, False (with an error message) when
        a live run fails; the outputs then keep their values."""
        if self.problem:
            raise UnitInputError(self.problem)
        inputs, warnings = check_inputs(self.values, self.window())
        stopped = float(self.values["yankee_speed"]) < STOPPED_SPEED
        messages = self.stop_messages(stopped)
        if stopped:  # not clamped to the valid box: the Yankee stands
            warnings.pop("yankee_speed", None)
            inputs["yankee_speed"] = float(self.values["yankee_speed"])
        self.inputs = inputs
        clamped = {name: inputs[name] for name in warnings}
        # warned when an input becomes clamped, or clamped to another bound; model_status
        # says so at every step
        messages += [("warning", text) for name, text in warnings.items()
                     if self.clamped.get(name) != clamped[name]]
        try:
            response, status = ((dict.fromkeys(RESPONSE, 0.0), STOPPED) if stopped
                                else self.response(inputs))
        except Exception:  # a failed live run: reported with its traceback, state kept
            setpoint = ", ".join(f"{name} = {BY_NAME[name].shown(value)}"
                                 for name, value in inputs.items())
            return False, [("error", f"the particle model failed at {setpoint}; step at "
                            f"t = {moment(time)} s refused:\n{traceback.format_exc()}")]
        self.stopped, self.clamped = stopped, clamped  # the step is taken: warned
        if warnings and status not in (NO_CREPE, STOPPED):
            status = CLAMPED
        self.values.update({name: response[name] for name in BLADE_SIDE})
        self.values["model_status"] = status
        reel = [response[name] for name in REEL_SIDE]
        if not self.history.ends_with(reel, status):  # the reel side changes
            self.history.append(time, reel, status)
        reel, self.values["reel_status"] = self.delayed(time + step_size, step_size)
        self.values.update(zip(REEL_SIDE, reel, strict=True))
        return True, messages

    def stop_messages(self, stopped: bool) -> list[tuple[str, str]]:
        """A warning when the Yankee stops and when it runs again (model_status says it at
        every step); ``self.stopped`` follows once the step is taken."""
        if stopped == self.stopped:
            return []
        speed = BY_NAME["yankee_speed"].shown(float(self.values["yankee_speed"]))
        limit = BY_NAME["yankee_speed"].shown(STOPPED_SPEED)
        if stopped:
            return [("warning", f"input yankee_speed = {speed} is below {limit}: the Yankee is "
                     "stopped; nothing is creped (every output 0, model_status 5) until it "
                     "runs again")]
        return [("warning", f"input yankee_speed = {speed}: the Yankee runs again")]

    def delayed(self, time: float, step_size: float) -> tuple[list[float], int]:
        """Reel-side outputs at ``time`` (the end of a step of ``step_size``) of the sheet
        that left the blade at time - reel_delay, and the status of their evaluation (before
        the first record: the first record, the steady state the run started from). A record
        made at t holds from just after t, as the blade side shows it from the end of that
        step on: the reel-side series is the blade side's, reel_delay later. "Just after" is
        beyond rounding (:func:`crepe_model.fmi.time_slack`), however large the clock."""
        cutoff = time - float(self.values["reel_delay"])
        cutoff -= time_slack(time, step_size)  # a record at the cutoff itself is not seen
        self.history.drop_before(cutoff)  # superseded: no later step can see them
        return self.history.oldest()
