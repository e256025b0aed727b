"""The Python front door (crepe_model.run and friends): the same results as ``crepe run``,
saved the same way, and user errors raised before anything runs."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import crepe, creping_dict, kernel_interrupt_at_chunk, small_scene_toml, to_toml

import crepe_model
from crepe_model.errors import CrepeError, SceneError, SimulationError
from crepe_model.scene import scene_from_dict, scene_hash

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"duration": "5 us"}


def test_run_gives_what_crepe_run_gives(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(to_toml(creping_dict(**SHORT)))
    done = crepe("run", path, "-o", tmp_path / "cli", "--set", "blade.angle=90 deg")
    assert done.returncode == 0, done.stderr
    cli = json.loads((tmp_path / "cli" / "summary.json").read_text())

    outcome = crepe_model.run(path, {"blade.angle": "90 deg"}, progress=False)
    assert outcome.directory is None and not (tmp_path / "run.h5").exists()
    assert outcome.summary["scene_hash"] == cli["scene_hash"]
    assert outcome.scene.blade.angle == pytest.approx(np.pi / 2)
    for key in ("creping_force_mean", "creping_force_max", "delamination_length_max",
                "energy_balance_error", "steps", "effects"):
        assert outcome.summary[key] == cli[key], key
    assert outcome.result.creping_force.mean() > 0.0


def test_a_scene_dict_runs_saved_and_plotted_and_reads_back(tmp_path):
    outcome = crepe_model.run(creping_dict(**SHORT), output_dir=tmp_path / "out", plots=True,
                              progress=False)
    assert outcome.directory == tmp_path / "out"
    stored = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert stored == outcome.summary
    assert (tmp_path / "out" / "snapshots.png").stat().st_size > 0
    data = crepe_model.load_run(tmp_path / "out")
    np.testing.assert_array_equal(data.observables["creping_force"],
                                  outcome.result.creping_force)
    assert "creping_force_mean" in repr(outcome) and str(tmp_path / "out") in repr(outcome)
    other = crepe_model.run(creping_dict(**SHORT), {"blade.angle": "85 deg"}, progress=False)
    assert repr(other).splitlines()[0] == "Run of <dict> with {'blade.angle': '85 deg'}"


def test_a_run_can_be_saved_afterwards(tmp_path):
    outcome = crepe_model.run(creping_dict(**SHORT), progress=False)
    assert outcome.save(tmp_path / "later") == tmp_path / "later"
    assert outcome.directory == tmp_path / "later"
    assert crepe_model.load_run(tmp_path / "later").run["steps"] == outcome.summary["steps"]


def test_bad_input_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(SceneError, match=r"blade\.angle.*400 deg"):
        crepe_model.run(creping_dict(**SHORT), {"blade.angle": "400 deg"},
                        output_dir=tmp_path / "never")
    assert not (tmp_path / "never").exists()
    loaded = scene_from_dict(creping_dict(**SHORT))
    with pytest.raises(SceneError, match=r"overrides .*blade\.angle.*scene file or dict"):
        crepe_model.run(loaded, {"blade.angle": "90 deg"})
    with pytest.raises(SceneError, match="scene file path, a scene dict or a Scene, got int"):
        crepe_model.run(42)
    unwritable = tmp_path / "file"
    unwritable.write_text("not a folder")
    with pytest.raises(CrepeError, match="is a file, not a directory for results"):
        crepe_model.run(creping_dict(**SHORT), output_dir=unwritable)
    # these gave an AttributeError, a TypeError from pathlib, and a progress bar
    for overrides in ([("blade.angle", "80 deg")], "blade.angle=80 deg"):
        with pytest.raises(SceneError, match=r"overrides = .*: expected a mapping of dotted"):
            crepe_model.run(creping_dict(**SHORT), overrides)
    with pytest.raises(CrepeError, match=r"output_dir = 5: expected a folder path"):
        crepe_model.run(creping_dict(**SHORT), output_dir=5)
    with pytest.raises(CrepeError, match=r"progress = 'no': expected True or False"):
        crepe_model.run(creping_dict(**SHORT), progress="no")


def test_a_failed_run_keeps_its_records_in_the_output_folder(tmp_path):
    # the unstable plastic scene of test_cli.test_a_failed_run_keeps_what_it_computed
    from crepe_model.system import build_creping_system
    from crepe_model.timestep import stability_limit

    data = creping_dict(duration="20 us")
    data["web"]["plasticity"] = {"plastic_modulus": "20 MPa", "yield_stress": "5 MPa"}
    data["numerics"]["time_step"] = 0.95 * stability_limit(
        build_creping_system(scene_from_dict(data))).limit
    with pytest.raises(SimulationError, match="energy balance broken") as caught:
        crepe_model.run(data, output_dir=tmp_path / "out", progress=False)
    assert str(tmp_path / "out" / "failed" / "run.h5") in str(caught.value)
    assert "error" in json.loads((tmp_path / "out" / "failed" / "summary.json").read_text())


def test_import_is_light_and_names_its_exports():
    code = ("import sys, crepe_model; assert 'numba' not in sys.modules, 'numba imported'; "
            "print(sorted(crepe_model.__all__)); crepe_model.run; crepe_model.load_scene")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with pytest.raises(AttributeError, match="no attribute 'simulate_everything'"):
        crepe_model.simulate_everything  # noqa: B018


def test_version_names_the_compiled_code():
    from crepe_model.effects.compiled import source_tree_hash

    done = crepe("--version")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"crepe_model {crepe_model.__version__} (compiled code "
                                  f"{source_tree_hash()})")
    assert "numba" in done.stdout and "Python" in done.stdout


def test_the_readme_python_example_runs(tmp_path, monkeypatch):
    readme = (ROOT / "README.md").read_text()
    block = readme.split("### From Python")[1].split("```python\n")[1].split("```")[0]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(block.replace('"examples/', f'"{ROOT}/examples/'), namespace)
    outcome = namespace["outcome"]
    assert outcome.scene.process.creping_ratio == 0.3
    assert outcome.summary["wavelength"] > 0.0, "the Fig. 2.10 scene forms a crepe"
    assert (tmp_path / "runs" / "fig2_10_90deg" / "crepe.gif").stat().st_size > 0
    assert namespace["data"].scene["blade"]["angle"] == pytest.approx(np.pi / 2)
    study = namespace["study"]
    assert study.counts() == "points: total 2, computed 2, cached 0"
    assert "creping_force_mean" in study.impact["blade.angle"]
    assert (tmp_path / "runs" / "angles" / "points.csv").exists()


def test_a_study_from_python_is_the_sweep_file_s_study(tmp_path):
    base = tmp_path / "base.toml"
    base.write_text(small_scene_toml("reel_speed = \"14 m/s\"", "8 us"))
    vary = {"blade.angle": ["80 deg", "90 deg"], "process.creping_ratio": [0.2, 0.4]}
    (tmp_path / "sweep.toml").write_text(
        'base = "base.toml"\n[vary]\n' + "".join(f'"{k}" = {json.dumps(v)}\n'
                                                 for k, v in vary.items()))
    done = crepe("sweep", tmp_path / "sweep.toml", "-o", tmp_path / "out", "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "points: total 4, computed 4, cached 0"

    again = crepe_model.study(base, tmp_path / "out", vary=vary, progress=False)
    assert again.counts() == "points: total 4, computed 0, cached 4"  # the same four scenes
    assert [row["process.creping_ratio"] for row in again.rows] == [0.2, 0.4, 0.2, 0.4]
    assert {row["blade.angle"] for row in again.rows} == {"80 deg", "90 deg"}
    assert set(again.impact) == set(vary)
    assert all(math.isfinite(v) for v in again.impact["blade.angle"].values())
    assert (tmp_path / "out" / "impact.md") in again.tables
    with pytest.raises(CrepeError, match=r'\[vary\] "blade.angle" = \[\]: expected a non-empty'):
        crepe_model.study(base, tmp_path / "never", vary={"blade.angle": []})
    with pytest.raises(SceneError, match=r"\[blade\] angel"):
        crepe_model.study(base, tmp_path / "never", vary={"blade.angel": ["80 deg"]})
    for workers in (0, "2", 1.5):
        with pytest.raises(CrepeError, match=f"workers = {workers!r}: expected a whole number"):
            crepe_model.study(base, tmp_path / "never", vary=vary, workers=workers)
    assert not (tmp_path / "never").exists()


def test_a_dry_run_from_python_is_the_commands(tmp_path):
    # the sweep's cost estimate lived in the CLI alone
    base = tmp_path / "base.toml"
    base.write_text(small_scene_toml("creping_ratio = 0.3", "3 us"))
    vary = {"blade.angle": ["80 deg", "90 deg"]}
    (tmp_path / "sweep.toml").write_text(f'base = "base.toml"\n[vary]\n"blade.angle" = '
                                         f'{json.dumps(vary["blade.angle"])}\n')
    out = tmp_path / "out"
    seen = []
    plan = crepe_model.study(base, out, vary=vary, dry_run=True, report=seen.append)
    assert not out.exists()  # nothing written
    assert seen == plan.points and len(plan.to_run) == 2 and plan.stored == []
    assert [p.overrides for p in plan.to_run] == [{"blade.angle": a} for a in vary["blade.angle"]]
    assert plan.not_estimated == 0 and all(p.creping_wall_time > 0 for p in plan.to_run)
    assert plan.creping_wall_time == sum(p.creping_wall_time for p in plan.to_run)
    done = crepe("sweep", tmp_path / "sweep.toml", "-o", out, "--dry-run")
    assert done.returncode == 0, done.stderr
    listed = done.stdout.splitlines()
    assert len(listed) == len(repr(plan).splitlines()) == 4
    for cli_line, line in zip(listed, repr(plan).splitlines(), strict=True):
        # the same lines but for the measured creping times
        number = r"[0-9.e+-]+"
        assert re.sub(number, "#", cli_line) == re.sub(number, "#", line)
    crepe_model.study(base, out, vary=vary, progress=False)
    again = crepe_model.study(base, out, vary=vary, dry_run=True)
    assert (len(again.to_run), len(again.stored)) == (0, 2)
    assert again.totals()[-1] == "points: total 2, to compute 0, cached 2"
    with pytest.raises(CrepeError, match="report is for a dry run"):
        crepe_model.study(base, out, vary=vary, report=print)


def test_numpy_numbers_are_taken_as_the_same_numbers(tmp_path):
    base = tmp_path / "base.toml"
    base.write_text(small_scene_toml("creping_ratio = 0.3", "5 us"))
    data = creping_dict(**SHORT)
    data["process"]["creping_ratio"] = np.float32(0.25)  # as np.linspace and friends give
    outcome = crepe_model.run(data, {"numerics.particles": np.int64(61)}, progress=False)
    assert outcome.scene.numerics.particles == 61
    assert outcome.scene.process.creping_ratio == 0.25
    same = scene_from_dict({**creping_dict(**SHORT), "process": {
        "yankee_speed": "20 m/s", "creping_ratio": 0.25}}, overrides={"numerics.particles": 61})
    assert outcome.summary["scene_hash"] == scene_hash(same)
    study = crepe_model.study(base, tmp_path / "out", progress=False, workers=np.int64(1),
                              vary={"numerics.particles": np.array([51, 61])})
    assert [row["numerics.particles"] for row in study.rows] == [51, 61]
    stored = [json.loads(p.read_text()) for p in (tmp_path / "out" / "points").glob("*.json")]
    assert sorted(r["overrides"]["numerics.particles"] for r in stored) == [51, 61]


def test_a_run_stopped_in_a_notebook_resumes_to_the_uninterrupted_records(tmp_path,
                                                                         monkeypatch):
    from crepe_model import api
    from crepe_model.errors import UserInterruptError

    data = creping_dict(duration="20 us")
    whole = crepe_model.run(data, progress=False)

    # what Jupyter's stop button does
    monkeypatch.setattr(api, "progress_bar", kernel_interrupt_at_chunk(40))
    with pytest.raises(UserInterruptError, match="goes on from there"):
        crepe_model.run(data, output_dir=tmp_path / "out")
    assert (tmp_path / "out" / "interrupted" / "checkpoint.pkl").is_file()
    resumed = crepe_model.run(data, output_dir=tmp_path / "out", progress=False, resume=True)
    assert not (tmp_path / "out" / "interrupted").exists()
    for name in ("time", "creping_force", "final_position", "final_velocity"):
        assert np.array_equal(getattr(resumed.result, name), getattr(whole.result, name)), name
    with pytest.raises(CrepeError, match="^resume needs an output_dir"):
        crepe_model.run(data, resume=True)
    with pytest.raises(CrepeError, match="^plots and summary_path need an output_dir"):
        crepe_model.run(data, plots=True, summary_path=tmp_path / "s.json")
    with pytest.raises(SceneError, match=r"checkpoint_every \(--checkpoint-every\) = "):
        crepe_model.run(data, output_dir=tmp_path / "out", checkpoint_every="5 kg")


def test_a_failed_tensile_test_keeps_the_creping_results_in_the_summary(tmp_path, monkeypatch):
    """The summary of a run whose tensile test failed after creping had all its creping
    figures null, although the README promises "the creping run without its test"."""
    import crepe_model.tensile

    def failing_test(*args, **kwargs):
        raise SimulationError("tensile test: the stop stress was not reached")

    monkeypatch.setattr(crepe_model.tensile, "tensile_test", failing_test)
    data = creping_dict(duration="10 us")
    data["web"]["plasticity"] = {"plastic_modulus": "20 MPa", "yield_stress": "10 MPa"}
    data["tensile_test"] = {}
    with pytest.raises(SimulationError, match="stop stress was not reached"):
        crepe_model.run(data, output_dir=tmp_path / "out", progress=False)
    failed = json.loads((tmp_path / "out" / "failed" / "summary.json").read_text())
    assert "stop stress was not reached" in failed["error"]
    assert failed["creping_force_mean"] > 0 and failed["first_contact_time"] > 0
    assert "stretch" not in failed


def test_the_progress_bar_follows_a_restart_at_a_smaller_step(monkeypatch, capsys):
    """After an automatic-step restart the bar showed t = 25.5/20 us, then 40/20 us."""
    from crepe_model import api

    monkeypatch.setattr(api, "BAR_DELAY", 0.0)
    scene = scene_from_dict(creping_dict(duration="20 us"))
    with api.progress_bar(scene, "restart") as update:
        update(1000, 20000)
        update(10000, 20000)
        update(30000, 40000)  # restarted at half the step: 30000 of 40000 steps is 15 us
    shown = capsys.readouterr().err.split("\r")[-1]  # the bar as it was left
    assert "t=15.0/20 us" in shown and "30000/40000" in shown, shown


def test_a_line_written_before_the_first_update_draws_no_bar(capsys):
    """A warning written (above the bar) before the first update drew the delayed bar, which
    was then never ended: the error of a run failing before its first update went on its
    line."""
    from crepe_model import api

    scene = scene_from_dict(creping_dict(duration="20 us"))
    with api.progress_bar(scene, "early"):
        api.report_line("warning: a line before the first update")
    assert capsys.readouterr().err == "warning: a line before the first update\n"


def test_a_very_long_run_starts_with_a_chunk_that_answers_ctrl_c_soon():
    """A 0.2 s run's first chunk was 1e6 steps (minutes), so Ctrl-C and SIGTERM waited."""
    from crepe_model.simulate import CHUNKS, FIRST_CHUNK_PARTICLE_STEPS, first_chunk

    assert first_chunk(300_000, 201) == 300_000 // CHUNKS  # ordinary runs as before
    assert first_chunk(200_000_000, 601) == FIRST_CHUNK_PARTICLE_STEPS // 601
    assert first_chunk(10, 601) == 1


