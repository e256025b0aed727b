"""FMI 2.0 co-simulation interfaces, described once and used twice: the FMU slaves register
their variables from a :class:`Variable` list (:func:`register`), and ``build_fmu.py`` writes
the complete modelDescription.xml from the same list (:func:`model_description`): SI units
with display units, ranges, start values, causality/variability/initial, Outputs and
InitialUnknowns, DefaultExperiment and log categories. pythonfmu's own description lacks
most of these; its binary never reads the file, so replacing it is safe.
"""

import json
import math
import traceback
from collections.abc import Callable, Iterable, Mapping, MutableMapping
from dataclasses import dataclass
from xml.dom import minidom
from xml.etree import ElementTree

UNITS: dict[str, tuple[dict[str, int], dict[str, float]]] = {
    # SI unit: (base-unit exponents, display units as {name: factor}; display = factor x SI)
    "m/s": ({"m": 1, "s": -1}, {"m/min": 60.0}),
    "1": ({}, {"%": 100.0}),
    "rad": ({"rad": 1}, {"deg": 180.0 / math.pi}),
    "N/m": ({"kg": 1, "s": -2}, {}),
    "kg/m2": ({"kg": 1, "m": -2}, {"g/m2": 1e3, "mg/m2": 1e6}),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, {"MPa": 1e-6}),
    "Pa.s": ({"kg": 1, "m": -1, "s": -1}, {}),
    "m": ({"m": 1}, {"mm": 1e3, "um": 1e6}),
    "s": ({"s": 1}, {"ms": 1e3}),
    "1/s": ({"s": -1}, {}),
    "m/s2": ({"m": 1, "s": -2}, {"m/min/s": 60.0}),
    "N.m/kg": ({"m": 2, "s": -2}, {}),  # adhesion energy per adhesive add-on (N/m per kg/m2)
}


def time_slack(time: float, step_size: float) -> float:
    """How far two communication times near ``time`` may lie apart and still be one point,
    rounding aside: a thousandth of the step and 1e-9 of the time, whichever is less, and at
    least a few ulp of ``time``. A relative tolerance alone grows with the clock (1.7 s at
    1e-9 on epoch seconds, 1.7e9 s), larger than a millisecond step."""
    return max(min(1e-9 * max(abs(time), 1.0), 1e-3 * step_size), 4.0 * math.ulp(time))


def moment(time: float) -> str:
    """A communication time as a log shows it: to 15 digits, so that millisecond steps on a
    large clock (epoch seconds, 1.7e9 s) stay apart."""
    return f"{time:.15g}"


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable. ``minimum``/``maximum`` are its range (inputs: the valid box
    outside which values are clamped; parameters: the allowed range). ``accepted`` is, for
    an input that is clamped, the range it is taken in without fmi2Discard (None: no bound):
    the modelDescription's min/max, as FMI 2.0 means them (the range a master may set), with
    the clamping box named in the description."""

    name: str
    causality: str  # "input", "parameter" or "output"
    description: str
    unit: str = ""  # a key of UNITS; "" for an Integer
    display_unit: str = ""
    start: float | int | None = None
    minimum: float | None = None
    maximum: float | None = None
    nominal: float | None = None
    integer: bool = False
    accepted: tuple[float | None, float | None] | None = None

    @property
    def declared_range(self) -> tuple[float | None, float | None]:
        """The modelDescription's (min, max): ``accepted`` if given, else the range."""
        return self.accepted if self.accepted is not None else (self.minimum, self.maximum)

    @property
    def fmi_description(self) -> str:
        """The description as the modelDescription gives it: with the clamping box when the
        declared range is wider."""
        if self.accepted is None:
            return self.description
        return (f"{self.description}; valid range {self.range_text()}: a value outside it "
                "is clamped to it (a warning, model_status 2)")

    @property
    def variability(self) -> str:
        if self.causality == "parameter":
            return "fixed"
        return "discrete" if self.integer else "continuous"

    @property
    def initial(self) -> str | None:
        return "calculated" if self.causality == "output" else None

    def as_set(self, value: float, digits: int = 6) -> str:
        """``value`` in the variable's FMI unit (SI), as a master sets it."""
        return f"{value:.{digits}g} {self.unit if self.unit != '1' else ''}".rstrip()

    def shown(self, value: float, digits: int = 6) -> str:
        """``value`` (SI) as a user reads it, to ``digits`` significant digits: in the
        display unit, if there is one."""
        if not self.display_unit:
            return self.as_set(value, digits)
        scale = UNITS[self.unit][1][self.display_unit]
        return f"{value * scale:.{digits}g} {self.display_unit}"

    def shown_beside(self, value: float, other: float) -> tuple[str, str]:
        """``value`` and ``other`` shown with the fewest digits (at least 6) that tell them
        apart, as a clamped value and its bound must be."""
        digits = next((d for d in range(6, 17) if self.shown(value, d) != self.shown(other, d)),
                      17)
        return self.shown(value, digits), self.shown(other, digits)

    def range_text(self) -> str:
        """The declared range as a user reads it, "[low, high]" with units."""
        return f"[{self.shown(self.minimum)}, {self.shown(self.maximum)}]"


