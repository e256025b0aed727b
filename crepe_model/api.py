"""The library's front door, for notebooks and scripts: run a scene (a file, a dict or a
:class:`~crepe_model.scene.Scene`), analyse it (Sec. 2.3.4: force, wavelength, amplitude;
Sec. 3.5: stretch and initial modulus with [tensile_test]) and, if asked, save and plot it,
exactly as ``crepe run`` does. ``crepe run``, ``crepe demo`` and the sweeps call these
functions."""

from __future__ import annotations

import numbers
import os
import shutil
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, nullcontext, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .checkpoint import STOPPED_DIR
from .errors import CrepeError, SceneError, SimulationError, UserInterruptError, retold
from .scene import Scene, check_overrides, load_scene, scene_from_dict

if TYPE_CHECKING:
    from .analysis import CrepeAnalysis
    from .results import RunData
    from .simulate import RunResult, RunState
    from .sweep import PointEstimate, SweepEstimate

FAILED_DIR = "failed"
"""Where a saved run that failed keeps its records, inside its output folder (one that was
stopped goes to ``checkpoint.STOPPED_DIR``)."""


@dataclass
class Run:
    """A finished run: its records (``result``, SI), the crepe analysis, the summary dict
    that ``summary.json`` holds, and the folder it was saved to (None if not saved). The
    plots take it as they take a saved run's RunData; :meth:`data` is that RunData."""

    result: RunResult
    analysis: CrepeAnalysis
    summary: dict[str, Any]
    directory: Path | None = None
    overrides: dict[str, Any] = field(default_factory=dict)  # as given to run()

    @property
    def scene(self) -> Scene:
        """The resolved scene the run ran."""
        return self.result.scene

    def data(self) -> RunData:
        """The run as :func:`~crepe_model.results.load_run` reads it back from the folder it
        would be saved to (a :class:`~crepe_model.results.RunData`), made in memory."""
        from .results import run_data

        return run_data(self.result, self.analysis, self.summary)

    def save(self, directory: str | Path, plots: bool = False,
             summary_path: str | Path | None = None) -> Path:
        """Write ``run.h5`` and ``summary.json`` to ``directory`` (and the summary to
        ``summary_path`` too), and with ``plots`` the figures and the animation of ``crepe
        plot``; the folder."""
        from .results import save_run, writable_directory, write_summary

        directory = writable_directory(Path(directory))
        save_run(self.result, self.analysis, directory)
        write_summary(self.summary, directory / "summary.json")
        if summary_path:
            write_summary(self.summary, Path(summary_path))
        if plots:
            from .plots import plot_all

            plot_all(self, directory)
        self.directory = directory
        return directory

    def __repr__(self) -> str:
        from .results import headline

        changed = f" with {self.overrides}" if self.overrides else ""
        where = f", saved in {self.directory}" if self.directory else ""
        return "\n".join([f"Run of {self.scene.source}{changed}{where}",
                          *headline(self.summary)])


def as_scene(scene: Scene | str | Path | Mapping[str, object],
             overrides: Mapping[str, object] | None = None) -> Scene:
    """A scene from a TOML file, a scene dict (the file's tables) or a loaded Scene, with
    ``overrides`` (dotted keys, numbers in SI or strings with a unit: ``{"blade.angle":
    "90 deg"}``) applied to a file or dict."""
    check_overrides(overrides)
    if isinstance(scene, Scene):
        if overrides:
            given = ("the scene as it was given: run(scene.given, overrides)"
                     if scene.given is not None else
                     "a saved run's scene as it was given: run(load_run(DIR).given_scene, "
                     "overrides)")
            raise SceneError(
                f"{scene.source}: overrides {dict(overrides)} cannot be applied to a loaded "
                "Scene (its defaults are already resolved); give the scene file or dict "
                f"instead, e.g. run('scene.toml', overrides), or {given}")
        return scene
    if isinstance(scene, Mapping):
        return scene_from_dict(scene, overrides=overrides)
    if isinstance(scene, (str, Path)):
        return load_scene(scene, overrides)
    raise SceneError(f"scene: expected a scene file path, a scene dict or a Scene, got "
                     f"{type(scene).__name__}")


