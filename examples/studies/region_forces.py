"""Mean creping force while each basis-weight region passes the blade (Fig. 4.11), from a
run of a scene with [basis_weight_variation]:

    crepe run examples/scenes/fig4_10_basis_weight.toml -o runs/fig4_10
    python examples/studies/region_forces.py runs/fig4_10

A region is "at the blade" while the material the Yankee brings to the blade tip belongs to
it (s = V_in t - initial_gap from the leading end), or, second table, while it is at the
delamination front (the web debonds from its leading end on, so the front is at s = the
delamination length).
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from crepe_model.cli import Parser, run_command
from crepe_model.errors import CrepeError
from crepe_model.results import load_run


def region_means(s: np.ndarray, force: np.ndarray, length: float, offset: float,
                 web_length: float) -> list:
    """(region index, low or high, mean force, samples) for each region reached."""
    reached = (s > 0.0) & (s < web_length)
    region = np.floor((s[reached] + offset) / length).astype(int)
    rows = []
    for k in np.unique(region):
        mask = region == k
        rows.append((int(k), "low" if k % 2 == 0 else "high", float(force[reached][mask].mean()),
                     int(mask.sum())))
    return rows


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", type=Path,
                   help="the results folder of a crepe run of a scene with "
                        "[basis_weight_variation] (or its run.h5)")
    return p


def main() -> None:
    run_dir = parser().parse_args().run_dir
    run = load_run(run_dir)
    variation = run.scene.get("basis_weight_variation")
    if variation is None:
        raise CrepeError(f"{run_dir}: the run's scene has no [basis_weight_variation]; run "
                         "one that has, e.g. examples/scenes/fig4_10_basis_weight.toml")
    s_tip = run.scene["process"]["yankee_speed"] * run.time - run.scene["blade"]["initial_gap"]
    force = run.observables["creping_force"]
    for name, s in (("at the blade tip", s_tip),
                    ("at the delamination front", run.observables["delamination_length"])):
        print(f"region material {name}: region, basis weight, mean force (N/m), samples")
        for row in region_means(s, force, variation["length"], variation["offset"],
                                run.scene["web"]["length"]):
            print(f"  {row[0]}  {row[1]:4s}  {row[2]:7.1f}  {row[3]}")


if __name__ == "__main__":
    sys.exit(run_command(main))