def start_values(variables: Iterable[Variable]) -> dict[str, float | int]:
    """The start value of every input and parameter (outputs start at 0 until computed)."""
    return {v.name: (v.start if v.start is not None else 0) for v in variables}


def register(slave, variables: Iterable[Variable], store: MutableMapping[str, float | int],
             on_set: Callable[[str], None] | None = None) -> None:
    """Register ``variables`` with a pythonfmu slave, reading and writing ``store``."""
    from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real

    for v in variables:
        def getter(name=v.name):
            return store[name]

        def setter(value, name=v.name):
            store[name] = value
            if on_set is not None:
                on_set(name)

        kind = Integer if v.integer else Real
        slave.register_variable(kind(
            v.name, causality=getattr(Fmi2Causality, v.causality),
            variability=getattr(Fmi2Variability, v.variability), description=v.fmi_description,
            getter=getter, setter=None if v.causality == "output" else setter,
        ))


def _number(value: float | int) -> str:
    return repr(int(value)) if isinstance(value, int) else repr(float(value))


def _variable_element(v: Variable, reference: int) -> ElementTree.Element:
    attrib = {"name": v.name, "valueReference": str(reference),
              "description": v.fmi_description, "causality": v.causality,
              "variability": v.variability}
    if v.initial:
        attrib["initial"] = v.initial
    element = ElementTree.Element("ScalarVariable", attrib)
    typed: dict[str, str] = {}
    if v.unit:
        typed["unit"] = v.unit
    if v.display_unit:
        typed["displayUnit"] = v.display_unit
    low, high = v.declared_range
    for key, value in (("min", low), ("max", high), ("nominal", v.nominal)):
        if value is not None:
            typed[key] = _number(value)
    if v.causality != "output":
        typed["start"] = _number(v.start if v.start is not None else 0)
    ElementTree.SubElement(element, "Integer" if v.integer else "Real", typed)
    return element


def _unit_definitions(variables: list[Variable]) -> ElementTree.Element:
    definitions = ElementTree.Element("UnitDefinitions")
    for name in sorted({v.unit for v in variables if v.unit}):
        exponents, displays = UNITS[name]
        unit = ElementTree.SubElement(definitions, "Unit", {"name": name})
        ElementTree.SubElement(unit, "BaseUnit", {k: str(e) for k, e in exponents.items()})
        for display, factor in displays.items():
            ElementTree.SubElement(unit, "DisplayUnit", {"name": display,
                                                         "factor": repr(factor)})
    return definitions


def model_description(generated: str, variables: list[Variable], description: str,
                      default_experiment: dict[str, float]) -> str:
    """modelDescription.xml for ``variables``, keeping what pythonfmu ``generated`` (the
    root attributes, CoSimulation capabilities, log categories and value references)."""
    source = ElementTree.fromstring(generated)
    references = {e.get("name"): int(e.get("valueReference"))
                  for e in source.iter("ScalarVariable")}
    missing = [v.name for v in variables if v.name not in references]
    if missing:
        raise ValueError(f"the slave did not register {missing}")
    root = ElementTree.Element("fmiModelDescription", dict(source.attrib))
    root.set("description", description)
    root.append(source.find("CoSimulation"))
    root.append(_unit_definitions(variables))
    categories = source.find("LogCategories")
    if categories is not None:
        root.append(categories)
    ElementTree.SubElement(root, "DefaultExperiment",
                           {k: repr(float(x)) for k, x in default_experiment.items()})
    model_variables = ElementTree.SubElement(root, "ModelVariables")
    for v in variables:
        model_variables.append(_variable_element(v, references[v.name]))
    structure = ElementTree.SubElement(root, "ModelStructure")
    outputs = [str(i + 1) for i, v in enumerate(variables) if v.causality == "output"]
    for section in ("Outputs", "InitialUnknowns"):
        node = ElementTree.SubElement(structure, section)
        for index in outputs:
            ElementTree.SubElement(node, "Unknown", {"index": index})
    text = ElementTree.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8").decode()