BAR_DELAY = 2.0
"""Seconds before a run's progress bar shows: the refusals that come from building the
system (an unstable time step, the records' memory) come first, alone."""


@contextmanager
def progress_bar(scene: Scene, label: str) -> Iterator[Callable[[int, int], None]]:
    """A tqdm bar over steps (simulated time, particle-steps per second, ETA): yields the
    ``progress`` callback for :func:`~crepe_model.simulate.run_scene`. The bar is made at the
    first update from BAR_DELAY on: a run refused before its first step leaves no empty bar
    behind, and a line written before the bar (a warning, an error) is not drawn after one."""
    import time

    from tqdm import tqdm

    opened = time.perf_counter()
    bars: list[tqdm] = []
    n = scene.particle_count
    duration_us = scene.numerics.duration * 1e6
    start: list[float] = []  # (steps, time, steps planned) at the first update

    def update(done: int, total: int) -> None:
        now = time.perf_counter()
        if not start or total > start[2]:  # compile time excluded from the rate; a run
            start[:] = (done, now, total)  # restarted at a smaller step starts again
        if not bars:
            if now - opened < BAR_DELAY:
                return
            bars.append(tqdm(total=total, unit="step", desc=label, mininterval=1.0,
                             dynamic_ncols=True))
        bar = bars[0]
        span = now - start[1]
        rate = (done - start[0]) * n / span if span > 0 else 0.0
        early = total < start[2]  # creping ended before the duration: the whole web debonded
        bar.total = total
        bar.set_postfix_str(
            f"t={done / start[2] * duration_us:.1f}/{duration_us:.0f} us"
            f"{', the whole web debonded' if early else ''}, {rate:.3g} particle-steps/s",
            refresh=False)
        bar.update(done - bar.n)
        if done >= total:  # the creping stage is done: the tensile test reports in lines
            bar.close()

    try:
        yield update
    finally:
        for bar in bars:
            bar.close()


RESUME_HINT = "(from Python, the same crepe_model.run with resume=True)"


def left_as_it_was(out_dir: Path) -> str:
    """The clause saying that the run.h5 in ``out_dir``, if there is one, is left alone."""
    from .results import RUN_FILE

    run_file = out_dir / RUN_FILE
    return f"; {run_file}, of the run before, is left as it was" if run_file.is_file() else ""


def save_partial_run(error: SimulationError | UserInterruptError, out_dir: Path) -> str:
    """Write what a failed or interrupted run computed to ``out_dir/failed`` or
    ``out_dir/interrupted`` (a good ``run.h5`` already in ``out_dir`` is left alone), with
    its summary and the message; say where it is (or, where it cannot be written, as on a
    full disk, why, and that the run.h5 in ``out_dir`` is left alone). Writing the records
    removes the figures drawn there of a run saved before: they are not of these records. An
    interrupted run's records are sound, so they are analysed (profile, wavelength) as far as
    they go, and so are those of a run whose tensile test failed after creping; a run that
    failed while creping is not analysed (its last records may hold the blow-up)."""
    from .analysis import analyse
    from .results import save_run, summary, write_summary

    stopped = isinstance(error, UserInterruptError)
    where = out_dir / (STOPPED_DIR if stopped else FAILED_DIR)
    analysis = analyse(error.partial) if stopped or error.creping_complete else None
    try:
        h5 = save_run(error.partial, analysis, where)
        note = {"interrupted": str(error)} if stopped else {"error": str(error)}
        write_summary(summary(error.partial, analysis) | note, where / "summary.json")
    except CrepeError as unsaved:  # a full disk: results.unwritable says it in a line
        with suppress(OSError):
            where.rmdir()  # made for these records, and empty
        return (f"{unsaved}; so what was computed up to the "
                f"{'stop' if stopped else 'failure'} is not kept{left_as_it_was(out_dir)}")
    told = (f"what was computed up to the {'stop' if stopped else 'failure'} is in {h5} (its "
            f"last record: t = {error.partial.time[-1]:.6g} s); 'crepe plot {where}' draws it")
    if stopped and error.state is not None:
        from .checkpoint import CHECKPOINT, save_checkpoint

        try:
            save_checkpoint(error.state, where / CHECKPOINT)
        except CrepeError as unsaved:
            return (f"{told}; but its checkpoint is not: {unsaved}; --resume cannot go on from "
                    "this stop")
        told += f"; the same command with --resume goes on from there {RESUME_HINT}"
    return told


