"""Shared scenes for the tests."""

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from crepe_model.scene import scene_from_dict


def crepe(*args, **kwargs) -> subprocess.CompletedProcess:
    """Run the ``crepe`` command line (arguments may be paths) to its end."""
    return subprocess.run([sys.executable, "-m", "crepe_model.cli", *map(str, args)],
                          capture_output=True, text=True, **kwargs)


def default_sigint() -> None:
    """In a child: Ctrl-C as a terminal delivers it, even where this process ignores it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_crepe(*args, **kwargs) -> subprocess.Popen:
    """Start the ``crepe`` command line, with pipes and the default Ctrl-C."""
    return subprocess.Popen([sys.executable, "-m", "crepe_model.cli", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint, **kwargs)


def window_table(data: dict, keep: int = 2) -> dict:
    """A response table over an operating window, cut from a full table's data: the nodes
    whose index on every axis is below ``keep`` (the same computed values, a smaller box)."""
    names = list(data["axes"])
    sizes = [len(data["axes"][name]) for name in names]
    kept = [int(sum(i * math.prod(sizes[k + 1:]) for k, i in enumerate(index)))
            for index in itertools.product(range(keep), repeat=len(names))]
    return {**data,
            "axes": {name: axis[:keep] for name, axis in data["axes"].items()},
            "outputs": {name: [values[i] for i in kept]
                        for name, values in data["outputs"].items()},
            "formed": [data["formed"][i] for i in kept], "failures": {}}


def constant_fast_table(path: Path, value: float = 1.0) -> None:
    """A fast-fidelity window table (the packaged grid cut to its lower two nodes) whose every
    output is ``value`` and where a crepe forms everywhere."""
    from crepe_model import unit
    from crepe_model.response_table import table_path

    data = window_table(json.loads(table_path().read_text()))
    data.update(fidelity=unit.FAST, fidelity_name="fast")
    data["outputs"] = {name: [value] * len(data["formed"]) for name in data["outputs"]}
    data["formed"] = [1.0] * len(data["formed"])
    path.write_text(json.dumps(data))


@pytest.fixture
def dask_cluster(tmp_path):
    """A real ``dask scheduler`` and one ``dask worker`` on 127.0.0.1; yields the address."""
    bin_dir = Path(sys.executable).parent
    scheduler_file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen(
        [str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
         "--no-dashboard", "--scheduler-file", str(scheduler_file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline and not scheduler_file.exists():
        time.sleep(0.1)
    address = json.loads(scheduler_file.read_text())["address"]
    worker = subprocess.Popen(
        [str(bin_dir / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1",
         "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True, cwd=tmp_path)
    try:
        yield address
    finally:
        for proc in (worker, scheduler):
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)


def interrupt_at_chunk(chunk: int):
    """A progress callback that acts as Ctrl-C once ``chunk`` chunks have run, and the list of
    the steps done it was called with."""
    calls = []

    def progress(done: int, total: int) -> None:
        calls.append(done)
        if len(calls) == chunk:
            raise KeyboardInterrupt

    return progress, calls


def kernel_interrupt_at_chunk(count: int):
    """A stand-in for ``api.progress_bar`` whose bar raises KeyboardInterrupt at its
    ``count``-th update (what Ctrl-C, or Jupyter's stop button, does between chunks)."""
    from contextlib import contextmanager

    @contextmanager
    def bar(scene, label):
        yield interrupt_at_chunk(count)[0]

    return bar

def creping_dict(**numerics) -> dict:
    """A small Fig. 2.10-like scene: 101 particles over 2 mm, 20 us."""
    return {
        "web": {"thickness": "50 um", "density": 300, "youngs_modulus": "100 MPa",
                "viscosity": 20, "length": "2 mm"},
        "adhesive": {"mode_I_energy": "100 N/m", "mode_II_energy": "100 N/m"},
        "blade": {"angle": "80 deg"},
        "process": {"yankee_speed": "20 m/s", "creping_ratio": 0.4},
        "self_contact": {},
        "numerics": {"particles": 101, "duration": "20 us", "record_interval": "0.1 us",
                     "snapshot_interval": "1 us", **numerics},
    }


SMALL_SCENE_TOML = """
[web]
thickness = "50 um"
density = 300
youngs_modulus = "100 MPa"
length = "1 mm"
[adhesive]
mode_I_energy = 100
mode_II_energy = 100
[blade]
angle = "85 deg"
[process]
yankee_speed = "{yankee_speed}"
{process_extra}
[numerics]
particles = 51
duration = "{duration}"
{numerics_extra}
"""


def small_scene_toml(process_extra: str = "", duration: str = "5 us",
                     numerics_extra: str = "", yankee_speed: str = "20 m/s") -> str:
    """A 51-particle scene file (1 mm web) for the command-line and sweep tests. A run ends
    when the whole web has debonded, about when it has passed the blade (50 us at 20 m/s): a
    test that needs a longer run gives a slower Yankee."""
    return SMALL_SCENE_TOML.format(process_extra=process_extra, duration=duration,
                                   numerics_extra=numerics_extra, yankee_speed=yankee_speed)


@pytest.fixture
def small_scene():
    return scene_from_dict(creping_dict())


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """End the test process without running the native libraries' exit finalizers once FMUs
    were loaded in it. pythonfmu 0.6.9's binary can corrupt the heap at process exit when
    FMUs were loaded by more than one importer in one process (fmpy then libcosim: 4 aborts
    in 10 runs of the paper-machine master), which this process does by design. The exit
    behaviour of real hosts is tested in fresh processes (tests/test_fmu.py, 20 exits per
    host); this guard only keeps the runner's exit status the tests' verdict."""
    import os
    import sys

    if "pythonfmu" in sys.modules or "fmpy.fmi2" in sys.modules:
        status = getattr(config, "crepe_exit_status", 0)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)


def pytest_sessionfinish(session, exitstatus):
    session.config.crepe_exit_status = int(exitstatus)


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(item) for item in value) + "]"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return repr(value)


def unstable_plastic_dict() -> dict:
    """A soft plastic web (creping_dict's, 20 us) at 0.95 x the stability limit of its rest
    geometry: it goes unstable once yielded links have shortened (test_plasticity)."""
    from crepe_model.scene import scene_from_dict
    from crepe_model.system import build_creping_system
    from crepe_model.timestep import stability_limit

    data = creping_dict(duration="20 us")
    data["web"]["plasticity"] = {"plastic_modulus": "20 MPa", "yield_stress": "5 MPa"}
    limit = stability_limit(build_creping_system(scene_from_dict(data))).limit
    data["numerics"]["time_step"] = 0.95 * limit
    return data


def to_toml(data: dict) -> str:
    """Minimal TOML writer for tables of scalars (one level of sub-tables)."""
    lines: list[str] = []
    for name, table in data.items():
        if not isinstance(table, dict):
            lines.insert(0, f"{name} = {_toml_value(table)}")
            continue
        lines.append(f"[{name}]")
        subtables = {}
        for key, value in table.items():
            if isinstance(value, dict):
                subtables[key] = value
            else:
                lines.append(f"{key} = {_toml_value(value)}")
        for key, sub in subtables.items():
            lines.append(f"[{name}.{key}]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in sub.items())
    return "\n".join(lines) + "\n"
