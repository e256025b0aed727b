"""The CrepingUnit's response table (fidelity 0): the particle model evaluated on a grid over
the valid input box, and multilinear interpolation in it. The table file records the
command, grid, fidelity, material and code version that made it. Interpolation is numpy
only: no numba kernel is compiled in table mode.

``crepe unit table`` builds it (:func:`build_table`); each grid point is stored under
``points/`` as it finishes, so an interrupted build resumes where it stopped.
"""

import bisect
import datetime
import hashlib
import itertools
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from . import __version__
from .errors import CrepeError, UserInterruptError
from .unit import (
    BY_NAME,
    FAST,
    FIDELITIES,
    INPUTS,
    RESPONSE,
    covers_valid_range,
    evaluate,
    in_range,
)

FORMAT = "crepe_model response table 1"
TABLE_FILE = "response_table.json"

DEFAULT_GRID: dict[str, list[float]] = {
    "yankee_speed": [15.0, 32.5, 50.0],  # 900, 1950, 3000 m/min
    "creping_ratio": [0.15, 0.275, 0.40],
    "creping_angle": [math.radians(a) for a in (70.0, 85.0, 100.0)],
    "adhesion_energy": [20.0, 63.245553203367585, 200.0],  # geometric: G enters as sqrt
    "basis_weight": [0.015, 0.020, 0.025],
}


CREPE_WEIGHT = 0.25
"""A crepe forms where the nodes that formed one carry at least this fraction of the
interpolation weight. Not 0.5: coarser runs miss crepes that finer runs find (off the grid:
fast 3 of 4, standard and reference 4 of 4), so a node without a detected crepe is weaker
evidence than one with. There the fast table's formed corners carried 39-48% of the weight
(0.5 missed all four crepes), the standard table's carry 56-74%."""


@dataclass
class ResponseTable:
    """Grid axes (SI, in INPUTS order), outputs on the grid (NaN where a run failed) and
    whether a crepe formed there; ``meta`` is the provenance record of the file. ``window``
    is the box the grid covers, (lowest, highest) node of each input."""

    axes: list[np.ndarray]
    outputs: np.ndarray  # (len(RESPONSE), n_points), C order over the axes
    formed: np.ndarray  # (n_points,), 1 formed, 0 not, NaN failed
    material: dict[str, float]
    meta: dict

    def __post_init__(self) -> None:
        shape = [a.size for a in self.axes]
        self._strides = np.array([int(np.prod(shape[k + 1:])) for k in range(len(shape))])
        self._corners = np.array(list(itertools.product((0, 1), repeat=len(shape))))
        self._axis_lists = [list(map(float, a)) for a in self.axes]
        wavy = np.array([name in ("crepe_wavelength", "crepe_amplitude") for name in RESPONSE])
        filled = np.nan_to_num(self.outputs, nan=0.0)  # failed nodes get zero weight anyway
        self._plain, self._wavy = filled[~wavy], filled[wavy]
        self._plain_names = [n for n, w in zip(RESPONSE, wavy, strict=True) if not w]
        self._wavy_names = [n for n, w in zip(RESPONSE, wavy, strict=True) if w]
        self._ok = np.isfinite(self.formed)
        self._formed = np.where(self._ok, self.formed, 0.0)
        self.window = {name: (axis[0], axis[-1])
                       for name, axis in zip(INPUTS, self._axis_lists, strict=True)}

    def interpolate(self, inputs: dict[str, float]) -> tuple[dict[str, float], bool]:
        """Multilinear interpolation at ``inputs`` (inside the grid's box). Failed nodes are
        left out (the weights of the others renormalised); wavelength and amplitude are
        interpolated over the nodes where a crepe formed, and a crepe forms where those
        nodes carry at least CREPE_WEIGHT of the weight."""
        lower, fraction = [], []
        for name, axis in zip(INPUTS, self._axis_lists, strict=True):
            x = inputs[name]
            i = min(max(bisect.bisect_right(axis, x) - 1, 0), len(axis) - 2)
            lower.append(i)
            fraction.append(min(max((x - axis[i]) / (axis[i + 1] - axis[i]), 0.0), 1.0))
        frac = np.array(fraction)
        weights = np.where(self._corners == 1, frac, 1.0 - frac).prod(axis=1)
        nodes = (np.array(lower) + self._corners) @ self._strides
        w = np.where(self._ok[nodes], weights, 0.0)
        total = w.sum()
        if total <= 0.0:
            raise ValueError(f"no grid node around {inputs} has a result")
        formed = self._formed[nodes]
        wavy_w = w * formed
        wavy_total = wavy_w.sum()
        response = dict(zip(self._plain_names, (self._plain[:, nodes] @ w) / total,
                            strict=True))
        crepe = wavy_total >= CREPE_WEIGHT * total
        wavy = (self._wavy[:, nodes] @ wavy_w) / wavy_total if crepe else (0.0, 0.0)
        response.update(zip(self._wavy_names, wavy, strict=True))
        return {name: float(response[name]) for name in RESPONSE}, bool(crepe)


