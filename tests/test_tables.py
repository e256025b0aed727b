"""Table 3.1 of the thesis: the signs of the impact factors, from a reduced version of the
shipped sweep (examples/sweeps/table3_1_plastic.toml: the same five parameters, ranges and
ties, on a 2 mm web of 51 particles, 150 us, the automatic step, pulled at 4 m/s; about 40 s of
CPU).

Every entry of the thesis's table is here once (test_every_entry_is_accounted_for):
- reproduced: the full-resolution sweep and the reduced one both have the thesis's sign;
- not reproduced: both have the opposite sign; a strict xfail with the measured numbers;
- not resolved: the sign changes with the resolution (full run against four reduced
  versions); skipped with the numbers, because a sign check would test the discretisation.
Full-resolution numbers: docs/validation.md, "Parametric studies (Tables 2.1 and 3.1)".
"""

import math
import re
from pathlib import Path

import pytest

from crepe_model.scene import load_scene, resolved_dict
from crepe_model.sweep import impact_factors, load_sweep, run_sweep

EXAMPLES = Path(__file__).parents[1] / "examples"
SWEEP = EXAMPLES / "sweeps" / "table3_1_plastic.toml"
BASE = EXAMPLES / "scenes" / "table3_1_base.toml"

BW, ANGLE, RATIO = "web.basis_weight", "blade.angle", "process.creping_ratio"
E1, G = "web.youngs_modulus", "adhesive.mode_II_energy"
LAMBDA, AMPLITUDE, FORCE, STRETCH = "wavelength", "amplitude", "creping_force_mean", "stretch"

THESIS = {  # Table 3.1, impact factors in %
    BW: {LAMBDA: 85.2, AMPLITUDE: 78.8, FORCE: 31.5, STRETCH: 53.1},
    ANGLE: {LAMBDA: -142, AMPLITUDE: -140, FORCE: -122, STRETCH: 280},
    RATIO: {LAMBDA: -8.4, AMPLITUDE: 50.9, FORCE: 2.3, STRETCH: 262},
    E1: {LAMBDA: 23.1, AMPLITUDE: 34.3, FORCE: 13.4, STRETCH: 142},
    G: {LAMBDA: -13.5, AMPLITUDE: -11.9, FORCE: 69.5, STRETCH: -101},
}

REPRODUCED = [  # full resolution / reduced, in %
    (BW, AMPLITUDE),  # 94.8 / 45.1
    (BW, FORCE),  # 23.9 / 14.8
    (BW, STRETCH),  # 8.4 / 11.1
    (RATIO, AMPLITUDE),  # 280.4 / 40.0
    (RATIO, STRETCH),  # 179.8 / 91.1
    (E1, FORCE),  # 15.3 / 27.5
    (G, FORCE),  # 45.4 / 75.8
    (G, STRETCH),  # -5.2 / -8.5
]

NOT_REPRODUCED = {  # the model's sign, full resolution and reduced, is the opposite
    (ANGLE, LAMBDA): "+238.0% at full resolution, +429.8% reduced; thesis -142%",
    (ANGLE, FORCE): "+94.4% at full resolution, +44.4% reduced; thesis -122%",
    (ANGLE, STRETCH): "-75.3% at full resolution, -175.4% reduced; thesis +280%",
    (RATIO, FORCE): "-6.0% at full resolution, -23.7% reduced; thesis +2.3%",
    (E1, AMPLITUDE): "-2.8% at full resolution, -6.9% reduced; thesis +34.3%",
    (E1, STRETCH): "-6.3% at full resolution, -5.2% reduced; thesis +142%",
}

