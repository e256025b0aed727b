"""What a scene will run and what it will cost, before it runs (``crepe check``): the resolved
scene with every default filled in and its units, the effects the step is assembled from, the
time step and what sets its stability limit (Sec. 2.3.3), the memory of the system and of the
records, the size of the run.h5 a run writes against the free disk space, and the creping
stage's wall time extrapolated from a short calibration run."""

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

from .effects.plasticity import state_arrays
from .errors import SceneError, SimulationError, UserInterruptError, retold
from .integrator import RECORDED_SERIES, recorder_sizes, steps_per
from .memory import (
    available_memory,
    check_records_fit,
    check_system_fits,
    record_bytes,
    system_bytes,
)
from .scene import INTEGER, SCHEMA, Scene, hashed_value, resolved_dict
from .simulate import AUTO_RESTARTS, restarts_after, run_system
from .system import ParticleSystem, build_creping_system, particle_properties
from .timestep import StepLimit, automatic_step, choose_time_step, stability_limit
from .units import DIMENSIONLESS, format_si

MEMORY, STEP = "its memory", "its time step"
"""What a run is refused for (SceneCheck.refused_for): records that do not fit, or a given
time step above the stability limit."""

CALIBRATION_STEPS = 10_000
"""Steps of the calibration run that measures the cost of a particle-step."""

RUN_FILE_OVERHEAD = 80 * 2**10
"""Bytes of a run.h5 beside its arrays: HDF5's groups, dataset headers and attributes, and the
scene's JSON (71 KiB measured on a 401-particle plastic web, 92 datasets)."""


@dataclass
class SceneCheck:
    """The figures ``crepe check`` prints."""

    effects: list[str]
    particles: int  # all layers
    spacing: float  # m, a0
    time_step: float  # s, the step the run will take
    time_step_given: bool
    automatic_step: float  # s, what time_step = "auto" would take
    automatic_reason: str  # what sets it
    limit: StepLimit
    steps: int
    system_bytes: float
    record_bytes: float
    available_bytes: float
    calibration_steps: int
    particle_step_cost: float  # s, measured on the calibration run (NaN if it failed)
    compile_time: float  # s, of the calibration run (0 with a warm cache)
    run_file_bytes: float  # about the size of the run.h5 the run writes
    output: Path  # where the run writes it (crepe run's default output folder)
    free_disk_folder: Path  # the nearest existing folder to ``output``, measured
    free_disk_bytes: float  # free on the disk of ``free_disk_folder`` (NaN if not known)
    failure: SimulationError | None = None  # how the calibration run failed, if it did
    refusal: SceneError | None = None  # why the run would be refused before its first step
    refused_for: str = ""  # what it is refused for: MEMORY or STEP

    @property
    def creping_wall_time(self) -> float:
        """s: the creping stage at the calibrated cost (at most: it ends when the whole web
        has debonded)."""
        return self.particle_step_cost * self.particles * self.steps


def step_or_refusal(system: ParticleSystem,
                    scene: Scene) -> tuple[float, StepLimit, SceneError | None]:
    """The step the run takes and its stability limit, and the refusal the run raises before
    its first step for a given step above the limit (that step kept, to be shown)."""
    try:
        return (*choose_time_step(system, scene.numerics.time_step, scene.source), None)
    except SceneError as error:
        if scene.numerics.time_step is None:  # the automatic step is refused: there is none
            raise
        return scene.numerics.time_step, stability_limit(system), error


def default_output(source: str | Path) -> Path:
    """The folder ``crepe run SCENE`` (``crepe sweep SWEEP``) writes to without ``-o``:
    runs/<the file's name>."""
    return Path("runs") / Path(source).stem


def run_file_bytes(scene: Scene, system: ParticleSystem, records: int, snapshots: int) -> float:
    """About the size of the scene's run.h5 (:func:`crepe_model.results.write_run_data`,
    uncompressed): the records as they are held in memory
    (:func:`crepe_model.memory.record_bytes`) with a step and a time column beside each of
    their series and the two snapshot series, the per-particle properties, the final state
    (position, velocity, bonded flag; the plastic state) and the file's own overhead; the
    crepe analysis's few profiles and the tensile test's curves are left out."""
    n = system.particles.mass.size
    series = RECORDED_SERIES - 1  # every column of a record row but the time: /observables
    columns = records * (16.0 * series - 8.0) + 24.0 * snapshots  # beyond record_bytes
    properties = sum(values.nbytes for values in particle_properties(scene).values())
    plastic = (sum(values.nbytes for values in state_arrays(system.plastic).values())
               if system.plastic is not None else 0)
    final = n * (16.0 + 16.0 + 1.0)
    return (record_bytes(n, records, snapshots, RECORDED_SERIES) + columns + properties
            + plastic + final + RUN_FILE_OVERHEAD)