def table_path() -> Path:
    return Path(str(resources.files("crepe_model") / "data" / TABLE_FILE))


def read_table_file(path: str | Path | None = None) -> dict:
    """The contents of a response table file (the packaged one by default); ValueError
    naming the file if it is not one."""
    path = Path(path or table_path())
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read a response table ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT!r} file")
    return data


def table_material(path: str | Path | None = None) -> dict[str, float]:
    """The material parameters a table file was computed for: the CrepingUnit's start values
    for them, so that a unit starts in table mode with the table it carries."""
    return {name: float(value) for name, value in read_table_file(path)["material"].items()}


def load_table(path: str | Path | None = None) -> ResponseTable:
    """Read a response table file (the packaged one by default)."""
    data = read_table_file(path)
    try:
        axes = [np.array(data["axes"][name], dtype=float) for name in INPUTS]
        nodes = int(np.prod([a.size for a in axes]))
        for name, values in [*((n, data["outputs"][n]) for n in RESPONSE),
                             ("formed", data["formed"])]:
            if len(values) != nodes:
                raise ValueError(f"{name} has {len(values)} values for a grid of {nodes} nodes")
        outputs = np.array([[math.nan if x is None else x for x in data["outputs"][name]]
                            for name in RESPONSE], dtype=float)
        formed = np.array([math.nan if x is None else x for x in data["formed"]], dtype=float)
        material = {name: float(value) for name, value in data["material"].items()}
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path or table_path()}: malformed response table: {exc}") from None
    return ResponseTable(axes, outputs, formed, material, data)


def provenance(table: ResponseTable) -> str:
    """One line on what a table is: fidelity, nodes, date, material and, if it covers less
    than the valid box, its operating window (display units)."""
    m = table.material
    window = "; ".join(f"{name} {BY_NAME[name].shown(low)} to {BY_NAME[name].shown(high)}"
                       for name, (low, high) in table.window.items()
                       if not covers_valid_range(name, low, high))
    return (f"{table.meta['fidelity_name']}-fidelity response table of {table.formed.size} "
            f"nodes, made {table.meta['created'][:10]}, for E1 = {m['youngs_modulus'] / 1e6:g} "
            f"MPa, E2 = {m['plastic_modulus'] / 1e6:g} MPa, sigma_y = "
            f"{m['yield_stress'] / 1e6:g} MPa, mu = {m['viscosity']:g} Pa s, G_IIC/G_IC = "
            f"{m['mode_ratio']:g}" + (f"; operating window: {window}" if window else ""))


def check_table(path: str | Path) -> ResponseTable:
    """A table file fit to ship in an FMU: readable, its outputs on a grid inside the valid
    box, made for valid material parameters. ValueError naming the file otherwise."""
    from .fmi import start_values
    from .unit import MATERIAL, VARIABLES, check_parameters

    table = load_table(path)
    try:
        check_grid(table.meta["axes"])
        if set(table.material) != set(MATERIAL):
            raise ValueError(f"its material names {sorted(table.material)}, expected "
                             f"{sorted(MATERIAL)}")
        check_parameters(start_values(VARIABLES) | table.material)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return table


def grid_points(grid: dict[str, list[float]]) -> list[dict[str, float]]:
    """Every node of the grid (C order, INPUTS order), as an inputs dict."""
    return [dict(zip(INPUTS, values, strict=True))
            for values in itertools.product(*(grid[name] for name in INPUTS))]


def evaluate_point(inputs: dict[str, float], material: dict[str, float],
                   fidelity: int) -> dict:
    """One grid node: its response, or the error that stopped its run."""
    started = time.perf_counter()
    try:
        response, formed = evaluate(inputs, material, fidelity)
    except CrepeError as exc:
        return {"inputs": inputs, "error": str(exc), "wall_time": time.perf_counter() - started}
    return {"inputs": inputs, "response": response, "formed": formed,
            "wall_time": time.perf_counter() - started}


