"""What the pulling speed does to the virtual tensile test, and what the extrapolation to zero
speed of the automatic test (``crepe_model.tensile``) makes of it. The scene's sheet is creped
and relaxed once; copies of it are pulled plain at each speed, and each pair of neighbouring
speeds is extrapolated as 2 s(V/2) - s(V):

    python examples/studies/pulling_speeds.py examples/scenes/fig4_14_adhesion.toml
    python examples/studies/pulling_speeds.py SCENE --speeds 2,1,0.5,0.25 --set KEY=VALUE
    python examples/studies/pulling_speeds.py SCENE --strain 0.0355  # and the stress there

The speeds may be given in any order: they are pulled fastest first, and each must be half the
next faster one (the extrapolation pairs V with V/2). The scene needs [web.plasticity] and
[tensile_test], and no [layers] (the test pulls a single-layer sheet); it is refused before
anything runs otherwise. docs/validation.md has the table for the Fig. 3.7, wire-mark and
adhesion scenes.
"""

import argparse
import copy
import math
import sys

import numpy as np

from crepe_model.cli import Parser, run_command
from crepe_model.errors import CrepeError
from crepe_model.scene import Scene, load_scene, parse_override_args


def positive_number(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0.0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def halving_speeds(text: str) -> list[float]:
    """An argparse type: comma-separated speeds (m/s), fastest first, each half the one
    before."""
    try:
        speeds = sorted((positive_number(v) for v in text.split(",")), reverse=True)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated speeds > 0 in m/s, e.g. 2,1,0.5,0.25; got {text!r}"
        ) from None
    halved = all(math.isclose(fast, 2.0 * slow, rel_tol=1e-9)
                 for fast, slow in zip(speeds, speeds[1:], strict=False))
    if len(speeds) < 2 or not halved:
        raise argparse.ArgumentTypeError(
            f"expected two or more speeds, each half the next faster one (the extrapolation "
            f"2 s(V/2) - s(V) pairs V with V/2), e.g. 2,1,0.5,0.25; got {text!r}")
    return speeds


def check_pullable(scene: Scene, path: str) -> None:
    """Refuse, before creping, a scene whose creped sheet the tensile test cannot pull."""
    if scene.layers is not None:
        raise CrepeError(f"scene {path}: has [layers]; the virtual tensile test pulls a "
                         "single-layer sheet ([layers] cannot be combined with [tensile_test])")
    missing = [name for name, table in (("[web.plasticity]", scene.web.plasticity),
                                        ("[tensile_test]", scene.tensile_test)) if table is None]
    if missing:
        raise CrepeError(f"scene {path}: has no {' and no '.join(missing)}; the study pulls the "
                         "creped sheet as [tensile_test] does, up to its stop_stress_ratio x "
                         "the yield_stress of [web.plasticity]")


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", help="a scene file with [web.plasticity] and [tensile_test], "
                                 "without [layers]")
    p.add_argument("--speeds", type=halving_speeds, default="2,1,0.5,0.25",
                   metavar="V1,V2,...",
                   help="comma-separated pulling speeds in m/s, each half the next faster "
                        "one, in any order (pulled fastest first; default 2,1,0.5,0.25)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help='override a scene value, e.g. --set "numerics.duration=300 us"')
    p.add_argument("--strain", type=positive_number,
                   help="also print each curve's stress (kPa) at this strain (> 0)")
    return p


def main() -> None:
    args = parser().parse_args()
    scene = load_scene(args.scene, parse_override_args(args.set))
    check_pullable(scene, args.scene)
    from crepe_model.simulate import run_creping  # the heavy part, once the checks passed
    from crepe_model.tensile import Pull, relaxed_sheet, zero_speed_curve

    system, _ = run_creping(scene)
    ready = relaxed_sheet(system, scene)
    pulls = []
    at = f"   stress at {args.strain:.4g} (kPa)" if args.strain is not None else ""

    def stress_at(curve) -> str:
        if args.strain is None:
            return ""
        return f"   {np.interp(args.strain, curve.strain, curve.stress) / 1e3:22.4g}"

    print(f"speed (m/s)   stretch   initial modulus (MPa)   wall (s){at}")
    for speed in args.speeds:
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
