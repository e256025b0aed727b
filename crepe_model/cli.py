"""Command line: ``crepe run | plot | validate | demo | compare | sweep | bench | unit``. A thin
layer over the library."""

import argparse
import contextlib
import io
import json
import math
import os
import signal
import sys
import warnings
from collections.abc import Callable, Iterator
from importlib import resources
from pathlib import Path
from typing import NoReturn

from tqdm import tqdm

from .errors import CrepeError, SimulationError, UserInterruptError

STOPPED_BY = [signal.SIGINT]  # the signal that stopped the command (SIGINT or SIGTERM)


def stop_like_ctrl_c(signum: int, frame) -> None:
    """SIGTERM (a batch scheduler's time limit, ``kill``) stops a command as Ctrl-C does,
    keeping what was computed."""
    STOPPED_BY[0] = signum
    raise KeyboardInterrupt


def stopped_status() -> int:
    """128 + the signal, as shells report a command stopped by it (130 for Ctrl-C)."""
    return 128 + int(STOPPED_BY[0])


def run_and_save(scene_path: Path, out_dir: Path, summary_path: Path | None,
                 overrides: list[str], plots: bool, resume: bool = False,
                 checkpoint_every: str | None = None, overwrite: bool = False) -> dict:
    """``crepe run``: :func:`crepe_model.api.run` of the scene file with the ``--set``
    overrides, saved in ``out_dir`` (refused where it holds another scene's run, unless
    ``overwrite``); its summary. A run refused or failed before it wrote anything leaves none
    of the folders it made behind."""
    from .api import run
    from .scene import parse_override_args

    made = [out_dir, *([summary_path.parent] if summary_path else [])]
    with removed_if_left_empty(*made):
        writable_outputs(("--summary", str(summary_path) if summary_path else None))
        return run(scene_path, parse_override_args(overrides), out_dir, plots=plots,
                   resume=resume, checkpoint_every=checkpoint_every,
                   summary_path=summary_path, overwrite=overwrite).summary


@contextlib.contextmanager
def removed_if_left_empty(*directories: Path) -> Iterator[None]:
    """Remove the given folders, and the parents made for them, if the block fails and
    leaves them empty (nothing computed is in them); folders that existed are kept."""
    made = [[folder for folder in (Path(d), *Path(d).parents) if not folder.exists()]
            for d in directories]
    try:
        yield
    except BaseException:
        for folders in made:
            for folder in folders:  # the deepest first; a folder with files in it stays
                with contextlib.suppress(OSError):
                    folder.rmdir()
        raise


def print_summary(digest: dict, out_dir: Path) -> None:
    """The headline numbers of a run, in display units (summary.json keeps SI)."""
    from .results import headline

    print("\n".join(headline(digest)))
    print(f"results in {out_dir}")


def command_run(args: argparse.Namespace) -> None:
    from .check import default_output

    out = Path(args.output) if args.output else default_output(args.scene)
    digest = run_and_save(Path(args.scene), out, Path(args.summary) if args.summary else None,
                          args.set, plots=args.plots, resume=args.resume,
                          checkpoint_every=args.checkpoint_every, overwrite=args.overwrite)
    print_summary(digest, out)


def command_check(args: argparse.Namespace) -> None:
    """What a scene will run and cost, before running it."""
    from .check import calibration_failure, check_scene, format_check, restarts
    from .scene import load_scene, parse_override_args

    scene = load_scene(args.scene, parse_override_args(args.set))
    check = check_scene(scene, args.calibration_steps)
    print(format_check(scene, check), flush=True)
    if check.refusal is not None:  # as crepe run refuses it, before its first step
        raise check.refusal
    if check.failure is None:
        return
    if not restarts(check):
        raise SimulationError(calibration_failure(check))
    warnings.warn(calibration_failure(check), RuntimeWarning, stacklevel=1)


def command_demo(args: argparse.Namespace) -> None:
    out = Path(args.output)
    with resources.as_file(resources.files("crepe_model") / "data" / "demo.toml") as scene:
        digest = run_and_save(scene, out, None, [], plots=True, resume=args.resume,
                              overwrite=args.overwrite)
    print_summary(digest, out)


def command_plot(args: argparse.Namespace) -> None:
    from .plots import ANIMATION, animation_note, plot_all
    from .results import load_run

    directory = Path(args.directory)
    refuse_an_unfinished_run(directory)
    data = load_run(directory)
    for path in plot_all(data, directory if directory.is_dir() else directory.parent):
        note = animation_note(len(data.snapshot_time)) if path.name == ANIMATION else None
        print(path if note is None else f"{path}\n{note}")


