"""Input at the edges: values beyond the floats, unit slips, wrong types and stale files are
refused with one line naming the key, the value and what is allowed."""

from pathlib import Path

import pytest
from conftest import crepe, creping_dict, interrupt_at_chunk

from crepe_model.api import save_partial_run
from crepe_model.check import check_scene, resolved_lines
from crepe_model.errors import SceneError, UserInterruptError
from crepe_model.memory import check_system_fits
from crepe_model.scene import load_scene, scene_from_dict
from crepe_model.simulate import run_scene

BASE = Path(__file__).parents[1] / "examples" / "scenes" / "fig2_10_periodic_folding.toml"
SMALL = {"numerics.particles": 101, "numerics.duration": "2 us", "numerics.time_step": "auto",
         "blade.initial_gap": "10 um"}
HUGE = 10**400


def refused(overrides: dict, *fragments: str) -> str:
    """The SceneError loading BASE with ``overrides`` raises; it holds every fragment."""
    with pytest.raises(SceneError) as caught:
        load_scene(BASE, {**SMALL, **overrides})
    message = str(caught.value)
    assert "\n" not in message and all(fragment in message for fragment in fragments), message
    return message


@pytest.mark.filterwarnings("ignore:.*a bare number", "ignore:divide by zero")
@pytest.mark.parametrize("key", ["web.thickness", "web.youngs_modulus", "web.density",
                                 "web.length"])
def test_an_automatic_step_below_the_floats_is_refused_before_the_run(key):
    scene = load_scene(BASE, {**SMALL, key: 1e-300})
    for start in (run_scene, check_scene):
        with pytest.raises(SceneError, match=r'time_step = "auto" would be 0 s .*too small '
                                             r"for a float.*\[web\] thickness, density"):
            start(scene)


def test_a_given_step_too_small_to_count_the_steps_is_refused():
    refused({"numerics.time_step": "1e-320 s"}, "[numerics] time_step", "more than",
            "(2^63) a run can count")


@pytest.mark.parametrize(("key", "value"), [pytest.param("web.thickness", HUGE, id="10**400"),
                                            ("web.thickness", "nan m"),
                                            ("web.thickness", "inf m"),
                                            ("web.thickness", "-Infinity"),
                                            ("web.thickness", "1e400 um")])
def test_a_value_beyond_the_floats_must_be_a_finite_number(key, value):
    message = refused({key: value}, "[web] thickness", "the value must be a finite number")
    assert "cannot read" not in message


def test_a_huge_integer_is_shown_by_its_size():
    refused({"web.thickness": HUGE}, "= 1.000000e+400 (an integer of 401 digits)")
    refused({"numerics.particles": HUGE}, "[numerics] particles = 1.000000e+400",
            "must be an integer below 2^63")


@pytest.mark.parametrize("value", [1e3, "1e3", "1000", 1000.0])
def test_an_integer_key_takes_an_integral_number_however_written(value):
    assert load_scene(BASE, {**SMALL, "numerics.particles": value}).numerics.particles == 1000


def test_a_billion_particles_written_1e9_meet_the_memory_check():
    scene = load_scene(BASE, {**SMALL, "numerics.particles": 1e9})
    with pytest.raises(SceneError, match=r"particles = 1000000000: the particle system would "
                                         "need"):
        check_system_fits(scene)


@pytest.mark.parametrize("value", [1.5, "1.5", "1e400", float("inf")])
def test_an_integer_key_still_refuses_a_fraction(value):
    refused({"numerics.particles": value}, "[numerics] particles", "expected an integer")


@pytest.mark.filterwarnings("ignore:.*a bare number")
@pytest.mark.parametrize(("key", "value", "hint"), [
    ("web.basis_weight", 18, 'did you mean "18 g/m^2"?'),
    ("adhesive.mode_I_energy", 1e6, "it is usually 0.01-10000 N/m"),
])
def test_bare_numbers_of_basis_weight_and_energies_are_warned_of(key, value, hint):
    with pytest.warns(UserWarning, match="a bare number") as warned:
        try:
            load_scene(BASE, {**SMALL, key: value})
        except SceneError:
            pass  # what the value leads to; the warning says where it came from
    assert any(hint in str(warning.message) for warning in warned)