def test_a_web_that_goes_into_the_blade_is_warned_about():
    """contact_stiffness = 1e-6 let the web 7 thicknesses into the blade without a word."""
    data = creping_dict(duration="20 us")
    data["blade"]["contact_stiffness"] = 1e-6
    with pytest.warns(UserWarning, match=r"into the blade: \[blade\] contact_stiffness"):
        outcome = crepe_model.run(data, progress=False)
    assert outcome.summary["max_blade_penetration"] > 0.5 * 50e-6


def test_a_run_refused_before_its_first_step_shows_no_progress_bar(tmp_path):
    """The bar drew an empty 0/1 line above a refusal that came from building the system."""
    from conftest import crepe, small_scene_toml

    path = tmp_path / "fast.toml"
    path.write_text(small_scene_toml(numerics_extra='time_step = "1 us"'))
    done = crepe("run", path, "-o", tmp_path / "out")
    assert done.returncode == 2 and "stability limit" in done.stderr
    assert "step/s" not in done.stderr and "0/1" not in done.stderr, done.stderr


def test_the_collapse_message_shows_a_link_far_below_one_percent():
    """A link at 0.4% of its rest length was shown as "0%" of it."""
    from crepe_model.integrator import Clock
    from crepe_model.simulate import collapse_message
    from crepe_model.system import build_creping_system

    system = build_creping_system(scene_from_dict(creping_dict()))
    i, j = int(system.axial.first[7]), int(system.axial.second[7])
    rest = float(system.axial.rest_length[7])
    shift = system.particles.pos[j] - system.particles.pos[i]
    system.particles.pos[j:] -= shift * (1.0 - 0.004 * rest / np.hypot(*shift))
    clock = Clock(1e-9, np.zeros(1), np.zeros(1, np.int64), np.array([7, 1234]), 1e3, 1.0)
    message = collapse_message(system, clock, 1e-9)
    assert message.startswith("web collapsed at step 1234 (t = 1.234e-06 s): link 7 between "
                              f"particles {i} and {j} is 0.400% of its rest length")


