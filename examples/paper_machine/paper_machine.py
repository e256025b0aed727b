"""A Modelica-free paper-machine co-simulation: four FMI 2.0 co-simulation FMUs (the Yankee
and reel drive, the adhesive spray boom, the CrepingUnit and a PI stretch controller) run
through a grade change by either of two masters, fmpy or libcosim, over the same system and
scenario.

The two masters:

- ``fmpy``: a Jacobi (parallel) fixed-step loop in this file over fmpy's FMU2Slave
  instances: every unit steps over [t, t+h] with its inputs from the outputs at t;
- ``libcosim``: Open Simulation Platform's libcosim through libcosimpy, from an
  OspSystemStructure.xml written from the same system definition (its fixed-step algorithm
  is the same Jacobi scheme); scenario events through an override manipulator.

Usage::

    python examples/paper_machine/paper_machine.py [-o DIR] [--duration S] [--step S]
        [--master fmpy|libcosim|both] [--fmu-dir DIR] [--rebuild]
    python examples/paper_machine/paper_machine.py --write-osp   # regenerate the XML

The FMUs missing from ``dist/`` are built with ``build_fmu.py``. Writes
``DIR/paper_machine_<master>.csv`` (every signal, SI units), ``DIR/setpoints_<master>.png``
and ``DIR/outputs_<master>.png``, and prints the wall time.
"""

import argparse
import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from ctypes import byref
from dataclasses import dataclass, field
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
DIST = ROOT / "dist"
OSP_FILE = HERE / "OspSystemStructure.xml"
MIN_PER_S = 60.0
DEG = math.pi / 180.0

# ----------------------------------------------------------------------------- the system


@dataclass(frozen=True)
class Unit:
    """One FMU instance of the system and the parameters it is given."""

    instance: str
    model: str  # the FMU's model name: dist/<model>.fmu
    parameters: dict[str, float | int] = field(default_factory=dict)


UNITS: tuple[Unit, ...] = (
    # the CrepingUnit first: every FMU ships a copy of crepe_model and the first instance
    # loaded in a process provides it to all (pythonfmu imports packages by name)
    Unit("creping", "CrepingUnit", {"fidelity": 0}),
    Unit("drive", "YankeeReelDrive"),
    Unit("spray", "SprayBoom"),
    Unit("controller", "StretchController"),
)

CONNECTIONS: tuple[tuple[str, str], ...] = (  # (output, input) as "instance.variable"
    ("drive.yankee_speed", "creping.yankee_speed"),
    ("drive.creping_ratio", "creping.creping_ratio"),
    ("spray.adhesion_energy", "creping.adhesion_energy"),
    ("creping.stretch", "controller.stretch"),
    ("controller.creping_ratio_setpoint", "drive.creping_ratio_setpoint"),
)

# ----------------------------------------------------------------------------- the scenario

INITIAL: dict[str, float] = {  # the setpoints (inputs no unit drives) at t = 0
    "drive.yankee_speed_setpoint": 1200 / MIN_PER_S,
    "controller.creping_ratio_base": 0.20,
    "controller.stretch_target": 0.40,
    "spray.spray_rate": 30e-6,
    "creping.creping_angle": 80 * DEG,
    "creping.basis_weight": 0.020,
}


@dataclass(frozen=True)
class Event:
    """A setpoint change at a fraction of the scenario's duration."""

    at: float  # fraction of the duration (0 < at < 1)
    signal: str  # "instance.variable", a key of INITIAL
    value: float
    label: str


EVENTS: tuple[Event, ...] = (
    Event(0.10, "drive.yankee_speed_setpoint", 1600 / MIN_PER_S,
          "speed setpoint 1200 -> 1600 m/min"),
    Event(0.40, "spray.spray_rate", 60e-6, "adhesive spray 30 -> 60 mg/m2"),
    Event(0.70, "creping.creping_angle", 85 * DEG, "blade angle 80 -> 85 deg"),
)