def refuse_an_unfinished_run(directory: Path) -> None:
    """A CrepeError for a results folder without a run file that holds what an unfinished
    run left (a failed or stopped run's records, or a --checkpoint-every checkpoint): what to
    do."""
    from .api import FAILED_DIR
    from .checkpoint import CHECKPOINT, STOPPED_DIR
    from .results import RUN_FILE

    if not directory.is_dir() or (directory / RUN_FILE).is_file():
        return
    if (directory / FAILED_DIR / RUN_FILE).is_file():
        raise CrepeError(f"{directory}: no {RUN_FILE} here, but the records of a failed run: "
                         f"'crepe plot {directory / FAILED_DIR}' draws them (its summary.json "
                         "says why it failed)")
    resume = (f"'crepe run SCENE -o {directory} --resume' (with the scene and --set it was "
              "started with) finishes it")
    if (directory / STOPPED_DIR / RUN_FILE).is_file():
        raise CrepeError(f"{directory}: no {RUN_FILE} here, but the records of a stopped run: "
                         f"'crepe plot {directory / STOPPED_DIR}' draws them, and {resume}")
    for checkpoint in (directory / CHECKPOINT, directory / STOPPED_DIR / CHECKPOINT):
        if checkpoint.is_file():  # DIR/interrupted/ holds only one: stopped after creping
            raise CrepeError(f"{directory}: no {RUN_FILE} here, but the checkpoint of an "
                             f"unfinished run ({checkpoint}): {resume}, then plot it")


def writable_outputs(*options: tuple[str, str | None]) -> None:
    """Check, before anything is computed, that the output files given as (option, file)
    can be written."""
    from .results import writable_file

    for given_as, name in options:
        if name:
            writable_file(Path(name), given_as)


def drawable(name: str | None, given_as: str = "--plot") -> None:
    """Check, before anything is computed, that a figure can be saved in the format of the
    file ``name`` (its extension)."""
    if not name:
        return
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    if Path(name).suffix.lstrip(".").lower() not in formats:
        raise CrepeError(f"{given_as} {name}: cannot draw a figure in a "
                         f"{Path(name).suffix or 'file without an extension'}; give one of "
                         f".{', .'.join(sorted(formats))}")


def parse_params(items: list[str]) -> dict[str, str]:
    """KEY=VALUE pairs; the values are read by the validation case, in its units."""
    params = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise CrepeError(f"--param {item!r}: expected KEY=VALUE, e.g. "
                             '"yankee_speed=1200 m/min" or yankee_speed=20 (m/s)')
        if key.strip() in params:
            raise CrepeError(f"--param {key.strip()}: given twice; give it once (the last one "
                             f"was {item!r})")
        params[key.strip()] = value.strip()
    return params


def command_validate(args: argparse.Namespace) -> int:
    from .validation import PLOTTED_CASES, run_validation

    params = parse_params(args.param)
    if args.plot and args.case not in PLOTTED_CASES:
        raise CrepeError(f"--plot: the {args.case} case has no curve to plot (only "
                         f"{', '.join(PLOTTED_CASES)})")
    writable_outputs(("--json", args.json), ("--plot", args.plot))
    drawable(args.plot)
    bars = []  # the bar starts with the first progress: a refused case draws none

    def update(done: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(total=total, desc=f"validate {args.case}", mininterval=1.0,
                             dynamic_ncols=True))
        bars[0].total = total
        bars[0].update(done - bars[0].n)

    try:
        report = run_validation(args.case, params, progress=update)
    finally:
        for bar in bars:
            bar.close()
    data = report.as_dict()
    unit = f" {report.unit}" if report.unit else ""
    further = "".join(f", {key} {report.details[key]:.2%}" for key in report.further_errors)
    print(f"{report.case}: measured {report.measured:.5g}{unit}, reference "
          f"{report.reference:.5g}{unit}, relative error {report.relative_error:.2%}{further} "
          f"(tolerance {report.tolerance:.0%}): {'PASS' if report.passed else 'FAIL'}")
    print(f"  ({report.quantity})")
    for key, value in data.items():
        shown = ("case", "quantity", "unit", "measured", "reference", "relative_error",
                 "passed", "tolerance", "units")
        if key not in shown and not isinstance(value, list):
            detail_unit = report.detail_units.get(key)
            print(f"  {key}: {value}{' ' + detail_unit if detail_unit else ''}")
    if args.json:
        Path(args.json).write_text(json.dumps(data, indent=2))
    if args.plot:
        from .plots import plot_cantilever

        print(plot_cantilever(report.details, report.reference, Path(args.plot)))
    return 0 if report.passed else 1


