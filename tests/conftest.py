"""Shared scenes for the tests."""

import pytest

from crepe_model.scene import scene_from_dict


def creping_dict(**numerics) -> dict:
    """A small Fig. 2.10-like scene: 101 particles over 2 mm, 20 us."""
    return {
        "web": {"thickness": "50 um", "density": 300, "youngs_modulus": "100 MPa",
                "viscosity": 20, "length": "2 mm"},
        "adhesive": {"mode_I_energy": "100 N/m", "mode_II_energy": "100 N/m"},
        "blade": {"angle": "80 deg"},
        "process": {"yankee_speed": "20 m/s", "creping_ratio": 0.4},
        "self_contact": {},
        "numerics": {"particles": 101, "duration": "20 us", "record_interval": "0.1 us",
                     "snapshot_interval": "1 us", **numerics},
    }


@pytest.fixture
def small_scene():
    return scene_from_dict(creping_dict())
