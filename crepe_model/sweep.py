"""Parametric studies (Tables 2.1 and 3.1): the Cartesian product of scene overrides, run in
local processes or on a Dask cluster, resumable, with the thesis's impact factors.

A sweep file (TOML) names a base scene and the values to vary::

    base = "fig3_7_creping_ratio.toml"   # relative to the sweep file, or absolute
    [vary]
    "blade.angle" = ["80 deg", "90 deg"]
    "process.creping_ratio" = [0.2, 0.3]

A ``[tie.KEY]`` table makes other scene keys move with the varied key ``KEY``: each tied list
has one value per value of ``KEY``, taken at the same position (the thesis's E2 = 0.1 E1, or
G_IC = G_IIC)::

    [vary]
    "web.youngs_modulus" = ["100 MPa", "1 GPa"]
    [tie."web.youngs_modulus"]
    "web.plasticity.plastic_modulus" = ["10 MPa", "100 MPa"]

Tied keys add no points; their impact is reported under the key they follow.

``design = "one_at_a_time"`` runs each varied key over its values with every other key at the
base scene's value (2 points per key for min/max pairs, instead of 2^keys): the thesis's own
way, by its worked example (E alone moving lambda 0.512 -> 1.1 mm), and a cheap screening
before a full product. ``design = "product"`` (the default) is the Cartesian product.

Each point's summary is stored as ``points/<scene hash>.json``, written atomically; a
restarted sweep loads finished points instead of running them again. The impact factor of a
parameter on an output is (relative change of the output) / (relative change of the
parameter) from its minimum to its maximum (Table 2.1), averaged over the combinations of the
other parameters (one pair per key in the one-at-a-time design).
"""

import csv
import dataclasses
import itertools
import json
import math
import signal
import statistics
import tomllib
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from .errors import CrepeError, UserInterruptError
from .results import writable_directory, write_atomically
from .scene import load_scene, plain, resolved_dict, scene_hash

DESIGNS = ("product", "one_at_a_time")
"""How the points are laid out: the Cartesian product, or one key at a time from the base."""

OUTPUTS = ("wavelength", "amplitude", "creping_force_mean", "stretch", "initial_modulus")
"""Summary keys whose impact factors are tabulated (those a run produced)."""


@dataclass(frozen=True)
class Sweep:
    """A resolved sweep: the base scene file, the values of each varied key, the keys
    tied to a varied key (one value per value of that key) and the design (DESIGNS)."""

    base: Path
    vary: dict[str, list]
    source: Path
    tie: dict[str, dict[str, list]] = field(default_factory=dict)
    design: str = "product"

    def points(self) -> list[dict]:
        """The points as scene overrides, with the tied keys: every combination of the varied
        values (product), or each key's values alone (one_at_a_time)."""
        keys = list(self.vary)
        if self.design == "one_at_a_time":
            return [self.setting(key, i) for key in keys for i in range(len(self.vary[key]))]
        points = []
        for indices in itertools.product(*(range(len(self.vary[k])) for k in keys)):
            point = {}
            for key, i in zip(keys, indices, strict=True):
                point |= self.setting(key, i)
            points.append(point)
        return points

    def setting(self, key: str, i: int) -> dict:
        """The overrides of value i of a varied key: the key and the keys tied to it."""
        return {key: self.vary[key][i]} | {
            tied: values[i] for tied, values in self.tie.get(key, {}).items()}

    def override_keys(self) -> list[str]:
        """Every scene key a point may override, varied and tied, in the file's order."""
        return list(dict.fromkeys(k for key in self.vary for k in self.setting(key, 0)))

    def label(self, key: str) -> str:
        """A varied key as the impact table names it, with the keys tied to it."""
        tied = list(self.tie.get(key, {}))
        return f"{key} (with {', '.join(tied)})" if tied else key