def command_compare(args: argparse.Namespace) -> None:
    """A run's virtual tensile test against laboratory curves (one file per specimen): the
    same figures for both, the laboratory's as the mean over its specimens."""
    from .api import compare_to_lab
    from .compare import as_json, notes, ratio_basis

    writable_outputs(("--json", args.json), ("--plot", args.plot))
    drawable(args.plot)
    refuse_an_unfinished_run(Path(args.run))
    result = compare_to_lab(args.run, args.lab)
    scale, unit = (1e-6, "MPa") if result["load"] == "stress" else (1.0, "N/m")
    shown = {"initial_modulus": (scale, unit), "stretch": (100.0, "%"),
             "end_strain": (100.0, "%"), "peak_load": (scale, unit),
             "inflection_strain": (100.0, "%"), "stretch_from_zero_load": (100.0, "%")}
    count = len(result["specimens"])
    over = f"the mean of {count} specimens" if count > 1 else "one specimen"
    width = max(17, *map(len, result["figures"]))  # stretch_from_zero_load: a longer name
    print(f"{'':{width}s} {'simulation':>11s} {'laboratory':>11s} {'lab std':>9s} {'n':>3s} "
          f"{'difference':>10s}  (laboratory: {over})")
    def cell(value: float, spec: str, width: int) -> str:
        return f"{value:{spec}}" if math.isfinite(value) else f"{'-':>{width}s}"

    reasons = {row["reason"] for row in result["figures"].values() if row.get("reason")}
    for name, row in result["figures"].items():
        factor, shown_unit = shown[name]
        difference = (f"{'n/a*':>10s}" if row.get("reason")
                      else cell(row['relative_difference'], '+10.1%', 10))
        print(f"{name:{width}s} {cell(row['simulation'] * factor, '11.4g', 11)} "
              f"{cell(row['laboratory'] * factor, '11.4g', 11)} "
              f"{cell(row['laboratory_std'] * factor, '9.3g', 9)} {row['specimens']:3d} "
              f"{difference}  {shown_unit}")
    print("- : not found (a curve that never reaches the stop load has no stretch; one "
          "specimen, no std)")
    for reason in sorted(reasons):
        print(f"n/a*: not compared: {reason}")
    print(f"stop load {result['stop_load'] * scale:.4g} {unit} (stop_stress_ratio x "
          f"{ratio_basis(result)}"
          "): the stretch of both curves is their strain at that load; end_strain is the strain "
          "at the highest load")
    print(*notes(result, scale, unit), sep="\n")
    if args.json:
        Path(args.json).write_text(json.dumps(as_json(result), indent=2))
        print(args.json)
    if args.plot:
        from .plots import plot_comparison

        print(plot_comparison(result, Path(args.plot)))


def local_workers(args: argparse.Namespace) -> int:
    """The local worker processes of a command with ``--workers`` and ``--scheduler`` (default
    one per core); refused together: a cluster's workers are its own."""
    if args.workers is not None and args.scheduler is not None:
        raise CrepeError(f"--workers {args.workers} with --scheduler {args.scheduler}: the "
                         "cluster's workers run the points; --workers is for local processes")
    return args.workers or os.cpu_count() or 1


def command_sweep(args: argparse.Namespace) -> int:
    """Run a parametric study; the last line counts the points. A point that fails is
    reported and not stored (a rerun retries it); the others go on. Status 2 if any failed."""
    from .api import as_sweep, study
    from .check import default_output
    from .scene import scene_hash

    workers = local_workers(args)
    plan = as_sweep(args.sweep, design=args.design)
    out = Path(args.output) if args.output else default_output(args.sweep)
    if args.dry_run:  # each point's line as it is estimated
        estimate = study(plan, out, dry_run=True, report=lambda point: print(point.line()))
        print("\n".join(estimate.totals()))
        return 0
    done = study(plan, out, workers=workers, scheduler=args.scheduler)
    for path in done.tables:
        print(path)
    for point, message in done.outcome.failed:
        sets = " ".join(f'--set "{key}={value}"' for key, value in point.items())
        named = f"point {json.dumps(point)}"
        message = message.replace(f" ({named})", "")  # the line starts with it
        alone = out / "failed_points" / scene_hash(plan.scene(point))
        print(f"error: {named} failed: {message}\n  to look at it alone: "
              f"crepe run {plan.base} {sets} -o {alone}", file=sys.stderr)
    print(done.counts())
    return 2 if done.outcome.failed else 0


def command_bench(args: argparse.Namespace) -> None:
    """Fig. 2.10 scene with and without self-contact, and elasto-plastic: ns per
    particle-step (the best of --repeat runs, as the machine's other load only ever slows a
    run down), compile time, and where a step goes."""
    from .bench import bench_scenes, run_case
    from .units import to_si

    if not to_si(args.duration, "[time]", "--duration") > 0.0:
        raise CrepeError(f"--duration {args.duration}: must be > 0 s")
    rows = {}
    for label, scene in bench_scenes(args.duration).items():
        case = run_case(label, scene, args.repeat)
        rows[label] = case.ns_per_particle_step
        print(f"{label:22s} {case.ns_per_particle_step:6.1f} ns/particle-step  ({case.steps} "
              f"steps x {case.particles} particles in {case.wall_time:.2f} s; compile/load "
              f"{case.compile_time:.2f} s)")
        print("    " + ", ".join(effect_cost(name, cost) for name, cost in case.effects.items()))
    ratio = rows["with self-contact"] / rows["without self-contact"]
    print(f"self-contact costs {ratio:.2f}x per particle-step")
    print("(indented, in ns/particle-step: each force effect timed alone on the state the best "
          "run left, and the rest of the step: particle update with the blade, reel and "
          "records, ~0 where the effects timed alone took as long as the whole step: timing "
          "noise; n = sublayers of the elasto-plastic web)")


def effect_cost(name: str, cost: float) -> str:
    """One part of a step's cost as bench prints it. The rest of the step is the whole
    step's cost less the effects timed alone; timing noise can make that negative."""
    from .bench import REST

    if name == REST and cost < 0.0:
        return f"{name} ~0"
    return f"{name} {cost:.1f}"


