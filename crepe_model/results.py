"""Store a run: H5MD-style HDF5 file, JSON summary, and the energy-balance check.

Layout of ``run.h5`` (SI units throughout)::

    /                       attrs creator, version
    /h5md                   attrs version = [1, 1]; subgroups author, creator (attr name)
    /particles/web/position/{step,time,value}   snapshots, value (S, N, 2)
    /particles/web/bonded/{step,time,value}     snapshots, value (S, N) uint8
    /particles/web/box      attrs dimension = 2, boundary = ["none", "none"]
    /observables/<name>/{step,time,value}       creping_force, creping_force_peak,
                                                delamination_length, energy_<column>
                                                (time and value with attr unit)
    /analysis               datasets profile_s, profile_z, wavenumber, spectrum (attr unit);
                            scalar attrs
    /scene                  attrs json (resolved scene), given_json (the scene as given), hash
    /final/{position,velocity,bonded}
    /tensile                [tensile_test]: datasets strain, stress, ... (attr unit); attrs
    /final/plastic/<name>   [web.plasticity]: the plastic state at the end of creping (per
                            link, per triple, per triple and sublayer), attr unit
    /blade                  attrs tip, direction, normal, edge_length
    /run                    attrs effects, time_step, steps, wall_time, ... (run metadata)
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import errno
import functools
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

import crepe_model

from .effects.plasticity import STATE_UNITS
from .energy import (
    DISSIPATED_TERMS,
    STORED_TERMS,
    WORK_TERMS,
    energy_balance,
    energy_balance_error,
    energy_balance_scale,
)
from .errors import CrepeError
from .integrator import steps_per
from .scene import ResolvedScene, resolved_dict, scene_hash
from .simulate import RunResult
from .system import PROPERTY_UNITS, particle_properties

__all__ = [
    "ANALYSIS_ARRAYS",
    "ANALYSIS_SCALARS",
    "DISSIPATED_TERMS",
    "RUN_FILE",
    "STORED_TERMS",
    "TRACE_OBSERVABLES",
    "WORK_TERMS",
    "RunData",
    "energy_balance",
    "energy_balance_error",
    "energy_balance_scale",
    "as_run_data",
    "load_run",
    "run_data",
    "save_run",
    "summary",
    "writable_directory",
    "write_atomically",
    "write_summary",
]

RUN_FILE = "run.h5"
"""File name of a run inside its output directory."""

TRACE_OBSERVABLES = ("creping_force", "creping_force_peak", "delamination_length")
"""Time series of :class:`RunResult` stored under ``/observables``."""

ANALYSIS_ARRAYS = ("profile_s", "profile_z", "wavenumber", "spectrum")
"""Array fields of a crepe analysis (stored as datasets)."""

ANALYSIS_SCALARS = (
    "wavelength",
    "amplitude",
    "creping_force_mean",
    "creping_force_max",
    "first_stage_force_max",
    "delamination_length_max",
    "first_contact_time",
)
"""Scalar fields of a crepe analysis (stored as attributes)."""

RUN_ATTRS = (
    "time_step",
    "stability_limit",
    "steps",
    "particles",
    "wall_time",
    "compile_time",
    "particle_steps_per_second",
    "max_blade_penetration",
    "max_yankee_penetration",
    "min_self_contact_gap",
    "neighbour_rebuilds",
    "time_step_restarts",
)



def _version() -> str:
    return str(getattr(crepe_model, "__version__", "0.1.0"))


@functools.cache
def code_hash() -> str:
    """Hash of every module of the package that runs here (a summary's ``code_hash``): two
    runs of one scene with the same code hash give the same results."""
    from .effects.compiled import source_tree_hash

    return source_tree_hash(every_module=True)


# --------------------------------------------------------------------------- data class


@dataclass
class RunData:
    """A run as read back from ``run.h5`` (or a fresh run, :func:`as_run_data`): plain numpy
    arrays and dicts (SI units). ``scene`` is the resolved scene; ``given_scene`` the scene as
    the user gave it (the raw tables after the overrides, before the defaults; None in a file
    written before run.h5 kept it, or for a run of a resolved scene), the one to re-run
    with other overrides: ``scene_from_dict(data.given_scene, overrides={...})``."""

    snapshot_time: np.ndarray  # (S,) s
    snapshot_position: np.ndarray  # (S, N, 2) m
    snapshot_bonded: np.ndarray  # (S, N) bool
    time: np.ndarray  # (T,) record times, s
    observables: dict[str, np.ndarray]  # creping_force, creping_force_peak, delamination_length
    energies: dict[str, np.ndarray]  # J, keyed by energy column name (no "energy_" prefix)
    analysis: dict[str, Any]  # arrays and floats of the crepe analysis (empty if none)
    scene: ResolvedScene  # resolved scene dict (overrides refused: use given_scene)
    final_position: np.ndarray  # (N, 2) m
    final_velocity: np.ndarray  # (N, 2) m/s
    final_bonded: np.ndarray  # (N,) bool
    blade: dict[str, Any]  # tip, direction, normal (arrays), edge_length (float)
    run: dict[str, Any] = field(default_factory=dict)  # run metadata, effects as list[str]
    tensile: dict[str, Any] = field(default_factory=dict)  # [tensile_test]: curve, shapes
    final_plastic: dict[str, np.ndarray] = field(default_factory=dict)  # [web.plasticity]
    properties: dict[str, np.ndarray] = field(default_factory=dict)  # particle_properties
    given_scene: dict[str, Any] | None = None  # the scene as given (overrides applied)
    summary: dict[str, Any] | None = None  # summary.json's dict, where the folder has one
    path: Path | None = None

    def __repr__(self) -> str:
        """What the run holds, in a line (the arrays are far too long to show)."""
        parts = [f"{self.final_position.shape[0]} particles",
                 f"{self.time.size} records to t = {self.time[-1] * 1e6:.4g} us" if self.time.size
                 else "no records", f"{self.snapshot_time.size} snapshots",
                 f"effects {', '.join(self.run.get('effects', [])) or 'none'}"]
        if self.tensile:
            parts.append("tensile test")
        where = f"{self.path}: " if self.path is not None else ""
        return f"RunData({where}{'; '.join(parts)})"


# --------------------------------------------------------------------------- helpers


def writable_directory(path: Path, given_as: str = "") -> Path:
    """Create ``path`` (and its parents) and check that files can be written in it, before
    anything is computed for it; a CrepeError naming the option it was ``given_as``, the
    directory and the reason if not."""
    path = Path(path)
    named = f"{given_as} {path}" if given_as else str(path)
    if path.exists() and not path.is_dir():
        raise CrepeError(f"{named}: is a file, not a directory for results; choose another")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as error:
        raise CrepeError(f"{named}: cannot write results here ({error.strerror or error}); "
                         "choose another directory") from None
    return path


def writable_file(path: Path, given_as: str = "") -> Path:
    """Check, before anything is computed, that the file ``path`` can be written (its folder
    made); a CrepeError naming the option it was ``given_as`` if not."""
    path = Path(path)
    if path.is_dir():
        named = f"{given_as} {path}" if given_as else str(path)
        raise CrepeError(f"{named}: is a directory; give a file name (in it, for instance)")
    writable_directory(path.parent, given_as)
    return path


UMASK = os.umask(0o022)
os.umask(UMASK)  # read once at import: the process's file-creation mask, unchanged


def unwritable(path: Path, error: OSError, needed: float | None = None) -> CrepeError:
    """The error for a file that could not be written: which file, why in a line (HDF5's
    reports run over several), and on a full disk how much it needed and how much is free."""
    text = str(error)
    if error.errno == errno.ENOSPC or "No space left on device" in text:
        free = shutil.disk_usage(path.parent).free
        size = f"it needs about {needed / 2**20:.3g} MiB, " if needed is not None else ""
        return CrepeError(f"{path}: cannot write it, the disk is full ({size}"
                          f"{free / 2**20:.3g} MiB are free in {path.parent}): free some space "
                          "or write the results elsewhere (crepe run -o DIR)")
    reason = error.strerror or (text.splitlines()[0] if text else type(error).__name__)
    return CrepeError(f"{path}: cannot write it ({reason})")


@contextlib.contextmanager
def atomic_path(path: Path, needed: float | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; move it onto ``path`` if the block succeeds.
    A write that fails (a full disk: ``needed`` bytes, where known) is a CrepeError naming
    ``path`` (:func:`unwritable`); the file there before is left as it was."""
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as error:
        raise unwritable(path, error, needed) from None
    os.close(fd)
    os.chmod(name, 0o666 & ~UMASK)  # as open() would make it (mkstemp makes it private)
    tmp = Path(name)
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as error:
        tmp.unlink(missing_ok=True)
        raise unwritable(path, error, needed) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _fields(obj: object) -> dict[str, Any]:
    """Fields of a dataclass, namespace or mapping as a dict (empty for None)."""
    if obj is None:
        return {}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return dict(obj)
    return dict(vars(obj))


def _steps(time: np.ndarray, time_step: float) -> np.ndarray:
    """Integer step index of each time."""
    return np.rint(np.asarray(time, dtype=float) / time_step).astype(np.int64)


def _write_series(group: h5py.Group, name: str, time: np.ndarray, value: np.ndarray,
                  time_step: float, unit: str) -> None:
    """H5MD time-dependent element: ``name/{step,time,value}``, time and value with their
    ``unit``."""
    element = group.create_group(name)
    element.create_dataset("step", data=_steps(time, time_step))
    element.create_dataset("time", data=np.asarray(time, dtype=float)).attrs["unit"] = "s"
    element.create_dataset("value", data=value).attrs["unit"] = unit


def _strings(items: list[str]) -> np.ndarray:
    return np.array([str(item) for item in items], dtype=h5py.string_dtype())


def _plain(value: Any) -> Any:
    """HDF5 attribute value -> plain Python (str, float, int, list, ndarray)."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "OSU":
            return [v.decode("utf-8") if isinstance(v, bytes) else str(v) for v in value]
        return value.copy()
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def _json_safe(value: Any) -> Any:
    """Recursively convert numpy types to Python and non-finite floats to None."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    return value


OBSERVABLE_UNITS = {"creping_force": "N m-1", "creping_force_peak": "N m-1",
                    "delamination_length": "m"}
"""Unit of each time series of ``/observables`` (the energy columns are in J)."""

ANALYSIS_UNITS = {"profile_s": "m", "profile_z": "m", "wavenumber": "m-1", "spectrum": "m"}
"""Unit of each dataset of ``/analysis``."""

TENSILE_UNITS = {"strain": "1", "stress": "Pa", "relaxed_position": "m",
                 "stretched_position": "m"}
"""Unit of each dataset of ``/tensile``."""


def _stored_fields(obj: object) -> dict[str, Any]:
    """An analysis's or tensile test's fields as run.h5 holds them: arrays as float arrays,
    strings as they are, other scalars as floats; None left out."""
    stored: dict[str, Any] = {}
    for name, value in _fields(obj).items():
        if value is None:
            continue
        if isinstance(value, str):
            stored[name] = value
        elif np.ndim(value) >= 1:
            stored[name] = np.asarray(value, dtype=float)
        else:
            stored[name] = float(value)
    return stored


def _run_metadata(result: RunResult) -> dict[str, Any]:
    """The ``/run`` attributes of a run, as :func:`load_run` reads them."""
    run: dict[str, Any] = {name: _plain(np.asarray(getattr(result, name))[()])
                           for name in RUN_ATTRS}
    if result.interlayer_broken_fraction is not None:  # [layers]: Sec. 3.7.3
        run["interlayer_broken_fraction"] = float(result.interlayer_broken_fraction)
        run["interlayer_broken_by_interface"] = np.asarray(
            result.interlayer_broken_by_interface, dtype=np.float64)
    return {"effects": [str(name) for name in result.effects], **run}


def run_data(result: RunResult, analysis: object | None,
             digest: Mapping[str, Any] | None = None) -> RunData:
    """A run's records in memory exactly as :func:`load_run` reads them back from the run.h5
    that :func:`save_run` writes (nothing is written); ``digest`` is its summary."""
    plastic = result.final_plastic or {}
    return RunData(
        snapshot_time=np.asarray(result.snapshot_time, dtype=float),
        snapshot_position=np.asarray(result.snapshot_position, dtype=float),
        snapshot_bonded=np.asarray(result.snapshot_bonded).astype(bool, copy=False),
        time=np.asarray(result.time, dtype=float),
        observables={name: np.asarray(getattr(result, name), dtype=float)
                     for name in TRACE_OBSERVABLES},
        energies={name: np.asarray(values, dtype=float)
                  for name, values in result.energies.items()},
        analysis=_stored_fields(analysis),
        scene=resolved_dict(result.scene),
        given_scene=copy.deepcopy(result.scene.given),
        final_position=np.asarray(result.final_position, dtype=float),
        final_velocity=np.asarray(result.final_velocity, dtype=float),
        final_bonded=np.asarray(result.final_bonded).astype(bool),
        blade={"tip": np.asarray(result.blade_tip, dtype=float),
               "direction": np.asarray(result.blade_direction, dtype=float),
               "normal": np.asarray(result.blade_normal, dtype=float),
               "edge_length": float(result.edge_length)},
        run=_run_metadata(result),
        tensile=_stored_fields(result.tensile),
        final_plastic={name: np.asarray(value, dtype=float) for name, value in plastic.items()},
        properties=particle_properties(result.scene),
        summary=dict(digest) if digest is not None else None,
    )


def as_run_data(run: Any) -> RunData:
    """What the plots take: a :class:`RunData` as it is, or the ``Run`` that
    :func:`crepe_model.run` returns (or its ``RunResult``), converted in memory
    (:func:`run_data`)."""
    if isinstance(run, RunData):
        return run
    if isinstance(run, RunResult):
        return run_data(run, None)
    result = getattr(run, "result", None)
    if isinstance(result, RunResult):
        return run_data(result, getattr(run, "analysis", None), getattr(run, "summary", None))
    raise CrepeError(f"run = {type(run).__name__}: expected a crepe_model.Run (what "
                     "crepe_model.run returns) or a RunData (crepe_model.load_run(DIR))")


# --------------------------------------------------------------------------- save / load


def _write_fields(group: h5py.Group, fields: Mapping[str, Any],
                  units: Mapping[str, str]) -> None:
    """Arrays as datasets (with their ``unit``), other values as attributes of ``group``."""
    for name, value in fields.items():
        if isinstance(value, np.ndarray):
            group.create_dataset(name, data=value).attrs["unit"] = units.get(name, "")
        else:
            group.attrs[name] = value


def save_run(result: RunResult, analysis: object | None, directory: Path) -> Path:
    """Write ``directory/run.h5`` atomically (temp file + ``os.replace``) and return its path.

    ``analysis`` is a ``CrepeAnalysis`` (or any object/mapping with its fields, or None):
    array fields become datasets of ``/analysis``, scalar fields its attributes.
    """
    return write_run_data(run_data(result, analysis), scene_hash(result.scene), directory)


ANIMATION = "crepe.gif"
RUN_FIGURES = ("snapshots.png", "traces.png", "spectrum.png", "energy.png", "tensile.png",
               "inhomogeneity.png", ANIMATION)
"""The files :func:`crepe_model.plots.plot_all` may draw in a run's folder (here, so that
saving a run, which removes those of the run it replaces, does not import matplotlib)."""


def run_data_bytes(data: RunData) -> float:
    """The bytes of a run's arrays, about the size of its run.h5 (stored uncompressed)."""
    arrays = [data.snapshot_time, data.snapshot_position, data.snapshot_bonded, data.time,
              data.final_position, data.final_velocity, data.final_bonded,
              *data.observables.values(), *data.energies.values(), *data.properties.values(),
              *data.final_plastic.values(),
              *(value for group in (data.analysis, data.tensile) for value in group.values()
                if isinstance(value, np.ndarray))]
    series = len(data.observables) + len(data.energies)  # each with its step and time
    return float(sum(np.asarray(array).nbytes for array in arrays)
                 + 16.0 * series * data.time.size + 16.0 * 2 * data.snapshot_time.size)


def write_run_data(data: RunData, digest: str, directory: Path) -> Path:
    """Write a run's :class:`RunData` (its scene's hash ``digest``) as ``directory/run.h5``.
    The figures ``crepe plot`` drew there of the run.h5 it replaces are removed: they are not
    of these records (``crepe run -o DIR`` again, with another scene, without --plots)."""
    path = Path(directory) / RUN_FILE
    dt = float(data.run["time_step"])
    with atomic_path(path, run_data_bytes(data)) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["creator"] = "crepe_model"
        f.attrs["version"] = _version()

        h5md = f.create_group("h5md")
        h5md.attrs["version"] = np.array([1, 1], dtype=np.int32)
        h5md.create_group("author").attrs["name"] = "crepe_model"
        creator = h5md.create_group("creator")
        creator.attrs["name"] = "crepe_model"
        creator.attrs["version"] = _version()

        web = f.create_group("particles").create_group("web")
        box = web.create_group("box")
        box.attrs["dimension"] = 2
        box.attrs["boundary"] = _strings(["none", "none"])
        _write_fields(web, data.properties, PROPERTY_UNITS)  # time-independent
        _write_series(web, "position", data.snapshot_time, data.snapshot_position, dt, "m")
        _write_series(web, "bonded", data.snapshot_time,
                      np.asarray(data.snapshot_bonded, dtype=bool).view(np.uint8), dt, "1")

        obs = f.create_group("observables")
        for name, values in data.observables.items():
            _write_series(obs, name, data.time, values, dt, OBSERVABLE_UNITS[name])
        for name, values in data.energies.items():
            _write_series(obs, f"energy_{name}", data.time, values, dt, "J")

        _write_fields(f.create_group("analysis"), data.analysis, ANALYSIS_UNITS)

        scene = f.create_group("scene")
        scene.attrs["json"] = json.dumps(data.scene)
        if data.given_scene is not None:
            scene.attrs["given_json"] = json.dumps(data.given_scene)
        scene.attrs["hash"] = digest
        final = f.create_group("final")
        final.create_dataset("position", data=data.final_position)
        final.create_dataset("velocity", data=data.final_velocity)
        final.create_dataset("bonded", data=data.final_bonded.astype(np.uint8))
        if data.final_plastic:
            _write_fields(final.create_group("plastic"), data.final_plastic, STATE_UNITS)

        blade = f.create_group("blade")
        for name, value in data.blade.items():
            blade.attrs[name] = value
        if data.tensile:
            _write_fields(f.create_group("tensile"), data.tensile, TENSILE_UNITS)

        run = f.create_group("run")
        run.attrs["effects"] = _strings(data.run["effects"])
        for name, value in data.run.items():
            if name != "effects":
                run.attrs[name] = value
    for name in RUN_FIGURES:
        (path.parent / name).unlink(missing_ok=True)
    return path


def _read_series(group: h5py.Group) -> tuple[np.ndarray, np.ndarray]:
    return group["time"][()], group["value"][()]


def load_run(path: Path) -> RunData:
    """Read a run written by :func:`save_run`; ``path`` is the file or its directory."""
    given = Path(path)
    path = given / RUN_FILE if given.is_dir() else given
    if not given.exists():
        raise CrepeError(f"{given}: no such run folder or file")
    if not path.is_file():
        raise CrepeError(f"{given}: no {RUN_FILE} here (make one with 'crepe run SCENE -o DIR')")
    try:
        with h5py.File(path, "r") as f:
            return _read_run(f, path)
    except (OSError, KeyError) as exc:  # not HDF5, truncated, or not written by save_run
        raise CrepeError(f"{path}: not a readable crepe_model run file ({exc}); write it "
                         "again with 'crepe run SCENE -o DIR'") from None


def _read_run(f: h5py.File, path: Path) -> RunData:
    """The contents of an open run file."""
    web = f["particles/web"]
    snapshot_time, snapshot_position = _read_series(web["position"])
    snapshot_bonded = web["bonded/value"][()].astype(bool)
    observables: dict[str, np.ndarray] = {}
    energies: dict[str, np.ndarray] = {}
    time = np.zeros(0)
    for name, element in f["observables"].items():
        t, value = _read_series(element)
        if name.startswith("energy_"):
            energies[name.removeprefix("energy_")] = value
        else:
            observables[name] = value
        if t.size > time.size:
            time = t
    analysis: dict[str, Any] = {k: _plain(v) for k, v in f["analysis"].attrs.items()}
    for name, dataset in f["analysis"].items():
        analysis[name] = dataset[()]
    scene = ResolvedScene(json.loads(_plain(f["scene"].attrs["json"])))
    given = f["scene"].attrs.get("given_json")
    blade = {k: _plain(v) for k, v in f["blade"].attrs.items()}
    run = {k: _plain(v) for k, v in f["run"].attrs.items()}
    run["effects"] = list(run.get("effects", []))
    tensile: dict[str, Any] = {}
    if "tensile" in f:
        tensile = {k: _plain(v) for k, v in f["tensile"].attrs.items()}
        tensile.update({name: ds[()] for name, ds in f["tensile"].items()})
    properties = {name: item[()] for name, item in web.items() if isinstance(item, h5py.Dataset)}
    plastic = f.get("final/plastic")
    final_plastic = {name: ds[()] for name, ds in plastic.items()} if plastic else {}
    return RunData(
        snapshot_time=snapshot_time,
        snapshot_position=snapshot_position,
        snapshot_bonded=snapshot_bonded,
        time=time,
        observables=observables,
        energies=energies,
        analysis=analysis,
        scene=scene,
        final_position=f["final/position"][()],
        final_velocity=f["final/velocity"][()],
        final_bonded=f["final/bonded"][()].astype(bool),
        blade=blade,
        run=run,
        tensile=tensile,
        final_plastic=final_plastic,
        properties=properties,
        given_scene=json.loads(_plain(given)) if given is not None else None,
        summary=_read_summary(path.parent / "summary.json"),
        path=path,
    )


def _read_summary(path: Path) -> dict[str, Any] | None:
    """A run folder's summary.json, None where there is none or it is not a JSON object."""
    try:
        digest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return digest if isinstance(digest, dict) else None


# --------------------------------------------------------------------------- summary


def simulated_time(result: RunResult) -> float:
    """The time the creping stage reached (s): its duration, or less where the whole web
    had debonded first (or the run was stopped)."""
    return float(result.steps * result.time_step)


EXPLOSION_FRACTION = 0.25
"""Share of failed inter-layer bonds from which the thesis calls the regime explosive-bulk."""


def summary(result: RunResult, analysis: object | None) -> dict[str, Any]:
    """Key numbers of a run as a JSON-ready dict (SI units; NaN becomes None)."""
    fields = _fields(analysis)
    scene = result.scene
    values: dict[str, Any] = {
        name: fields.get(name, math.nan) for name in ANALYSIS_SCALARS
    }
    values.update(
        effects=list(result.effects),
        particles=int(result.particles),
        steps=int(result.steps),
        duration=float(scene.numerics.duration),
        simulated_time=simulated_time(result),
        time_step=float(result.time_step),
        stability_limit=float(result.stability_limit),
        wall_time=float(result.wall_time),
        compile_time=float(result.compile_time),
        particle_steps_per_second=float(result.particle_steps_per_second),
        energy_balance_error=energy_balance_error(result.energies),
        max_blade_penetration=float(result.max_blade_penetration),
        max_yankee_penetration=float(result.max_yankee_penetration),
        min_self_contact_gap=float(result.min_self_contact_gap),
        neighbour_rebuilds=int(result.neighbour_rebuilds),
        time_step_restarts=int(result.time_step_restarts),
        scene_hash=scene_hash(scene),
        version=_version(),
        code_hash=code_hash(),
    )
    if result.interlayer_broken_fraction is not None:
        # Sec. 3.7.3: sheet explosion once a quarter of the inter-layer bonds have failed
        values.update(
            interlayer_broken_fraction=float(result.interlayer_broken_fraction),
            interlayer_broken_by_interface=list(result.interlayer_broken_by_interface),
            explosive_bulk=bool(result.interlayer_broken_fraction >= EXPLOSION_FRACTION),
        )
    wavelength = values.get("wavelength", math.nan)
    values["amplitude_to_wavelength"] = (
        values.get("amplitude", math.nan) / wavelength if wavelength else math.nan)
    # crepes per metre (SI); the headline adds per cm and per inch
    values["crepe_frequency"] = 1.0 / wavelength if wavelength and wavelength > 0 else math.nan
    values["crepe_periods"] = crepe_periods(fields.get("profile_s"), wavelength)
    values["crepe_formed"] = crepe_formed(values.get("amplitude", math.nan),
                                          float(scene.web.thickness))
    values["fold_height"] = profile_fold_height(fields)
    values["folds_without_period"] = folds_without_period(
        wavelength, values["fold_height"], float(scene.web.thickness))
    if result.tensile is not None:
        stop_stress = float(result.tensile.stop_stress)
        values.update(
            stretch=float(result.tensile.stretch),
            initial_modulus=float(result.tensile.initial_modulus),
            inflection_strain=float(result.tensile.inflection_strain),
            relaxation_residual_kinetic=float(result.tensile.residual_kinetic_fraction),
            relaxation_time=float(result.tensile.relaxation_time),
            relaxation_wall_time=float(result.tensile.relaxation_wall_time),
            tensile_wall_time=float(result.tensile.wall_time),
            pulling_speed=float(result.tensile.pulling_speed),
            rate_extrapolated=bool(result.tensile.rate_extrapolated),
            quasi_static_change=float(result.tensile.quasi_static_change),
            tensile_start_stress=float(result.tensile.start_stress),
            zero_load_strain=float(result.tensile.zero_load_strain),
            tensile_stop_stress=stop_stress,
            tensile_stop_tension=stop_stress * float(scene.web.thickness),
        )
    return _json_safe(values)


SURE_PERIODS = 2.0
"""Periods of its wavelength a final profile should hold for the wavelength to be sure (the
FFT peak is searched down to 1.5)."""


def crepe_periods(profile_s: np.ndarray | None, wavelength: float) -> float:
    """How many periods of ``wavelength`` the final crepe profile holds (nan if none)."""
    if profile_s is None or len(profile_s) < 2 or not wavelength or math.isnan(wavelength):
        return math.nan
    return float(profile_s[-1] - profile_s[0]) / wavelength


def profile_fold_height(analysis: Mapping[str, Any]) -> float:
    """:func:`~crepe_model.analysis.fold_height` of an analysis's final profile (nan if none)."""
    from .analysis import fold_height

    s, z = analysis.get("profile_s"), analysis.get("profile_z")
    if s is None or z is None:
        return math.nan
    return fold_height(np.asarray(s, dtype=float), np.asarray(z, dtype=float))


def folds_without_period(wavelength: float | None, height: float, thickness: float) -> bool:
    """Whether the profile has no crepe wavelength although its folds are tall enough for a
    crepe (:func:`crepe_formed`'s criterion): they are further apart than the search window
    of 1.5 periods in the profile allows, not absent."""
    no_wavelength = wavelength is None or not math.isfinite(wavelength)
    return bool(no_wavelength and crepe_formed(height, thickness))


FOLDS_WITHOUT_PERIOD = ("the folds are tall (fold_height), but further apart than a period "
                        "the final profile can tell (the wavelength is searched down to 1.5 "
                        "periods in it): a longer web or run would show their wavelength")
"""Why a profile with tall folds has no wavelength (summary, notes, spectrum.png)."""


def crepe_formed(amplitude: float, thickness: float) -> bool:
    """Whether the profile holds a crepe: an amplitude of at least NO_CREPE_AMPLITUDE of the
    web's thickness (the CrepingUnit's criterion); a smaller one is noise on a flat sheet."""
    from .unit import NO_CREPE_AMPLITUDE

    return bool(math.isfinite(amplitude) and amplitude >= NO_CREPE_AMPLITUDE * thickness)


SUMMARY_UNITS = {  # the headline numbers of a run: summary key -> (display unit, per SI unit)
    "simulated_time": ("us", 1e6),
    "creping_force_mean": ("N/m", 1.0),
    "creping_force_max": ("N/m", 1.0),
    "wavelength": ("mm", 1e3),
    "amplitude": ("mm", 1e3),
    "crepe_frequency": ("crepes/m", 1.0),
    "fold_height": ("mm", 1e3),
    "delamination_length_max": ("mm", 1e3),
    "energy_balance_error": ("% of the work done + the initial stored energy", 1e2),
    "particle_steps_per_second": ("particle-steps/s", 1.0),
    "stretch": ("%", 1e2),
    "initial_modulus": ("MPa", 1e-6),
    "amplitude_to_wavelength": ("", 1.0),
    "interlayer_broken_fraction": ("% of the bonds", 1e2),
    "explosive_bulk": ("", 1.0),
}


CREPE_SHAPE = ("wavelength", "amplitude", "amplitude_to_wavelength",
               "crepe_frequency")  # None: no crepe formed
NO_WAVELENGTH = "none (no crepe wavelength in the final profile)"
"""How the summary shows a crepe shape it has none of: no crepe formed, or the spectrum still
rises at the longest wave the profile can tell (1.5 periods)."""


def headline(digest: Mapping[str, Any]) -> list[str]:
    """The headline numbers of a summary, one line each, in display units (``crepe run``
    prints them; the summary keeps SI)."""
    lines = []
    for key, (unit, scale) in SUMMARY_UNITS.items():
        if key not in digest:
            continue
        value = digest[key]
        if value is None:
            shown = NO_WAVELENGTH if key in CREPE_SHAPE else "none"
        elif isinstance(value, float):
            shown = f"{value * scale:.4g} {unit}".rstrip()
        else:
            shown = str(value).lower()
        lines.append(f"  {key:28s} {shown}{headline_detail(key, digest)}")
    if digest.get("folds_without_period"):
        lines.append(f"  note: no wavelength, yet no flat sheet: {FOLDS_WITHOUT_PERIOD}")
    if digest.get("wavelength") is not None and digest.get("crepe_formed") is False:
        lines.append("  note: the amplitude is below a quarter of the web's thickness: that "
                     "is noise on a flat sheet, not a crepe (crepe_formed false)")
    lines += ended_early_note(digest)
    periods = digest.get("crepe_periods")
    if periods is not None and periods < SURE_PERIODS:
        lines.append(f"  note: the final profile holds {periods:.2g} periods of this wavelength; "
                     "a longer web or run makes it surer")
    return lines


INCH = 0.0254
"""m per inch."""


def headline_detail(key: str, digest: Mapping[str, Any]) -> str:
    """What a headline number needs said beside it: the load the stretch is read at, the
    crepe frequency in the mill's units."""
    value = digest.get(key)
    if key == "stretch" and value is not None and digest.get("tensile_stop_stress") is not None:
        return (f" at the stop load {digest['tensile_stop_stress'] * 1e-6:.4g} MPa "
                f"({digest['tensile_stop_tension']:.4g} N/m)")
    if key == "crepe_frequency" and value is not None:
        return f" ({value * 1e-2:.4g} per cm, {value * INCH:.4g} per inch)"
    return ""


def ended_early_note(digest: Mapping[str, Any]) -> list[str]:
    """A note when a finished run's creping stage ended a step or more before its duration
    (rounded to whole time steps): the whole web had debonded (a failed or stopped run says
    why it ended itself)."""
    reached, duration = digest.get("simulated_time"), digest.get("duration")
    if reached is None or duration is None or "error" in digest or "interrupted" in digest:
        return []
    # a full run takes steps_per(duration, time_step) steps: up to half a step off duration
    step = digest.get("time_step")
    full = duration if step is None else steps_per(duration, step) * step
    if reached >= full * (1.0 - 1e-9):
        return []
    return [f"  note: creping ended at {reached * 1e6:.4g} us of the {duration * 1e6:.4g} us "
            "duration: the whole web had debonded (simulated_time)"]


def write_atomically(path: Path, text: str) -> None:
    """Write a text file so that it either exists whole or not at all."""
    with atomic_path(Path(path)) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_summary(summary: Mapping[str, Any], path: Path) -> Path:
    """Write ``summary`` as JSON (NaN/inf as null) atomically; return the path."""
    path = Path(path)
    write_atomically(path, json.dumps(_json_safe(summary), indent=2, allow_nan=False) + "\n")
    return path