def load_sweep(path: str | Path, design: str | None = None) -> Sweep:
    """Read and check a sweep file; every point's scene is validated before anything runs.
    ``design``, if given, replaces the file's."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CrepeError(f"{path}: sweep file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise CrepeError(f"{path}: invalid TOML: {exc}") from None
    unknown = sorted(set(data) - {"base", "vary", "tie", "design"})
    if unknown:
        raise CrepeError(f"{path}: unknown key(s) {unknown}; a sweep has base, [vary], "
                         "optionally [tie.KEY] tables and design")
    if not isinstance(data.get("base"), str):
        raise CrepeError(f'{path}: base = "scene.toml" (a path) is required')
    base = Path(data["base"])
    return make_sweep(base if base.is_absolute() else path.parent / base, data.get("vary"),
                      data.get("tie", {}), design or data.get("design", "product"), path)


def make_sweep(base: str | Path, vary: object, tie: object = None, design: str = "product",
               source: str | Path | None = None) -> Sweep:
    """A checked sweep over the scene file ``base`` (a sweep file's contents, or a script's
    arguments; ``source`` names it in messages); every point's scene is validated before
    anything runs."""
    base = Path(base)
    source = Path(source) if source is not None else base
    if design not in DESIGNS:
        raise CrepeError(f"{source}: design = {design!r} (in the file or --design): expected "
                         f"one of {', '.join(repr(d) for d in DESIGNS)}")
    vary, tie = plain(vary), plain(tie or {})  # numpy's arrays and numbers as Python's
    if not isinstance(vary, dict) or not vary:
        raise CrepeError(f"{source}: [vary] must map dotted scene keys to lists of values")
    for key, values in vary.items():
        if not isinstance(values, list) or not values:
            raise CrepeError(f'{source}: [vary] "{key}" = {values!r}: expected a non-empty list')
    sweep = Sweep(base, vary, source, check_ties(source, vary, tie), design)
    for point in sweep.points():
        load_scene(base, point)  # a bad key or value is refused here, before any run
    return sweep


def check_ties(path: Path, vary: dict[str, list], tie) -> dict[str, dict[str, list]]:
    """[tie.KEY] tables: KEY is varied, each tied key appears once, one value per KEY value."""
    if not isinstance(tie, dict):
        raise CrepeError(f'{path}: tie must be tables [tie."varied.key"]')
    seen: set[str] = set()
    for leader, tied in tie.items():
        if leader not in vary:
            raise CrepeError(f'{path}: [tie."{leader}"]: "{leader}" is not a key of [vary]')
        if not isinstance(tied, dict) or not tied:
            raise CrepeError(f'{path}: [tie."{leader}"] must map dotted scene keys to lists')
        for key, values in tied.items():
            if key in vary or key in seen:
                raise CrepeError(f'{path}: [tie."{leader}"] "{key}" is already varied or tied')
            seen.add(key)
            if not isinstance(values, list) or len(values) != len(vary[leader]):
                raise CrepeError(
                    f'{path}: [tie."{leader}"] "{key}" = {values!r}: expected a list of '
                    f'{len(vary[leader])} values, one per value of "{leader}"')
    return tie


def run_point(base: str, overrides: dict) -> dict:
    """Run one point (creping, and the tensile test if the scene has one); its summary."""
    from .api import run

    scene = load_scene(base, overrides)  # its warnings name the point, not just the base
    return run(dataclasses.replace(scene, source=f"{scene.source} (point "
                                                 f"{json.dumps(overrides)})"),
               progress=False).summary


@dataclass
class SweepOutcome:
    """Every finished point's overrides and summary, how many were computed or cached, and
    the points that failed (overrides, message): they are not stored, so a rerun retries them."""

    rows: list[dict]
    computed: int
    cached: int
    failed: list[tuple[dict, str]] = field(default_factory=list)

    @property
    def total(self) -> int:
        """Distinct scenes in the sweep (two points may resolve to one scene)."""
        return self.computed + self.cached + len(self.failed)


def start_worker(workers: int) -> None:
    """A local worker process: its share of the cores for the tensile pulls; Ctrl-C is the
    parent's to handle (it stops the workers), so a worker does not print a traceback, and
    SIGTERM ends a worker at once (the CLI's own handler is not inherited)."""
    from .tensile import share_pull_threads

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    share_pull_threads(workers)


def stop_local_workers(pool) -> None:
    """Cancel what is queued and terminate the running workers at once (their points are not
    stored: the parent stores a point only when it is finished)."""
    running = list((getattr(pool, "_processes", None) or {}).values())  # gone after shutdown
    pool.shutdown(wait=False, cancel_futures=True)
    for process in running:
        process.terminate()


@contextmanager
def worker_pool(workers: int, scheduler: str | None):
    """(submit(fn, *args) -> future, as_completed) on local processes or a Dask cluster.
    Leaving it on Ctrl-C cancels the queued points; local workers are terminated, while a
    Dask worker finishes a point it has started (Dask does not interrupt a running task) and
    its result is dropped."""
    if scheduler:
        from dask.distributed import Client, as_completed

        try:
            client = Client(scheduler, timeout="30s")
        except (ValueError, OSError) as exc:  # a malformed address, or nothing listening
            raise CrepeError(
                f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc}); give "
                "the address a running 'dask scheduler' prints, e.g. tcp://127.0.0.1:8786"
            ) from None
        submitted = []

        def submit(fn, *args):
            submitted.append(client.submit(fn, *args, pure=False))
            return submitted[-1]

        try:
            yield submit, as_completed
        except KeyboardInterrupt:
            client.cancel(submitted)
            raise
        finally:
            client.close()
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=workers, initializer=start_worker,
                               initargs=(workers,))
    try:
        yield pool.submit, as_completed
    except KeyboardInterrupt:
        stop_local_workers(pool)
        raise
    finally:
        pool.shutdown()


