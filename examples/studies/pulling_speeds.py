"""What the pulling speed does to the virtual tensile test, and what the extrapolation to zero
speed of the automatic test (``crepe_model.tensile``) makes of it. The scene's sheet is creped
and relaxed once; copies of it are pulled plain at each speed, and each pair of neighbouring
speeds is extrapolated as 2 s(V/2) - s(V):

    python examples/studies/pulling_speeds.py examples/scenes/fig4_14_adhesion.toml
    python examples/studies/pulling_speeds.py SCENE --speeds 2,1,0.5,0.25 --set KEY=VALUE
    python examples/studies/pulling_speeds.py SCENE --strain 0.0355  # and the stress there

docs/validation.md has the table for the Fig. 3.7, wire-mark and adhesion scenes.
"""

import argparse
import copy
import sys

import numpy as np

from crepe_model.cli import run_command
from crepe_model.scene import load_scene, parse_override_args
from crepe_model.simulate import run_creping
from crepe_model.tensile import Pull, relaxed_sheet, zero_speed_curve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", help="a scene with [web.plasticity] and [tensile_test]")
    parser.add_argument("--speeds", default="2,1,0.5,0.25", help="m/s, fastest first")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--strain", type=float, help="also print each curve's stress there")
    args = parser.parse_args()
    scene = load_scene(args.scene, parse_override_args(args.set))
    system, _ = run_creping(scene)
    ready = relaxed_sheet(system, scene)
    pulls = []
    at = f"   stress at {args.strain:.4g} (kPa)" if args.strain is not None else ""

    def stress_at(curve) -> str:
        if args.strain is None:
            return ""
        return f"   {np.interp(args.strain, curve.strain, curve.stress) / 1e3:22.4g}"

    print(f"speed (m/s)   stretch   initial modulus (MPa)   wall (s){at}")
    for speed in (float(v) for v in args.speeds.split(",")):
        pull = Pull(copy.deepcopy(ready.sheet), scene, speed, ready.stop_stress, ready.dt,
                    ready.limit)
        curve = pull.curve()
        pulls.append(pull)
        print(f"{speed:11.4g}   {curve.stretch:7.5f}   {curve.initial_modulus / 1e6:21.5g}   "
              f"{pull.wall_time:8.1f}{stress_at(curve)}")
    print(f"extrapolated from   stretch   initial modulus (MPa){at}")
    for fast, slow in zip(pulls, pulls[1:], strict=False):
        curve = zero_speed_curve(fast, slow)
        print(f"{fast.speed:7.4g}, {slow.speed:<7.4g}    {curve.stretch:7.5f}   "
              f"{curve.initial_modulus / 1e6:21.5g}{stress_at(curve)}")


if __name__ == "__main__":
    sys.exit(run_command(main))