def free_disk(folder: Path) -> tuple[Path, float]:
    """The nearest existing folder to ``folder`` (itself, or the parent a run would make it
    in) and the bytes free on its disk (NaN where the system does not tell)."""
    existing = next((path for path in (folder, *folder.parents) if path.is_dir()), Path("."))
    try:
        return existing, float(shutil.disk_usage(existing).free)
    except OSError:
        return existing, math.nan


def check_scene(scene: Scene, calibration_steps: int = CALIBRATION_STEPS,
                output: Path | None = None) -> SceneCheck:
    """Build the scene's system, choose its step, and time ``calibration_steps`` of it. A
    system too big for the memory is refused before it is built, as a run refuses it; records
    too big, or a given time step above the stability limit, make the ``refusal``, and no
    calibration is run. The run.h5 is set against the free space of ``output`` (default
    :func:`default_output`)."""
    numerics = scene.numerics
    check_system_fits(scene)
    system = build_creping_system(scene)
    dt, limit, refusal = step_or_refusal(system, scene)
    refused_for = STEP if refusal is not None else ""
    failure, cost, compile_time = None, math.nan, 0.0
    automatic, automatic_reason = automatic_step(system)
    steps = steps_per(numerics.duration, dt)
    records, snapshots = recorder_sizes(steps, steps_per(numerics.record_interval, dt),
                                        steps_per(numerics.snapshot_interval, dt))
    n = system.particles.mass.size
    disk_bytes = run_file_bytes(scene, system, records, snapshots)
    output = default_output(scene.source) if output is None else Path(output)
    free_folder, free_bytes = free_disk(output)
    calibration = min(calibration_steps, steps) if refusal is None else 0
    try:
        check_records_fit(n, records, snapshots, RECORDED_SERIES, numerics.duration,
                          numerics.record_interval, numerics.snapshot_interval)
        run = None if refusal is not None else run_system(
            system, scene, calibration * dt, dt, limit, calibration * dt, calibration * dt)
    except UserInterruptError as error:  # Ctrl-C: the check stops, as a run would
        raise retold(error, f"the calibration run was {error}; nothing was written") from None
    except SceneError as error:  # the run would be refused before its first step
        refusal, refused_for, calibration = error, MEMORY, 0
    except SimulationError as error:  # the run itself would fail (or restart) the same way
        failure = error
    else:
        if run is not None:
            calibration, cost = run.steps, run.wall_time / max(run.steps * n, 1)
            compile_time = run.compile_time
    return SceneCheck(
        effects=system.effects, particles=n, spacing=scene.rest_spacing,
        time_step=dt, time_step_given=numerics.time_step is not None, automatic_step=automatic,
        automatic_reason=automatic_reason,
        limit=limit, steps=steps, system_bytes=system_bytes(scene),
        record_bytes=record_bytes(n, records, snapshots, RECORDED_SERIES),
        available_bytes=available_memory(), calibration_steps=calibration,
        particle_step_cost=cost, compile_time=compile_time, run_file_bytes=disk_bytes,
        output=output, free_disk_folder=free_folder, free_disk_bytes=free_bytes,
        failure=failure, refusal=refusal, refused_for=refused_for,
    )


def restarts(check: SceneCheck) -> bool:
    """Whether the run would go on after the calibration run's failure
    (:func:`crepe_model.simulate.restarts_after`); else it fails the same way."""
    return restarts_after(check.failure, check.time_step_given)


def calibration_failure(check: SceneCheck) -> str:
    """What the failed calibration run means for the run."""
    if restarts(check):
        return (f"{check.failure}; the run restarts at half the automatic step, up to "
                f"{AUTO_RESTARTS} times")
    return f"the run will fail the same way: {check.failure}"


def resolved_lines(scene: Scene) -> list[str]:
    """The resolved scene as TOML-like lines, SI values with their units."""
    lines = []
    for table, values in resolved_dict(scene).items():
        nested = {k: v for k, v in values.items() if isinstance(v, dict)}
        for name, content in [(table, values), *((f"{table}.{k}", v) for k, v in nested.items())]:
            lines.append(f"[{name}]")
            fields = SCHEMA[name].fields
            for key, value in content.items():
                if isinstance(value, dict):
                    continue
                dimension = fields[key].dimension
                if dimension == INTEGER:
                    shown = value
                elif dimension == DIMENSIONLESS:  # as hashed: 0.2, not 0.2000000000000001
                    shown = hashed_value(value)
                else:
                    shown = format_si(value, dimension)
                lines.append(f"  {key} = {shown}")
            lines += [f'  {key} = "auto"' for key, field in fields.items()
                      if field.auto and key not in content]  # None in the scene: "auto"
    return lines