def test_a_bare_creping_ratio_in_percent_gets_the_hint():
    refused({"process.creping_ratio": 20}, "must be in [0, 1)",
            'a bare number is a plain fraction: did you mean "20 %"?')
    message = refused({"process.creping_ratio": 100}, "must be in [0, 1)")
    assert "did you mean" not in message


@pytest.mark.parametrize("value", ["20 %%", "20 % %", "20 percent**2", "20 ppm*%"])
def test_a_product_of_ratios_is_refused(value):
    refused({"process.creping_ratio": value}, "[process] creping_ratio",
            "is a product of ratios", 'e.g. "20 %"')


def test_a_limit_is_also_shown_in_the_unit_of_the_value():
    refused({"process.reel_speed": "5500 fpm"}, "<= yankee_speed (20 m/s = 3937.01 fpm)")
    refused({"numerics.record_interval": "3 us"}, "<= duration (2e-06 s = 2 us)")
    message = refused({"process.reel_speed": 30}, "<= yankee_speed (20 m/s)")
    assert "= " not in message.split("yankee_speed (")[1]


def test_check_shows_derived_ratios_to_twelve_digits():
    scene = load_scene(BASE, {**SMALL, "process.yankee_speed": "5000 fpm",
                              "process.reel_speed": "4000 fpm"})
    assert scene.process.creping_ratio != 0.2  # float noise: 0.2000000000000001
    assert "  creping_ratio = 0.2" in resolved_lines(scene)


@pytest.mark.parametrize("key", ["web.thickness.x", "web.plasticity.yield_stress.x"])
def test_a_key_inside_a_value_is_refused_as_such(key):
    refused({key: 1}, f"override {key}: {key.rpartition('.')[0]} is a value, not a table")


@pytest.mark.parametrize(("args", "fragments"), [
    (({"web": 5},), ["expected a scene file path", "got a dict", "scene_from_dict"]),
    ((5,), ["expected a scene file path (a str or Path), got 5 (int)"]),
    ((BASE, [("web.thickness", "50 um")]), ["expected a mapping of dotted scene keys"]),
])
def test_load_scene_names_what_it_takes(args, fragments):
    with pytest.raises(SceneError) as caught:
        load_scene(*args)
    assert all(fragment in str(caught.value) for fragment in fragments)


def test_scene_from_dict_refuses_overrides_that_are_not_a_mapping():
    with pytest.raises(SceneError, match="expected a mapping of dotted scene keys"):
        scene_from_dict(creping_dict(), overrides=[("web.thickness", "50 um")])


def test_a_new_partial_run_removes_the_figures_of_the_one_before(tmp_path):
    with pytest.raises(UserInterruptError) as caught:
        run_scene(scene_from_dict(creping_dict(duration="5 us")), progress=interrupt_at_chunk(3)[0])
    stale = tmp_path / "interrupted"
    stale.mkdir()
    for name in ("snapshots.png", "crepe.gif", "notes.txt"):
        (stale / name).write_text("from the first stop")
    save_partial_run(caught.value, tmp_path)
    assert (stale / "run.h5").is_file() and (stale / "notes.txt").is_file()
    assert not (stale / "snapshots.png").exists() and not (stale / "crepe.gif").exists()


@pytest.mark.parametrize(("setting", "words"), [
    ("web.thickness=1e-300", 'time_step = "auto" would be 0 s'),
    ("web.thickness=1" + "0" * 400, "the value must be a finite number"),
])
def test_the_command_line_refuses_them_with_one_line_and_status_2(setting, words):
    done = crepe("check", "--calibration-steps", "10", BASE, "--set", "numerics.particles=101",
                 "--set", "numerics.duration=2 us", "--set", "numerics.time_step=auto",
                 "--set", setting)
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert len(errors) == 1 and words in errors[0]


@pytest.mark.filterwarnings("ignore:.*so this is .*:UserWarning")
def test_an_automatic_step_too_small_to_count_the_run_is_refused():
    """A normal-float automatic step can still mean more steps than a run counts: a run of
    2.8e20 steps started and ran on (only a given step was checked)."""
    scene = load_scene(BASE, {"numerics.duration": "1 s", "web.density": 1e-22,
                              "web.viscosity": 0, "numerics.time_step": "auto"})
    with pytest.raises(SceneError, match=r"duration / time_step = \S+ steps, more than the "
                                         r"9\.22e\+18 \(2\^63\) a run can count"):
        run_scene(scene)
