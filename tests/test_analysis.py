"""Crepe profile analysis (Sec. 2.3.4) and the analytical force, eqs. 2.20-2.23."""

import numpy as np
import pytest

from crepe_model.analysis import (
    adhesion_force,
    crepe_profile,
    dominant_wave,
    first_stage_maximum,
    fitted_alpha,
    maximum_creping_force,
)


@pytest.mark.parametrize("wavelength", [0.5e-3, 0.63e-3, 0.76e-3, 0.9e-3])
def test_dominant_wave_of_a_short_sinusoid(wavelength):
    # 2.3 mm of profile, as a 200 us run leaves on the blade: 2.5 to 4.6 periods
    s = np.arange(0.0, 2.3e-3, 16.7e-6)
    z = 1e-4 + 1.2e-4 * np.sin(2 * np.pi * s / wavelength + 0.3) + 0.05 * s
    _, _, found, amplitude = dominant_wave(s, z)
    assert found == pytest.approx(wavelength, rel=0.02)
    assert amplitude == pytest.approx(1.2e-4, rel=0.1)


def test_profile_is_the_outer_envelope_above_the_face():
    # a vertical blade face at x = 0; debonded points in the pocket (x < 0)
    y = np.linspace(0.0, 1e-3, 61)
    outer = np.column_stack([-2e-4 * (1 + np.sin(2 * np.pi * y / 5e-4)), y])
    inner = np.column_stack([-0.5e-4 * np.ones_like(y), y])
    pos = np.vstack([outer, inner])
    s, z = crepe_profile(pos, np.zeros(len(pos), dtype=bool), np.zeros(2),
                         np.array([0.0, 1.0]), np.array([-1.0, 0.0]), 1e-5)
    assert z.max() == pytest.approx(4e-4, rel=0.02)
    assert z.min() >= 0.5e-4 - 1e-12


def test_analytical_force_terms():
    e, h, g, rho, v = 100e6, 50e-6, 200.0, 300.0, 20.0
    assert adhesion_force(e, h, g) == pytest.approx(np.sqrt(2e6))
    total = maximum_creping_force(e, h, g, rho, v, alpha=0.7)
    assert total == pytest.approx(np.sqrt(2e6) + 0.7 * h * v * np.sqrt(rho * e))
    assert fitted_alpha(total, e, h, g, rho, v) == pytest.approx(0.7)


def test_first_stage_ends_at_buckling_not_at_impact_ringing():
    force = np.array([0, 300, 250, 600, 900, 1000, 1000, 700, 1300, 400.0])
    delamination = np.array([0, 0, 0, 0, 0, 1e-4, 2e-4, 2e-4, 2e-4, 3e-4])
    # the dip at impact (250 < 0.9 x 300) comes before any bond failed; 700 is buckling;
    # the 1300 spike after it is the buckled web striking the blade
    assert first_stage_maximum(force, delamination) == 1000.0


def test_self_crossings_counts_a_web_through_itself():
    from crepe_model.analysis import self_crossings

    zigzag = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 2.0]])
    assert self_crossings(zigzag) == 0
    through = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, -1.0]])
    assert self_crossings(through) == 1