UNIT_DIMENSIONS = {"m/s": "[length]/[time]", "1": "", "rad": "angle", "N/m": "[mass]/[time]**2",
                   "kg/m2": "[mass]/[length]**2", "Pa": "[mass]/[length]/[time]**2",
                   "Pa.s": "[mass]/[length]/[time]", "s": "[time]", "": ""}


def unit_settings(items: list[str], allowed: tuple[str, ...] | None = None,
                  what: str = "an input or parameter of the unit") -> dict[str, float]:
    """``NAME=VALUE`` settings of CrepingUnit inputs and parameters (or of the ``allowed``
    ones, ``what`` they are), converted to SI."""
    from .scene import parse_override_args
    from .unit import BY_NAME, bare_number_warning
    from .units import to_si

    known = allowed or tuple(v for v, x in BY_NAME.items() if x.causality != "output")
    values = {}
    for name, raw in parse_override_args(items, "--set", "NAME=VALUE").items():
        variable = BY_NAME.get(name)
        if name not in known:
            raise CrepeError(f"--set {name}: not {what} ({', '.join(known)})")
        values[name] = to_si(raw, UNIT_DIMENSIONS[variable.unit], name, "--set")
        untypical = bare_number_warning(name, raw, values[name])
        if untypical:
            warnings.warn(f"--set {name}={raw}: {untypical}", UserWarning, stacklevel=2)
        if variable.integer:
            if values[name] != int(values[name]):
                raise CrepeError(f"--set {name}={raw}: {name} is an integer "
                                 f"({variable.description})")
            values[name] = int(values[name])
    return values


def table_material_settings(items: list[str]) -> dict[str, float]:
    """The material a response table is made for: the unit's defaults with ``--set``
    settings of material parameters, checked as the unit checks its parameters."""
    from .fmi import start_values
    from .unit import MATERIAL, VARIABLES, UnitInputError, check_parameters, default_material

    settings = unit_settings(items, MATERIAL, "a material parameter: a response table covers "
                             "every input and is made for one material")
    material = default_material() | settings
    try:
        check_parameters(start_values(VARIABLES) | material)
    except UnitInputError as exc:
        raise CrepeError(f"--set: {exc}") from None
    return material


def table_grid_settings(items: list[str]) -> dict[str, list[float]]:
    """The grid of a response table: DEFAULT_GRID with the ``--axis NAME=VALUES`` axes given
    (``"creping_angle=75, 80, 85 deg"``: the last value's unit applies to bare numbers; or a
    TOML list), in SI, checked before anything runs."""
    from .response_table import DEFAULT_GRID, check_grid
    from .scene import parse_override_args
    from .unit import BY_NAME, INPUTS
    from .units import to_si

    grid = dict(DEFAULT_GRID)
    for name, raw in parse_override_args(items, "--axis", "INPUT=VALUES").items():
        if name not in INPUTS:
            raise CrepeError(f"--axis {name}: not an input of the unit ({', '.join(INPUTS)})")
        dimension = UNIT_DIMENSIONS[BY_NAME[name].unit]
        grid[name] = [to_si(value, dimension, name, "--axis") for value in axis_values(raw)]
    try:
        check_grid(grid)
    except ValueError as exc:
        raise CrepeError(f"--axis: {exc}") from None
    return grid


def axis_values(raw: object) -> list:
    """``"75, 80, 85 deg"`` -> ``["75 deg", "80 deg", "85 deg"]``; a list as it is."""
    if isinstance(raw, list):
        return raw
    parts = [part.strip() for part in str(raw).split(",")]
    unit = parts[-1].lstrip("+-0123456789.eE ").strip()
    return [f"{part} {unit}".strip() if is_number(part) else part for part in parts]


def is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def command_unit_eval(args: argparse.Namespace) -> None:
    """Evaluate the CrepingUnit once at the given inputs, as the FMU would; print JSON, with
    the inputs the outputs were computed at (clamped into the valid range, as warned)."""
    from .unit import BY_NAME, CrepingUnit, UnitInputError

    unit = CrepingUnit()
    unit.values.update(unit_settings(args.set))
    try:
        messages = unit.initialize(0.0)
    except UnitInputError as exc:
        raise CrepeError(f"--set: {exc}") from None
    errors = [text for level, text in messages if level == "error"]
    for text in (text for level, text in messages if level != "error"):
        print(f"warning: {text}", file=sys.stderr)
    if errors:
        raise CrepeError(errors[0])
    print(json.dumps({name: unit.inputs.get(name, unit.values[name]) for name in BY_NAME},
                     indent=1))


def command_unit_table(args: argparse.Namespace) -> None:
    """Build the CrepingUnit's response table (fidelity 0) with the particle model."""
    from .response_table import build_table, grid_points

    workers = local_workers(args)
    material = table_material_settings(args.set)
    grid = table_grid_settings(args.axis)
    command = "crepe unit table " + " ".join(
        [f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items()
         if k in ("fidelity", "workers", "work_dir", "output", "scheduler") and v is not None]
        + [f'--set "{item}"' for item in args.set]
        + [f'--axis "{item}"' for item in args.axis])
    bar = tqdm(total=len(grid_points(grid)), unit="point", desc="response table")

    def update(done: int, total: int) -> None:
        bar.update(done - bar.n)

    try:
        table = build_table(Path(args.output), Path(args.work_dir), grid, args.fidelity,
                            material, workers, command, update, args.scheduler)
    finally:
        bar.close()
    nodes, computed = len(table["formed"]), table["nodes_computed"]
    print(f"{args.output}: {nodes} points ({computed} computed, {nodes - computed} stored), "
          f"{len(table['failures'])} failed, "
          f"{table['point_wall_time']:.0f} s of runs")