@dataclass(frozen=True)
class Scenario:
    """The grade change over ``duration`` seconds at fixed steps of ``step`` seconds.
    Time is counted in whole nanoseconds, as libcosim does: t_k = (k * step_ns) / 1e9 and
    the k-th step is t_k+1 - t_k in floating point (not exactly ``step``: libcosim's
    ``to_double_duration``), so both masters hand the FMUs the same numbers."""

    duration: float = 3600.0
    step: float = 0.1

    @property
    def step_ns(self) -> int:
        return round(self.step * 1e9)

    @property
    def steps(self) -> int:
        n = round(self.duration / self.step)
        if n < 1 or not math.isclose(n * self.step, self.duration, rel_tol=1e-9):
            raise ValueError(f"duration {self.duration} s is not a whole number of "
                             f"{self.step} s steps")
        return n

    def times(self) -> np.ndarray:
        return np.arange(self.steps + 1) * self.step_ns / 1e9

    def events(self) -> dict[int, list[Event]]:
        """The events by the step index at whose start they apply (1 <= k < steps)."""
        out: dict[int, list[Event]] = {}
        for event in EVENTS:
            k = round(event.at * self.steps)
            if not 1 <= k < self.steps:
                raise ValueError(f"event {event.label!r}, at {event.at:.0%} of the run, falls "
                                 f"on step {k} of {self.steps}; give the run more steps")
            out.setdefault(k, []).append(event)
        return out

    def setpoints(self) -> dict[str, np.ndarray]:
        """Every setpoint at every t_k: the value held over [t_k, t_k+1]."""
        values = {name: np.full(self.steps + 1, value) for name, value in INITIAL.items()}
        for k, events in sorted(self.events().items()):
            for event in events:
                values[event.signal][k:] = event.value
        return values


def split(signal: str) -> tuple[str, str]:
    instance, variable = signal.split(".", 1)
    return instance, variable


# ----------------------------------------------------------------------------- FMUs


def fmu_paths(fmu_dir: Path) -> dict[str, Path]:
    return {u.instance: Path(fmu_dir) / f"{u.model}.fmu" for u in UNITS}


FMU_SOURCES = ("build_fmu.py", "crepe_model", "fmu_src", "examples/paper_machine/units")


def newer_source(fmu: Path) -> Path | None:
    """A file the FMUs are built from (code, scenes, the response table) changed after
    ``fmu`` was built, if there is one."""
    built = fmu.stat().st_mtime
    for top in FMU_SOURCES:
        for path in sorted([ROOT / top] if top.endswith(".py") else (ROOT / top).rglob("*")):
            if (path.suffix in (".py", ".json", ".toml") and "__pycache__" not in path.parts
                    and path.stat().st_mtime > built):
                return path
    return None


def ensure_fmus(fmu_dir: Path = DIST, rebuild: bool = False) -> Path:
    """Build the system's FMUs that are missing from ``fmu_dir`` (all of them with
    ``rebuild``) with build_fmu.py. The others, and FMUs older than a file they are built
    from (with a warning), are used as they are: they may be a user's own build
    (``build_fmu.py --only CrepingUnit --table``), which a rebuild would replace."""
    fmu_dir = Path(fmu_dir)
    wanted = [u.model for u in UNITS]
    missing = [name for name in wanted if rebuild or not (fmu_dir / f"{name}.fmu").exists()]
    if missing:
        sys.path.insert(0, str(ROOT))
        import build_fmu

        for spec in build_fmu.FMUS:
            if spec.name in missing:
                print(f"building {build_fmu.build(spec, fmu_dir)}")
    for path in (fmu_dir / f"{name}.fmu" for name in wanted if name not in missing):
        source = newer_source(path)
        if source is not None:
            print(f"warning: {path} is older than {source.relative_to(ROOT)}; --rebuild builds "
                  "the FMUs again from the current files", file=sys.stderr)
            break
    return fmu_dir


def pin_crepe_model() -> None:
    """Import the installed crepe_model into this process before any FMU loads.

    pythonfmu FMUs run in the host's interpreter and every FMU here ships a copy of
    crepe_model; Python imports a package once per process, so the first copy loaded serves
    every instance after it. Loaded from an FMU's extraction folder, that copy breaks the
    next run in the same process once the folder is deleted (fmpy's and libcosim's are
    temporary): the CrepingUnit then fails at initialisation (its response table and lazily
    imported modules are gone). With the installed package imported first, all instances use
    it; without one, each master run should be its own process."""
    try:
        import crepe_model.fmi  # noqa: F401
        import crepe_model.response_table  # noqa: F401
        import crepe_model.unit  # noqa: F401
    except ImportError:
        pass


@dataclass(frozen=True)
class Port:
    """A variable of the system: where it lives and its FMI type."""

    signal: str
    instance: str
    name: str
    reference: int
    integer: bool
    causality: str


