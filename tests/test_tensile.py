"""Relaxation and the virtual tensile test of the creped sheet (Secs. 3.4-3.5)."""

from pathlib import Path

import numpy as np
import pytest

from crepe_model.analysis import analyse
from crepe_model.results import load_run, save_run, summary
from crepe_model.scene import load_scene
from crepe_model.simulate import run_scene
from crepe_model.system import build_creping_system
from crepe_model.tensile import creped_range, cut_sheet

SCENE = Path(__file__).parents[1] / "examples" / "scenes" / "fig3_7_creping_ratio.toml"


@pytest.fixture(scope="module")
def tested():
    return run_scene(load_scene(SCENE, {"tensile_test.pulling_speed": "2 m/s"}))


def test_tensile_curve_reaches_the_stop_stress(tested):
    test = tested.tensile
    stop = 0.3 * tested.scene.web.plasticity.yield_stress
    assert test.stress[-1] >= stop > test.stress[-2]
    assert np.all(np.diff(test.strain) > 0.0)  # displacement control
    assert 0.0 < test.stretch <= test.strain[-1]
    # the creped sheet is far softer than its base sheet (thesis: ~20 MPa from E1 = 1 GPa;
    # measured 14.7 MPa)
    assert 0.0 < test.initial_modulus < 0.1 * tested.scene.web.youngs_modulus
    assert test.residual_kinetic_fraction < 1e-3  # relaxed to rest before the pull
    # it stiffens as the folds open: the last slope exceeds the initial modulus
    last_slope = (test.stress[-1] - test.stress[-3]) / (test.strain[-1] - test.strain[-3])
    assert last_slope > test.initial_modulus


def test_the_default_pulling_speed_is_quasi_static():
    # issue 3: halving the pulling speed changes the stretch and the initial modulus by less
    # than 2% (measured from the default 0.5 m/s to 0.25 m/s: 0.02% and 0.3%)
    scene = load_scene(SCENE)
    half = scene.tensile_test.pulling_speed / 2
    default = run_scene(scene).tensile
    slower = run_scene(load_scene(SCENE, {"tensile_test.pulling_speed": half})).tensile
    assert slower.stretch == pytest.approx(default.stretch, rel=0.02)
    assert slower.initial_modulus == pytest.approx(default.initial_modulus, rel=0.02)


def test_summary_and_results_carry_the_test(tested, tmp_path):
    digest = summary(tested, analyse(tested))
    for key in ("stretch", "initial_modulus", "amplitude_to_wavelength"):
        assert digest[key] is not None and digest[key] > 0.0
    save_run(tested, analyse(tested), tmp_path)
    data = load_run(tmp_path)
    np.testing.assert_allclose(data.tensile["stress"], tested.tensile.stress)
    assert data.tensile["stretch"] == pytest.approx(tested.tensile.stretch)


def test_results_keep_the_plastic_state(tested, tmp_path):
    # issue 3: the stress state per link and per sublayer is saved with the results
    save_run(tested, None, tmp_path)
    state = load_run(tmp_path).final_plastic
    n = tested.particles
    sublayers = tested.scene.web.plasticity.sublayers
    assert state["link_stress"].shape == (n - 1,)
    assert state["sublayer_stress"].shape == state["sublayer_back"].shape == (n - 2, sublayers)
    for name, value in tested.final_plastic.items():
        np.testing.assert_array_equal(state[name], value)
    # the creped web yielded: plastic strain where the back stress moved, none where it did not
    yielded = np.abs(state["link_back"]) > 0.0
    assert yielded.any() and not yielded.all()
    assert np.abs(state["link_plastic_strain"][yielded]).max() > 1e-3
    np.testing.assert_allclose(state["link_plastic_strain"][~yielded], 0.0, atol=1e-12)
    # kinematic hardening: |sigma - alpha| never exceeds sigma_y
    yield_stress = tested.scene.web.plasticity.yield_stress
    assert np.abs(state["sublayer_stress"] - state["sublayer_back"]).max() <= yield_stress * (
        1.0 + 1e-9)


def test_the_cut_sheet_keeps_its_plastic_history():
    scene = load_scene(SCENE, {"numerics.duration": "30 us"})
    system = build_creping_system(scene)
    from crepe_model.simulate import run_system
    from crepe_model.timestep import choose_time_step

    dt, limit = choose_time_step(system, 1e-9)
    run_system(system, scene, 30e-6, dt, limit, 1e-7, 1e-5)
    start, stop = creped_range(system)
    sheet = cut_sheet(system, start, stop, 0.3)
    assert np.abs(system.plastic.link_back[start:stop - 1]).max() > 0.0  # it did yield
    np.testing.assert_array_equal(sheet.plastic.link_back, system.plastic.link_back[start:stop - 1])
    np.testing.assert_array_equal(sheet.plastic.sublayer_stress,
                                  system.plastic.sublayer_stress[:, start:stop - 2])
    np.testing.assert_array_equal(sheet.particles.pos, system.particles.pos[start:stop])