def stored_rows(path: str, check: Callable[[list], list], given_as: str = "--rows") -> list[dict]:
    """The particle runs an earlier study wrote to ``path`` (JSON), passed through ``check``
    (ValueError naming the first row it cannot use); CrepeError naming the argument
    ``given_as`` and the file otherwise."""
    try:
        return check(json.loads(Path(path).read_text()))
    except (UnicodeDecodeError, json.JSONDecodeError, AttributeError, TypeError) as exc:
        raise CrepeError(f"{given_as} {path}: not the JSON of a study ({exc})") from None
    except ValueError as exc:
        raise CrepeError(f"{given_as} {path}: {exc}") from None
    except OSError as exc:
        raise CrepeError(f"{given_as} {path}: cannot read it ({exc.strerror})") from None


def report_files(output: str) -> tuple[Path, Path]:
    """(the markdown report, the JSON of its rows written beside it) of ``crepe unit
    accuracy`` and ``table-error``, checked writable before anything runs; a ``-o`` ending in
    .json is refused: the rows (hours of runs) would be overwritten by the report."""
    report = Path(output)
    if report.suffix.lower() == ".json":
        raise CrepeError(f"-o {output}: the report is markdown, and the JSON of its rows is "
                         f"written beside it as {report.with_suffix('.json')}: the report "
                         f"would overwrite the rows; give a .md file, e.g. -o "
                         f"{report.with_suffix('.md')}")
    rows = report.with_suffix(".json")
    writable_outputs(("-o", output), ("-o (its rows)", str(rows)))
    return report, rows


def command_unit_accuracy(args: argparse.Namespace) -> None:
    """Cost and error of every fidelity against the reference, at points off the grid."""
    from .response_table import OFF_GRID, accuracy_markdown, accuracy_study, reused_live_rows

    live_rows = None
    command = f"crepe unit accuracy --workers {args.workers} -o {args.output}"
    if args.rows:
        command = f"crepe unit accuracy --rows {args.rows} -o {args.output}"
        live_rows = stored_rows(args.rows, lambda rows: reused_live_rows(rows, OFF_GRID))
    output, rows_file = report_files(args.output)
    rows = accuracy_study(workers=args.workers, live_rows=live_rows)
    rows_file.write_text(json.dumps(rows, indent=1))  # every run, in full
    text = accuracy_markdown(rows, command, reused_from=args.rows)
    output.write_text(text)
    print(text)


def command_unit_table_error(args: argparse.Namespace) -> None:
    """How far a response table's interpolation is from the particle model, at points spread
    over the table's window, run at the table's own fidelity and material."""
    from .response_table import (
        check_table,
        interpolation_markdown,
        interpolation_study,
        provenance,
        reused_model_rows,
        table_path,
        window_points,
        with_interpolation,
    )

    workers = local_workers(args)
    name = args.table or str(table_path())
    try:
        table = check_table(name)
    except ValueError as exc:
        raise CrepeError(str(exc)) from None
    command = " ".join(["crepe unit table-error", *([args.table] if args.table else []),
                        "-o", args.output])
    output, rows_file = report_files(args.output)
    if args.rows:
        command += f" --rows {args.rows}"
        rows = stored_rows(args.rows, lambda rows: reused_model_rows(rows, table))
    else:
        command += f" --points {args.points} --seed {args.seed}"
        points = window_points(table.window, args.points, args.seed)
        bar = tqdm(total=len(points), unit="run", desc="model runs")
        try:
            rows, computed = interpolation_study(table, points, args.work_dir, workers,
                                                 args.scheduler,
                                                 lambda done, total: bar.update(done - bar.n))
        finally:
            bar.close()
        print(f"{len(rows)} model runs ({computed} computed, {len(rows) - computed} stored in "
              f"{Path(args.work_dir) / 'points'})")
    rows_file.write_text(json.dumps(rows, indent=1))  # the model runs
    text = interpolation_markdown(with_interpolation(table, rows), command, provenance(table),
                                  args.rows)
    output.write_text(text)
    print(text)


def command_unit_bench(args: argparse.Namespace) -> None:
    """What the FMU costs: table-mode cycles/s, fast setpoints, start-up, cold compile."""
    from .unit_bench import bench, check_fmu

    if not Path(args.fmu).is_file():
        raise CrepeError(f"--fmu {args.fmu}: no such FMU; build it with python build_fmu.py")
    check_fmu(args.fmu)
    numbers = bench(args.fmu)
    print(json.dumps(numbers, indent=1))


def validation_parameters_help() -> str:
    """The validation cases' parameters, for ``crepe validate --help``."""
    from .validation import parameters_help

    return parameters_help()


