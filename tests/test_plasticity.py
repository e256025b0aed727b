"""Elasto-plastic web (Sec. 3.2): the bilinear kinematic-hardening law, and E2 = E1 is the
elastic engine."""

import re

import numpy as np
import pytest
from conftest import creping_dict, unstable_plastic_dict

from crepe_model.effects import ledger
from crepe_model.effects.axial import make_axial_links
from crepe_model.effects.bending import apply_bending, make_bending_triples
from crepe_model.effects.plasticity import (
    apply_plastic_axial,
    apply_plastic_bending,
    make_plasticity,
    plastic_stored_energy,
)
from crepe_model.errors import SimulationError
from crepe_model.results import energy_balance_error
from crepe_model.scene import scene_from_dict
from crepe_model.simulate import run_scene

E1, E2, SY = 1e9, 1e8, 3e7
H = E1 * E2 / (E1 - E2)


def one_link(e2=E2):
    plastic = make_plasticity(np.array([E1]), np.array([e2]), np.array([SY]), np.array([1e-4]),
                              np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), 1e-3, 1.0, 20)
    links = make_axial_links(np.array([0]), np.array([1]), np.array([1e-3]),
                             np.array([E1 * 1e-4 / 1e-3]), np.array([0.0]))
    return links, plastic


def stress_at(links, plastic, strain, acc):
    pos = np.array([[0.0, 0.0], [1e-3 * (1 + strain), 0.0]])
    force = np.zeros((2, 2))
    apply_plastic_axial(links, plastic, pos, np.zeros((2, 2)), force, acc, 1e-9)
    return force[0, 0] / 1e-4  # tension / (w h)


def bilinear_reference(path):
    """Closed-form bilinear kinematic hardening along a strain path, by tiny steps."""
    stress, back, out = 0.0, 0.0, []
    previous = 0.0
    for strain in path:
        trial = stress + E1 * (strain - previous)
        excess = abs(trial - back) - SY
        if excess > 0:
            sign = np.sign(trial - back)
            slip = excess / (E1 + H)
            stress, back = trial - E1 * slip * sign, back + H * slip * sign
        else:
            stress = trial
        previous = strain
        out.append(stress)
    return np.array(out)


def test_single_link_load_unload_reverse_follows_kinematic_hardening():
    links, plastic = one_link()
    eps_y = SY / E1
    path = np.concatenate([np.linspace(0, 5 * eps_y, 200), np.linspace(5 * eps_y, -5 * eps_y, 400),
                           np.linspace(-5 * eps_y, 2 * eps_y, 300)])
    acc = np.zeros(ledger.SIZE)
    stresses = np.array([stress_at(links, plastic, e, acc) for e in path])
    np.testing.assert_allclose(stresses, bilinear_reference(path), rtol=1e-9, atol=1e-3)
    # the textbook landmarks: slope E2 after yield; unloading elastic over 2 sigma_y, so
    # reverse yield at sigma_peak - 2 sigma_y (Bauschinger effect)
    peak = SY + E2 * (5 * eps_y - eps_y)
    assert stresses[199] == pytest.approx(peak, rel=1e-9)
    unloading = path[200:600]
    at = {m: 200 + int(np.argmin(np.abs(unloading - m * eps_y))) for m in (4, 3, 2)}
    assert stresses[at[4]] == pytest.approx(peak - E1 * (path[199] - path[at[4]]), rel=1e-6)
    assert stresses[at[3]] == pytest.approx(peak - 2 * SY, rel=1e-2)
    assert stresses[at[2]] == pytest.approx(peak - 2 * SY - E2 * eps_y, rel=1e-2)
    # dissipation: work minus the stored elastic energy is positive after a loop
    axial, _ = plastic_stored_energy(plastic)
    assert acc[ledger.WORK_PLASTIC] - axial > 0.0


def test_equal_moduli_never_yield():
    links, plastic = one_link(e2=E1)
    acc = np.zeros(ledger.SIZE)
    assert stress_at(links, plastic, 0.05, acc) == pytest.approx(E1 * 0.05)