def mebibytes(size: float) -> str:
    """A size in MiB or GiB."""
    return f"{size / 2**30:.3g} GiB" if size >= 2**30 else f"{size / 2**20:.3g} MiB"


THESIS_RESOLUTION = (1.25, 3.0)
"""h/a0 of the thesis's creping scenes: 1.25 (Fig. 3.10, three layers) to 3 (Figs. 2.6-2.13)."""


def coarseness(scene: Scene, spacing: float) -> str:
    """A remark on a web whose particles are further apart than it is thick, or ""."""
    web = scene.web
    if spacing <= web.thickness * (1.0 + 1e-9):  # a0 = h as given, float noise aside
        return ""
    needed = math.ceil(web.length / web.thickness * (1.0 - 1e-9)) + 1
    low, high = THESIS_RESOLUTION
    return (f"; coarser than the thesis's creping scenes (h/a0 {low:g}-{high:g}): folds a few "
            f"h across are not resolved; particles >= {needed} for a0 <= h")


def disk_line(check: SceneCheck, default: bool) -> str:
    """The run.h5's size against the free space where the run writes it (``default``:
    :func:`default_output`, where ``crepe run`` writes without ``-o``)."""
    where = str(check.output)
    if check.free_disk_folder != check.output:
        where = f"{check.free_disk_folder}, the nearest existing folder to {where}"
    where += " (crepe run's default output)" if default else ""
    size = f"disk: about {mebibytes(check.run_file_bytes)} for run.h5"
    if math.isnan(check.free_disk_bytes):
        return f"{size} (the free space in {where} is not known)"
    fits = "fits" if check.run_file_bytes <= check.free_disk_bytes else "does NOT fit"
    return f"{size}, of {mebibytes(check.free_disk_bytes)} free in {where} ({fits})"


def format_check(scene: Scene, check: SceneCheck) -> str:
    """The report ``crepe check`` prints."""
    h = scene.web.thickness
    given = "given" if check.time_step_given else f'"auto": {check.automatic_reason}'
    automatic = (f'; "auto" would take {check.automatic_step:.4g} s ({check.automatic_reason})'
                 if check.time_step_given else "")
    tensile = ("; the tensile test comes on top and is not estimated here (with pulling_speed "
               "\"auto\" three or more pulls; docs/validation.md gives measured times)"
               if scene.tensile_test is not None else "")
    ends = ", at most: it ends when the whole web has debonded"
    cost = (f"cost: {check.particle_step_cost * 1e9:.3g} ns per particle-step over "
            f"{check.calibration_steps} calibration steps (compile {check.compile_time:.1f} s): "
            f"creping about {check.creping_wall_time:.3g} s{ends} (the first steps' cost: "
            f"folding and self-contact change it later){tensile}")
    if check.failure is not None:  # on a line of its own, whatever else is printed
        cost = (f"cost: not measured: the calibration run of {check.calibration_steps} steps "
                f"went wrong:\n  {calibration_failure(check)}")
    if check.refusal is not None:
        cost = f"cost: not measured: the run would be refused for {check.refused_for} (below)"
    lines = [
        f"effects: {', '.join(check.effects)}",
        f"particles: {check.particles} (a0 = {check.spacing * 1e6:.4g} um, h/a0 = "
        f"{h / check.spacing:.3g}){coarseness(scene, check.spacing)}",
        f"time step: {check.time_step:.4g} s ({given}); stability limit "
        f"{check.limit.limit:.4g} s, set {check.limit.where}{automatic}",
        f"steps: {check.steps} over {scene.numerics.duration:.4g} s, "
        f"{check.steps * check.particles:.3g} particle-steps",
        f"memory: {mebibytes(check.system_bytes)} for the system and "
        f"{mebibytes(check.record_bytes)} for the records, of "
        f"{mebibytes(check.available_bytes)} available "
        f"({'does NOT fit: refused' if check.refused_for == MEMORY else 'fits'})",
        disk_line(check, check.output == default_output(scene.source)),
        cost,
        "the resolved scene (SI, every default filled in):",
    ]
    return "\n".join(lines + [f"  {line}" for line in resolved_lines(scene)])
