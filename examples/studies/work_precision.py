"""Work-precision diagram of a resolution sweep: each output's relative difference from the
finest run against the wall time, from a sweep's points.csv.

    crepe sweep examples/sweeps/resolution_fig2_13.toml -o runs/resolution --workers 2
    python examples/studies/work_precision.py runs/resolution

writes runs/resolution/work_precision.png and prints the table.
"""

import argparse
import csv
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from crepe_model.cli import run_command  # noqa: E402

OUTPUTS = ("creping_force_mean", "first_stage_force_max", "wavelength", "amplitude")


def number(text: str) -> float:
    """A CSV cell as a float (NaN for an empty cell: no wavelength found)."""
    return float(text) if text not in ("", "None") else math.nan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--key", default="numerics.particles", help="the resolution key")
    args = parser.parse_args()
    rows = list(csv.DictReader((args.sweep_dir / "points.csv").open()))
    rows.sort(key=lambda row: number(row[args.key]))
    finest = rows[-1]
    print(f"| {args.key} | wall time (s) | " + " | ".join(OUTPUTS) + " |")
    print("|---|---|" + "---|" * len(OUTPUTS))
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for output in OUTPUTS:
        reference = number(finest[output])
        points = [(number(row["wall_time"]), abs(number(row[output]) - reference) / abs(reference))
                  for row in rows[:-1]]
        shown = [(t, e) for t, e in points if math.isfinite(e) and e > 0.0]  # log axes
        if shown and math.isfinite(reference):
            ax.loglog(*zip(*shown, strict=True), "o-", label=output)
    for row in rows:
        cells = [f"{number(row[o]):.4g}" for o in OUTPUTS]
        print(f"| {row[args.key]} | {number(row['wall_time']):.1f} | " + " | ".join(cells) + " |")
    ax.set_xlabel("wall time per run (s)")
    ax.set_ylabel(f"relative difference from {args.key} = {finest[args.key]}")
    ax.legend(fontsize=8)
    path = args.sweep_dir / "work_precision.png"
    fig.savefig(path, dpi=150)
    print(path)


if __name__ == "__main__":
    sys.exit(run_command(main))
