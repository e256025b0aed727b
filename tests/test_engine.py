"""The assembled engine on short runs: stability, conservation, contact, time-step safety."""

import re
import warnings

import numpy as np
import pytest
from conftest import creping_dict

from crepe_model.analysis import self_crossings
from crepe_model.errors import SceneError, SimulationError
from crepe_model.results import energy_balance_error
from crepe_model.scene import scene_from_dict
from crepe_model.simulate import run_scene
from crepe_model.system import build_creping_system
from crepe_model.timestep import SAFETY, choose_time_step, stability_limit


@pytest.fixture(scope="module")
def small_run():
    return run_scene(scene_from_dict(creping_dict()))


def test_run_is_finite_and_conserves_energy(small_run):
    assert np.all(np.isfinite(small_run.final_position))
    assert small_run.creping_force.max() > 0.0
    # every stored, dissipated and fracture term against the work of the Yankee and the reel
    assert energy_balance_error(small_run.energies) < 0.01


def test_blade_is_not_penetrated(small_run):
    h = small_run.scene.web.thickness
    assert small_run.max_blade_penetration < 1e-3 * h
    rel = small_run.snapshot_position - small_run.blade_tip
    depth = -(rel @ small_run.blade_normal)
    along = rel @ small_run.blade_direction
    assert np.all(depth[along <= small_run.edge_length] < 1e-3 * h)


def test_the_deepest_yankee_penetration_is_reported(small_run):
    """max_yankee_penetration was always 0 (it read a wall no scene builds)."""
    # (measured at the start of each step: the state after the last one is not)
    deepest_seen = float(np.max(-small_run.snapshot_position[:-1, :, 1]))
    assert 0.0 < deepest_seen <= small_run.max_yankee_penetration
    assert small_run.max_yankee_penetration < small_run.scene.web.thickness


def test_web_never_passes_through_itself(small_run):
    assert all(self_crossings(shot) == 0 for shot in small_run.snapshot_position)


def test_only_enabled_effects_are_assembled():
    with_contact = build_creping_system(scene_from_dict(creping_dict()))
    plain = creping_dict()
    del plain["self_contact"]
    plain["process"] = {"yankee_speed": "20 m/s"}
    without = build_creping_system(scene_from_dict(plain))
    assert "self_contact" in with_contact.effects and "creping_ratio" in with_contact.effects
    assert without.self_contact is None and without.reel is None
    assert "self_contact" not in without.effects


def test_auto_step_is_the_safety_fraction_of_the_limit(small_scene):
    system = build_creping_system(small_scene)
    dt, limit = choose_time_step(system, None)
    assert dt <= SAFETY * limit.limit * (1 + 1e-12)
    assert limit == stability_limit(system)


def test_thesis_time_step_is_accepted():
    # Fig. 2.10 as the thesis ran it: 601 particles over 10 mm at 1 ns
    data = creping_dict(particles=601, time_step="1 ns")
    data["web"]["length"] = "10 mm"
    system = build_creping_system(scene_from_dict(data))
    assert choose_time_step(system, 1e-9)[0] == 1e-9


def test_unsafe_time_step_is_refused_before_running(small_scene):
    system = build_creping_system(small_scene)
    limit = stability_limit(system).limit
    data = creping_dict(time_step=1.5 * limit)
    with pytest.raises(SceneError, match="stability limit"):  # was a SimulationError
        run_scene(scene_from_dict(data))


def test_a_duration_that_creps_nothing_is_warned_about():
    # 20 m/s for 2 us: the leading end travels 40 um, the default gap 2 a0
    with pytest.warns(UserWarning, match=r"initial_gap = 40 um: the web reaches the blade only "
                      r"at t = initial_gap / yankee_speed = 2 us, .* nothing is creped"):
        build_creping_system(scene_from_dict(creping_dict(duration="2 us")))
    # a duration past the web's passing (102 us for 2 mm) is no longer warned about: the run
    # ends when the whole web has debonded
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for duration in ("2.1 us", "100 us", "110 us"):
            build_creping_system(scene_from_dict(creping_dict(duration=duration)))


def unstable_run(guard: bool) -> SimulationError:
    """A step three times the limit, with the time-step check bypassed."""
    scene = scene_from_dict(creping_dict(duration="2 us"))
    system = build_creping_system(scene)
    limit = stability_limit(system)
    from crepe_model import simulate

    with pytest.MonkeyPatch.context() as patch:
        if not guard:
            patch.setattr(simulate, "ENERGY_GUARD", np.inf)
        with pytest.raises(SimulationError) as caught:
            simulate.run_system(system, scene, 2e-6, 3.0 * limit.limit, limit, 1e-7, 1e-6)
    return caught.value