def test_a_folder_holding_another_scene_s_run_is_refused_unless_overwritten(tmp_path):
    """A typo in -o (output_dir) overwrote the run.h5 of a long run of another scene without
    a word. The same scene runs again into its folder; another is refused, naming both scenes
    and what differs, unless overwrite; a stopped run's checkpoint counts as a run."""
    out = tmp_path / "out"
    first = crepe_model.run(creping_dict(**SHORT), output_dir=out, progress=False)
    before = (out / "run.h5").read_bytes()
    crepe_model.run(creping_dict(**SHORT), output_dir=out, progress=False)  # the same scene
    other = creping_dict(**SHORT)
    other["web"]["length"] = "3 mm"
    mine = scene_hash(scene_from_dict(other))
    with pytest.raises(CrepeError) as caught:
        crepe_model.run(other, output_dir=out, progress=False)
    message = str(caught.value)
    assert message.startswith(f"{out}: holds the run of another scene ({out / 'summary.json'} "
                              f"is of scene {first.summary['scene_hash']}; this scene "), message
    assert f"is {mine}: web.length = \"2 mm\" there, \"3 mm\" here)" in message, message
    assert "give another -o DIR (output_dir), or --overwrite (overwrite=True)" in message
    assert "\n" not in message
    assert json.loads((out / "summary.json").read_text())["steps"] == first.summary["steps"]
    replaced = crepe_model.run(other, output_dir=out, progress=False, overwrite=True)
    assert (out / "run.h5").read_bytes() != before
    assert json.loads((out / "summary.json").read_text())["scene_hash"] == mine
    assert replaced.summary["scene_hash"] == mine
    # a run stopped with its checkpoint alone (no summary, no run.h5) is of its scene too
    from crepe_model.checkpoint import save_checkpoint
    from crepe_model.simulate import creping_stage

    stopped = tmp_path / "stopped"
    save_checkpoint(creping_stage(scene_from_dict(other)), stopped / "interrupted" /
                    "checkpoint.pkl")
    with pytest.raises(CrepeError, match=rf"^{re.escape(str(stopped))}: holds the run of "
                       rf"another scene \({re.escape(str(stopped / 'interrupted'))}/checkpoint"
                       rf".pkl is of scene {mine}; "):
        crepe_model.run(creping_dict(**SHORT), output_dir=stopped, progress=False)
    with pytest.raises(CrepeError, match="^overwrite needs an output_dir"):
        crepe_model.run(creping_dict(**SHORT), overwrite=True)
