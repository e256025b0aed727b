"""Work-precision diagram of a resolution sweep: each output's relative difference from the
finest run against the wall time, from a sweep's points.csv.

    crepe sweep examples/sweeps/resolution_fig2_13.toml -o runs/resolution --workers 2
    python examples/studies/work_precision.py runs/resolution

writes runs/resolution/work_precision.png and prints the table.
"""

import argparse
import math
import sys
from pathlib import Path

from crepe_model.cli import Parser, run_command
from crepe_model.errors import CrepeError
from crepe_model.scene import INTEGER, SCHEMA
from crepe_model.sweep import cell_number, read_points
from crepe_model.units import to_si

OUTPUTS = ("creping_force_mean", "first_stage_force_max", "wavelength", "amplitude")
FINER_WHEN_SMALLER = ("numerics.time_step", "numerics.record_interval",
                      "numerics.snapshot_interval")
"""Resolution keys whose smallest value is the finest run (the others: their largest)."""


def scene_dimension(key: str) -> str | None:
    """The dimension of a dotted scene key such as numerics.duration (None: not a key)."""
    table, _, name = key.rpartition(".")
    field = SCHEMA[table].fields.get(name) if table in SCHEMA else None
    if field is None:
        return None
    return "" if field.dimension == INTEGER else field.dimension


def resolution_points(sweep_dir: Path, key: str, finest: str) -> list[dict]:
    """The sweep's points as {key: its value as given, "wall_time" and OUTPUTS: floats},
    sorted by the resolution ``key`` (finest last: at its ``finest`` value, "largest" or
    "smallest"); CrepeError if it cannot make a diagram."""
    path = sweep_dir / "points.csv"
    rows = read_points(sweep_dir)
    varied = [column for column in rows[0] if scene_dimension(column) is not None]
    if key not in varied:
        raise CrepeError(f"--key {key}: not a key the sweep in {sweep_dir} varies (it varies "
                         f"{', '.join(varied) or 'none'})")
    columns = ("wall_time", *OUTPUTS)
    missing = [column for column in columns if column not in rows[0]]
    if missing:
        raise CrepeError(f"{path}: no column {missing[0]}; not the points.csv of a crepe sweep")
    if len(rows) < 2:
        raise CrepeError(f"{path}: one point; the diagram compares each with the finest")
    dimension = scene_dimension(key)
    rows.sort(key=lambda row: to_si(row[key], dimension, key, str(path)),
              reverse=finest == "smallest")
    return [{key: row[key], **{c: cell_number(row, c, path) for c in columns}} for row in rows]


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep_dir", type=Path,
                   help="the output folder of a finished crepe sweep (with points.csv)")
    p.add_argument("--key", default="numerics.particles",
                   help="the varied scene key that sets the resolution (default "
                        "numerics.particles)")
    p.add_argument("--finest", choices=("largest", "smallest"),
                   help="which value of --key is the finest run, the reference (default: "
                        f"smallest for {', '.join(FINER_WHEN_SMALLER)}, else largest)")
    return p


def plot(points: list[dict], key: str, path: Path) -> Path:
    """The diagram of the ``points`` (finest last) as ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    finest = points[-1]
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for output in OUTPUTS:
        reference = finest[output]
        if not math.isfinite(reference) or reference == 0.0:
            continue  # no relative difference from it
        errors = [(p["wall_time"], abs(p[output] - reference) / abs(reference))
                  for p in points[:-1]]
        shown = [(t, e) for t, e in errors if math.isfinite(e) and e > 0.0]  # log axes
        if shown:
            ax.loglog(*zip(*shown, strict=True), "o-", label=output)
    ax.set_xlabel("wall time per run (s)")
    ax.set_ylabel(f"relative difference from {key} = {finest[key]}")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=150)
    return path


def main() -> None:
    args = parser().parse_args()
    finest = args.finest or ("smallest" if args.key in FINER_WHEN_SMALLER else "largest")
    points = resolution_points(args.sweep_dir, args.key, finest)
    print(f"| {args.key} | wall time (s) | " + " | ".join(OUTPUTS) + " |")
    print("|---|---|" + "---|" * len(OUTPUTS))
    for p in points:
        cells = [f"{p[o]:.4g}" for o in OUTPUTS]
        print(f"| {p[args.key]} | {p['wall_time']:.1f} | " + " | ".join(cells) + " |")
    print(plot(points, args.key, args.sweep_dir / "work_precision.png"))


if __name__ == "__main__":
    sys.exit(run_command(main))