def ports(fmu_dir: Path) -> dict[str, Port]:
    """Every variable of every instance, by "instance.variable" (from modelDescription)."""
    from fmpy import read_model_description

    out = {}
    for instance, path in fmu_paths(fmu_dir).items():
        for v in read_model_description(str(path)).modelVariables:
            signal = f"{instance}.{v.name}"
            out[signal] = Port(signal, instance, v.name, v.valueReference, v.type == "Integer",
                               v.causality)
    return out


def output_signals(table: dict[str, Port]) -> list[str]:
    """The outputs of all units, in UNITS order then modelDescription order."""
    return [s for s, p in table.items() if p.causality == "output"]


def check_system(table: dict[str, Port]) -> None:
    """Connections go from outputs to inputs, setpoints are unconnected inputs, every
    input is driven by exactly one of them, and parameters exist."""
    targets = [b for _, b in CONNECTIONS]
    for a, b in CONNECTIONS:
        if table[a].causality != "output" or table[b].causality != "input":
            raise ValueError(f"connection {a} -> {b} must go from an output to an input")
    for name in INITIAL:
        if table[name].causality != "input" or name in targets:
            raise ValueError(f"setpoint {name} must be an unconnected input")
    inputs = [s for s, p in table.items() if p.causality == "input"]
    undriven = sorted(set(inputs) - set(targets) - set(INITIAL))
    driven_twice = sorted({t for t in targets if targets.count(t) > 1})
    if undriven or driven_twice:
        raise ValueError(f"inputs not driven: {undriven}; driven twice: {driven_twice}")
    for unit in UNITS:
        for name in unit.parameters:
            if table[f"{unit.instance}.{name}"].causality != "parameter":
                raise ValueError(f"{unit.instance}.{name} is not a parameter")


def initial_values(unit: Unit) -> dict[str, float | int]:
    """What a master sets on ``unit`` before initialisation: parameters and setpoints."""
    values: dict[str, float | int] = dict(unit.parameters)
    for signal, value in INITIAL.items():
        instance, name = split(signal)
        if instance == unit.instance:
            values[name] = value
    return values


# ----------------------------------------------------------------------------- results


@dataclass
class Result:
    """Signals over time: ``data[k, j]`` is ``columns[j]`` at ``time[k]`` (SI units)."""

    master: str
    time: np.ndarray
    columns: list[str]
    data: np.ndarray
    wall_time: float
    messages: list[str] = field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    @classmethod
    def read_csv(cls, path: Path, master: str) -> "Result":
        """A Result from a CSV written by :meth:`write_csv` (``%.17g``: exact)."""
        columns = Path(path).read_text().split("\n", 1)[0].split(",")[1:]
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return cls(master, data[:, 0], columns, data[:, 1:], math.nan)

    def write_csv(self, path: Path) -> Path:
        header = ",".join(["time", *self.columns])
        np.savetxt(path, np.column_stack([self.time, self.data]), delimiter=",",
                   header=header, comments="", fmt="%.17g")
        return path


def assemble(master: str, scenario: Scenario, outputs: list[str], values: np.ndarray,
             wall_time: float, messages: list[str]) -> Result:
    """A Result of the outputs and the scenario's setpoints."""
    setpoints = scenario.setpoints()
    columns = [*setpoints, *outputs]
    data = np.column_stack([*setpoints.values(), values])
    return Result(master, scenario.times(), columns, data, wall_time, messages)


# ----------------------------------------------------------------------------- fmpy master


_LOG_SINK: list[list[str]] = [[]]  # the message list of the current fmpy run
_CALLBACKS = []  # the one fmi2CallbackFunctions of this process (kept alive, never freed)


def fmpy_callbacks():
    """FMI callbacks whose logger appends to ``_LOG_SINK[0]``. Created once per process:
    fmpy's logger proxy keeps the last registered logger in a C global, so a logger of a
    freed run would be called through a dangling pointer."""
    if not _CALLBACKS:
        import fmpy
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )
        from fmpy.logging import addLoggerProxy

        labels = ["ok", "warning", "discard", "error", "fatal", "pending"]

        def logger(component, instance, status, category, message):
            label = labels[status] if 0 <= status < len(labels) else str(status)
            _LOG_SINK[0].append(f"{instance.decode()} [{label}] {message.decode()}")

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        addLoggerProxy(byref(callbacks))
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]