def run_keeping_partial(scene: Scene, out_dir: Path | None, **options: Any):
    """:func:`~crepe_model.simulate.run_scene` with ``options``; if it fails or is stopped
    and ``out_dir`` is given, what it computed is saved there first (:func:`save_partial_run`)
    and the error says where."""
    from .simulate import run_scene

    try:
        return run_scene(scene, **options)
    except (SimulationError, UserInterruptError) as error:
        if error.partial is None or out_dir is None:
            raise
        raise retold(error, f"{error}\n{save_partial_run(error, out_dir)}") from None


def report_line(line: str) -> None:
    """A line of news from a run (the tensile test's pulling speed) on stderr, above any
    progress bar."""
    import sys

    from tqdm import tqdm

    tqdm.write(line, file=sys.stderr)


def analysed(result: Any) -> Run:
    """A run's records with their analysis and summary."""
    from .analysis import analyse
    from .results import summary

    warn_of_penetration(result)
    analysis = analyse(result)
    return Run(result, analysis, summary(result, analysis))


PENETRATION_WARNING = 0.5
"""Deepest blade penetration, in web thicknesses, a run passes without a warning (the stock
scenes stay below 1e-3 h)."""


def warn_of_penetration(result: Any) -> None:
    """A warning when the web went into the blade by more than PENETRATION_WARNING h: the
    penalty contact (eq. 2.11) is too soft for the web, and the force is not the blade's."""
    from .errors import warn

    h = result.scene.web.thickness
    if result.max_blade_penetration > PENETRATION_WARNING * h:
        warn(
            f"the web went {result.max_blade_penetration * 1e6:.3g} um "
            f"({result.max_blade_penetration / h:.2g} h) into the blade: [blade] "
            f"contact_stiffness = {result.scene.blade.contact_stiffness:.3g} N/m is too soft "
            "for this web (the default is 1000 k_a); the creping force is not to be trusted")


def checkpoint_interval(every: str | float) -> float:
    """``checkpoint_every`` (``--checkpoint-every``) as seconds of wall time: "10 min", "30 s"
    or a number of seconds."""
    from .units import to_si

    name = "checkpoint_every (--checkpoint-every)"
    seconds = to_si(every, "[time]", name)
    if not seconds > 0.0:
        raise CrepeError(f'{name} = {every!r}: expected a positive time, e.g. "10 min"')
    return seconds


def check_run_arguments(output_dir: object, progress: object) -> None:
    """CrepeError naming an argument of run() or study() that is not of its kind."""
    import numpy as np

    if output_dir is not None and not isinstance(output_dir, str | os.PathLike):
        raise CrepeError(f"output_dir = {output_dir!r}: expected a folder path (str or Path)")
    if not isinstance(progress, bool | np.bool_):
        raise CrepeError(f"progress = {progress!r}: expected True or False")


class LatestState:
    """The ``checkpoint`` callback of a run's creping stage: it keeps the latest state (the
    resumed one before the first chunk) and passes it on to ``periodic``
    (``checkpoint_every``), so that a stop after creping has finished can save that state."""

    def __init__(self, state: RunState | None, periodic: Callable[[RunState], None] | None):
        self.state, self.periodic = state, periodic

    def __call__(self, state: RunState) -> None:
        self.state = state
        if self.periodic is not None:
            self.periodic(state)


