"""``crepe unit bench --fmu dist/CrepingUnit.fmu``: what the CrepingUnit FMU costs, measured
through fmpy's FMU2Slave API: table-mode cycles per second (set inputs, doStep, get
outputs), the cost of a new setpoint at the fast fidelity, the warm start-up overhead
(instantiate and first live evaluation, beyond the evaluation itself) and the cold compile
time of the numba kernels (an empty cache folder). "The evaluation itself" is the same
evaluation by a second instance of the same extraction, so in the worker the first one
started and warmed: the overhead is what the first one paid beyond it."""

import json
import math
import os
import subprocess
import sys
import tempfile
import time

INPUT_NAMES = ("yankee_speed", "creping_ratio", "creping_angle", "adhesion_energy",
               "basis_weight")
OUTPUT_NAMES = ("creping_force", "creping_force_peak", "crepe_wavelength", "crepe_amplitude",
                "stretch", "initial_modulus")


def check_fmu(path: str) -> None:
    """Refuse a file that is not a co-simulation FMU with the CrepingUnit's variables."""
    from fmpy import read_model_description

    from .errors import CrepeError

    try:
        description = read_model_description(path)
    except Exception as exc:  # fmpy raises bare Exceptions, zipfile and lxml their own
        raise CrepeError(f"--fmu {path}: not a readable FMU ({exc})") from None
    names = {v.name for v in description.modelVariables}
    missing = [name for name in INPUT_NAMES + OUTPUT_NAMES if name not in names]
    if description.coSimulation is None or missing:
        what = f"it has no variable {missing[0]}" if missing else "it has no co-simulation"
        raise CrepeError(f"--fmu {path}: not a CrepingUnit FMU ({what}); build it with "
                         "python build_fmu.py")


class Instance:
    """An initialised FMU2Slave with references by name."""

    def __init__(self, path: str, unzipdir: str, name: str, start: dict):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        description = read_model_description(path)
        self.refs = {v.name: v.valueReference for v in description.modelVariables}
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipdir,
                             modelIdentifier=description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for key, value in start.items():
            self.fmu.setInteger([self.refs[key]], [int(value)])
        self.fmu.exitInitializationMode()

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def table_cycles(path: str, unzipdir: str, cycles: int = 20000) -> float:
    """set + doStep + get cycles per second in table mode, inputs changing every cycle."""
    unit = Instance(path, unzipdir, "table", {"fidelity": 0})
    inputs = [unit.refs[n] for n in INPUT_NAMES]
    outputs = [unit.refs[n] for n in OUTPUT_NAMES]
    status = [unit.refs["model_status"]]
    started = time.perf_counter()
    for k in range(cycles):
        phase = math.sin(0.001 * k)
        unit.fmu.setReal(inputs, [25.0 + 10.0 * phase, 0.25 + 0.05 * phase,
                                  1.45 + 0.1 * phase, 60.0 + 30.0 * phase, 0.02])
        unit.fmu.doStep(k * 0.1, 0.1)
        unit.fmu.getReal(outputs)
        unit.fmu.getInteger(status)
    rate = cycles / (time.perf_counter() - started)
    unit.free()
    return rate


def fast_setpoints(path: str, unzipdir: str, count: int = 3) -> list[float]:
    """Wall time of doSteps at ``count`` new setpoints, fidelity 1 (after a warm-up)."""
    unit = Instance(path, unzipdir, "fast", {"fidelity": 1})
    speed = unit.refs["yankee_speed"]
    times = []
    for k in range(count):
        unit.fmu.setReal([speed], [22.0 + 3.0 * k])
        started = time.perf_counter()
        unit.fmu.doStep(0.1 * k, 0.1)
        times.append(time.perf_counter() - started)
    unit.free()
    return times


STARTUP = """
import json, sys, time
from fmpy import extract
t0 = time.perf_counter()
from crepe_model.unit_bench import Instance
folder = extract(sys.argv[1], unzipdir=sys.argv[2])
first = Instance(sys.argv[1], folder, "first", {"fidelity": 1})
t1 = time.perf_counter()
second = Instance(sys.argv[1], folder, "second", {"fidelity": 1})  # the same, warm worker
t2 = time.perf_counter()
workers = len(sys.modules["crepe_model.unit_worker"].WORKER.processes)
first.free(); second.free()
print(json.dumps({"first": t1 - t0, "evaluation": t2 - t1, "workers": workers}))
"""


def startup(path: str, cache_dir: str | None = None) -> dict:
    """A fresh host process: instantiate + first live evaluation, then the same evaluation
    by a second instance of the same extraction (its own result cache, so it evaluates
    again, in the worker process the first one started: the evaluation itself); ``workers``
    is how many worker processes the host started (1). The host extracts the FMU to a
    folder removed here, however it ends (an abort at exit cannot remove its own)."""
    env = dict(os.environ)
    if cache_dir:
        env["CREPE_MODEL_CACHE_DIR"] = cache_dir
    with tempfile.TemporaryDirectory(prefix="crepe_unit_bench_") as unzipdir:
        out = subprocess.run([sys.executable, "-c", STARTUP, path, unzipdir],
                             capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench(path: str) -> dict:
    """Every measurement of the module docstring; the FMU is extracted to a temporary folder
    that is removed at the end, also when a measurement fails."""
    from fmpy import extract

    warm = startup(path)  # also warms the default cache
    warm = startup(path)
    with tempfile.TemporaryDirectory() as empty:
        cold = startup(path, empty)
    with tempfile.TemporaryDirectory(prefix="crepe_unit_bench_") as unzipdir:
        extract(path, unzipdir=unzipdir)
        cycles = table_cycles(path, unzipdir)
        setpoints = fast_setpoints(path, unzipdir)
    return {
        "table_cycles_per_second": cycles,
        "fast_new_setpoint_seconds": setpoints,
        "warm_first_evaluation_seconds": warm["first"],
        "evaluation_seconds": warm["evaluation"],
        "warm_overhead_seconds": warm["first"] - warm["evaluation"],
        "cold_first_evaluation_seconds": cold["first"],
        "cold_compile_seconds": cold["first"] - cold["evaluation"],
    }
