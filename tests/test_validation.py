"""Validation against the thesis's analytical results (Sec. 2.3.3, Appendix A)."""

import numpy as np
import pytest

from crepe_model.analysis import adhesion_force
from crepe_model.errors import CrepeError
from crepe_model.validation import run_validation

# Fig. 2.9: V_in 5-25 m/s (a) and E 100-600 MPa (b); the corners and the centre of that box
FIG_2_9 = [(5.0, 100e6), (25.0, 100e6), (5.0, 600e6), (25.0, 600e6), (15.0, 350e6)]


@pytest.fixture(scope="module")
def fig_2_9_reports():
    return {
        (speed, modulus): run_validation(
            "max-force", {"yankee_speed": speed, "youngs_modulus": modulus, "particles": 401,
                          "length": 8e-3})
        for speed, modulus in FIG_2_9
    }


@pytest.mark.parametrize("point", FIG_2_9, ids=[f"{v:g}m/s-{e / 1e6:g}MPa" for v, e in FIG_2_9])
def test_max_force_matches_eq_2_23_within_10_percent(fig_2_9_reports, point):
    report = fig_2_9_reports[point]
    assert report.passed, report.as_dict()
    # the adhesion term alone (eq. 2.20) is the exact quasi-static limit, approached from above
    assert report.measured > adhesion_force(point[1], 50e-6, 200.0)


def test_max_force_rises_with_speed_and_modulus(fig_2_9_reports):
    f = {point: report.measured for point, report in fig_2_9_reports.items()}
    for modulus in (100e6, 600e6):
        assert f[(25.0, modulus)] > f[(5.0, modulus)]
    for speed in (5.0, 25.0):
        assert f[(speed, 600e6)] > f[(speed, 100e6)]


def test_buckle_delamination_appendix_a_within_5_percent():
    report = run_validation("buckle-delamination", {})
    assert report.details["half_width_damage_front"] > report.details["half_width_initial"]
    assert report.details["residual_kinetic_fraction"] < 1e-6
    assert report.passed, report.as_dict()


def least_squares_alpha(reports) -> float:
    """alpha of eq. 2.23 over a set of points: sum(a_i * I_i) / sum(I_i^2)."""
    inertia = np.array([r.details["inertia_term"] for r in reports])
    excess = np.array([r.measured - r.details["adhesion_term"] for r in reports])
    return float(inertia @ excess / (inertia @ inertia))


@pytest.mark.xfail(strict=True, reason=(
    "coupling coefficient alpha of eq. 2.23: the thesis fits 0.7 (Fig. 2.9); this model "
    "measures about 0.14 at 20-25 m/s with the thesis's sigma_c = 0.01 E (docs/validation.md)"))
def test_alpha_in_thesis_range(fig_2_9_reports):
    alpha = least_squares_alpha(fig_2_9_reports.values())
    assert 0.6 <= alpha <= 0.8, alpha


def test_a_short_process_zone_gives_the_thesis_alpha():
    # alpha measures how much of the impact stress h V sqrt(rho E) survives into the first
    # stage. With sigma_c = 0.1 E (delta_m 10x shorter than at 0.01 E) the bond fails within
    # about one wave transit of the cohesive zone, and F_m rises linearly with V_in as in
    # Fig. 2.9. Measured alpha per point: 0.635 (5 m/s, 100 MPa), 0.639 (25, 100), 1.11
    # (5, 600: an excess of 44 N/m over eq. 2.23, 1.2% of F_m), 0.622 (25, 600), 0.643 (15,
    # 350); 0.63 at 10 and 20 m/s too. With 0.01 E: 0.13 (the xfail above)
    reports = {(speed, modulus): run_validation(
        "max-force", {"yankee_speed": speed, "youngs_modulus": modulus, "particles": 401,
                      "length": 8e-3, "strength_ratio": 0.1})
        for speed, modulus in FIG_2_9}
    for report in reports.values():
        assert report.passed, report.as_dict()
    assert 0.6 <= least_squares_alpha(reports.values()) <= 0.8
    # F_m linear in V_in: the same alpha at 5 and 25 m/s
    slow, fast = (reports[(v, 100e6)].details["alpha_fitted"] for v in (5.0, 25.0))
    assert abs(slow - fast) < 0.05


@pytest.fixture(scope="module")
def convergence_reports():
    return {n: run_validation("buckle-delamination", {"particles": n}) for n in (201, 301, 501)}


def test_buckle_delamination_converges_with_particles(convergence_reports):
    # Fig. A.2: the normalised maximum deflection settles as N grows
    zeta = {n: r.measured for n, r in convergence_reports.items()}
    assert abs(zeta[501] - zeta[301]) < abs(zeta[301] - zeta[201]) + 0.01 * zeta[501]
    assert abs(zeta[501] - zeta[301]) < 0.02 * zeta[501]
    errors = [convergence_reports[n].relative_error for n in (201, 301, 501)]
    assert errors[-1] < errors[0]


@pytest.mark.parametrize("mode_ratio", [1.0, 3.0])
def test_buckle_delamination_other_mode_mixities(mode_ratio):
    # Fig. A.3: G_IC = 0.8 Gamma0 with other G_IIC/G_IC
    report = run_validation("buckle-delamination", {"mode_ratio": mode_ratio})
    assert report.passed, report.as_dict()