class FmpyUnit:
    """An FMU2Slave instance of a Unit; its log messages go to ``messages``."""

    def __init__(self, unit: Unit, path: Path, unzip_dir: Path, messages: list[str]) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        description = read_model_description(str(path))
        self.unit = unit
        self.messages = messages
        self.fmu = FMU2Slave(guid=description.guid,
                             unzipDirectory=extract(str(path), unzipdir=str(unzip_dir)),
                             modelIdentifier=description.coSimulation.modelIdentifier,
                             instanceName=unit.instance)
        self.callbacks = fmpy_callbacks()
        self.instantiated = False

    def instantiate(self) -> None:
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.instantiated = True

    def set(self, ports_: Sequence[Port], values: Sequence[float | int]) -> None:
        reals = [(p.reference, float(v)) for p, v in zip(ports_, values, strict=True)
                 if not p.integer]
        ints = [(p.reference, int(v)) for p, v in zip(ports_, values, strict=True)
                if p.integer]
        if reals:
            self.fmu.setReal([r for r, _ in reals], [v for _, v in reals])
        if ints:
            self.fmu.setInteger([r for r, _ in ints], [v for _, v in ints])

    def free(self) -> None:
        """terminate (its failure after a refused step is logged only) and freeInstance."""
        if not self.instantiated:
            return
        try:
            self.fmu.terminate()
        except Exception as exc:  # freeing must go on
            self.messages.append(f"{self.unit.instance}: terminate failed: {exc}")
        self.fmu.freeInstance()
        self.instantiated = False


def run_fmpy(fmu_dir: Path, scenario: Scenario) -> Result:
    """The Jacobi fixed-step master over fmpy's FMU2Slave instances."""
    table = ports(fmu_dir)
    check_system(table)
    outputs = output_signals(table)
    column = {name: j for j, name in enumerate(outputs)}
    messages: list[str] = []
    _LOG_SINK[0] = messages
    n, times = scenario.steps, scenario.times().tolist()
    values = np.zeros((n + 1, len(outputs)))
    with tempfile.TemporaryDirectory(prefix="paper_machine_") as tmp:
        units = [FmpyUnit(u, p, Path(tmp) / u.instance, messages)
                 for u, p in zip(UNITS, fmu_paths(fmu_dir).values(), strict=True)]
        started = time.perf_counter()
        try:
            for u in units:
                u.instantiate()
                start = initial_values(u.unit)
                u.set([table[f"{u.unit.instance}.{name}"] for name in start], list(start.values()))
            for u in units:
                u.fmu.setupExperiment(startTime=0.0)
                u.fmu.enterInitializationMode()
            # per unit: (fmu, real output refs, their columns, integer refs, their columns)
            reads = []
            for u in units:
                mine = [table[s] for s in outputs if table[s].instance == u.unit.instance]
                reads.append((u.fmu,
                              [p.reference for p in mine if not p.integer],
                              [column[p.signal] for p in mine if not p.integer],
                              [p.reference for p in mine if p.integer],
                              [column[p.signal] for p in mine if p.integer]))
            # per target unit: (fmu, input refs, source columns); all connections are Real
            writes = []
            for u in units:
                conns = [(table[b], column[a]) for a, b in CONNECTIONS
                         if table[b].instance == u.unit.instance]
                if conns:
                    writes.append((u.fmu, [p.reference for p, _ in conns],
                                   [c for _, c in conns]))
            events = {k: [(units[[x.unit.instance for x in units].index(split(e.signal)[0])],
                           table[e.signal], e.value) for e in evs]
                      for k, evs in scenario.events().items()}

            def sample(row: np.ndarray) -> None:
                for fmu, real_refs, real_cols, int_refs, int_cols in reads:
                    if real_refs:
                        row[real_cols] = fmu.getReal(real_refs)
                    if int_refs:
                        row[int_cols] = fmu.getInteger(int_refs)

            def transfer(row: np.ndarray) -> None:
                for fmu, refs, cols in writes:
                    fmu.setReal(refs, row[cols].tolist())

            for _ in units:  # propagate initial values, as libcosim does (N iterations)
                sample(values[0])
                transfer(values[0])
            for u in units:
                u.fmu.exitInitializationMode()
            sample(values[0])
            transfer(values[0])
            fmus = [u.fmu for u in units]
            for k in range(n):
                for unit, port, value in events.get(k, ()):
                    unit.set([port], [value])
                t, step = times[k], times[k + 1] - times[k]  # libcosim's arithmetic
                for fmu in fmus:
                    try:
                        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                    except Exception as exc:
                        raise RuntimeError(f"doStep at t = {t:g} s failed: {exc}\n"
                                           + "\n".join(messages[-20:])) from exc
                sample(values[k + 1])
                transfer(values[k + 1])
            wall = time.perf_counter() - started
        finally:
            for u in units:
                u.free()
    return assemble("fmpy", scenario, outputs, values, wall, messages)