def check_grid(grid: dict[str, list[float]]) -> None:
    """A grid has at least two increasing values on every input's axis, inside the input's
    valid range; an axis narrower than that makes a table for an operating window."""
    for name in INPUTS:
        axis = grid.get(name)
        v = BY_NAME[name]
        shown = ", ".join(v.shown(x) for x in axis or [])
        if not axis or len(axis) < 2 or any(b <= a for a, b in itertools.pairwise(axis)):
            raise ValueError(f"grid axis {name} = [{shown}]: need at least 2 increasing "
                             "values")
        if not (in_range(axis[0], v.minimum, v.maximum)
                and in_range(axis[-1], v.minimum, v.maximum)):
            raise ValueError(f"grid axis {name} = [{shown}] must lie within the valid range "
                             f"[{v.shown(v.minimum)}, {v.shown(v.maximum)}]")


def stored_point_path(work_dir: str | Path, fidelity: int, material: dict[str, float],
                      inputs: dict[str, float]) -> Path:
    """Where :func:`build_table` keeps a finished grid node: under the fidelity, the compiled
    code, the material and the node's inputs, so tables for several materials share a work
    dir and a grid refined by ``--axis`` reuses the nodes it keeps."""
    from .effects.compiled import source_tree_hash

    def digest(values: dict[str, float]) -> str:
        return hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()[:12]

    return (Path(work_dir) / "points"
            / f"f{fidelity}-{source_tree_hash()}-{digest(material)}-{digest(inputs)}.json")


def node_record_problem(record: object) -> str | None:
    """What a stored grid node's record lacks (its inputs, material, wall time, and its
    response or the error of its run), or None."""
    if (isinstance(record, dict) and isinstance(record.get("inputs"), dict)
            and isinstance(record.get("material"), dict)
            and isinstance(record.get("wall_time"), int | float)
            and (isinstance(record.get("error"), str)
                 or isinstance(record.get("response"), dict)
                 and set(RESPONSE) <= set(record["response"]) and "formed" in record)):
        return None
    return "without its inputs, material, wall time, and response or error"


def evaluate_stored(points: list[dict[str, float]], material: dict[str, float], fidelity: int,
                    work_dir: str | Path, workers: int = 1, scheduler: str | None = None,
                    progress: Callable[[int, int], None] | None = None,
                    what: tuple[str, str] = ("table build", "grid points")
                    ) -> tuple[list[dict], int]:
    """The particle model at every point (:func:`evaluate_point`, with the material), in
    point order, and how many were computed now. Each finished run is stored under
    ``work_dir/points`` (:func:`stored_point_path`) and taken from there the next time, so an
    interrupted study resumes; a damaged stored run is warned about and computed again, and a
    run lost with its worker process is run once more
    (:func:`crepe_model.sweep.run_through_store`). Runs go to ``workers`` local processes, or
    to the Dask cluster at ``scheduler``. Ctrl-C raises UserInterruptError saying what is
    stored, a run lost twice a CrepeError; ``what`` is (the study, its runs) as the messages
    name them."""
    from .errors import warn
    from .results import writable_directory
    from .sweep import ClusterLostError, run_through_store, stored_record

    store = writable_directory(Path(work_dir) / "points")
    keys = [stored_point_path(work_dir, fidelity, material, inputs).stem for inputs in points]
    done: dict[str, dict] = {}
    todo: dict[str, tuple] = {}
    for key, inputs in zip(keys, points, strict=True):
        path = store / f"{key}.json"
        record = stored_record(path, node_record_problem)
        if record is not None and record["inputs"] == inputs and record["material"] == material:
            done[key] = record
            continue
        if record is not None:
            warn(f"{path}: a stored point of other inputs or material than its name's: "
                 "computing it again")
        todo[key] = (inputs, material, fidelity)
    study, things = what
    total = len(done) + len(todo)

    def kept() -> str:
        return (f"{len(done)} of {total} {things} are stored in {store}; the same command "
                "resumes without computing them again")

    failed: list[tuple[str, str]] = []
    try:
        run_through_store(evaluate_point, todo, store, done, failed,
                          lambda key, outputs: {**outputs, "material": material}, workers,
                          scheduler, progress, what)
    except ClusterLostError as error:
        raise CrepeError(f"{error}; {kept()}") from None
    except KeyboardInterrupt:
        raise UserInterruptError(f"{study} interrupted: {kept()}") from None
    if failed:  # evaluate_point keeps a run's own errors: these are workers lost twice
        raise CrepeError(f"{study}: {len(failed)} of {total} {things} could not be computed: "
                         f"{failed[0][1]}; {kept()}")
    return [done[key] for key in keys], len(todo)