def test_blow_up_stops_and_says_where():
    # without the energy guard, the blow-up (a particle past the speed limit) is caught at once
    error = unstable_run(guard=False)
    assert re.search(r"blow-up at step \d+ .*particle \d+", str(error)), error
    # the records up to the blow-up are kept, finite, and end before the duration
    partial = error.partial
    assert 0 < partial.steps < round(2e-6 / partial.time_step)
    assert partial.time[-1] < 2e-6 and np.isfinite(partial.creping_force).all()
    assert np.isfinite(partial.snapshot_position).all()


def test_the_energy_guard_stops_an_unstable_step_before_it_blows_up():
    blown_up = unstable_run(guard=False).partial.steps
    error = unstable_run(guard=True)
    assert "energy balance broken" in str(error) and 0 < error.partial.steps <= blown_up
    assert np.isfinite(error.partial.final_position).all()


def test_the_records_do_not_depend_on_how_the_loop_is_chunked(monkeypatch):
    """A long run's chunks are cut to CHUNK_SECONDS of wall time; cut to a single step each,
    the run gives the same records to the last bit."""
    from crepe_model import simulate

    scene = scene_from_dict(creping_dict(duration="10 us"))
    whole = run_scene(scene)
    monkeypatch.setattr(simulate, "CHUNK_SECONDS", 0.0)
    stepwise = run_scene(scene)
    assert stepwise.steps == whole.steps
    assert np.array_equal(stepwise.final_position, whole.final_position)
    assert np.array_equal(stepwise.creping_force, whole.creping_force)
    assert np.array_equal(stepwise.snapshot_position, whole.snapshot_position)
    for name, column in whole.energies.items():
        assert np.array_equal(stepwise.energies[name], column), name


def test_a_run_without_tensile_test_ends_when_the_whole_web_has_debonded():
    """Without [tensile_test] the run went on to its duration after the web had left the
    Yankee; the loose tail then reshaped the final profile (a wire-mark scene's wavelength
    went from 0.78 mm at full debonding to 3.6 mm 4 us later)."""
    data = creping_dict(duration="400 us", record_interval="1 us")
    data["web"]["length"] = "1 mm"
    data["numerics"]["particles"] = 51
    result = run_scene(scene_from_dict(data))  # 1 mm at 20 m/s: debonded within ~60 us
    assert result.time[-1] < 200e-6
    assert result.delamination_length[-1] >= 1e-3  # all of the web


def test_a_given_step_close_to_the_limit_is_warned_about():
    """0.88 x the limit was taken in silence and blew up 7 us into the Fig. 2.10 scene."""
    from crepe_model.timestep import NEAR_LIMIT, choose_time_step, stability_limit

    system = build_creping_system(scene_from_dict(creping_dict()))
    limit = stability_limit(system).limit
    with pytest.warns(UserWarning, match=r"is 90% of the stability limit .* can go unstable"):
        choose_time_step(system, 0.9 * limit, "scene.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert choose_time_step(system, 0.99 * NEAR_LIMIT * limit)[0] < limit


@pytest.mark.filterwarnings("ignore:.*so this is 1e-15 s.*:UserWarning")  # on purpose
def test_a_record_interval_below_the_step_is_warned_about():
    """1e-15 s was taken in silence: every step recorded, creping_force_max a per-step peak."""
    with pytest.warns(UserWarning, match=r"record_interval = 1e-15 s is shorter than the time"):
        run_scene(scene_from_dict(creping_dict(duration="0.2 us", record_interval=1e-15,
                                               snapshot_interval="0.1 us")))


def test_a_failure_says_when_the_web_has_gone_round_the_end_of_the_blade_face():
    from crepe_model.simulate import over_the_blade_end

    data = creping_dict()
    data["blade"]["edge_length"] = "100 um"
    system = build_creping_system(scene_from_dict(data))
    assert over_the_blade_end(system) == ""  # the web lies on the Yankee
    blade = system.blade
    beyond = blade.tip + 1.5 * blade.edge_length * blade.direction
    system.particles.pos[-3:] = beyond - 10e-6 * blade.normal  # behind the face
    told = over_the_blade_end(system)
    assert "3 particles have gone round the far end of the blade face" in told
    assert "edge_length = 0.0001 m" in told
    system.particles.pos[-3:] = beyond + 10e-6 * blade.normal  # off its end, in the pocket
    assert over_the_blade_end(system) == ""
