"""How much the particle model's outputs move between neighbouring setpoints: a floor for the
interpolation error of any response table. Each run of a ``crepe unit table-error`` report is
run again at a setpoint shifted by a fraction of the table's window in every input (random
signs), at the same fidelity and material:

    python examples/studies/model_roughness.py docs/window_study.json \\
        examples/tables/paper_machine_window.json --shift 0.02 --seed 1 --workers 2

docs/validation.md ("Response tables for an operating window") has the numbers.
"""

import argparse
import json
import sys

import numpy as np

from crepe_model.cli import run_command
from crepe_model.response_table import COMPARED, evaluate_point, load_table
from crepe_model.sweep import worker_pool


def shifted(inputs: dict[str, float], window: dict[str, tuple[float, float]], shift: float,
            rng: np.random.Generator) -> dict[str, float]:
    """``inputs`` moved by ``shift`` of the window's range in every input, kept inside it."""
    moved = {}
    for name, (low, high) in window.items():
        x = inputs[name] + rng.choice([-1.0, 1.0]) * shift * (high - low)
        moved[name] = float(min(max(x, low), high))
    return moved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rows", help="the JSON of a crepe unit table-error report")
    parser.add_argument("table", help="the table whose window sets the shift")
    parser.add_argument("--shift", type=float, default=0.02, help="of each input's range")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    rows = [r for r in json.loads(open(args.rows).read()) if "response" in r]
    window = load_table(args.table).window
    rng = np.random.default_rng(args.seed)
    points = [shifted(r["inputs"], window, args.shift, rng) for r in rows]
    moved = {}
    with worker_pool(args.workers, None) as (submit, completed):
        futures = {submit(evaluate_point, p, r["material"], r["fidelity"]): k
                   for k, (p, r) in enumerate(zip(points, rows, strict=True))}
        for future in completed(futures):
            moved[futures[future]] = future.result()
    print(f"{len(rows)} setpoints, each shifted by {args.shift:.0%} of the window's range:")
    for name in COMPARED:
        change = [abs(moved[k]["response"][name] / r["response"][name] - 1.0)
                  for k, r in enumerate(rows) if "response" in moved[k]
                  and r["response"][name] and moved[k]["response"][name]]
        print(f"  {name}: moved by {100 * np.median(change):.1f}% (median), "
              f"{100 * max(change):.1f}% (max), over {len(change)}")
    flips = sum(moved[k].get("formed") != r["formed"] for k, r in enumerate(rows))
    print(f"  whether a crepe formed changed at {flips} of them")


if __name__ == "__main__":
    sys.exit(run_command(main))
