"""Hard cases stay stable: they complete without NaN, close the energy balance, and neither
the blade nor the web is penetrated."""

import numpy as np
import pytest

from crepe_model.analysis import self_crossings
from crepe_model.results import energy_balance_error
from crepe_model.scene import scene_from_dict
from crepe_model.simulate import run_scene

# one scene with every hard condition of issue 2 at once: creping angle 70 deg with creping
# ratio 40% (heavy self-contact), 3000 m/min, E = 1000 MPa with h = 30 um, G = 200 N/m,
# a0 = 6.7 um < h/4
HARD = {
    "web": {"thickness": "30 um", "density": 500, "youngs_modulus": "1000 MPa",
            "length": "2 mm"},
    "adhesive": {"mode_I_energy": "200 N/m", "mode_II_energy": "200 N/m"},
    "blade": {"angle": "70 deg"},
    "process": {"yankee_speed": "3000 m/min", "creping_ratio": 0.4},
    "self_contact": {},
    "numerics": {"particles": 301, "duration": "20 us"},
}

ENERGY_TOLERANCE = 1e-3  # max |residual| / (work in + initial energy); measured 2e-5


@pytest.fixture(scope="module")
def hard_run():
    return run_scene(scene_from_dict(HARD))


def test_hard_case_completes_finite(hard_run):
    assert hard_run.steps > 0
    assert np.all(np.isfinite(hard_run.final_position))
    assert np.all(np.isfinite(hard_run.creping_force))
    assert hard_run.creping_force.max() > 0.0


def test_hard_case_energy_balance(hard_run):
    assert energy_balance_error(hard_run.energies) < ENERGY_TOLERANCE


LONG_WEB = {**HARD,
            "web": {**HARD["web"], "length": "40 mm", "youngs_modulus": "300 MPa"},
            "process": {"yankee_speed": "1200 m/min", "creping_ratio": 0.2},
            "blade": {"angle": "85 deg"},
            "numerics": {"particles": 2401, "duration": "15 us"}}


def test_long_web_is_stable():
    # a 40 mm web: 2401 particles 16.7 um apart
    run = run_scene(scene_from_dict(LONG_WEB))
    assert np.all(np.isfinite(run.final_position))
    assert energy_balance_error(run.energies) < ENERGY_TOLERANCE
    assert run.max_blade_penetration < 1e-3 * run.scene.web.thickness


def test_hard_case_no_penetration(hard_run):
    h = hard_run.scene.web.thickness
    assert hard_run.max_blade_penetration < 1e-3 * h
    # the exponential barrier was met but never crossed: d stayed a fair fraction of d_c
    assert 0.1 < hard_run.min_self_contact_gap <= 1.0
    # and the web never passed through itself in any snapshot
    assert all(self_crossings(shot) == 0 for shot in hard_run.snapshot_position)


def test_heavy_self_contact_at_70_degrees_and_40_percent():
    # Fig. 2.11 scene at 70 deg, creping ratio 40%, 200 us: folds pile up against each other
    from pathlib import Path

    from crepe_model.scene import load_scene

    scene = load_scene(Path(__file__).parents[1] / "examples" / "scenes"
                       / "fig2_11_creping_angle.toml", {"blade.angle": "70 deg"})
    run = run_scene(scene)
    assert run.min_self_contact_gap < 0.9  # contacts were pressed into the barrier
    assert energy_balance_error(run.energies) < ENERGY_TOLERANCE  # measured 3.6e-4
    assert all(self_crossings(shot) == 0 for shot in run.snapshot_position)
    assert run.max_blade_penetration < 1e-3 * scene.web.thickness


# the Table 3.1 corner that went unstable on the automatic step (5.7 ns): basis weight
# 15 g/m2, 75 deg, creping ratio 30%, E1 100 MPa, E2 10 MPa, G 100 N/m, 51 particles over 2 mm
# (a0 > h). Folds pressed to d_s = 0.64 d_c stiffen the barrier (2.12) about 4x.
SOFT_PLASTIC_CORNER = {
    "web": {"basis_weight": "15 g/m^2", "youngs_modulus": "100 MPa", "viscosity": "20 Pa*s",
            "length": "2 mm",
            "plasticity": {"plastic_modulus": "10 MPa", "yield_stress": "30 MPa"}},
    "adhesive": {"mode_I_energy": "100 N/m", "mode_II_energy": "100 N/m"},
    "blade": {"angle": "75 deg"},
    "process": {"yankee_speed": "1200 m/min", "creping_ratio": 0.3},
    "self_contact": {},
    "numerics": {"particles": 51, "time_step": "auto", "duration": "40 us"},
}


def test_automatic_step_recovers_from_a_pressed_fold():
    with pytest.warns(RuntimeWarning, match="restarting with time_step"):
        result = run_scene(scene_from_dict(SOFT_PLASTIC_CORNER))
    assert result.time_step_restarts >= 1
    assert np.isfinite(result.final_position).all()
    assert energy_balance_error(result.energies) < 0.01


def test_a_given_time_step_is_never_changed(monkeypatch):
    from crepe_model import simulate
    from crepe_model.errors import InstabilityError

    calls = []

    def unstable(state, *args):
        calls.append(state.clock.dt)
        raise InstabilityError("energy balance broken")

    monkeypatch.setattr(simulate, "drive", unstable)
    given = {**SOFT_PLASTIC_CORNER, "numerics": {**SOFT_PLASTIC_CORNER["numerics"],
                                                 "time_step": "2 ns"}}
    with pytest.raises(InstabilityError):
        simulate.run_scene(scene_from_dict(given))
    assert calls == [2e-9]
    calls.clear()
    with pytest.raises(InstabilityError), pytest.warns(RuntimeWarning):
        simulate.run_scene(scene_from_dict(SOFT_PLASTIC_CORNER))
    assert len(calls) == simulate.AUTO_RESTARTS + 1
    assert calls == pytest.approx([calls[0] * 0.5**k for k in range(len(calls))])