def build_table(out: Path, work_dir: Path, grid: dict[str, list[float]] | None = None,
                fidelity: int = FAST, material: dict[str, float] | None = None,
                workers: int = 1, command: str = "",
                progress: Callable[[int, int], None] | None = None,
                scheduler: str | None = None) -> dict:
    """Evaluate every grid node (resumable under ``work_dir/points``; in ``workers`` local
    processes, or on the Dask cluster at ``scheduler``) and write the table."""
    from .effects.compiled import source_tree_hash
    from .results import writable_directory, write_atomically
    from .unit import default_material

    grid = grid or DEFAULT_GRID
    check_grid(grid)
    material = material or default_material()
    writable_directory(Path(out).parent)
    started = time.perf_counter()
    records, computed = evaluate_stored(grid_points(grid), material, fidelity, work_dir,
                                        workers, scheduler, progress)
    table = {
        "format": FORMAT,
        "command": command,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "code_version": __version__,
        "source_hash": source_tree_hash(),
        "fidelity": fidelity,
        "fidelity_name": FIDELITIES[fidelity].name,
        "fidelity_settings": FIDELITIES[fidelity].__dict__,
        "material": material,
        "axes": {name: list(grid[name]) for name in INPUTS},
        "outputs": {name: [r["response"][name] if "response" in r else None for r in records]
                    for name in RESPONSE},
        "formed": [float(r["formed"]) if "response" in r else None for r in records],
        "failures": {str(i): r["error"] for i, r in enumerate(records) if "error" in r},
        "point_wall_time": sum(r["wall_time"] for r in records),
        "build_wall_time": time.perf_counter() - started,
        "nodes_computed": computed,  # by this build; the others were stored before it
    }
    write_atomically(Path(out), json.dumps(table, indent=1) + "\n")
    return table



OFF_GRID = (  # typical operating points, off the table's grid (SI)
    {"yankee_speed": 20.0, "creping_ratio": 0.22, "creping_angle": math.radians(80.0),
     "adhesion_energy": 30.0, "basis_weight": 0.018},
    {"yankee_speed": 25.0, "creping_ratio": 0.25, "creping_angle": math.radians(78.0),
     "adhesion_energy": 45.0, "basis_weight": 0.019},
    {"yankee_speed": 40.0, "creping_ratio": 0.30, "creping_angle": math.radians(92.0),
     "adhesion_energy": 100.0, "basis_weight": 0.022},
    {"yankee_speed": 16.7, "creping_ratio": 0.35, "creping_angle": math.radians(75.0),
     "adhesion_energy": 150.0, "basis_weight": 0.024},
)
COMPARED = ("creping_force", "crepe_wavelength", "stretch")


def accuracy_study(workers: int = 1, points=OFF_GRID,
                   live_rows: list[dict] | None = None) -> list[dict]:
    """Each fidelity at each point: its outputs and wall time (the table's interpolation
    time for fidelity 0), for :func:`accuracy_markdown`. With ``live_rows`` (the rows of an
    earlier study) the particle runs are taken from there and only the table is evaluated
    again: a new table is scored without the hours the reference runs take (checked by
    :func:`reused_live_rows`)."""
    from .sweep import worker_pool
    from .unit import TABLE, default_material

    material = default_material()
    table = load_table()
    rows = []
    for k, inputs in enumerate(points):
        started = time.perf_counter()
        response, formed = table.interpolate(inputs)
        rows.append({"point": k, "fidelity": TABLE, "response": response, "formed": formed,
                     "wall_time": time.perf_counter() - started, "inputs": inputs})
    if live_rows is not None:
        return sorted(rows + live_rows, key=lambda r: (r["point"], r["fidelity"]))
    with worker_pool(workers, None) as (submit, completed):
        futures = {submit(evaluate_point, inputs, material, fidelity): (k, fidelity)
                   for fidelity in sorted(FIDELITIES, reverse=True)
                   for k, inputs in enumerate(points)}
        for future in completed(futures):
            k, fidelity = futures[future]
            rows.append({"point": k, "fidelity": fidelity, **future.result()})
    return sorted(rows, key=lambda r: (r["point"], r["fidelity"]))


