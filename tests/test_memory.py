"""The memory estimates that refuse a run too big for the machine, and ``crepe check``."""

from pathlib import Path

import numpy as np
import pytest
from conftest import creping_dict

import crepe_model
from crepe_model.check import check_scene, format_check
from crepe_model.integrator import RECORDED_SERIES, make_recorder, recorder_sizes
from crepe_model.memory import record_bytes, system_bytes
from crepe_model.results import RUN_FILE
from crepe_model.scene import load_scene, read_toml, scene_from_dict
from crepe_model.system import build_creping_system

SCENES = Path(__file__).parents[1] / "examples" / "scenes"


def array_bytes(obj, seen=None) -> int:
    """Bytes of every numpy array reachable from ``obj`` (each counted once)."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if isinstance(obj, list | tuple):
        return sum(array_bytes(item, seen) for item in obj)
    if hasattr(obj, "__dict__"):
        return sum(array_bytes(item, seen) for item in vars(obj).values())
    return 0


@pytest.mark.parametrize("name", ["fig2_10_periodic_folding", "fig3_7_creping_ratio",
                                  "fig3_10_three_layers"])
def test_the_system_estimate_bounds_what_is_built(name):
    scene = load_scene(SCENES / f"{name}.toml")
    built = array_bytes(build_creping_system(scene))
    estimate = system_bytes(scene)
    assert built <= estimate <= 2.0 * built


def test_the_record_estimate_is_what_the_recorder_allocates():
    particles, steps, every, shot_every = 101, 10_000, 7, 300
    recorder = make_recorder(particles, steps, every, shot_every)
    rows, snapshots = recorder_sizes(steps, every, shot_every)
    allocated = array_bytes(recorder)
    estimate = record_bytes(particles, rows, snapshots, RECORDED_SERIES)
    assert estimate == pytest.approx(allocated, rel=1e-3, abs=1024)


def test_check_reports_the_step_the_effects_and_the_cost():
    without = scene_from_dict({k: v for k, v in creping_dict().items() if k != "self_contact"})
    check = check_scene(without, calibration_steps=500)
    assert check.effects == ["axial", "bending", "cohesive_zone", "blade_contact",
                             "creping_ratio"]
    assert check.steps * check.time_step == pytest.approx(without.numerics.duration, rel=1e-3)
    assert check.time_step == pytest.approx(check.automatic_step)  # "auto"
    assert check.time_step < check.limit.limit
    assert check.calibration_steps == 500
    assert check.creping_wall_time == pytest.approx(
        check.particle_step_cost * check.particles * check.steps)
    report = format_check(without, check)
    assert "self_contact" not in report.splitlines()[0]
    assert "angle = 1.39626 rad (80 deg)" in report
    assert 'time_step = "auto"' in report
    assert "fits" in report
    assert "set across the sheet at particle" in report and ", by the " in report


def test_check_shows_every_automatic_key_as_auto():
    from crepe_model.check import resolved_lines

    data = creping_dict()
    data["web"]["plasticity"] = {"plastic_modulus": "10 MPa", "yield_stress": "1 MPa"}
    data["tensile_test"] = {}
    lines = resolved_lines(scene_from_dict(data))
    assert '  pulling_speed = "auto"' in lines and '  time_step = "auto"' in lines


def test_check_remarks_on_particles_further_apart_than_the_web_is_thick():
    # creping_dict: h 50 um over 2 mm; 101 particles are 20 um apart, 21 are 100 um apart
    fine = scene_from_dict(creping_dict())
    coarse = scene_from_dict(creping_dict(particles=21))
    line = format_check(coarse, check_scene(coarse, calibration_steps=10)).splitlines()[1]
    assert line == ("particles: 21 (a0 = 100 um, h/a0 = 0.5); coarser than the thesis's creping "
                    "scenes (h/a0 1.25-3): folds a few h across are not resolved; particles >= 41 "
                    "for a0 <= h")
    assert "coarser" not in format_check(fine, check_scene(fine, calibration_steps=10))
    # h = 40 um (3.9999999999999996e-05 m) and a0 = 2 mm / 50 = 4e-05 m: a0 = h as given,
    # the particles the remark asks for; it still remarked
    data = creping_dict(particles=51)
    data["web"]["thickness"] = "40 um"
    edge = scene_from_dict(data)
    assert edge.web.thickness < edge.rest_spacing
    assert "coarser" not in format_check(edge, check_scene(edge, calibration_steps=10))


def test_check_refuses_a_given_step_above_the_limit(tmp_path):
    import subprocess
    import sys

    from conftest import small_scene_toml

    path = tmp_path / "fast.toml"
    path.write_text(small_scene_toml(numerics_extra='time_step = "1 us"'))
    done = subprocess.run([sys.executable, "-m", "crepe_model.cli", "check", str(path)],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "stability limit" in done.stderr
    assert "Traceback" not in done.stderr


def test_check_says_what_sets_the_automatic_step():
    """A plastic web's automatic step allows for links shortened to half a0 (well below
    SAFETY x the limit of the undeformed web); an elastic one's is SAFETY x the limit."""
    from crepe_model.timestep import PLASTIC_COMPRESSION, SAFETY, choose_time_step

    plastic = load_scene(SCENES / "table3_1_base.toml", {"numerics.time_step": "auto"})
    check = check_scene(plastic, calibration_steps=10)
    assert check.time_step == choose_time_step(build_creping_system(plastic), None)[0]
    assert check.time_step < 0.9 * SAFETY * check.limit.limit
    assert f"links shortened to {PLASTIC_COMPRESSION} a0" in format_check(plastic, check)
    given = load_scene(SCENES / "table3_1_base.toml")  # its 1 ns
    report = format_check(given, check_scene(given, calibration_steps=10))
    assert f'"auto" would take {check.time_step:.4g} s' in report
    elastic = scene_from_dict({k: v for k, v in creping_dict().items() if k != "self_contact"})
    report = format_check(elastic, check_scene(elastic, calibration_steps=10))
    assert f'("auto": {SAFETY} x the limit)' in report