def test_unyielded_sublayer_bending_equals_elastic_bending():
    # a bent triple below yield: the sublayer moment is the elastic k_b/a0 theta
    pos = np.array([[0.0, 0.0], [1e-5, 0.0], [2e-5, 2e-7]])
    vel = np.zeros_like(pos)
    h, w, a0 = 3e-5, 1.0, 1e-5
    triples = make_bending_triples(np.array([0]), np.array([1]), np.array([2]),
                                   np.array([E1 * w * h**3 / (12 * a0)]), np.array([0.0]),
                                   np.array([0.0]))
    plastic = make_plasticity(np.full(2, E1), np.full(2, E2), np.full(2, 1e12), np.full(2, h),
                              np.array([E1]), np.array([E2]), np.array([1e12]), np.array([h]),
                              a0, w, 20)
    elastic, plastic_force = np.zeros_like(pos), np.zeros_like(pos)
    apply_bending(triples, pos, vel, elastic, np.zeros(ledger.SIZE), 1e-9)
    apply_plastic_bending(triples, plastic, pos, vel, plastic_force, np.zeros(ledger.SIZE), 1e-9)
    np.testing.assert_allclose(plastic_force, elastic, rtol=1e-9, atol=1e-12 * abs(elastic).max())


@pytest.fixture(scope="module")
def elastic_and_equal_moduli():
    data = creping_dict(duration="10 us", time_step="1 ns")  # same step for both
    elastic = run_scene(scene_from_dict(data))
    data["web"]["plasticity"] = {"plastic_modulus": "100 MPa", "yield_stress": "1 MPa"}
    equal = run_scene(scene_from_dict(data))  # E2 = E1 = 100 MPa
    return elastic, equal


def test_e2_equal_e1_reproduces_the_elastic_engine(elastic_and_equal_moduli):
    elastic, equal = elastic_and_equal_moduli
    assert "plasticity" in equal.effects and "plasticity" not in elastic.effects
    scale = np.abs(elastic.creping_force).max()
    assert np.abs(equal.creping_force - elastic.creping_force).max() < 1e-6 * scale
    assert np.abs(equal.final_position - elastic.final_position).max() < 1e-9


def test_unstable_plastic_step_is_stopped_by_the_energy_guard():
    # below the limit of the rest geometry, but unstable once yielded links have shortened
    data = unstable_plastic_dict()
    limit = data["numerics"]["time_step"] / 0.95
    with pytest.raises(SimulationError, match="energy balance broken .* shortest link") as info:
        run_scene(scene_from_dict(data))
    # the message says why: the step against the rest limit, and the limit of links that short
    message = str(info.value)
    assert f"95% of the stability limit {limit:.4g} s of the undeformed web" in message
    lowered = float(re.search(r"bring the limit down to (\S+) s", message).group(1))
    assert lowered < 0.95 * limit
    # when: the first record past the guard, its step, and where the run stopped after it
    found = re.search(r"broken at step (\d+) \(t = (\S+) s, the first record past 5%; "
                      r"stopped at t = (\S+) s\)", message)
    step, broken, stopped = int(found.group(1)), float(found.group(2)), float(found.group(3))
    assert step == round(broken / (0.95 * limit)) and 0.0 < broken <= stopped
    assert np.isclose(info.value.partial.time, broken, rtol=1e-5).any()  # a record's time
    # where: the shortest link's particles, which are neighbours
    i, j = map(int, re.search(r"between particles (\d+) and (\d+)", message).groups())
    assert j == i + 1


def test_the_energy_guard_does_not_wait_for_a_coarse_record():
    """It read only the records: with one record per run, the scene above went on to its end
    (20 us) before it was stopped, although it had broken down by 5 us."""
    data = unstable_plastic_dict()
    data["numerics"]["record_interval"] = data["numerics"]["duration"]
    with pytest.raises(SimulationError, match="energy balance broken") as info:
        run_scene(scene_from_dict(data))
    stopped = float(re.search(r"stopped at t = (\S+) s", str(info.value)).group(1))
    assert stopped < 0.5 * 20e-6
    partial = info.value.partial
    assert partial.time[-1] == pytest.approx(stopped)  # the state at the check is recorded
    assert energy_balance_error(partial.energies) > 0.05


def test_plastic_creping_conserves_energy():
    data = creping_dict(duration="20 us")
    data["web"]["plasticity"] = {"plastic_modulus": "20 MPa", "yield_stress": "1 MPa"}
    run = run_scene(scene_from_dict(data))
    assert run.energies["dissipated_plastic"][-1] > 0.0
    assert energy_balance_error(run.energies) < 0.01


@pytest.fixture(scope="module")
def cantilever():
    from crepe_model.validation import run_validation

    # Appendix B at 51 particles (the thesis's 201 take minutes: the beam is 4 a0 thick)
    return run_validation("cantilever", {"particles": 51})