@pytest.mark.parametrize("case, params, words", [
    ("max-force", {"angle": 180.0}, ["angle=180", "(0, 180) deg"]),
    ("max-force", {"particles": 100.5}, ["particles=100.5", "an integer"]),
    ("buckle-delamination", {"particles": -5.0}, ["particles=-5", "integer >= 3"]),
    ("buckle-delamination", {"particles": 20.0}, ["particles = 20", "particles >= 21"]),
    ("buckle-delamination", {"strain": 0.005}, ["strain = 0.005", "buckling strain", "0.008225"]),
    ("buckle-delamination", {"half_width": 60.0}, ["half_width = 60", "length/2 = 50"]),
    ("buckle-delamination", {"mode_ratio": -1.0}, ["mode_ratio=-1", "> 0"]),
    ("cantilever", {"sublayers": 0.0}, ["sublayers=0", "integer in [2, 1000]"]),
    ("cantilever", {"sublayers": 1001.0}, ["sublayers=1001", "integer in [2, 1000]"]),
    ("cantilever", {"yield_stress": -1.0}, ["yield_stress=-1", "> 0 Pa"]),
    ("cantilever", {"plastic_modulus": 2e10}, ["plastic_modulus", "youngs_modulus (1e+10 Pa)"]),
    # 0.6 mm in 5 steps of 0.12 mm: no sample below 0.8 x the yield deflection 0.104 mm, so the
    # elastic slope was NaN
    ("cantilever", {"increments": 5.0}, ["increments = 5", "0.12 mm a step", "0.08333 mm",
                                         "increments >= 8"]),
    # "must be > 0 m/s" for inf; a converted angle showed only the converted number
    ("max-force", {"yankee_speed": "inf"}, ["yankee_speed=inf must be a finite number > 0"]),
    ("max-force", {"angle": "3.2 rad"}, ["angle=3.2 rad (183.346 deg) must be in (0, 180)"]),
    # a first step exactly at the edge of the fit (5 mm / 60 = 0.08333 mm) gave NaN too
    ("cantilever", {"max_deflection": 5e-3, "increments": 60.0},
     ["increments = 60", "0.08333 mm a step", "increments >= 61"]),
    # bilinear laws with delta_m <= delta_c: an energy-balance stop, a FAIL or even a PASS
    ("buckle-delamination", {"mode_ratio": 0.1},
     ["mode_ratio = 0.1", "delta_m = 2 G / sigma_c = 0.16 um", "delta_c = 0.01 h = 0.5 um",
      "mode_ratio must be > 0.312"]),
    ("buckle-delamination", {"mode_I": 0.1}, ["mode_I = 0.1", "0.2 um", "mode_I must be > 0.25"]),
    ("max-force", {"strength_ratio": 0.9, "mode_II_energy": 20.0},
     ["mode_II_energy = 20 N/m", "0.444 um", "mode_II_energy must be > 22.5 N/m"]),
])
def test_a_parameter_out_of_range_is_refused_with_its_range(case, params, words):
    # each of these ran before it was checked, into a ZeroDivisionError, a NumPy error, an
    # energy-balance stop or (yield_stress < 0) a run that did not end
    with pytest.raises(CrepeError) as refused:
        run_validation(case, params)
    for word in words:
        assert word in str(refused.value)


@pytest.mark.parametrize("case, name, raw, value", [
    ("max-force", "yankee_speed", "1200 m/min", 20.0),
    ("max-force", "thickness", "50 um", 50e-6),
    ("max-force", "youngs_modulus", "0.6 GPa", 600e6),
    ("max-force", "angle", "1.5707963267948966 rad", 90.0),
    ("max-force", "angle", "85", 85.0),  # a bare number is in the unit shown
    ("cantilever", "yield_stress", "10 MPa", 10e6),
    ("buckle-delamination", "strain", "2 %", 0.02),
])
def test_a_parameter_may_carry_its_unit(case, name, raw, value):
    from crepe_model.validation import CASES

    assert CASES[case][1][name].read(name, raw) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("case, name, raw, meant", [
    ("max-force", "thickness", "50", '"50 um"'),
    ("max-force", "yankee_speed", "1200", "m/min"),
    ("cantilever", "yield_stress", "10", '"10 MPa"'),
])
def test_a_bare_number_far_outside_its_usual_range_is_warned_of(case, name, raw, meant):
    from crepe_model.validation import CASES

    with pytest.warns(UserWarning, match=f"--param {name}={raw}: a bare number") as caught:
        CASES[case][1][name].read(name, raw)
    assert meant in str(caught[0].message)


@pytest.mark.parametrize("params, words", [
    ({"thickness": "50 kg"}, ["--param thickness", "a length"]),
    ({"angle": "200 deg"}, ["angle=200", "(0, 180) deg"]),
    ({"yankee_speed": "fast"}, ["--param yankee_speed", "a speed"]),
])
def test_a_parameter_in_a_wrong_unit_is_refused_by_name(params, words):
    with pytest.raises(CrepeError) as refused:
        run_validation("max-force", params)
    for word in words:
        assert word in str(refused.value)


@pytest.mark.parametrize("case, params", [
    ("cantilever", {"particles": 21.0, "increments": 8.0}),
    ("buckle-delamination", {"particles": 201.0}),
])
def test_a_case_reports_its_progress_to_the_end(case, params):
    # `crepe validate` draws its progress bar from these calls
    calls = []
    run_validation(case, params, progress=lambda done, total: calls.append((done, total)))
    done, total = zip(*calls, strict=True)
    assert list(done) == sorted(done) and done[-1] == total[-1] > 0
    if case == "cantilever":
        assert calls == [(i, 8) for i in range(1, 9)]