def range_problem(v: Variable, value: object) -> str | None:
    """Why a parameter's ``value`` is not allowed (not a finite number in its declared
    range), or None."""
    if (isinstance(value, int | float) and math.isfinite(value)
            and v.minimum <= value <= v.maximum):
        return None
    given = v.shown(value) if isinstance(value, int | float) else repr(value)
    return f"parameter {v.name} = {given} is outside its allowed range {v.range_text()}"


def range_problems(variables: Iterable[Variable], values: Mapping) -> list[str]:
    """A message for each parameter outside its declared range (or not finite), in the
    order of ``variables`` (:func:`range_problem`)."""
    return [problem for v in variables if v.causality == "parameter"
            and (problem := range_problem(v, values[v.name])) is not None]


def within(value: float, low: float, high: float, tolerance: float = 0.0) -> bool:
    """low <= value <= high, with a relative slack of ``tolerance`` at each end."""
    return (low * (1 - tolerance) if low >= 0 else low * (1 + tolerance)) <= value <= (
        high * (1 + tolerance) if high >= 0 else high * (1 - tolerance))


def clamp_inputs(variables: Iterable[Variable], values: Mapping,
                 ranges: Mapping[str, tuple[float, float, str]] | None = None,
                 tolerance: float = 0.0) -> tuple[dict[str, float], dict[str, str]]:
    """The inputs among ``variables`` clamped to a range each, and a warning per input
    clamped, by name. ``ranges`` gives each input's (low, high, what the range is called);
    by default its declared [minimum, maximum], "its range". A value within ``tolerance``
    (relative) of an end is taken as that end without a warning (:func:`within`). A
    non-finite input raises ValueError (the step is refused)."""
    clamped, warnings = {}, {}
    for v in variables:
        if v.causality != "input":
            continue
        value = float(values[v.name])
        if not math.isfinite(value):
            raise ValueError(f"input {v.name} = {v.shown(value)} is not finite")
        low, high, where = ranges[v.name] if ranges else (v.minimum, v.maximum, "its range")
        clamped[v.name] = min(max(value, low), high)
        if not within(value, low, high, tolerance):
            given, bound = v.shown_beside(value, clamped[v.name])
            warnings[v.name] = (f"input {v.name} = {given} is outside {where} "
                                f"[{v.shown(low)}, {v.shown(high)}]; clamped to {bound}")
    return clamped, warnings


def clamped_inputs(variables: Iterable[Variable],
                   values: Mapping) -> tuple[dict[str, float], list[str]]:
    """The inputs clamped to their declared range, and the warnings of the inputs clamped
    (:func:`clamp_inputs`); a non-finite input raises ValueError (the step is refused)."""
    clamped, warnings = clamp_inputs(variables, values)
    return clamped, list(warnings.values())


def first_order_lag(x: float, target: float, dt: float, tau: float) -> float:
    """tau x' = target - x over dt with the target held (the exact update)."""
    if tau <= 0.0:
        return target
    return target + (x - target) * math.exp(-dt / tau)


class PlantModel:
    """Base of the example plant models: every FMI variable in ``values``, which is also the
    whole state for FMI get/set state (models with more state extend state/restore)."""

    values: dict[str, float]

    def state(self) -> dict:
        """A copy of the model's state."""
        return {"values": dict(self.values)}

    def restore(self, state: dict) -> None:
        """Return to a state from :meth:`state`."""
        self.values.clear()
        self.values.update(state["values"])


class ForeignStateError(ValueError):
    """An FMU state another FMU, build or version produced (the message says what differs)."""


