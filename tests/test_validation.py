"""Validation against the thesis's analytical results (Sec. 2.3.3, Appendix A)."""

import pytest

from crepe_model.analysis import adhesion_force
from crepe_model.validation import run_validation


def test_max_force_matches_eq_2_23_within_10_percent():
    report = run_validation("max-force", {"yankee_speed": 20.0, "particles": 401,
                                          "length": 8e-3})
    assert report.passed, report.as_dict()
    # the adhesion term alone (eq. 2.20) is the exact quasi-static limit
    assert report.measured > adhesion_force(100e6, 50e-6, 200.0)


def test_buckle_delamination_appendix_a_within_5_percent():
    report = run_validation("buckle-delamination", {})
    assert report.details["half_width_damage_front"] > report.details["half_width_initial"]
    assert report.details["residual_kinetic_fraction"] < 1e-6
    assert report.passed, report.as_dict()


@pytest.mark.xfail(strict=True, reason=(
    "coupling coefficient alpha of eq. 2.23: the thesis fits 0.7 (Fig. 2.9); this model "
    "measures about 0.14 at 20-25 m/s (docs/validation.md)"))
def test_alpha_in_thesis_range():
    report = run_validation("max-force", {"yankee_speed": 20.0, "particles": 401,
                                          "length": 8e-3})
    assert 0.6 <= report.details["alpha_fitted"] <= 0.8