def planned_points(sweep: Sweep, points_dir: Path) -> tuple[list[tuple[str, dict]], dict]:
    """(the distinct scenes still to run, as (scene hash, overrides); the stored results by
    scene hash)."""
    todo, done = [], {}
    for point in sweep.points():
        key = scene_hash(load_scene(sweep.base, point))
        stored = points_dir / f"{key}.json"
        if stored.exists():
            done[key] = json.loads(stored.read_text())
        elif all(key != k for k, _ in todo):  # two points may resolve to one scene
            todo.append((key, point))
    return todo, done


def run_sweep(sweep: Sweep, out_dir: Path, workers: int = 1, scheduler: str | None = None,
              progress: Callable[[int, int], None] | None = None) -> SweepOutcome:
    """Run every point not stored yet; store each as it finishes (the output directory is
    checked to be writable first: no point is computed for nothing)."""
    points_dir = writable_directory(Path(out_dir) / "points")
    todo, done = planned_points(sweep, points_dir)
    failed = []
    cached = len(done)
    total = cached + len(todo)
    if progress is not None:
        progress(cached, total)
    if todo:
        try:
            with worker_pool(workers, scheduler) as (submit, completed):
                futures = {submit(run_point, str(sweep.base), point): (key, point)
                           for key, point in todo}
                for future in completed(futures):
                    key, point = futures[future]
                    try:
                        record = {"overrides": point, "summary": future.result()}
                    except CrepeError as error:
                        failed.append((point, str(error)))
                        continue
                    write_atomically(points_dir / f"{key}.json", json.dumps(record, indent=1))
                    done[key] = record
                    if progress is not None:
                        progress(len(done), total)
        except KeyboardInterrupt:
            error = UserInterruptError(
                f"sweep interrupted: {len(done)} of {total} points are stored in {points_dir}; "
                "the same command resumes without computing them again")
            error.partial = SweepOutcome(stored_rows(sweep, done), len(done) - cached, cached,
                                         failed)
            raise error from None
    return SweepOutcome(stored_rows(sweep, done), len(todo) - len(failed), cached, failed)


