"""Hard cases stay stable: they complete without NaN, close the energy balance, and neither
the blade nor the web is penetrated."""

import numpy as np
import pytest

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


def test_hard_case_no_penetration(hard_run):
    h = hard_run.scene.web.thickness
    assert hard_run.max_blade_penetration < 1e-3 * h
    # the exponential barrier was met but never crossed: d stayed a fair fraction of d_c
    assert 0.1 < hard_run.min_self_contact_gap <= 1.0