def stopped_after_creping(state: RunState, out_dir: Path, saved: bool, plots: bool,
                          kept: str) -> UserInterruptError:
    """The error of a run stopped after its creping stage had finished: while it was analysed
    or saved, its finished state is written to ``out_dir/interrupted/checkpoint.pkl``, for
    --resume to analyse and save it without creping again (an earlier stop's records there are
    removed: the checkpoint is newer); once it was ``saved`` (its plots being drawn) the run
    is kept as it is. ``kept``: the clause saying the run.h5 there before is left alone, if
    it is (:func:`left_as_it_was`)."""
    from .checkpoint import CHECKPOINT, save_checkpoint

    if saved:
        removed_unfinished(out_dir)
        unplotted = f": its plots are not all drawn; 'crepe plot {out_dir}' draws them"
        return UserInterruptError(f"interrupted after the run was saved in {out_dir}"
                                  f"{unplotted if plots else ''}")
    stopped = (f"interrupted after creping had finished (t = {state.clock.time[0]:.6g} s), "
               "before the run was analysed and saved")
    where = out_dir / STOPPED_DIR
    try:
        checkpoint = save_checkpoint(state, where / CHECKPOINT)
    except CrepeError as unsaved:  # a full disk: results.unwritable says it in a line
        return UserInterruptError(f"{stopped}; {unsaved}; so the finished creping is not kept"
                                  f"{kept}")
    for path in where.iterdir():  # an earlier stop's records: the checkpoint is newer
        if path.name != CHECKPOINT and path.is_file():
            path.unlink()
    again = " (and tests it again)" if state.scene.tensile_test is not None else ""
    error = UserInterruptError(
        f"{stopped}: the finished creping is in {checkpoint}; the same command with --resume "
        f"analyses and saves it without creping again{again} {RESUME_HINT}{kept}")
    error.state = state
    return error


def file_stamp(path: Path) -> tuple[int, int] | None:
    """A file's inode and modification time, to tell whether it was replaced; None if none."""
    try:
        stat = path.stat()
    except OSError:
        return None
    return stat.st_ino, stat.st_mtime_ns


def run_file_scene(path: Path) -> tuple[str | None, dict[str, Any]]:
    """The scene hash a run.h5 records and its scenes (``given``: the scene file with its
    overrides; ``resolved``: SI, defaults filled), read from its ``/scene`` attributes alone;
    no hash and no scenes where there is no run file to read."""
    import json

    import h5py

    scenes: dict[str, Any] = {}
    if not path.is_file():
        return None, scenes
    try:
        with h5py.File(path, "r") as f:
            attrs = dict(f["scene"].attrs)
    except (OSError, KeyError):
        return None, scenes
    for name, key in (("resolved", "json"), ("given", "given_json")):
        with suppress(TypeError, ValueError):
            scenes[name] = json.loads(attrs.get(key))
    digest = attrs.get("hash")
    return (digest if isinstance(digest, str) else None), scenes


def removed_unfinished(out_dir: Path) -> None:
    """Remove what an unfinished run left in ``out_dir`` (a stopped run's ``interrupted/``,
    a ``--checkpoint-every`` checkpoint), once a whole run is saved there: it is superseded,
    and a later --resume is not to go on from it."""
    from .checkpoint import CHECKPOINT

    shutil.rmtree(out_dir / STOPPED_DIR, ignore_errors=True)
    (out_dir / CHECKPOINT).unlink(missing_ok=True)


def held_runs(out_dir: Path) -> list[tuple[Path, str]]:
    """(file, scene hash) of the runs ``out_dir`` holds, as far as they can be read: its run
    (``summary.json``, else ``run.h5``), a stopped run's (``interrupted/summary.json``, else
    its ``run.h5``) and the checkpoints (``interrupted/`` and ``--checkpoint-every``'s)."""
    from .checkpoint import CHECKPOINT, checkpoint_scene_hash
    from .results import RUN_FILE

    held: list[tuple[Path, str]] = []
    for folder in (out_dir, out_dir / STOPPED_DIR):
        summary_file = folder / "summary.json"
        digest = recorded_summary_hash(summary_file)
        if digest is not None:
            held.append((summary_file, digest))
        elif (folder / RUN_FILE).is_file():
            digest = run_file_scene(folder / RUN_FILE)[0]
            if digest is not None:
                held.append((folder / RUN_FILE, digest))
        digest = checkpoint_scene_hash(folder / CHECKPOINT)
        if digest is not None:
            held.append((folder / CHECKPOINT, digest))
    return held