def reused_live_rows(rows: list[dict], points) -> list[dict]:
    """The particle-run rows of an earlier study, each checked to be at its point's inputs;
    ValueError naming the first that is not."""
    from .unit import REFERENCE, TABLE

    live = [r for r in rows if r.get("fidelity") != TABLE]
    for r in live:
        k = r.get("point")
        at_point = isinstance(k, int) and 0 <= k < len(points) and r.get("inputs") == points[k]
        outcome = "error" in r or set(COMPARED) <= set(r.get("response", {}))
        if not (at_point and outcome and r.get("fidelity") in FIDELITIES and "wall_time" in r):
            raise ValueError(f"row {r.get('point')!r} (fidelity {r.get('fidelity')!r}) is not "
                             f"a run at one of the study's {len(points)} points")
    if not any(r["fidelity"] == REFERENCE for r in live):
        raise ValueError("no reference-fidelity rows to score against")
    return live


def inputs_text(inputs: dict[str, float]) -> str:
    """A setpoint in display units, for the reports' tables."""
    return (f"{inputs['yankee_speed'] * 60:.0f} m/min, {inputs['creping_ratio']:.1%}, "
            f"{math.degrees(inputs['creping_angle']):.1f} deg, "
            f"{inputs['adhesion_energy']:.1f} N/m, {inputs['basis_weight'] * 1e3:.1f} g/m2")