# ----------------------------------------------------------------------------- libcosim


def osp_structure(fmu_dir: Path, xml_dir: Path, scenario: Scenario,
                  source_dir: Path | None = None) -> str:
    """OspSystemStructure.xml of the system, with the parameters and the t = 0 setpoints as
    initial values. The FMUs are read from ``fmu_dir`` and referenced in ``source_dir``
    (default ``fmu_dir``) relative to ``xml_dir``, the folder of the file."""
    table = ports(fmu_dir)
    sources = fmu_paths(Path(source_dir or fmu_dir))
    check_system(table)
    ns = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
    root = ElementTree.Element("OspSystemStructure", {"xmlns": ns, "version": "0.1"})
    ElementTree.SubElement(root, "StartTime").text = "0.0"
    ElementTree.SubElement(root, "BaseStepSize").text = repr(scenario.step)
    ElementTree.SubElement(root, "Algorithm").text = "fixedStep"
    simulators = ElementTree.SubElement(root, "Simulators")
    for unit in UNITS:
        source = Path(os.path.relpath(sources[unit.instance].resolve(),
                                      Path(xml_dir).resolve())).as_posix()
        sim = ElementTree.SubElement(simulators, "Simulator", {
            "name": unit.instance, "source": source, "stepSize": repr(scenario.step)})
        values = initial_values(unit)
        if values:
            initial = ElementTree.SubElement(sim, "InitialValues")
            for name, value in values.items():
                node = ElementTree.SubElement(initial, "InitialValue", {"variable": name})
                if table[f"{unit.instance}.{name}"].integer:
                    ElementTree.SubElement(node, "Integer", {"value": str(int(value))})
                else:
                    ElementTree.SubElement(node, "Real", {"value": repr(float(value))})
    connections = ElementTree.SubElement(root, "Connections")
    for a, b in CONNECTIONS:
        conn = ElementTree.SubElement(connections, "VariableConnection")
        for signal in (a, b):
            instance, name = split(signal)
            ElementTree.SubElement(conn, "Variable", {"simulator": instance, "name": name})
    text = ElementTree.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="utf-8").decode()


def write_osp(path: Path, fmu_dir: Path, scenario: Scenario) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(osp_structure(fmu_dir, path.parent, scenario))
    return path


def _samples(observer, slave: int, reference: int, count: int, integer: bool) -> np.ndarray:
    """All ``count`` samples (from step 0) of a time-series observer. libcosimpy's own
    wrapper drops one sample per step number 0, i.e. the initial one."""
    from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32

    from libcosimpy._internal import libcosimc, wrap_function
    from libcosimpy.CosimObserver import CosimObserver

    kind = c_int if integer else c_double
    get = wrap_function(
        lib=libcosimc(),
        funcname=f"cosim_observer_slave_get_{'integer' if integer else 'real'}_samples",
        argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t, kind * count,
                  c_int64 * count, c_int64 * count],
        restype=c_int64)
    values, steps, times = (kind * count)(), (c_int64 * count)(), (c_int64 * count)()
    got = get(observer.ptr(), slave, reference, 0, count, values, steps, times)
    if got != count or list(steps[:3]) != list(range(min(3, count))):
        raise RuntimeError(f"libcosim returned {got} of {count} samples "
                           f"(steps {list(steps[:3])}...) for slave {slave}, ref {reference}")
    return np.array(values[:], dtype=float)


