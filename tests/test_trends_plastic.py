"""Trends of Chapter 3 (Figs. 3.3-3.4, 3.7-3.8) on the Fig. 3.7 scene (80 deg). Trends the
model does not reproduce are strict xfails carrying the measured numbers."""

import math
import tomllib
from pathlib import Path

import pytest

from crepe_model.analysis import analyse
from crepe_model.scene import load_scene, scene_from_dict
from crepe_model.simulate import run_scene

SCENE = Path(__file__).parents[1] / "examples" / "scenes" / "fig3_7_creping_ratio.toml"


def creping_only(plastic_modulus: str):
    data = tomllib.loads(SCENE.read_text())
    data.pop("tensile_test")
    data["web"]["plasticity"]["plastic_modulus"] = plastic_modulus
    return analyse(run_scene(scene_from_dict(data)))


def pulled(**overrides):
    return run_scene(load_scene(SCENE, {"tensile_test.pulling_speed": "2 m/s", **overrides}))


@pytest.fixture(scope="module")
def by_plastic_modulus():
    return {e2: creping_only(e2) for e2 in ("1 GPa", "100 MPa")}


@pytest.fixture(scope="module")
def tensile_runs():
    return {
        "base": pulled(),
        "ratio": pulled(**{"process.creping_ratio": 0.3}),
        "energy": pulled(**{"adhesive.mode_I_energy": "50 N/m",
                            "adhesive.mode_II_energy": "50 N/m"}),
        "energy_max": pulled(**{"adhesive.mode_I_energy": "100 N/m",
                                "adhesive.mode_II_energy": "100 N/m"}),
    }


def shortest_wavelength(analysis) -> float:
    """The crepe wavelength, or, where the spectrum still rises at the longest wave the
    profile resolves (a fold too long for it: nan), that longest wave, 2/3 of the profile."""
    if not math.isnan(analysis.wavelength):
        return analysis.wavelength
    assert math.isnan(analysis.amplitude)  # nan with it: no shape was fitted
    return (analysis.profile_s[-1] - analysis.profile_s[0]) / 1.5


def test_lower_plastic_modulus_lowers_force_and_wavelength(by_plastic_modulus):
    # Figs. 3.3-3.4; measured for E2 = E1 -> 0.1 E1 at full debonding: 1283 -> 1184 N/m, and
    # one elastic fold too long for the 3.1 mm profile (spectrum peak near 2.3 mm, 0.96 mm
    # high; longer than the 2.07 mm it resolves) -> 0.63 mm. (Run on past full debonding, to
    # 300 us, the loose tail gave 1.33 -> 0.56 mm.)
    elastic, plastic = by_plastic_modulus["1 GPa"], by_plastic_modulus["100 MPa"]
    assert plastic.first_stage_force_max < elastic.first_stage_force_max
    assert plastic.wavelength < shortest_wavelength(elastic)


def test_higher_creping_ratio_raises_stretch_and_lowers_modulus(tensile_runs):
    # Fig. 3.7; measured at creping ratio 0.2 -> 0.3: stretch 0.19 -> 0.39, initial modulus
    # 14.7 -> 6.0 MPa
    ratio, base = tensile_runs["ratio"].tensile, tensile_runs["base"].tensile
    assert ratio.stretch > base.stretch
    assert ratio.initial_modulus < base.initial_modulus


@pytest.mark.xfail(strict=True, reason=(
    "Fig. 3.8 not reproduced: at G 25 -> 50 N/m the stretch stays (0.191 -> 0.194) and the "
    "initial modulus falls (14.7 -> 5.1 MPa); the thesis has the stretch falling and the "
    "modulus rising"))
def test_higher_fracture_energy_lowers_stretch_and_raises_modulus(tensile_runs):
    higher, base = tensile_runs["energy"].tensile, tensile_runs["base"].tensile
    assert higher.stretch < base.stretch
    assert higher.initial_modulus > base.initial_modulus


def test_over_the_table_3_1_range_fracture_energy_lowers_stretch_and_raises_modulus(
    tensile_runs,
):
    # Fig. 3.8 over G 25 -> 100 N/m, Table 3.1's range (the step to 50 N/m above is not
    # reproduced). Measured at 25, 50, 75, 100 N/m: stretch 0.191, 0.194, 0.124, 0.077;
    # initial modulus 14.7, 5.1, 7.9, 24.2 MPa; amplitude 57, 33, 10, 5.5 um
    highest, base = tensile_runs["energy_max"].tensile, tensile_runs["base"].tensile
    assert highest.stretch < base.stretch
    assert highest.initial_modulus > base.initial_modulus


def test_higher_fracture_energy_lowers_the_amplitude(tensile_runs):
    # Fig. 3.8(a): A falls with G (57, 33, 5.5 um at 25, 50, 100 N/m); lambda does not here
    amplitudes = [analyse(tensile_runs[k]).amplitude for k in ("base", "energy", "energy_max")]
    assert amplitudes[0] > amplitudes[1] > amplitudes[2]