def accuracy_markdown(rows: list[dict], command: str, reused_from: str | None = None) -> str:
    """Cost of a new setpoint and error against the reference fidelity, per fidelity."""
    from .unit import REFERENCE, TABLE

    reference = {r["point"]: r for r in rows if r["fidelity"] == REFERENCE}
    names = {TABLE: "0 table", **{f: f"{f} {s.name}" for f, s in FIDELITIES.items()}}
    header = f"Measured with `{command}` ({len(reference)} points off the table grid)."
    if reused_from:
        header += (f" The particle runs are those an earlier study stored in `{reused_from}`; "
                   "the table was evaluated again.")
    lines = [header, "",
             "| fidelity | cost of a new setpoint (median) | "
             + " | ".join(f"error on {n} (median, max)" for n in COMPARED) + " |",
             "|---|---|" + "---|" * len(COMPARED)]
    for fidelity in sorted(names):
        mine = [r for r in rows if r["fidelity"] == fidelity and "response" in r]
        cost = float(np.median([r["wall_time"] for r in mine])) if mine else math.nan
        cells = []
        for name in COMPARED:
            errors = [abs(r["response"][name] / reference[r["point"]]["response"][name] - 1.0)
                      for r in mine if "response" in reference.get(r["point"], {})
                      and reference[r["point"]]["response"][name] != 0.0]
            cells.append(f"{100 * np.median(errors):.1f}%, {100 * max(errors):.1f}%"
                         if errors else "-")
        cost_text = f"{cost * 1e6:.0f} us" if cost < 0.01 else f"{cost:.1f} s"
        lines.append(f"| {names[fidelity]} | {cost_text} | " + " | ".join(cells) + " |")
    lines += ["", "| point | inputs | fidelity | creping force (N/m) | wavelength (mm) | "
              "stretch | crepe formed | wall time (s) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        text = inputs_text(r["inputs"])
        if "response" not in r:
            lines.append(f"| {r['point']} | {text} | {names[r['fidelity']]} | failed: "
                         f"{r['error']} | | | | {r['wall_time']:.1f} |")
            continue
        o = r["response"]
        lines.append(f"| {r['point']} | {text} | {names[r['fidelity']]} | "
                     f"{o['creping_force']:.0f} | {o['crepe_wavelength'] * 1e3:.2f} | "
                     f"{o['stretch']:.3f} | {r['formed']} | {r['wall_time']:.3g} |")
    return "\n".join(lines) + "\n"


def window_points(window: dict[str, tuple[float, float]], count: int,
                  seed: int) -> list[dict[str, float]]:
    """``count`` points spread over a table's window: a Latin hypercube (each input's range
    cut into ``count`` equal strata, one point in each, paired at random), seeded."""
    rng = np.random.default_rng(seed)
    columns = {name: low + (high - low) * (rng.permutation(count) + rng.uniform(size=count))
               / count for name, (low, high) in window.items()}
    return [{name: float(columns[name][k]) for name in INPUTS} for k in range(count)]


def interpolation_study(table: ResponseTable, points: list[dict[str, float]],
                        work_dir: str | Path, workers: int = 1, scheduler: str | None = None,
                        progress: Callable[[int, int], None] | None = None
                        ) -> tuple[list[dict], int]:
    """The particle model at the table's own fidelity and material at each point, stored
    and resumed as :func:`evaluate_stored` does (local processes or a Dask cluster), as rows
    for :func:`with_interpolation`; and how many runs were computed now."""
    fidelity = int(table.meta["fidelity"])
    records, computed = evaluate_stored(points, table.material, fidelity, work_dir, workers,
                                        scheduler, progress, ("table-error", "model runs"))
    return [{"point": k, "fidelity": fidelity, **record}
            for k, record in enumerate(records)], computed


def reused_model_rows(rows: list, table: ResponseTable) -> list[dict]:
    """The model runs of an earlier interpolation study, each checked to be a run at the
    table's fidelity and material inside its window; ValueError naming the first that is
    not."""
    fidelity = int(table.meta["fidelity"])
    if not rows:
        raise ValueError("it holds no model runs")
    for k, r in enumerate(rows):
        inputs = r.get("inputs") if isinstance(r, dict) else None
        inside = isinstance(inputs, dict) and set(inputs) == set(INPUTS) and all(
            in_range(inputs[n], *table.window[n]) for n in INPUTS)
        if not inside or not ("error" in r or set(RESPONSE) <= set(r.get("response", {}))):
            raise ValueError(f"row {k} is not a model run inside the table's window")
        if r.get("fidelity") != fidelity or r.get("material") != table.material:
            raise ValueError(f"row {k} was run at fidelity {r.get('fidelity')!r} for material "
                             f"{r.get('material')!r}; the table is of fidelity {fidelity} for "
                             f"{table.material}")
    return rows


def with_interpolation(table: ResponseTable, rows: list[dict]) -> list[dict]:
    """Each model run with the table's interpolation at its inputs beside it."""
    scored = []
    for r in rows:
        response, formed = table.interpolate(r["inputs"])
        scored.append({**r, "table": {"response": response, "formed": formed}})
    return scored


def interpolation_markdown(rows: list[dict], command: str, about: str,
                           reused_from: str | None = None) -> str:
    """How far the table's interpolation is from the model runs at the study's points."""
    done = [r for r in rows if "response" in r]
    where = (f"the {len(rows)} runs stored in `{reused_from}`" if reused_from else
             f"{len(rows)} points spread over its window (a Latin hypercube)")
    lines = [f"Measured with `{command}`: the {about}, against the particle model at the "
             f"table's own fidelity and material at {where}.", "",
             "| output | error of the interpolation (median, max) | points compared |",
             "|---|---|---|"]
    for name in COMPARED:
        errors = [abs(r["table"]["response"][name] / r["response"][name] - 1.0) for r in done
                  if r["response"][name] != 0.0 and r["table"]["response"][name] != 0.0]
        cell = f"{100 * np.median(errors):.1f}%, {100 * max(errors):.1f}%" if errors else "-"
        lines.append(f"| {name} | {cell} | {len(errors)} |")
    agree = sum(r["formed"] == r["table"]["formed"] for r in done)
    lines += ["", f"A crepe forms in {sum(r['formed'] for r in done)} of the {len(done)} model "
              f"runs; the table agrees (a crepe or none) at {agree} of the {len(done)}. The "
              "wavelength is compared where both have a crepe."]
    failed = [r for r in rows if "response" not in r]
    if failed:
        lines.append(f"{len(failed)} model runs failed (listed below).")
    lines += ["", "| point | inputs | creping force (N/m), model / table | wavelength (mm) | "
              "stretch | crepe formed | wall time (s) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        text = inputs_text(r["inputs"])
        if "response" not in r:
            lines.append(f"| {r['point']} | {text} | failed: {r['error']} | | | | "
                         f"{r['wall_time']:.1f} |")
            continue
        o, t = r["response"], r["table"]["response"]
        lines.append(f"| {r['point']} | {text} | {o['creping_force']:.0f} / "
                     f"{t['creping_force']:.0f} | {o['crepe_wavelength'] * 1e3:.2f} / "
                     f"{t['crepe_wavelength'] * 1e3:.2f} | {o['stretch']:.3f} / "
                     f"{t['stretch']:.3f} | {r['formed']} / {r['table']['formed']} | "
                     f"{r['wall_time']:.1f} |")
    return "\n".join(lines) + "\n"
