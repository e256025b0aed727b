"""Trends of Figs. 2.12-2.13 on the thesis's scene (h 50 um, E 100 MPa, rho 390, mu 20,
V_in 20 m/s, V_out 12 m/s, 200 us). Where the model does not reproduce a trend the test is
a strict xfail carrying the measured numbers (docs/validation.md)."""

from pathlib import Path

import pytest

from crepe_model.analysis import analyse
from crepe_model.scene import load_scene
from crepe_model.simulate import run_scene

SCENES = Path(__file__).parents[1] / "examples" / "scenes"


def crepe(overrides: dict) -> tuple[float, float]:
    """(wavelength m, mean creping force N/m) of the Fig. 2.13 scene with overrides."""
    result = run_scene(load_scene(SCENES / "fig2_13_fracture_energy.toml", overrides))
    analysis = analyse(result)
    return analysis.wavelength, analysis.creping_force_mean


@pytest.fixture(scope="module")
def by_energy():
    return {g: crepe({"adhesive.mode_I_energy": g, "adhesive.mode_II_energy": g})
            for g in (50.0, 100.0, 200.0)}


@pytest.fixture(scope="module")
def by_angle():
    return {a: crepe({"blade.angle": f"{a} deg"}) for a in (70, 80, 90)}


def test_higher_fracture_energy_shortens_wavelength_and_raises_force(by_energy):
    # Fig. 2.13, G_IC = G_IIC; measured: 0.86, 0.76, 0.72 mm and 491, 818, 1269 N/m
    wavelengths = [by_energy[g][0] for g in (50.0, 100.0, 200.0)]
    forces = [by_energy[g][1] for g in (50.0, 100.0, 200.0)]
    assert wavelengths[0] > wavelengths[1] > wavelengths[2]
    assert forces[0] < forces[1] < forces[2]


@pytest.mark.xfail(strict=True, reason=(
    "Fig. 2.12 not reproduced: measured wavelength 0.80, 0.76, 1.29 mm and mean force 806, "
    "818, 850 N/m at 70, 80, 90 deg; the thesis has both falling with the angle"))
def test_wavelength_and_force_fall_as_the_angle_rises(by_angle):
    assert by_angle[70][0] > by_angle[80][0] > by_angle[90][0]
    assert by_angle[70][1] > by_angle[80][1] > by_angle[90][1]


@pytest.fixture(scope="module")
def lower_mode_i(by_energy):
    return crepe({"adhesive.mode_I_energy": 25.0})


@pytest.mark.xfail(strict=True, reason=(
    "Fig. 2.13 mode mixity not reproduced in size: G_IC 25 N/m at G_IIC 100 N/m lengthens the "
    "wavelength by 0.4% (0.760 -> 0.763 mm), below the 2% this test asks; with 401, 801 and "
    "1001 particles: no wavelength, +2.6%, -28% (the wavelength is not converged in N)"))
def test_lower_mode_i_energy_lengthens_wavelength(by_energy, lower_mode_i):
    assert lower_mode_i[0] > 1.02 * by_energy[100.0][0]


def test_lower_mode_i_energy_lowers_the_mean_force(by_energy, lower_mode_i):
    # Fig. 2.13(a): at fixed G_IIC a lower G_IC lets the third-stage delamination run further,
    # so the mean force falls. Measured at G_IIC 100 N/m, G_IC 100 -> 25 N/m: 818 -> 812 N/m;
    # the sign is the same with 401, 801 and 1001 particles (735 -> 626, 771 -> 763,
    # 766 -> 760), and at G_IIC 200 N/m (1269 -> 1264, G_IC 50)
    assert lower_mode_i[1] < by_energy[100.0][1]