def run_libcosim(fmu_dir: Path, scenario: Scenario, work_dir: Path) -> Result:
    """The same system from an OspSystemStructure.xml in libcosim (fixed-step algorithm);
    the events through an override manipulator at the same steps."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    table = ports(fmu_dir)
    outputs = output_signals(table)
    xml = write_osp(Path(work_dir) / "OspSystemStructure.xml", fmu_dir, scenario)
    started = time.perf_counter()
    execution = CosimExecution.from_osp_config_file(str(xml))
    try:
        index = {u.instance: execution.slave_index_from_instance_name(u.instance)
                 for u in UNITS}
        observer = CosimObserver.create_time_series(buffer_size=scenario.steps + 1)
        execution.add_observer(observer)
        manipulator = CosimManipulator.create_override()
        execution.add_manipulator(manipulator)
        for s in outputs:
            p = table[s]
            kind = CosimVariableType.INTEGER if p.integer else CosimVariableType.REAL
            if not observer.start_time_series(index[p.instance], p.reference, kind):
                raise RuntimeError(f"cannot observe {s}")
        done = 0
        for k, events in sorted(scenario.events().items()):
            if not execution.step(k - done):
                raise RuntimeError(f"libcosim failed before step {k}: {execution.status()}")
            done = k
            for event in events:
                p = table[event.signal]
                if not manipulator.slave_real_values(index[p.instance], [p.reference],
                                                     [event.value]):
                    raise RuntimeError(f"cannot override {event.signal}")
        if not execution.step(scenario.steps - done):
            raise RuntimeError(f"libcosim failed: {execution.status()}")
        count = scenario.steps + 1
        values = np.column_stack([
            _samples(observer, index[table[s].instance], table[s].reference, count,
                     table[s].integer) for s in outputs])
        wall = time.perf_counter() - started
    finally:
        del execution  # destroys the execution: terminates and frees the instances
    return assemble("libcosim", scenario, outputs, values, wall, [])


# ----------------------------------------------------------------------------- plots

PLOT_UNITS = {  # display unit -> factor from SI
    "m/min": MIN_PER_S, "%": 100.0, "deg": 1 / DEG, "mg/m2": 1e6, "N/m": 1.0, "mm": 1e3,
    "um": 1e6, "MPa": 1e-6,
}


def plot(result: Result, path_setpoints: Path, path_outputs: Path) -> tuple[Path, Path]:
    """Setpoints and plant states, and the creping unit's outputs, over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    minutes = result.time[-1] > 600
    t = result.time / 60 if minutes else result.time
    xlabel = "time (min)" if minutes else "time (s)"
    event_times = [e.at * result.time[-1] / (60 if minutes else 1) for e in EVENTS]

    def panel(ax, signals, unit, title):
        factor = PLOT_UNITS[unit]
        for name, style in signals:
            ax.plot(t, result[name] * factor, style, label=name, lw=1.2)
        for x in event_times:
            ax.axvline(x, color="0.8", lw=0.8, zorder=0)
        ax.set_ylabel(unit)
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)

    def finish(fig, axes, xlabel, title, path):
        for ax in axes[-1]:
            ax.set_xlabel(xlabel)
        fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    panel(axes[0, 0], [("drive.yankee_speed_setpoint", "k--"),
                       ("drive.yankee_speed_reference", "C1-"), ("drive.yankee_speed", "C0-"),
                       ("drive.reel_speed", "C2-")], "m/min", "Yankee and reel speeds")
    panel(axes[0, 1], [("controller.creping_ratio_base", "k--"),
                       ("controller.creping_ratio_setpoint", "C1-"),
                       ("drive.creping_ratio", "C0-")], "%", "creping ratio")
    panel(axes[1, 0], [("spray.spray_rate", "C0-")], "mg/m2", "adhesive spray rate")
    panel(axes[1, 1], [("spray.adhesion_target", "k--"), ("spray.adhesion_energy", "C0-")],
          "N/m", "coating fracture energy G_IC")
    panel(axes[2, 0], [("creping.creping_angle", "C0-")], "deg", "blade (creping) angle")
    panel(axes[2, 1], [("controller.stretch_target", "k--"), ("creping.stretch", "C0-")],
          "%", "stretch and its target")
    finish(fig, axes, xlabel, f"paper machine grade change ({result.master} master): "
           "setpoints and plant", path_setpoints)

    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    panel(axes[0, 0], [("creping.creping_force", "C0-"), ("creping.creping_force_peak", "C1-")],
          "N/m", "creping force (mean, peak)")
    panel(axes[0, 1], [("controller.stretch_target", "k--"), ("creping.stretch", "C0-")],
          "%", "stretch")
    panel(axes[1, 0], [("creping.crepe_wavelength", "C0-")], "mm", "crepe wavelength")
    panel(axes[1, 1], [("creping.crepe_amplitude", "C0-")], "um", "crepe amplitude")
    panel(axes[2, 0], [("creping.initial_modulus", "C0-")], "MPa", "initial modulus")
    ax = axes[2, 1]
    ax.step(t, result["creping.model_status"], where="post", lw=1.2)
    ax.set_yticks([0, 1, 2, 3], ["computed", "interpolated", "clamped", "no crepe"])
    ax.set_title("model_status", fontsize=9)
    ax.grid(alpha=0.3)
    finish(fig, axes, xlabel, f"paper machine grade change ({result.master} master): "
           "CrepingUnit outputs", path_outputs)
    return Path(path_setpoints), Path(path_outputs)