def stored_rows(sweep: Sweep, done: dict) -> list[dict]:
    """The points-table rows of the stored points, in the sweep's order."""
    rows = []
    for point in sweep.points():
        key = scene_hash(load_scene(sweep.base, point))
        if key in done:
            rows.append({"point": key, **point, **done[key]["summary"]})
    return rows


def row_overrides(sweep: Sweep, row: dict) -> dict:
    """The scene overrides of a points-table row (its varied and tied keys)."""
    return {k: row[k] for k in sweep.override_keys() if k in row}


def parameter_value(sweep: Sweep, point: dict, key: str) -> float:
    """The SI value of a varied key at a point, read from the resolved scene (NaN where it is
    not a number, such as time_step = "auto")."""
    node = resolved_dict(load_scene(sweep.base, point))
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return float(node) if isinstance(node, int | float) else math.nan


def impact_pairs(sweep: Sweep, rows: list[dict]) -> dict[str, dict[str, list[float]]]:
    """Per varied key and output, the impact of every pair of points that differ only in
    that key: d(output)/output over d(param)/param, min to max (Table 2.1)."""
    table: dict[str, dict[str, list[float]]] = {}
    for key in sweep.vary:
        values = {row["point"]: parameter_value(sweep, row_overrides(sweep, row), key)
                  for row in rows}
        low, high = min(values.values()), max(values.values())
        if not (math.isfinite(low) and math.isfinite(high)) or high == low or low == 0.0:
            continue
        others = [k for k in sweep.vary if k != key]
        groups: dict[tuple, dict[str, dict]] = {}
        for row in rows:
            # a key a point leaves at the base scene's value counts as one more value
            group = groups.setdefault(tuple(json.dumps(row.get(k)) for k in others), {})
            if values[row["point"]] == low:
                group["low"] = row
            elif values[row["point"]] == high:
                group["high"] = row
        table[key] = {}
        for output in OUTPUTS:
            ratios = []
            for group in groups.values():
                a = group.get("low", {}).get(output)
                b = group.get("high", {}).get(output)
                if a is not None and b is not None and a != 0:
                    ratios.append(((b - a) / a) / ((high - low) / low))
            if ratios:
                table[key][output] = ratios
    return table


def trend_series(sweep: Sweep, rows: list[dict]
                 ) -> dict[str, dict[str, list[tuple[str, list[float], list[float]]]]]:
    """Per varied key and output, the output against the key's SI value: one series per
    combination of the other keys (its label, x sorted, y), as Figs. 2.12-2.13 and 3.7-3.8
    plot them. Points without the output (no crepe found) are left out, and so are keys given
    a single value (settings of the whole sweep, not trends)."""
    series: dict[str, dict[str, list[tuple[str, list[float], list[float]]]]] = {}
    trend_keys = [k for k, values in sweep.vary.items() if len(values) > 1]
    for key in trend_keys:
        others = [k for k in trend_keys if k != key]
        groups: dict[str, list[tuple[float, dict]]] = {}
        for row in rows:
            x = parameter_value(sweep, row_overrides(sweep, row), key)
            label = ", ".join(f"{k} = {row[k]}" for k in others if k in row) or "base"
            groups.setdefault(label, []).append((x, row))
        series[key] = {}
        for output in OUTPUTS:
            lines = []
            for label, points in groups.items():
                kept = sorted((x, row[output]) for x, row in points
                              if isinstance(row.get(output), int | float)
                              and math.isfinite(row[output]) and math.isfinite(x))
                if kept:
                    lines.append((label, [x for x, _ in kept], [y for _, y in kept]))
            if lines:
                series[key][output] = lines
    return series


def impact_factors(sweep: Sweep, rows: list[dict]) -> dict[str, dict[str, float]]:
    """Table 2.1 impact factors: the mean of :func:`impact_pairs` over the pairs."""
    return {key: {output: sum(ratios) / len(ratios) for output, ratios in outputs.items()}
            for key, outputs in impact_pairs(sweep, rows).items()}