class GuardedSlave:
    """The FMI 2.0 rules on calls that pythonfmu leaves to the slave (mixed in before
    pythonfmu's Fmi2Slave). pythonfmu turns any exception in a call into fmi2Fatal, after
    which the next call crashes the host; so a value for an output, for a reference no
    variable has, of the wrong type or for a fixed parameter after initialisation is ignored
    and logged as an error, and the next doStep is discarded with the same message; so is a
    state that fmi2SetFMUstate cannot restore (the instance keeps its own), and so is a
    second fmi2Terminate. A doStep is also
    discarded outside Step Mode (before initialisation, after fmi2Terminate), for a step size
    that is not > 0 and for a step that starts before the last one ended (or before the
    experiment's start): the outputs depend on the history, so going back in time takes a
    saved FMU state. A step that starts after the last one ended is taken with a warning.
    ``mode`` follows FMI's states ("instantiated", "initialization", "step", "terminated");
    subclasses call :meth:`enter_step_mode` at the end of exitInitializationMode,
    implement :meth:`take_step` (the step itself: :meth:`do_step` refuses, warns and
    catches around it) and ``restore_state`` for ``_get_fmu_state``'s states. ``clock`` is
    the end of the last accepted step; the FMU state must carry it.

    Each message is logged with its status in its category: why a doStep was discarded under
    logStatusDiscard. pythonfmu's wrapper passes a message only if its category is one that
    fmi2SetDebugLogging named (or it named none); it never matches its default "logAll", so
    that category is not offered."""

    log_categories = {
        "logStatusWarning": "Log messages with fmi2Warning status.",
        "logStatusDiscard": "Log messages with fmi2Discard status: why a doStep was discarded.",
        "logStatusError": "Log messages with fmi2Error status.",
        "logStatusFatal": "Log messages with fmi2Fatal status.",
    }

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.mode = "instantiated"
        self.start_time: float | None = None  # from fmi2SetupExperiment
        self.clock: float | None = None
        self.misuse = ""
        self.allowed: dict[tuple, frozenset[int]] = {}  # (kind, setting, mode) -> refs

    def log(self, msg: str, status=None, category: str | None = None) -> None:
        """Log ``msg`` as written: FMI 2.0 hands the message to the logger as a printf
        format, so a percent sign ("150 %", a traceback) is escaped."""
        kwargs = {} if status is None else {"status": status}
        super().log(msg.replace("%", "%%"), category=category, **kwargs)

    def setup_experiment(self, start_time: float) -> None:
        self.start_time = float(start_time or 0.0)

    def enter_initialization_mode(self) -> None:
        self.mode = "initialization"

    def enter_step_mode(self) -> None:
        """End of exitInitializationMode: the first step starts at the experiment's start."""
        self.mode = "step"
        self.clock = self.start_time

    def terminate(self) -> None:
        """fmi2Terminate, once: FMI 2.0 does not allow it in the Terminated state, and
        pythonfmu lets it return nothing but OK or Fatal, so a second one is refused (an
        error logged, see :meth:`refuse`)."""
        if self.mode == "terminated":
            self.refuse("fmi2Terminate: the instance is already terminated; after "
                        "fmi2Terminate only fmi2FreeInstance or fmi2Reset may follow (and "
                        "the getters and FMU state calls)")
            return
        self.mode = "terminated"

    def allowed_refs(self, kind: str, setting: bool) -> frozenset[int]:
        """The references a getter (or setter) of ``kind`` may touch in this mode, found
        once per mode (the variables are all registered by the first call)."""
        key = (kind, setting, self.mode)
        if key not in self.allowed:
            self.allowed[key] = frozenset(
                vr for vr in self.vars if not self.misused(vr, kind, "", setting))
        return self.allowed[key]

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        super().set_real(*self.settable(vrs, values, "Real", "fmi2SetReal"))

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        super().set_integer(*self.settable(vrs, values, "Integer", "fmi2SetInteger"))

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        super().set_boolean(*self.settable(vrs, values, "Boolean", "fmi2SetBoolean"))

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        super().set_string(*self.settable(vrs, values, "String", "fmi2SetString"))

    def get_real(self, vrs: list[int]) -> list[float]:
        return self.gettable(vrs, "Real", "fmi2GetReal", super().get_real, math.nan)

    def get_integer(self, vrs: list[int]) -> list[int]:
        return self.gettable(vrs, "Integer", "fmi2GetInteger", super().get_integer, 0)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self.gettable(vrs, "Boolean", "fmi2GetBoolean", super().get_boolean, False)

    def get_string(self, vrs: list[int]) -> list[str]:
        return self.gettable(vrs, "String", "fmi2GetString", super().get_string, "")

    def misused(self, vr: int, kind: str, call: str, setting: bool) -> str | None:
        """Why ``call`` may not touch the reference ``vr``, or None."""
        var = self.vars.get(vr)
        if var is None:
            return f"{call}: no variable has valueReference {vr}"
        if type(var).__name__ != kind:
            return f"{call}: {var.name} (valueReference {vr}) is not of type {kind}"
        if setting and var.setter is None:
            return (f"{call}: {var.name} (valueReference {vr}) is an output; only inputs and "
                    "parameters can be set")
        fixed = getattr(var.variability, "name", "") == "fixed"
        if setting and fixed and self.mode in ("step", "terminated"):
            return (f"{call}: {var.name} (valueReference {vr}) is a fixed parameter; it can be "
                    "set only before fmi2ExitInitializationMode (fmi2Reset the instance to "
                    "change it)")
        return None

    def refuse(self, problem: str) -> None:
        """Log a refused call; the next doStep is discarded with it."""
        from pythonfmu.enums import Fmi2Status

        self.misuse = problem
        self.log(problem, Fmi2Status.error)

    def settable(self, vrs: list[int], values: list, kind: str,
                 call: str) -> tuple[list[int], list]:
        """The (references, values) that can be set; the others are refused."""
        if self.allowed_refs(kind, True).issuperset(vrs):
            return vrs, values
        kept_refs, kept_values = [], []
        for vr, value in zip(vrs, values, strict=True):
            problem = self.misused(vr, kind, call, setting=True)
            if problem:
                self.refuse(f"{problem}; the value {value!r} was ignored")
            else:
                kept_refs.append(vr)
                kept_values.append(value)
        return kept_refs, kept_values

    def gettable(self, vrs: list[int], kind: str, call: str,
                 get: Callable[[list[int]], list], placeholder: object) -> list:
        """The values of ``vrs``; ``placeholder`` (refused, logged) where none can be read."""
        if self.allowed_refs(kind, False).issuperset(vrs):
            return get(vrs)
        problems = [self.misused(vr, kind, call, setting=False) for vr in vrs]
        values = []
        for vr, problem in zip(vrs, problems, strict=True):
            if problem:
                self.refuse(f"{problem}; {placeholder!r} was returned")
                values.append(placeholder)
            else:
                values.extend(get([vr]))
        return values

    def step_refusal(self, current_time: float, step_size: float) -> str | None:
        """Why this doStep must be discarded, or None (a pending refused call counts once)."""
        at = f"doStep at t = {moment(current_time)} s"
        if self.mode != "step":
            return (f"{at} in {self.mode} mode: steps are taken between "
                    "fmi2ExitInitializationMode and fmi2Terminate")
        if self.misuse:
            problem, self.misuse = self.misuse, ""
            return f"{at} refused after an earlier call: {problem}"
        if not (math.isfinite(step_size) and step_size > 0.0):
            return f"{at}: communicationStepSize = {step_size!r} s; it must be > 0"
        if self.clock is not None and current_time < self.clock and not self.on_time(
                current_time, step_size):
            return (f"{at} starts before {self.last_end()}; to go back in time, restore a "
                    "saved FMU state (fmi2SetFMUstate)")
        return None

    def on_time(self, current_time: float, step_size: float) -> bool:
        """Whether a step starts where the last one ended, rounding aside
        (:func:`time_slack`), however large the time."""
        return abs(current_time - self.clock) <= time_slack(self.clock, step_size)

    def last_end(self) -> str:
        if self.clock == self.start_time:
            return f"the experiment's start (t = {moment(self.clock)} s, fmi2SetupExperiment)"
        return f"the end of the last accepted step (t = {moment(self.clock)} s)"

    def gap_warning(self, current_time: float, step_size: float) -> str | None:
        """A step that starts after the last one ended (a master going on after a discarded
        step) is taken, with the inputs as held over the gap; this says so."""
        if (self.clock is None or current_time < self.clock
                or self.on_time(current_time, step_size)):
            return None
        return (f"doStep at t = {moment(current_time)} s starts after {self.last_end()}: the "
                f"inputs are taken as held over [{moment(self.clock)}, {moment(current_time)}] s")

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep: refused (Discard, :meth:`step_refusal`) or taken by the subclass's
        :meth:`take_step`, after a warning for a gap since the last step
        (:meth:`gap_warning`). An exception in it is logged with its traceback and discards
        the step (pythonfmu would make it fmi2Fatal); ``clock`` moves on only when the step
        is taken."""
        from pythonfmu.enums import Fmi2Status

        refusal = self.step_refusal(current_time, step_size)
        if refusal:
            self.log(refusal, Fmi2Status.discard)
            return False
        gap = self.gap_warning(current_time, step_size)
        if gap:
            self.log(gap, Fmi2Status.warning)
        try:
            taken = self.take_step(current_time, step_size)
        except Exception:  # a non-finite input or a bug: logged, the step refused
            self.log(f"doStep at t = {moment(current_time)} s: {traceback.format_exc()}",
                     Fmi2Status.discard)
            return False
        if taken:
            self.clock = current_time + step_size
        return taken

    def take_step(self, current_time: float, step_size: float) -> bool:
        """Advance the model over [current_time, current_time + step_size] (the step is
        allowed), logging its messages; whether the step was taken (False: discarded, the
        reason logged with fmi2Discard)."""
        raise NotImplementedError

    def _set_fmu_state(self, state) -> None:
        """fmi2SetFMUstate, all or nothing: a state this FMU cannot restore (another FMU's or
        version's, or a damaged serialization) is refused and the instance keeps its own."""
        saved = self._get_fmu_state()
        try:
            if isinstance(state, dict) and "refused" in state:
                raise ValueError(state["refused"])
            self.restore_state(state)
            for var in self.vars.values():
                var.getter()  # every variable can be read from the restored state
        except Exception as exc:
            self.restore_state(saved)
            reason = str(exc) if isinstance(exc, ForeignStateError) else repr(exc)
            self.refuse(f"fmi2SetFMUstate: not a state of this FMU ({reason}); the instance "
                        "keeps its own state")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        """fmi2DeSerializeFMUstate; bytes that do not parse give a state that
        fmi2SetFMUstate refuses."""
        try:
            return json.loads(state.decode("utf-8"))
        except ValueError as exc:  # UnicodeDecodeError and JSONDecodeError
            return {"refused": f"the serialized FMU state does not parse: {exc}"}


class PlantSlave(GuardedSlave):
    """FMI behaviour shared by the example plant units (mixed into a pythonfmu Fmi2Slave):
    each instance makes its ``model_class`` model (a :class:`PlantModel` with ``values``,
    ``settle()``, ``step(dt) -> warnings``, ``state()`` and ``restore(state)``). Parameters
    outside their range are logged at exitInitializationMode and refuse every step (Discard)
    until reset; an exception in a step is logged with its traceback and discards the step;
    during initialisation the outputs follow the inputs (``settle``)."""

    author = "crepe_model developers"
    variables: tuple[Variable, ...] = ()
    model_class: type[PlantModel]  # the unit's model, instantiated per FMU instance

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.model = self.model_class()
        self.problem = ""
        register(self, self.variables, self.model.values, on_set=self.changed)

    def parameter_problems(self) -> list[str]:
        return range_problems(self.variables, self.model.values)

    def changed(self, name: str) -> None:
        if self.mode != "step":
            self.model.settle()

    def exit_initialization_mode(self):
        from pythonfmu.enums import Fmi2Status

        self.problem = "; ".join(self.parameter_problems())
        if self.problem:
            self.log(self.problem + "; every doStep is refused", Fmi2Status.error)
        self.model.settle()
        self.enter_step_mode()

    def step_refusal(self, current_time: float, step_size: float) -> str | None:
        """A parameter problem refuses every step, before any other reason."""
        return self.problem or super().step_refusal(current_time, step_size)

    def take_step(self, current_time: float, step_size: float) -> bool:
        from pythonfmu.enums import Fmi2Status

        for text in self.model.step(step_size):
            self.log(text, Fmi2Status.warning)
        return True

    def _get_fmu_state(self):
        return {"model": self.model.state(), "problem": self.problem, "clock": self.clock}

    def restore_state(self, state):
        model, problem, clock = state["model"], state["problem"], state["clock"]
        self.model.restore(model)
        self.problem = problem
        self.clock = clock
