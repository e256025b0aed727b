"""How much the particle model's outputs move between neighbouring setpoints: a floor for the
interpolation error of any response table. Each run of a ``crepe unit table-error`` report is
run again at a setpoint shifted by a fraction of the table's window in every input (random
signs), at the same fidelity and material:

    python examples/studies/model_roughness.py docs/window_study.json \\
        examples/tables/paper_machine_window.json --shift 0.02 --seed 1 --workers 2

docs/validation.md ("Response tables for an operating window") has the numbers.
"""

import argparse
import math
import sys

import numpy as np

from crepe_model.cli import Parser, count, run_command, stored_rows
from crepe_model.errors import CrepeError
from crepe_model.response_table import COMPARED, evaluate_point, load_table, reused_model_rows


def window_fraction(text: str) -> float:
    """An argparse type: a fraction in (0, 1]."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a fraction in (0, 1], got {text!r}")
    return value


def shifted(inputs: dict[str, float], window: dict[str, tuple[float, float]], shift: float,
            rng: np.random.Generator) -> dict[str, float]:
    """``inputs`` moved by ``shift`` of the window's range in every input, kept inside it."""
    moved = {}
    for name, (low, high) in window.items():
        x = inputs[name] + rng.choice([-1.0, 1.0]) * shift * (high - low)
        moved[name] = float(min(max(x, low), high))
    return moved


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("rows", help="the JSON of a crepe unit table-error report (its model runs)")
    p.add_argument("table", help="the response table of that report, whose window sets the "
                                 "shift")
    p.add_argument("--shift", type=window_fraction, default=0.02,
                   help="the shift, a fraction in (0, 1] of each input's range in the window "
                        "(default 0.02)")
    p.add_argument("--seed", type=count(0), default=1,
                   help="seed of the random signs of the shifts (an integer >= 0; default 1)")
    p.add_argument("--workers", type=count(1), default=2,
                   help="local worker processes (default 2)")
    return p


def main() -> None:
    args = parser().parse_args()
    try:
        table = load_table(args.table)
    except ValueError as exc:
        raise CrepeError(f"table {exc}") from None
    runs = stored_rows(args.rows, lambda rows: reused_model_rows(rows, table), "rows")
    rows = [r for r in runs if "response" in r]
    if not rows:
        raise CrepeError(f"{args.rows}: every model run in it failed; none to shift")
    from crepe_model.sweep import worker_pool  # the heavy part, once the checks passed

    rng = np.random.default_rng(args.seed)
    points = [shifted(r["inputs"], table.window, args.shift, rng) for r in rows]
    moved = {}
    with worker_pool(args.workers, None) as (submit, completed):
        futures = {submit(evaluate_point, p, r["material"], r["fidelity"]): k
                   for k, (p, r) in enumerate(zip(points, rows, strict=True))}
        for future in completed(futures):
            moved[futures[future]] = future.result()
    print(f"{len(rows)} setpoints, each shifted by {100 * args.shift:g}% of the window's range:")
    for name in COMPARED:
        change = [abs(moved[k]["response"][name] / r["response"][name] - 1.0)
                  for k, r in enumerate(rows) if "response" in moved[k]
                  and r["response"][name] and moved[k]["response"][name]]
        if not change:
            print(f"  {name}: no shifted run to compare")
            continue
        print(f"  {name}: moved by {100 * np.median(change):.1f}% (median), "
              f"{100 * max(change):.1f}% (max), over {len(change)}")
    flips = sum(moved[k].get("formed") != r.get("formed") for k, r in enumerate(rows))
    print(f"  whether a crepe formed changed at {flips} of them")


if __name__ == "__main__":
    sys.exit(run_command(main))
