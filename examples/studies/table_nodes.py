"""Whether a response table (the packaged one by default) is still the particle model at its
nodes: the chosen nodes run again at the table's fidelity and material with this code, each
output set against the table's value. Run it after a change to the compiled engine (a new
``source_tree_hash()``) to see whether the table must be built again (``crepe unit table``,
about an hour on two cores):

    python examples/studies/table_nodes.py --nodes 0 13 40 81 121 162 202 242 --workers 2

prints, for each node, the outputs that differ from the table's and by how much (relative),
and a last line counting the nodes whose outputs are all identical. The runs are kept in
``--work-dir`` (under this code's hash: a changed engine runs them anew).
"""

import argparse
import math
import sys

from crepe_model.cli import Parser, count, run_command
from crepe_model.errors import CrepeError
from crepe_model.response_table import (
    RESPONSE,
    evaluate_stored,
    grid_points,
    read_table_file,
)


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--table", help="the response table file (default: the packaged one)")
    p.add_argument("--nodes", type=count(0), nargs="+", default=[0],
                   help="the nodes' indices in the table (C order over its axes; default 0)")
    p.add_argument("--workers", type=count(1), default=1, help="local processes (default 1)")
    p.add_argument("--work-dir", default="runs/table_nodes",
                   help="where the runs are kept (default runs/table_nodes)")
    return p


def relative_difference(now: float | None, stored: float | None) -> float:
    """|now - stored| / |stored| (0 for equal values, NaN where only one is missing)."""
    now = math.nan if now is None else now
    stored = math.nan if stored is None else stored
    if now == stored or (math.isnan(now) and math.isnan(stored)):
        return 0.0
    return abs(now - stored) / abs(stored) if stored else math.inf


def main() -> None:
    args = parser().parse_args()
    try:
        table = read_table_file(args.table)
    except ValueError as exc:
        raise CrepeError(str(exc)) from None
    points = grid_points(table["axes"])
    wrong = [k for k in args.nodes if k >= len(points)]
    if wrong:
        raise CrepeError(f"--nodes {wrong[0]}: the table has {len(points)} nodes (0 to "
                         f"{len(points) - 1})")
    runs, _ = evaluate_stored([points[k] for k in args.nodes], table["material"],
                              table["fidelity"], args.work_dir, args.workers,
                              what=("table-node check", "node runs"))
    identical = 0
    for k, run in zip(args.nodes, runs, strict=True):
        if "error" in run:
            print(f"node {k}: the run failed: {run['error']}")
            continue
        differences = {name: relative_difference(run["response"][name],
                                                 table["outputs"][name][k])
                       for name in RESPONSE}
        moved = [f"{name} by {d:.3g}" for name, d in differences.items() if d != 0.0]
        if run["formed"] != table["formed"][k]:
            moved.append("whether a crepe formed")
        identical += not moved
        print(f"node {k}: " + (f"differs in {', '.join(moved)} (relative)" if moved
                               else "identical"))
    print(f"{identical} of {len(args.nodes)} nodes identical to the table")


if __name__ == "__main__":
    sys.exit(run_command(main))