# ----------------------------------------------------------------------------- entry points


def run(master: str, scenario: Scenario, out_dir: Path, fmu_dir: Path = DIST,
        plots: bool = True) -> Result:
    """Run one master and write its CSV (and plots) into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pin_crepe_model()
    if master == "fmpy":
        result = run_fmpy(fmu_dir, scenario)
    elif master == "libcosim":
        result = run_libcosim(fmu_dir, scenario, out_dir)
    else:
        raise ValueError(f"unknown master {master!r} (fmpy or libcosim)")
    result.write_csv(out_dir / f"paper_machine_{master}.csv")
    if plots:
        plot(result, out_dir / f"setpoints_{master}.png", out_dir / f"outputs_{master}.png")
    return result


def difference(a: Result, b: Result) -> dict[str, float]:
    """Largest absolute difference of every signal between two results."""
    if a.columns != b.columns or a.data.shape != b.data.shape:
        raise ValueError("the results have different signals or lengths")
    return {name: float(np.max(np.abs(a[name] - b[name]))) for name in a.columns}


def what_happened(result: Result) -> list[str]:
    """The grade change in figures (the "What happens" paragraph of the README): the stretch
    against its target at the start and after each event, the creping-ratio setpoint, the
    creping force and whether a crepe formed."""
    t, last = result.time, len(result.time) - 1
    error = result["creping.stretch"] - result["controller.stretch_target"]
    ratio = result["controller.creping_ratio_setpoint"]
    force, status = result["creping.creping_force"], result["creping.model_status"]
    inside = np.abs(error) < 0.002
    reached = (f"within 0.2% of the target after {t[np.argmax(inside)]:.1f} s" if inside.any()
               else "never within 0.2% of the target")
    lines = [f"stretch {100 * result['creping.stretch'][0]:.1f}% at the start, {reached}"]
    starts = [int(np.searchsorted(t, e.at * t[-1])) for e in EVENTS] + [last + 1]
    for event, k0, k1 in zip(EVENTS, starts[:-1], starts[1:], strict=True):
        phase = error[k0:k1]
        j = int(np.argmax(np.abs(phase)))
        outside = np.nonzero(np.abs(phase) >= 0.001)[0]
        if outside.size and outside[-1] == phase.size - 1:  # still outside at the phase's end
            back = ("not back within 0.1% by the end of the run" if k1 > last
                    else "not back within 0.1% before the next event")
        else:
            back = (f"back within 0.1% after "
                    f"{t[k0 + outside[-1] + 1] - t[k0] if outside.size else 0.0:.0f} s")
        lines.append(f"{event.label}: stretch off by {100 * phase[j]:+.1f}% at "
                     f"+{t[k0 + j] - t[k0]:.0f} s, {back}; creping ratio setpoint "
                     f"{100 * ratio[k0]:.1f}% -> {100 * ratio[k1 - 1]:.1f}%")
    lines.append(f"creping force {force[0]:.0f} -> {force[-1]:.0f} N/m; no crepe formed "
                 f"(model_status 3) in {100 * np.mean(status == 3):.0f}% of the run")
    return lines


def argument_problem(args: argparse.Namespace, scenario: Scenario) -> str | None:
    """What is wrong with the command line, before any FMU is loaded (None: nothing)."""
    for name in ("duration", "step"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            return f"--{name} {value:g}: must be a positive number of seconds"
    try:
        scenario.setpoints()  # a whole number of steps, with every event inside the run
    except ValueError as exc:
        return f"--duration {args.duration:g} --step {args.step:g}: {exc}"
    try:
        Path(args.output).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"--output {args.output}: cannot write there ({exc.strerror})"
    if Path(args.fmu_dir).exists() and not Path(args.fmu_dir).is_dir():
        return f"--fmu-dir {args.fmu_dir}: not a folder"
    return None


def fmu_problem(fmu_dir: Path) -> str | None:
    """What keeps the FMUs in ``fmu_dir`` from making the system (None: nothing)."""
    from fmpy import read_model_description

    paths = fmu_paths(fmu_dir)
    for unit in UNITS:
        path = paths[unit.instance]
        try:
            model = read_model_description(str(path)).modelName
        except Exception as exc:  # fmpy raises BadZipFile, KeyError, XML errors, ...
            return f"{path.name} is not a readable FMU ({type(exc).__name__}: {exc})"
        if model != unit.model:
            return f"{path.name} is the model {model!r}, not {unit.model}"
    try:
        check_system(ports(fmu_dir))
    except KeyError as exc:
        signal = str(exc.args[0])
        return f"{paths[split(signal)[0]].name} has no variable {split(signal)[1]!r}"
    except ValueError as exc:
        return f"the FMUs do not make the system: {exc}"
    return None


class Parser(argparse.ArgumentParser):
    """Errors in one line, as crepe_model.cli.Parser words them. This master does not
    import crepe_model: the FMUs it loads bring their own copy into the process."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("-o", "--output", default=str(ROOT / "runs" / "paper_machine"),
                        help="output folder (runs/paper_machine)")
    parser.add_argument("--duration", type=float, default=3600.0, help="simulated s (3600)")
    parser.add_argument("--step", type=float, default=0.1, help="communication step, s (0.1)")
    parser.add_argument("--master", choices=("fmpy", "libcosim", "both"), default="fmpy")
    parser.add_argument("--fmu-dir", default=str(DIST), help="where the FMUs are (dist/)")
    parser.add_argument("--rebuild", action="store_true", help="rebuild the FMUs first")
    parser.add_argument("--no-plots", action="store_true", help="write the CSV only")
    parser.add_argument("--write-osp", action="store_true",
                        help=f"write {OSP_FILE.relative_to(ROOT)} (FMUs in dist/) and exit")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    scenario = Scenario(args.duration, args.step)
    problem = argument_problem(args, scenario)
    if problem:
        parser.error(problem)  # one line on stderr, exit status 2
    try:
        fmu_dir = ensure_fmus(Path(args.fmu_dir), args.rebuild)
    except OSError as exc:
        parser.error(f"--fmu-dir {args.fmu_dir}: cannot build the FMUs there "
                     f"({exc.strerror or exc})")
    problem = fmu_problem(fmu_dir)
    if problem:
        parser.error(f"--fmu-dir {args.fmu_dir}: {problem}")
    if args.write_osp:
        print(write_osp(OSP_FILE, fmu_dir, scenario))
        return 0
    masters = ("fmpy", "libcosim") if args.master == "both" else (args.master,)
    results = []
    for master in masters:
        result = run(master, scenario, Path(args.output), fmu_dir, plots=not args.no_plots)
        results.append(result)
        warnings = sum("[warning]" in m for m in result.messages)
        print(f"{master}: {scenario.duration:g} s simulated in {scenario.steps} steps of "
              f"{scenario.step:g} s; simulation wall time {result.wall_time:.2f} s"
              + (f"; {warnings} warnings logged" if warnings else ""))
    print("\n".join(f"  {line}" for line in what_happened(results[0])))
    if len(results) == 2:
        diff = difference(*results)
        worst = max(diff, key=diff.get)
        where = worst if diff[worst] > 0 else f"all {len(diff)} signals identical"
        print(f"fmpy vs libcosim: largest difference {diff[worst]:.3g} ({where})")
    print(f"written to {args.output}; total wall time {time.perf_counter() - started:.1f} s "
          "(with loading, CSV and plots)")
    return 0


if __name__ == "__main__":
    status = main()
    # pythonfmu 0.6.9's binary reads freed memory in its finalizer (finalizePythonInterpreter)
    # when the process exits after Python has finalized (valgrind); now and then that
    # corrupts the heap and the process aborts after a successful run ("corrupted
    # double-linked list", exit 134). Everything is written and flushed here, so the script
    # ends without running the exit handlers.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