def unstable_plastic_scene(tmp_path, step_given: bool = True) -> Path:
    from conftest import to_toml, unstable_plastic_dict

    data = unstable_plastic_dict()
    if not step_given:
        data["numerics"]["time_step"] = "auto"
    path = tmp_path / "unstable.toml"
    path.write_text(to_toml(data))
    return path


def test_check_reports_a_calibration_run_that_goes_unstable(tmp_path):
    # it printed nothing but the instability: not the step, the memory or the scene
    from conftest import crepe

    done = crepe("check", unstable_plastic_scene(tmp_path))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "time step: " in done.stdout and "the resolved scene" in done.stdout
    assert "cost: not measured: the calibration run of 7916 steps went wrong" in done.stdout
    assert "error: the run will fail the same way: energy balance broken" in done.stderr


@pytest.mark.parametrize("failure", ["collapse", "interrupt"])
def test_check_tells_a_failure_auto_does_not_restart_from_and_hears_ctrl_c(
        tmp_path, monkeypatch, capsys, failure):
    """Any failure of an automatic step was "restarted at half the step" (only an
    instability is) with status 0, and Ctrl-C was reported as a failed calibration."""
    from crepe_model import check
    from crepe_model.cli import main
    from crepe_model.errors import SimulationError, UserInterruptError

    def failing(*args, **kwargs):
        if failure == "interrupt":
            raise UserInterruptError("interrupted at t = 4.7e-08 s")
        raise SimulationError("web collapsed at step 7")

    monkeypatch.setattr(check, "run_system", failing)
    status = main(["check", str(unstable_plastic_scene(tmp_path, step_given=False))])
    shown = capsys.readouterr()
    if failure == "interrupt":
        assert status == 130 and "cost:" not in shown.out
    else:
        assert status == 2
        assert "error: the run will fail the same way: web collapsed at step 7" in shown.err


def test_check_warns_that_an_automatic_step_restarts_after_an_unstable_calibration(
        tmp_path, monkeypatch, capsys):
    from crepe_model import check
    from crepe_model.cli import main
    from crepe_model.errors import InstabilityError

    def unstable(*args, **kwargs):
        raise InstabilityError("numerical blow-up at step 7")

    monkeypatch.setattr(check, "run_system", unstable)
    assert main(["check", str(unstable_plastic_scene(tmp_path, step_given=False))]) == 0
    shown = capsys.readouterr()
    assert "cost: not measured" in shown.out
    assert ("numerical blow-up at step 7; the run restarts at half the automatic step, up to 3 "
            "times") in shown.err


@pytest.mark.parametrize(("name", "data"), [
    ("elastic, snapshots", creping_dict(snapshot_interval="0.2 us")),
    ("plastic wire mark", {**{k: v for k, v in read_toml(
        SCENES / "fig4_4_forming_fabric.toml", "scene file").items() if k != "tensile_test"},
        "numerics": {"particles": 201, "duration": "5 us", "record_interval": "0.05 us",
                     "snapshot_interval": "1 us", "time_step": "1 ns"}}),
])
def test_check_tells_the_size_of_the_run_file_and_the_free_disk(tmp_path, name, data):
    """crepe check said nothing of the disk: a long run of a big web can fill it at the end."""
    scene = scene_from_dict(data)
    out = tmp_path / "runs" / "this"
    check = check_scene(scene, calibration_steps=10, output=out)
    assert check.free_disk_folder == tmp_path  # runs/this is made by the run
    written = (tmp_path / "written")
    crepe_model.run(scene, output_dir=written, progress=False)
    assert check.run_file_bytes == pytest.approx((written / RUN_FILE).stat().st_size, rel=0.1)
    line = format_check(scene, check).splitlines()[5]
    assert line.startswith("disk: about ") and " MiB for run.h5, of " in line
    assert line.endswith(f" free in {tmp_path}, the nearest existing folder to {out} (fits)")


def test_a_failed_calibration_is_told_on_a_line_of_its_own(tmp_path, monkeypatch, capsys):
    """The report said "went wrong (below)" and left the reason to stderr, where it could run
    on behind that line."""
    from crepe_model import check
    from crepe_model.cli import main
    from crepe_model.errors import InstabilityError

    def unstable(*args, **kwargs):
        raise InstabilityError("numerical blow-up at step 7")

    monkeypatch.setattr(check, "run_system", unstable)
    assert main(["check", str(unstable_plastic_scene(tmp_path, step_given=False))]) == 0
    lines = capsys.readouterr().out.splitlines()
    cost = next(i for i, line in enumerate(lines) if line.startswith("cost: "))
    assert lines[cost].endswith("steps went wrong:")
    assert lines[cost + 1] == ("  numerical blow-up at step 7; the run restarts at half the "
                               "automatic step, up to 3 times")