NOT_RESOLVED = {  # full resolution; then the reduced versions: this test's (51 particles, 2 mm,
    # 150 us, automatic step, 4 m/s; in brackets the same at 2 ns), 51 / 2 mm / 150 us / 1 ns /
    # 2 m/s, 76 / 3 mm / 200 us / 2 ns / 4 m/s and 101 / 2 mm / 150 us / 1 ns / 4 m/s
    (BW, LAMBDA): "+7.8% at full resolution (4 of 8 pairs positive); reduced +57.4% (+27.8%), "
                  "+39.9%, +136.2%, -2.3%; thesis +85.2%",
    (ANGLE, AMPLITUDE): "+2852% at full resolution (median -84.5%, 3 of 7 pairs positive); "
                        "reduced +23.0% (+14.4%), -37.8%, +123.8%, -175.5%; thesis -140%",
    (RATIO, LAMBDA): "-19.5% at full resolution (2 of 8 pairs positive); reduced +8.7% (+17.1%), "
                     "+5.4%, +2.6%, -21.4%; thesis -8.4%",
    (E1, LAMBDA): "+1.7% at full resolution (4 of 8 pairs positive); reduced -1.2% (+2.2%), +0.6%, "
                  "-3.6%, +6.0%; thesis +23.1%",
    (G, LAMBDA): "+3.4% at full resolution (median -2.6%, 2 of 8 pairs positive); reduced "
                 "+0.8% (+2.0%), -2.6%, -4.6%, +4.1%; thesis -13.5%",
    (G, AMPLITUDE): "+3.0% at full resolution (median -9.3%, 2 of 8 pairs positive); reduced "
                    "-0.5% (-5.3%), -5.0%, -0.7%, -12.1%; thesis -11.9%",
}


def entries():
    for key, output in REPRODUCED:
        yield pytest.param(key, output, id=f"{key}-{output}")
    for (key, output), reason in NOT_REPRODUCED.items():
        yield pytest.param(key, output, id=f"{key}-{output}",
                           marks=pytest.mark.xfail(strict=True, reason=reason))
    for (key, output), reason in NOT_RESOLVED.items():
        yield pytest.param(key, output, id=f"{key}-{output}",
                           marks=pytest.mark.skip(reason=f"sign not resolved: {reason}"))


def reduced_base() -> str:
    """The shipped Table 3.1 base on a 2 mm web of 51 particles (a0 40 um), 150 us."""
    text = BASE.read_text()
    for key, value in (("length", '"2 mm"'), ("particles", "51"), ("duration", '"150 us"'),
                       ("time_step", '"auto"')):
        text, count = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, flags=re.M)
        assert count == 1, key
    return text.replace("[tensile_test]\n", '[tensile_test]\npulling_speed = "4 m/s"\n')


@pytest.fixture(scope="module")
def impacts(tmp_path_factory):
    out = tmp_path_factory.mktemp("table3_1_reduced")
    (out / "base.toml").write_text(reduced_base())
    text, count = re.subn(r"^base = .*$", 'base = "base.toml"', SWEEP.read_text(), flags=re.M)
    assert count == 1
    (out / "sweep.toml").write_text(text)
    sweep = load_sweep(out / "sweep.toml")
    outcome = run_sweep(sweep, out, workers=2)
    assert outcome.computed == 32
    return impact_factors(sweep, outcome.rows)


def test_every_entry_is_accounted_for():
    listed = [*REPRODUCED, *NOT_REPRODUCED, *NOT_RESOLVED]
    assert sorted(listed) == sorted((k, o) for k, row in THESIS.items() for o in row)


def test_the_sweep_has_the_thesis_parameters_ranges_and_ties():
    sweep = load_sweep(SWEEP)
    assert list(sweep.vary) == list(THESIS)
    ends = {key: set() for key in THESIS}
    for point in sweep.points():
        scene = resolved_dict(load_scene(sweep.base, point))
        web, adhesive = scene["web"], scene["adhesive"]
        assert web["plasticity"]["plastic_modulus"] == pytest.approx(0.1 * web["youngs_modulus"])
        assert adhesive["mode_I_energy"] == adhesive["mode_II_energy"]
        for key in THESIS:
            table, name = key.split(".")
            ends[key].add(round(scene[table][name], 9))
    assert ends[BW] == {0.015, 0.025}  # kg/m^2
    assert ends[ANGLE] == {round(math.radians(x), 9) for x in (75.0, 95.0)}
    assert ends[RATIO] == {0.15, 0.3}
    assert ends[E1] == {1e8, 1e9}
    assert ends[G] == {25.0, 100.0}


@pytest.mark.parametrize("key, output", list(entries()))
def test_sign_agrees_with_table_3_1(impacts, key, output):
    measured = impacts[key][output]
    assert measured * THESIS[key][output] > 0, f"{100 * measured:.1f}%"
