"""Three hosts for an FMU: fmpy's low-level FMU2Slave API, fmpy's simulate_fmu, and Open
Simulation Platform's libcosim (libcosimpy). Each runs the same input schedule and returns
the outputs after every step. Run as a script (``python fmu_hosts.py HOST FMU``) it is the
host process of the exit-code test: a short run, instances freed, then a normal exit.
A host removes the folders it extracts the FMU to when it frees the instance (or, if a test
fails before that, when the instance is collected or the process exits normally)."""

import shutil
import sys
import tempfile
import weakref
from ctypes import byref

import numpy as np

OUTPUTS = ("creping_force", "creping_force_peak", "crepe_wavelength", "crepe_amplitude",
           "stretch", "initial_modulus")
STEP = 0.1


def schedule_inputs(schedule: list[dict], steps: int) -> list[dict]:
    """The inputs held over each step: the start values, changed by ``schedule[k]`` from step
    k on."""
    from crepe_model.unit import BY_NAME, INPUTS

    held, current = [], {name: BY_NAME[name].start for name in INPUTS}
    for k in range(steps):
        if k < len(schedule):
            current = {**current, **schedule[k]}
        held.append(dict(current))
    return held


def variables(path: str):
    from fmpy import read_model_description

    description = read_model_description(path)
    return description, {v.name: v for v in description.modelVariables}


def collecting_callbacks(messages: list, categories: list | None = None):
    """fmi2CallbackFunctions whose logger appends (status, text) to ``messages`` (and the
    category to ``categories``)."""
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    def logger(component, instance, status, category, message):
        messages.append((status, message.decode()))
        if categories is not None:
            categories.append(category.decode() if category else "")

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    return callbacks


class LowLevel:
    """One FMU2Slave instance, set up and initialised, with name-based access. Without
    ``unzipdir`` it extracts the FMU to a temporary folder of its own and removes it in
    :meth:`free` (at the latest when it is collected or the process exits normally); a
    given ``unzipdir`` belongs to the caller."""

    def __init__(self, path: str, name: str = "unit", start: dict | None = None,
                 messages: list | None = None, unzipdir: str | None = None,
                 start_time: float = 0.0):
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave

        self.description, self.vars = variables(path)
        self.messages = messages if messages is not None else []
        self.categories: list[str] = []  # of the messages, in order
        self.start_time = start_time
        if unzipdir is None:
            unzipdir = tempfile.mkdtemp(prefix="crepe_fmu_host_")
            self.remove_extraction = weakref.finalize(self, shutil.rmtree, unzipdir, True)
            extract(path, unzipdir=unzipdir)
        else:
            self.remove_extraction = None
        self.unzipdir = unzipdir
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.callbacks = collecting_callbacks(self.messages, self.categories)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.initialise(start or {})

    def initialise(self, start: dict) -> None:
        self.fmu.setupExperiment(startTime=self.start_time)
        self.fmu.enterInitializationMode()
        self.set(start)
        self.fmu.exitInitializationMode()

    def set(self, values: dict) -> None:
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            else:
                self.fmu.setReal([v.valueReference], [float(value)])

    def get(self) -> dict:
        values = dict(zip(OUTPUTS, self.fmu.getReal([self.vars[n].valueReference
                                                     for n in OUTPUTS]), strict=True))
        values["model_status"] = self.fmu.getInteger([self.vars["model_status"]
                                                      .valueReference])[0]
        return values

    def free(self) -> None:
        """Terminate and free the instance; remove the folder it extracted."""
        self.fmu.terminate()
        self.fmu.freeInstance()
        if self.remove_extraction is not None:
            self.remove_extraction()


def run_low_level(path: str, schedule: list[dict], steps: int, start: dict | None = None):
    host = LowLevel(path, start=start)
    rows = []
    for k, inputs in enumerate(schedule_inputs(schedule, steps)):
        host.set(inputs)
        host.fmu.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
        rows.append(host.get())
    host.free()
    return rows


def run_simulate(path: str, schedule: list[dict], steps: int, start: dict | None = None):
    from fmpy import simulate_fmu

    held = schedule_inputs(schedule, steps)
    names = sorted({n for row in held for n in row})
    # one row per communication point: the interpolated input equals the held value there
    signal = np.array([(k * STEP, *(row[n] for n in names)) for k, row in enumerate(held)],
                      dtype=[("time", float)] + [(n, float) for n in names])
    result = simulate_fmu(path, start_values=start or {}, input=signal, stop_time=steps * STEP,
                          step_size=STEP, output_interval=STEP,
                          output=[*OUTPUTS, "model_status"])
    return [{n: (int(r[n]) if n == "model_status" else float(r[n]))
             for n in (*OUTPUTS, "model_status")} for r in result[1:]]


def run_libcosim(path: str, schedule: list[dict], steps: int, start: dict | None = None):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    _, vars_ = variables(path)
    execution = CosimExecution.from_step_size(step_size=int(round(STEP * 1e9)))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="unit"))
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    for name, value in (start or {}).items():
        if vars_[name].type == "Integer":
            execution.integer_initial_value(index, vars_[name].valueReference, int(value))
        else:
            execution.real_initial_value(index, vars_[name].valueReference, float(value))
    rows = []
    real_refs = [vars_[n].valueReference for n in OUTPUTS]
    for inputs in schedule_inputs(schedule, steps):
        for name, value in inputs.items():
            override.slave_real_values(index, [vars_[name].valueReference], [float(value)])
        if not execution.step():
            raise RuntimeError("libcosim step failed")
        row = dict(zip(OUTPUTS, observer.last_real_values(index, real_refs), strict=True))
        row["model_status"] = observer.last_integer_values(
            index, [vars_["model_status"].valueReference])[0]
        rows.append(row)
    execution.stop()
    return rows


def run_ecos(path: str, schedule: list[dict], steps: int, start: dict | None = None):
    """ecospy (Vico's ecos), in-process."""
    from ecospy import EcosSimulation, EcosSimulationStructure

    structure = EcosSimulationStructure()
    structure.add_model("unit", str(path))
    if start:
        structure.add_parameter_set("start", {f"unit::{k}": v for k, v in start.items()})
    simulation = EcosSimulation(structure=structure, step_size=STEP)
    simulation.init(parameter_set="start" if start else None)
    rows = []
    for inputs in schedule_inputs(schedule, steps):
        for name, value in inputs.items():
            simulation.set_real(f"unit::{name}", float(value))
        simulation.step()
        row = {n: simulation.get_real(f"unit::{n}") for n in OUTPUTS}
        row["model_status"] = simulation.get_integer("unit::model_status")
        rows.append(row)
    simulation.terminate()
    simulation.free()
    return rows


HOSTS = {"low-level": run_low_level, "simulate": run_simulate, "libcosim": run_libcosim,
         "ecos": run_ecos}

SCHEDULE = [{"yankee_speed": 20.0}, {}, {"yankee_speed": 30.0, "creping_ratio": 0.3},
            {"creping_angle": 1.5}, {"adhesion_energy": 60.0, "basis_weight": 0.018}]

if __name__ == "__main__":
    rows = HOSTS[sys.argv[1]](sys.argv[2], SCHEDULE, 6)
    assert len(rows) == 6 and all(np.isfinite(rows[-1][n]) for n in OUTPUTS), rows