def recorded_summary_hash(path: Path) -> str | None:
    """The ``scene_hash`` of a summary.json; None where there is none to read."""
    import json

    try:
        digest = json.loads(path.read_text(encoding="utf-8")).get("scene_hash")
    except (OSError, ValueError, AttributeError):
        return None
    return digest if isinstance(digest, str) else None


SHOWN_DIFFERENCES = 3
"""Scene values a refusal to overwrite another scene's run names, at most."""


def scene_differences(stored: Mapping[str, Any], scene: Scene) -> list[str]:
    """The values in which a saved run's scene and ``scene`` differ: as given (the scene files
    with their overrides, ``"web.length = '8 mm' there, '9 mm' here"``) where both were
    recorded and differ so, else as resolved (SI) at the scene hash's precision. ``stored``
    holds the run file's ``given`` and ``resolved`` scene dicts, those it recorded."""
    import json

    from .scene import hashed_value, resolved_dict

    def flat(tables: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
        values: dict[str, Any] = {}
        for key, value in tables.items():
            if isinstance(value, Mapping):
                values |= flat(value, f"{prefix}{key}.")
            else:
                values[f"{prefix}{key}"] = value
        return values

    def shown(values: dict[str, Any], key: str) -> str:
        value = values.get(key, "none")
        return f"{value:.6g}" if isinstance(value, float) else (
            value if value == "none" else json.dumps(value))

    pairs = [(stored.get("given"), scene.given),
             (stored.get("resolved"), json.loads(json.dumps(resolved_dict(scene))))]
    for there, here in pairs:
        if not isinstance(there, Mapping) or not isinstance(here, Mapping):
            continue
        there, here = flat(hashed_value(dict(there))), flat(hashed_value(dict(here)))
        differences = [f"{key} = {shown(there, key)} there, {shown(here, key)} here"
                       for key in sorted(there.keys() | here.keys())
                       if there.get(key) != here.get(key)]
        if differences:
            return differences
    return []


def refuse_another_scene_s_run(out_dir: Path, scene: Scene) -> None:
    """A CrepeError, before anything runs, where ``out_dir`` holds a run (or a stopped run's
    records or checkpoint) of another scene than ``scene`` (its scene hash): a run saved there
    would replace it. A re-run of the same scene into its folder goes on."""
    from .results import RUN_FILE
    from .scene import scene_hash

    if not out_dir.is_dir():
        return
    mine = scene_hash(scene)
    other = [(path, digest) for path, digest in held_runs(out_dir) if digest != mine]
    if not other:
        return
    path, theirs = other[0]
    differences: list[str] = []
    for folder in (out_dir, out_dir / STOPPED_DIR):
        digest, stored = run_file_scene(folder / RUN_FILE)
        if digest == theirs:
            differences = scene_differences(stored, scene)
            break
    shown = "; ".join(differences[:SHOWN_DIFFERENCES]) + (
        "; ..." if len(differences) > SHOWN_DIFFERENCES else "")
    raise CrepeError(
        f"{out_dir}: holds the run of another scene ({path} is of scene {theirs}; this scene "
        f"{scene.source}, with its --set overrides, is {mine}{': ' + shown if shown else ''}); "
        "a run saved here would replace it: give another -o DIR (output_dir), or --overwrite "
        "(overwrite=True) to replace it")


def run(scene: Scene | str | Path | Mapping[str, object],
        overrides: Mapping[str, object] | None = None,
        output_dir: str | Path | None = None, *, plots: bool = False,
        progress: bool = True, resume: bool = False, checkpoint_every: str | float | None = None,
        summary_path: str | Path | None = None, overwrite: bool = False) -> Run:
    """Run a scene (creping, then relaxation and the tensile test with [tensile_test]) and
    analyse it; with ``output_dir``, save it there as ``crepe run -o`` does (``plots``: and
    draw it; ``summary_path``: the summary there too), a failed or stopped run's records
    included; a folder that holds the run of another scene is refused unless ``overwrite``.
    ``resume`` goes on from the newest checkpoint in ``output_dir`` (a stopped run's,
    or ``checkpoint_every``'s: one saved that often, e.g. "10 min" of wall time, for a run
    killed outright). Stopped after creping, while the run is analysed or saved, its finished
    state is kept for ``resume``. ``overrides`` as in :func:`as_scene`. Bad input raises
    :class:`~crepe_model.errors.SceneError` before anything runs; a blow-up raises
    :class:`~crepe_model.errors.SimulationError` saying where."""
    from .checkpoint import CHECKPOINT, PeriodicCheckpoint, find_checkpoint, load_checkpoint
    from .results import RUN_FILE, writable_directory, writable_file

    scene = as_scene(scene, overrides)
    check_run_arguments(output_dir, progress)
    if output_dir is None:
        needing = [name for name, given in (("plots", plots), ("resume", resume),
                                            ("checkpoint_every", checkpoint_every is not None),
                                            ("summary_path", summary_path is not None),
                                            ("overwrite", bool(overwrite))) if given]
        if needing:
            verb = "needs" if len(needing) == 1 else "need"
            raise CrepeError(f"{' and '.join(needing)} {verb} an output_dir: the run's files are "
                             "kept there (or save it later: outcome.save(DIR, plots=True))")
    elif not overwrite:
        refuse_another_scene_s_run(Path(output_dir), scene)
    out_dir = writable_directory(Path(output_dir)) if output_dir is not None else None
    if summary_path is not None:
        writable_file(Path(summary_path), "summary_path")
    periodic = (PeriodicCheckpoint(out_dir / CHECKPOINT, checkpoint_interval(checkpoint_every))
                if checkpoint_every is not None else None)
    state = load_checkpoint(find_checkpoint(out_dir), scene) if resume else None
    latest = LatestState(state, periodic)
    earlier = file_stamp(out_dir / RUN_FILE) if out_dir is not None else None
    bar = progress_bar(scene, Path(scene.source).stem) if progress else nullcontext(None)
    outcome = None
    try:
        with bar as update:
            result = run_keeping_partial(scene, out_dir, progress=update,
                                         report=report_line if progress else None,
                                         resume=state, checkpoint=latest)
        outcome = analysed(result)
        outcome.overrides = dict(overrides or {})
        if out_dir is not None:
            outcome.save(out_dir, summary_path=summary_path)
            removed_unfinished(out_dir)
            if plots:
                from .plots import plot_all

                plot_all(outcome, out_dir)
    except UserInterruptError:  # stopped in a stage, its records saved as it says
        raise
    except KeyboardInterrupt:
        if out_dir is None or latest.state is None or not latest.state.finished:
            raise
        saved = outcome is not None and outcome.directory is not None
        kept = left_as_it_was(out_dir) if file_stamp(out_dir / RUN_FILE) == earlier else ""
        raise stopped_after_creping(latest.state, out_dir, saved, plots, kept) from None
    return outcome


def compare_to_lab(run: Run | str | Path, lab: str | Path | list[str | Path]) -> dict:
    """``crepe compare``: a saved run's virtual tensile test (a Run saved to a folder, or the
    folder or run.h5) against laboratory curves, one CSV file per specimen; the same figures
    for both (initial modulus, stretch, end strain, peak load, inflection), the laboratory's
    as the mean over its specimens, with the relative differences (none, with a ``reason``,
    for the end strain and peak load: the simulation stops at its stop load, the lab at its
    break) (:func:`crepe_model.compare.compare`)."""
    from .compare import compare, specimen_paths
    from .results import load_run

    lab = specimen_paths(lab)
    if isinstance(run, Run):
        if run.directory is None:
            raise CrepeError("compare_to_lab reads a saved run: give crepe_model.run an "
                             "output_dir, or outcome.save(DIR) first")
        run = run.directory
    data = load_run(Path(run))
    return compare(data.tensile, data.scene, lab)


@dataclass
class Study:
    """A finished parametric study: the sweep, its points (:class:`SweepOutcome`: rows,
    computed, cached, failed), the tables written (points.csv, impact.md, ...) and where."""

    sweep: Any  # crepe_model.sweep.Sweep
    outcome: Any  # crepe_model.sweep.SweepOutcome
    tables: list[Path]
    directory: Path

    @property
    def rows(self) -> list[dict]:
        """One dict per stored point: its overrides and its summary (SI)."""
        return self.outcome.rows

    @property
    def impact(self) -> dict[str, dict[str, float]]:
        """Table 2.1's impact factors: varied key -> output -> relative change ratio."""
        from .sweep import impact_factors

        return impact_factors(self.sweep, self.rows)

    def counts(self) -> str:
        """The line ``crepe sweep`` ends with: ``points: total T, computed C, cached K``."""
        out = self.outcome
        failed = f", failed {len(out.failed)}" if out.failed else ""
        return f"points: total {out.total}, computed {out.computed}, cached {out.cached}{failed}"

    def __repr__(self) -> str:
        return f"Study of {self.sweep.base} in {self.directory}: {self.counts()}"


@contextmanager
def point_bar(points: int, label: str) -> Iterator[Callable[[int, int], None]]:
    """A tqdm bar over a sweep's points; yields the ``progress`` callback of run_sweep."""
    from tqdm import tqdm

    bar = tqdm(total=points, unit="point", desc=label)

    def update(done: int, total: int) -> None:
        bar.total = total  # distinct scenes: two points may resolve to one
        bar.update(done - bar.n)

    try:
        yield update
    finally:
        bar.close()


def as_sweep(sweep: Any, vary: Mapping[str, list] | None = None,
             tie: Mapping[str, Mapping[str, list]] | None = None, design: str | None = None):
    """A checked Sweep: ``sweep`` is a sweep file, or with ``vary`` the base scene file
    (``tie`` and ``design`` as a sweep file's), or a Sweep already."""
    from .sweep import Sweep, load_sweep, make_sweep

    if isinstance(sweep, Sweep):
        return sweep
    if vary is not None:
        return make_sweep(sweep, dict(vary), dict(tie or {}), design or "product")
    return load_sweep(sweep, design)


def study(sweep: Any, output_dir: str | Path | None = None, *,
          vary: Mapping[str, list] | None = None,
          tie: Mapping[str, Mapping[str, list]] | None = None, design: str | None = None,
          workers: int = 1, scheduler: str | None = None, progress: bool = True,
          dry_run: bool = False, report: Callable[[PointEstimate], None] | None = None
          ) -> Study | SweepEstimate:
    """Run a parametric study as ``crepe sweep`` does (``sweep`` as in :func:`as_sweep`):
    every point not stored yet in ``output_dir`` (default ``runs/<file name>``), in ``workers``
    local processes or on the Dask cluster at ``scheduler``; then its tables; a
    :class:`Study`. A point that fails is in ``outcome.failed`` and not stored. Stopped with
    Ctrl-C, the tables of the stored points are written and the UserInterruptError says where.
    With ``dry_run``, as ``crepe sweep --dry-run``: nothing is run or written, and the
    :class:`~crepe_model.sweep.SweepEstimate` says which points are stored and which are to
    run, with the creping time of each from a calibration run (``report`` gets each
    :class:`~crepe_model.sweep.PointEstimate` as it is made)."""
    from .sweep import estimate, run_sweep, write_tables

    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 1:
        raise CrepeError(f"workers = {workers!r}: expected a whole number >= 1 (local worker "
                         "processes)")
    workers = int(workers)
    check_run_arguments(output_dir, progress)
    plan = as_sweep(sweep, vary, tie, design)
    from .check import default_output

    out = Path(output_dir) if output_dir is not None else default_output(plan.source)
    if dry_run:
        return estimate(plan, out, report)
    if report is not None:
        raise CrepeError("report is for a dry run (dry_run=True): it gets each point's "
                         "estimate; a study's progress is its bar (progress=True)")
    bar = point_bar(len(plan.points()), plan.source.stem) if progress else nullcontext(None)
    try:
        with bar as update:
            outcome = run_sweep(plan, out, workers=workers, scheduler=scheduler,
                                progress=update)
    except UserInterruptError as error:
        if error.partial is None or not error.partial.rows:
            raise
        written = write_tables(plan, error.partial, out)
        raise retold(error, f"{error}\nthe tables of the {len(error.partial.rows)} stored "
                     f"points are in {out} ({', '.join(p.name for p in written)})") from None
    return Study(plan, outcome, write_tables(plan, outcome, out), out)