def impact_markdown(sweep: Sweep, pairs: dict[str, dict[str, list[float]]]) -> str:
    """impact.md: the mean over the pairs (the thesis's number), then the median and how
    many pairs are positive (how settled its sign is)."""
    outputs = [o for o in OUTPUTS if any(o in v for v in pairs.values())]
    header = ["| parameter | " + " | ".join(outputs) + " |", "|---|" + "---|" * len(outputs)]

    def table(cell) -> list[str]:
        return header + [
            f"| {sweep.label(key)} | "
            + " | ".join(cell(row[o]) if o in row else "-" for o in outputs) + " |"
            for key, row in pairs.items()
        ]

    mean = table(lambda r: f"{100 * sum(r) / len(r):.1f}%")
    median = table(lambda r: f"{100 * statistics.median(r):.1f}% "
                             f"({sum(1 for x in r if x > 0)}/{len(r)})")
    design = ("each parameter alone, the others at the base scene's values"
              if sweep.design == "one_at_a_time"
              else "the Cartesian product of the parameters' values")
    if not outputs:
        return (f"Design: {design}.\n\nNo impact factors: they need a varied key that takes "
                "two or more numbers (a minimum and a maximum), and two points that differ "
                "only in it, with the outputs computed at both.\n")
    return (f"Design: {design}.\n\n"
            "Impact factors (relative change of the output over relative change of the "
            "parameter, minimum to maximum; Table 2.1), mean over the pairs of points that "
            "differ only in the parameter\n\n" + "\n".join(mean)
            + "\n\nMedian over the pairs (positive pairs / pairs)\n\n" + "\n".join(median)
            + "\n")


def write_tables(sweep: Sweep, outcome: SweepOutcome, out_dir: Path) -> list[Path]:
    """points.csv, points.parquet, impact.md, impact.png and trends.png in ``out_dir``."""
    out_dir = Path(out_dir)
    overrides = sweep.override_keys()
    columns = sorted({k for row in outcome.rows for k in row},
                     key=lambda k: (k not in ("point", *overrides), k))
    flat = [{k: (json.dumps(v) if isinstance(v, list | dict) else v) for k, v in row.items()}
            for row in outcome.rows]
    csv_path = out_dir / "points.csv"
    with csv_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(flat)
    import pyarrow as pa
    import pyarrow.parquet as pq

    parquet_path = out_dir / "points.parquet"
    pq.write_table(pa.table({c: [str(r[c]) if c in r and (isinstance(r[c], str) or c in overrides)
                                 else r.get(c) for r in flat] for c in columns}), parquet_path)
    pairs = impact_pairs(sweep, outcome.rows)
    md_path = out_dir / "impact.md"
    md_path.write_text(impact_markdown(sweep, pairs))
    from .plots import plot_impact, plot_trends

    written = [csv_path, parquet_path, md_path,
               plot_impact(impact_factors(sweep, outcome.rows), out_dir / "impact.png")]
    series = trend_series(sweep, outcome.rows)
    if series:  # some key takes more than one value
        written.append(plot_trends(series, out_dir / "trends.png"))
    return written


def read_points(sweep_dir: Path) -> list[dict[str, str]]:
    """The points of a finished sweep, as its points.csv holds them (strings), one or more."""
    path = Path(sweep_dir) / "points.csv"
    if not path.is_file():
        raise CrepeError(f"{sweep_dir}: not a finished sweep (no points.csv; make one with "
                         "`crepe sweep SWEEP.toml -o DIR`)")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise CrepeError(f"{path}: no points")
    return rows


def cell_number(row: dict[str, str], column: str, path: Path) -> float:
    """A points.csv cell as a float (NaN for an empty cell: no wavelength found)."""
    text = row[column]
    if text in ("", "None", None):
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise CrepeError(f"{path}: {column} = {text!r} is not a number") from None