def test_cantilever_follows_the_elastic_beam_before_yield(cantilever):
    assert cantilever.passed, {k: v for k, v in cantilever.as_dict().items()
                               if not isinstance(v, list)}


def test_cantilever_softens_after_yield(cantilever):
    deflection = np.array(cantilever.details["deflection"])
    load = np.array(cantilever.details["load"])
    assert np.all(np.diff(load) > 0.0)  # E2 > 0: it still hardens
    slopes = np.diff(load) / np.diff(deflection)
    assert slopes[-1] < 0.5 * cantilever.reference  # the partly yielded section is soft
    assert cantilever.details["load_at_max_over_elastic"] < 0.6


def test_cantilever_follows_the_elastoplastic_beam_after_yield(cantilever):
    # measured 0.41% at the default 60 increments (1.65% at 20: each rise overshoots)
    assert cantilever.details["plastic_branch_relative_error"] < 0.01
    deflection = np.array(cantilever.details["deflection"])
    reference = np.array(cantilever.details["elastoplastic_load"])
    past = deflection > 2.0 * cantilever.details["yield_deflection"]
    assert np.all(reference[past] < 0.9 * cantilever.reference * deflection[past])


BEAM = {"youngs_modulus": 10e9, "plastic_modulus": 2e9, "yield_stress": 10e6,
        "thickness": 1e-3}


def test_the_elastoplastic_section_bends_elastically_to_first_yield_then_harden():
    from crepe_model.validation import elastoplastic_curvature, elastoplastic_moment

    inertia = BEAM["thickness"] ** 3 / 12.0
    first_yield = 2.0 * BEAM["yield_stress"] / (BEAM["youngs_modulus"] * BEAM["thickness"])
    kappa = first_yield * np.array([0.3, 1.0, 2.0, 50.0, 1e4])
    moment = elastoplastic_moment(kappa, BEAM)
    assert np.allclose(moment[:2], BEAM["youngs_modulus"] * inertia * kappa[:2], rtol=1e-12)
    assert np.all(moment[2:] < BEAM["youngs_modulus"] * inertia * kappa[2:])
    # far past yield the section is the E2 beam plus the stress block of (sigma_y - E2 eps_y)
    block = (BEAM["yield_stress"] - BEAM["plastic_modulus"] * first_yield * 0.5
             * BEAM["thickness"]) * BEAM["thickness"] ** 2 / 4.0
    assert moment[-1] == pytest.approx(BEAM["plastic_modulus"] * inertia * kappa[-1] + block,
                                       rel=1e-6)
    assert np.allclose(elastoplastic_curvature(moment, BEAM), kappa, rtol=1e-9)
    perfect = elastoplastic_moment(kappa, {**BEAM, "plastic_modulus": 0.0})
    assert perfect[-1] == pytest.approx(BEAM["yield_stress"] * BEAM["thickness"] ** 2 / 4.0,
                                        rel=1e-6)  # the plastic moment
    same = elastoplastic_moment(kappa, {**BEAM, "plastic_modulus": BEAM["youngs_modulus"]})
    assert np.allclose(same, BEAM["youngs_modulus"] * inertia * kappa, rtol=1e-12)


def test_the_elastoplastic_beam_is_the_elastic_one_before_yield():
    from crepe_model.validation import elastoplastic_load

    span = 12.5e-3
    stiffness = 3.0 * BEAM["youngs_modulus"] * BEAM["thickness"] ** 3 / 12.0 / span**3
    first = 2.0 / 3.0 * BEAM["yield_stress"] * span**2 / (BEAM["youngs_modulus"]
                                                         * BEAM["thickness"])
    deflection = np.array([0.2, 0.9, 3.0]) * first
    load = elastoplastic_load(deflection, span, BEAM)
    assert np.allclose(load[:2], stiffness * deflection[:2], rtol=1e-4)
    assert load[2] < 0.8 * stiffness * deflection[2]


@pytest.mark.xfail(strict=True, reason=(
    "E2 = 0 at 20 sublayers: the discrete section keeps hardening past the collapse load "
    "M_p/L, 4.97% above it at 5.8 yield deflections (30 increments; 5.90% at 60, 0.87% at 80 "
    "sublayers): each sublayer's own elastic bending, E1 kappa w h^3/(12 n^2), never yields"))
def test_a_perfectly_plastic_cantilever_follows_the_beam():
    from crepe_model.validation import run_validation

    report = run_validation("cantilever", {"particles": 51, "plastic_modulus": 0.0,
                                           "increments": 30})
    assert report.details["plastic_branch_relative_error"] < report.tolerance