def unit_settings_help() -> str:
    """The CrepingUnit's inputs and parameters, for ``crepe unit eval --help``."""
    from .unit import VARIABLES

    lines = ["inputs and parameters (NAME=VALUE: a bare number in the SI unit in "
             'parentheses, or a value with its unit, e.g. "yankee_speed=1500 m/min"):']
    for v in VARIABLES:
        if v.causality != "output":
            unit = f", {v.unit}" if v.unit else ""
            lines.append(f"  {v.name} ({v.causality}{unit}): {v.shown(v.start)}, valid "
                         f"{v.shown(v.minimum)} to {v.shown(v.maximum)}; {v.description}")
    return "\n".join(lines)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, as every user error is (``error: ...``,
    status 2, pointing to ``--help`` for the usage), and whose epilog may be made only when
    the help is shown (``epilog_source``), so that building the parser imports nothing
    heavy. The study scripts use it too."""

    def __init__(self, *args, epilog_source: Callable[[], str] | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.epilog_source = epilog_source

    def format_help(self) -> str:
        if self.epilog_source:
            self.epilog = self.epilog_source()
        return super().format_help()

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")

    def parse_args(self, args: list[str] | None = None,
                   namespace: argparse.Namespace | None = None) -> argparse.Namespace:
        """As argparse's, but stray words after a KEY=VALUE option's value are told as a
        value with a space in it that was not quoted (:meth:`unquoted_value`)."""
        given = sys.argv[1:] if args is None else list(args)
        parsed, extras = self.parse_known_args(given, namespace)
        if extras:
            self.error(self.unquoted_value(given)
                       or f"unrecognized arguments: {' '.join(extras)}")
        return parsed

    def unquoted_value(self, argv: list[str]) -> str | None:
        """The message for an option's KEY=VALUE whose value was split at a space (``--set
        numerics.duration=10 us``): the fewest following words that, joined to it, make
        the command line parse; else (two values split) the first value whose joined words
        leave fewest words over; None if no such value is found."""
        candidates = []
        for at in range(1, len(argv)):
            option, value = argv[at - 1], argv[at]
            if not option.startswith("--") or "=" not in value or value.startswith("-"):
                continue
            words = []
            for word in argv[at + 1:]:
                if word.startswith("-"):
                    break
                words.append(word)
                joined = " ".join([value, *words])
                left = self.left_over([*argv[:at], joined, *argv[at + 1 + len(words):]])
                if left == 0:
                    return self.quote(option, joined)
                candidates.append((left, at, option, joined))
        fewest = min(candidates, default=None)
        if fewest is not None and fewest[0] < self.left_over(argv):
            return self.quote(fewest[2], fewest[3])
        return None

    @staticmethod
    def quote(option: str, joined: str) -> str:
        """The message for a value that must be quoted."""
        return (f"{option} {joined}: the value seems to contain a space and must be quoted: "
                f'{option} "{joined}"')

    def left_over(self, argv: list[str]) -> float:
        """How many words of ``argv`` do not parse (inf if it does not parse at all;
        argparse's messages silenced)."""
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            try:
                return len(self.parse_known_args(argv)[1])
            except SystemExit:
                return math.inf


def count(minimum: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``minimum`` (argparse names the option if not)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {value}")
        return value

    return parse


class ShowVersion(argparse.Action):
    """``--version``: the package's version, the hash of its compiled code (which keys the
    kernel cache and response tables), the ``code_hash`` of all its modules (as summaries,
    checkpoints and FMU states record it) and the versions it runs on, for a bug report."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="print the version, the compiled code's hash, the code_hash "
                              "runs record and the versions of Python, numpy and numba, and "
                              "exit")

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        import platform

        import numba
        import numpy

        from . import __version__
        from .effects.compiled import source_tree_hash

        # code_hash as results.code_hash() gives it, without importing the kernels
        print(f"crepe_model {__version__} (compiled code {source_tree_hash()}), code_hash "
              f"{source_tree_hash(every_module=True)}, Python {platform.python_version()}, "
              f"numpy {numpy.__version__}, numba {numba.__version__}")
        parser.exit()


def parser() -> argparse.ArgumentParser:
    """The argument parser: one ``add_<command>_parser`` per subcommand."""
    p = Parser(prog="crepe", description="Particle-dynamics creping simulator")
    p.add_argument("--version", action=ShowVersion)
    sub = p.add_subparsers(dest="command", required=True)
    for add in (add_run_parser, add_check_parser, add_demo_parser, add_plot_parser,
                add_validate_parser, add_compare_parser, add_sweep_parser, add_bench_parser,
                add_unit_parser):
        add(sub)
    return p


OVERWRITE_HELP = ("replace the run of another scene that DIR holds (without it, such a DIR is "
                  "refused; the same scene is always run again into its DIR)")


def add_run_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe run``: run a scene file."""
    run = sub.add_parser("run", help="run a scene file")
    run.add_argument("scene")
    run.add_argument("-o", "--output", help="results directory (default runs/<scene name>)")
    run.add_argument("--summary", help="also write the summary JSON to this file (DIR keeps "
                                       "its summary.json)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help='override a scene value, e.g. --set "blade.angle=90 deg"')
    run.add_argument("--plots", action="store_true", help="write the plots too")
    run.add_argument("--resume", action="store_true",
                     help="go on from the newest checkpoint in DIR (a stopped run's, or "
                          "--checkpoint-every's), to the records of an unstopped run")
    run.add_argument("--checkpoint-every", metavar="TIME",
                     help='save the run\'s state that often (wall time, e.g. "10 min"), for '
                          "--resume after a kill or crash")
    run.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    run.set_defaults(func=command_run)


def add_check_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe check``: what a scene will run and cost."""
    check = sub.add_parser("check", help="what a scene will run and cost, before running it")
    check.add_argument("scene")
    check.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help='override a scene value, e.g. --set "blade.angle=90 deg"')
    check.add_argument("--calibration-steps", type=count(1), default=10_000,
                       help="steps timed to estimate the cost (default 10000)")
    check.set_defaults(func=command_check)


def add_demo_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe demo``: the built-in example."""
    demo = sub.add_parser("demo", help="run the built-in example (Fig. 2.10) and plot it")
    demo.add_argument("-o", "--output", default="runs/demo")
    demo.add_argument("--resume", action="store_true",
                      help="go on from the checkpoint a stopped demo left in DIR/interrupted")
    demo.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    demo.set_defaults(func=command_demo)


def add_plot_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe plot``: plot a results directory."""
    plot = sub.add_parser("plot", help="plot a results directory")
    plot.add_argument("directory")
    plot.set_defaults(func=command_plot)


def add_validate_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe validate``: a validation case."""
    val = sub.add_parser("validate", help="run a validation case",
                         epilog_source=validation_parameters_help,
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    val.add_argument("case", help="max-force, buckle-delamination or cantilever")
    val.add_argument("--param", action="append", default=[], metavar="KEY=VALUE")
    val.add_argument("--json", help="write the report as JSON")
    val.add_argument("--plot", help="write the load-deflection curve (cantilever) as PNG")
    val.set_defaults(func=command_validate)


def add_compare_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe compare``: a run's tensile test against laboratory curves."""
    compare = sub.add_parser("compare", help="a run's tensile test against a laboratory curve")
    compare.add_argument("run", help="results directory of a run with [tensile_test]")
    compare.add_argument("lab", nargs="+", help="CSV, one per specimen: 'strain [%%]' and "
                         "'stress [MPa]' or 'tension [N/m]'")
    compare.add_argument("--json", help="write the figures as JSON")
    compare.add_argument("--plot", help="write both curves as PNG")
    compare.set_defaults(func=command_compare)


def add_sweep_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe sweep``: a parametric study."""
    sweep = sub.add_parser("sweep", help="run a parametric study (resumable)")
    sweep.add_argument("sweep", help="sweep file: base scene and [vary] lists")
    sweep.add_argument("-o", "--output", help="results directory (default runs/<sweep name>)")
    sweep.add_argument("--workers", type=count(1), default=None,
                       help="local worker processes (default: one per core; not with "
                            "--scheduler)")
    sweep.add_argument("--scheduler", help="a Dask scheduler address, e.g. tcp://host:8786")
    sweep.add_argument("--design", help="override the sweep file's design: product (the "
                                        "Cartesian product) or one_at_a_time (each key alone "
                                        "from the base scene)")
    sweep.add_argument("--dry-run", action="store_true",
                       help="list the points, stored or to run, with the creping time of "
                            "those to run (calibrated as crepe check does); run nothing")
    sweep.set_defaults(func=command_sweep)


def add_bench_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe bench``: the engine's cost."""
    bench = sub.add_parser("bench", help="benchmark the engine on the Fig. 2.10 scene (with "
                           "and without self-contact) and the Fig. 3.7 elasto-plastic one")
    bench.add_argument("--duration", default="200 us", help='simulated time (default "200 us")')
    bench.add_argument("--repeat", type=count(1), default=3,
                       help="runs per case, the best kept (default 3)")
    bench.set_defaults(func=command_bench)


def add_unit_parser(sub: argparse._SubParsersAction) -> None:
    """``crepe unit``: the CrepingUnit without an FMU, one ``add_unit_<command>_parser`` per
    subcommand."""
    unit = sub.add_parser("unit", help="the CrepingUnit (the FMU's model) without an FMU")
    unit_sub = unit.add_subparsers(dest="unit_command", required=True)
    for add in (add_unit_eval_parser, add_unit_table_parser, add_unit_accuracy_parser,
                add_unit_table_error_parser, add_unit_bench_parser):
        add(unit_sub)


def add_unit_eval_parser(unit_sub: argparse._SubParsersAction) -> None:
    """``crepe unit eval``: outputs at one setpoint."""
    evaluate = unit_sub.add_parser("eval", help="outputs at one setpoint, as JSON",
                                   epilog_source=unit_settings_help,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    evaluate.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                          help='an input or parameter, e.g. --set "yankee_speed=1500 m/min" '
                               "--set fidelity=1")
    evaluate.set_defaults(func=command_unit_eval)


def add_unit_table_parser(unit_sub: argparse._SubParsersAction) -> None:
    """``crepe unit table``: build the response table."""
    table = unit_sub.add_parser("table", help="build the response table of fidelity 0")
    table.add_argument("-o", "--output", default="runs/response_table/response_table.json",
                       help="the table file (default runs/response_table/response_table.json; "
                            "build_fmu.py --table FILE ships it)")
    table.add_argument("--fidelity", type=int, default=2, choices=(1, 2, 3),
                       help="fidelity of the particle runs at the nodes (default 2, standard, "
                            "as the packaged table)")
    table.add_argument("--workers", type=count(1), default=None,
                       help="local worker processes (default: one per core; not with "
                            "--scheduler)")
    table.add_argument("--work-dir", default="runs/response_table",
                       help="where finished grid points are kept (resumable)")
    table.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help='a material parameter the table is made for, e.g. --set '
                            '"youngs_modulus=2 GPa" (build_fmu.py --table ships the table)')
    table.add_argument("--axis", action="append", default=[], metavar="INPUT=VALUES",
                       help='the nodes of one input\'s axis, e.g. --axis "creping_angle=75, '
                            '80, 85 deg": more nodes, or a table for an operating window '
                            "(inputs outside it are clamped to it); default 3 nodes over the "
                            "valid range")
    table.add_argument("--scheduler", help="a Dask scheduler address, e.g. tcp://host:8786 "
                                           "(the nodes run on that cluster)")
    table.set_defaults(func=command_unit_table)


def add_unit_accuracy_parser(unit_sub: argparse._SubParsersAction) -> None:
    """``crepe unit accuracy``: cost and error of each fidelity."""
    accuracy = unit_sub.add_parser("accuracy", help="cost and error of each fidelity")
    accuracy.add_argument("-o", "--output", default="runs/fidelity.md",
                          help="the markdown report (default runs/fidelity.md); the JSON of "
                               "its runs is written beside it, as FILE.json")
    accuracy.add_argument("--workers", type=count(1), default=os.cpu_count() or 1)
    accuracy.add_argument("--rows", metavar="FILE.json",
                          help="take the particle runs from an earlier study's JSON (written "
                               "next to its -o file) and evaluate only the table again")
    accuracy.set_defaults(func=command_unit_accuracy)


def add_unit_table_error_parser(unit_sub: argparse._SubParsersAction) -> None:
    """``crepe unit table-error``: a table against the model."""
    table_error = unit_sub.add_parser(
        "table-error", help="how far a response table is from the particle model, inside "
                            "its window")
    table_error.add_argument("table", nargs="?",
                             help="the table file (default: the packaged one)")
    table_error.add_argument("--points", type=count(1), default=8,
                             help="model runs, spread over the table's window (default 8)")
    table_error.add_argument("--seed", type=int, default=0)
    table_error.add_argument("--workers", type=count(1), default=None,
                             help="local worker processes (default: one per core; not with "
                                  "--scheduler)")
    table_error.add_argument("--scheduler", help="a Dask scheduler address")
    table_error.add_argument("--work-dir", default="runs/table_error",
                             help="where finished model runs are kept: a killed study resumes "
                                  "from them (default runs/table_error)")
    table_error.add_argument("--rows", metavar="FILE.json",
                             help="take the model runs from an earlier report's JSON (written "
                                  "next to its -o file) and interpolate only this table")
    table_error.add_argument("-o", "--output", default="runs/table_error.md",
                             help="the markdown report (default runs/table_error.md); the "
                                  "JSON of its runs is written beside it, as FILE.json")
    table_error.set_defaults(func=command_unit_table_error)


def add_unit_bench_parser(unit_sub: argparse._SubParsersAction) -> None:
    """``crepe unit bench``: what the FMU costs."""
    unit_bench = unit_sub.add_parser("bench", help="what the FMU costs, through fmpy")
    unit_bench.add_argument("--fmu", default="dist/CrepingUnit.fmu",
                            help="the CrepingUnit FMU to measure (default "
                                 "dist/CrepingUnit.fmu, as python build_fmu.py writes it)")
    unit_bench.set_defaults(func=command_unit_bench)


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings as ``warning: <message>`` lines on stderr, without source locations, on a
    line of their own above any progress bar."""
    tqdm.write(f"warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point: the command's function under :func:`run_command`."""
    args = parser().parse_args(argv)
    return run_command(lambda: args.func(args))


def run_command(command: Callable[[], int | None]) -> int:
    """Run a command (the CLI's, or a study script's ``main``): user errors print one line
    and give status 2; Ctrl-C (130) and SIGTERM (143) stop it keeping what was computed.
    Standard output goes out line by line, into a pipe too (``crepe sweep --dry-run | tee``)."""
    warnings.showwarning = show_warning
    if callable(getattr(sys.stdout, "reconfigure", None)):
        sys.stdout.reconfigure(line_buffering=True)
    previous = signal.signal(signal.SIGTERM, stop_like_ctrl_c)
    STOPPED_BY[0] = signal.SIGINT  # until SIGTERM says otherwise (a script's second command)
    try:
        return command() or 0
    except UserInterruptError as error:
        print(error, file=sys.stderr)  # its message says what was stopped and what is kept
        return stopped_status()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return stopped_status()
    except CrepeError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (crepe check | head): nothing to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error
        return 141
    except OSError as error:  # a file the user named that cannot be read or written
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
