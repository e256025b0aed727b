"""The command line: user errors exit with status 2 and one message, no traceback."""

import json
import re
import signal
import subprocess
import sys

import pytest
from conftest import crepe, interrupt_at_chunk, small_scene_toml, to_toml

from crepe_model.cli import main

BAD_SCENES = {
    "thickness = \"50 kg\"": ("thickness", "length"),
    "creping_ratio = 1.2": ("creping_ratio", "[0, 1)"),
    "colour = 3": ("colour", "unknown"),
}


@pytest.mark.parametrize("line", list(BAD_SCENES))
def test_bad_scene_exits_2_with_message(tmp_path, line):
    text = small_scene_toml()
    if line.startswith("thickness"):
        text = text.replace('thickness = "50 um"', line)
    elif line.startswith("creping_ratio"):
        text = small_scene_toml(line)
    else:
        text = text.replace("[blade]", f"[blade]\n{line}")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    done = crepe("run", str(path), "-o", str(tmp_path / "out"))
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    for word in BAD_SCENES[line]:
        assert word in done.stderr


def test_unsafe_time_step_exits_2(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text(small_scene_toml(numerics_extra='time_step = "1 us"'))
    done = crepe("run", str(path))
    assert done.returncode == 2 and "stability limit" in done.stderr
    assert "Traceback" not in done.stderr


def test_a_run_that_never_reaches_the_blade_warns_on_a_line_of_its_own(tmp_path):
    # 20 m/s for 1 us: the leading end travels 20 um of the default gap 2 a0 = 40 um
    path = tmp_path / "short.toml"
    path.write_text(small_scene_toml(duration="1 us"))
    done = crepe("run", str(path), "-o", str(tmp_path / "out"))
    assert done.returncode == 0, done.stderr
    assert re.search(r"(^|[\r\n])warning: \S+short.toml: \[blade\] initial_gap = 40 um: .*"
                     r"nothing is creped; give initial_gap < 20 um", done.stderr)
    assert "Traceback" not in done.stderr and "UserWarning" not in done.stderr


def test_run_writes_results_and_summary(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(small_scene_toml("creping_ratio = 0.3"))
    out = tmp_path / "out"
    done = crepe("run", str(path), "-o", str(out), "--summary", str(tmp_path / "s.json"))
    assert done.returncode == 0, done.stderr
    digest = json.loads((tmp_path / "s.json").read_text())
    for key in ("creping_force_mean", "creping_force_max", "wavelength", "amplitude",
                "delamination_length_max", "effects", "particles", "steps", "time_step",
                "wall_time", "particle_steps_per_second"):
        assert key in digest
    assert digest["particles"] == 51
    # the printed headline numbers carry display units; summary.json stays SI
    printed = {line.split()[0]: line.split()[1:] for line in done.stdout.splitlines()
               if line.startswith("  ")}
    assert printed["creping_force_mean"] == [f"{digest['creping_force_mean']:.4g}", "N/m"]
    assert printed["delamination_length_max"] == [
        f"{digest['delamination_length_max'] * 1e3:.4g}", "mm"]
    assert printed["wavelength"] == ("none (no crepe wavelength in the final profile)".split()
                                     if digest["wavelength"] is None
                                     else [f"{digest['wavelength'] * 1e3:.4g}", "mm"])
    assert (out / "run.h5").exists()
    plotted = crepe("plot", str(out))
    assert plotted.returncode == 0, plotted.stderr
    assert (out / "snapshots.png").stat().st_size > 0
    assert (out / "crepe.gif").stat().st_size > 0


@pytest.mark.parametrize("where", ["a file", "under a file"])
def test_an_output_directory_that_cannot_be_written_is_refused_before_the_run(tmp_path, where):
    path = tmp_path / "good.toml"
    path.write_text(small_scene_toml("creping_ratio = 0.3"))
    blocker = tmp_path / "taken"
    blocker.write_text("a user's file")
    out = blocker if where == "a file" else blocker / "out"
    done = crepe("run", str(path), "-o", str(out))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert str(out) in done.stderr and "choose another" in done.stderr
    assert "particle-steps" not in done.stderr  # refused before the run, not after it
    assert blocker.read_text() == "a user's file"


def test_an_unwritable_summary_or_json_file_is_refused_before_computing(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(small_scene_toml("creping_ratio = 0.3"))
    blocker = tmp_path / "taken"
    blocker.write_text("")
    done = crepe("run", str(path), "-o", str(tmp_path / "out"), "--summary",
                 str(blocker / "s.json"))
    assert done.returncode == 2 and str(blocker) in done.stderr
    assert not (tmp_path / "out" / "run.h5").exists()
    done = crepe("validate", "max-force", "--json", str(blocker / "v.json"))
    assert done.returncode == 2 and str(blocker) in done.stderr
    assert "measured" not in done.stdout


@pytest.mark.parametrize("argv, words", [
    (["validate", "cantilever", "--param", "particles=21", "--plot", "B2.txt"],
     ["--plot B2.txt: cannot draw a figure in a .txt", ".png"]),
    (["validate", "max-force", "--plot", "curve.png"],
     ["--plot: the max-force case has no curve to plot (only cantilever)"]),
    (["validate", "max-force", "--json", "."], ["--json .: is a directory"]),
    (["run", "SCENE", "-o", "OUT", "--summary", "."], ["--summary .: is a directory"]),
])
def test_output_files_that_cannot_be_written_are_refused_by_option_before_computing(
        tmp_path, argv, words):
    """They ran the case first, then failed with a traceback (a figure format matplotlib does
    not know) or a bare errno (a directory given for a file)."""
    scene = tmp_path / "good.toml"
    scene.write_text(small_scene_toml("creping_ratio = 0.3"))
    places = {"SCENE": str(scene), "OUT": str(tmp_path / "out")}
    done = crepe(*[places.get(arg, arg) for arg in argv])
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert "measured" not in done.stdout and not (tmp_path / "out").exists()
    for word in words:
        assert word in done.stderr


def test_summary_goes_to_the_folder_and_to_the_file_given(tmp_path):
    scene = tmp_path / "good.toml"
    scene.write_text(small_scene_toml("creping_ratio = 0.3"))
    done = crepe("run", str(scene), "-o", str(tmp_path / "out"), "--summary",
                 str(tmp_path / "s.json"))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "summary.json").read_text() == (tmp_path / "s.json").read_text()


def test_validation_results_carry_their_units(tmp_path):
    """measured 1436.7 (of what, in what?) was all the report said."""
    done = crepe("validate", "max-force", "--param", "particles=3", "--json",
                 str(tmp_path / "v.json"))
    first, second = done.stdout.splitlines()[:2]
    assert re.match(r"max-force: measured [\d.]+ N/m, reference 1535.5 N/m, ", first)
    assert second == "  (first-stage maximum creping force F_m (eq. 2.23))"
    assert "  adhesion_term: 1414.213562373095 N/m" in done.stdout.splitlines()
    report = json.loads((tmp_path / "v.json").read_text())
    assert report["unit"] == "N/m" and report["units"]["inertia_term"] == "N/m"


@pytest.mark.parametrize("duration, words", [
    ("5 m", ['--duration = "5 m": expected a time']), ("-1 us", ["--duration -1 us: must be > 0"]),
])
def test_bench_names_its_duration_option(duration, words):
    """A bad --duration was reported as the demo scene's [numerics] duration override."""
    done = crepe("bench", "--duration", duration, "--repeat", "1")
    assert done.returncode == 2 and all(w in done.stderr for w in words), done.stderr
    assert "demo.toml" not in done.stderr


def test_a_parameter_given_twice_is_refused():
    done = crepe("validate", "max-force", "--param", "particles=31", "--param", "particles=41")
    assert done.returncode == 2 and "--param particles: given twice" in done.stderr
    assert "measured" not in done.stdout


def test_a_failed_validation_exits_1():
    """FAIL exited 0, so a script or CI could not tell (3 particles: far from eq. 2.23)."""
    done = crepe("validate", "max-force", "--param", "particles=3")
    assert done.returncode == 1, done.stderr
    assert done.stdout.splitlines()[0].endswith(": FAIL")


@pytest.mark.parametrize("overrides, words", [
    (["numerics.particles=1000000000"], ["particles = 1000000000", "GiB"]),
    (["numerics.duration=1000 s", "numerics.snapshot_interval=1 ns"],
     ["snapshot_interval", "snapshots of 51 particles", "GiB"]),
])
def test_a_run_too_big_for_the_memory_is_refused_before_it_allocates(tmp_path, overrides,
                                                                      words):
    path = tmp_path / "big.toml"
    path.write_text(small_scene_toml())
    sets = [arg for item in overrides for arg in ("--set", item)]
    done = crepe("run", str(path), "-o", str(tmp_path / "out"), *sets)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    for word in words:
        assert word in done.stderr


def test_unknown_validation_case_exits_2():
    done = crepe("validate", "no-such-case")
    assert done.returncode == 2 and "max-force" in done.stderr


def test_a_validation_parameter_out_of_range_exits_2_before_it_runs():
    # it ran into a ZeroDivisionError before it was checked; the other refusals are in
    # test_validation.py
    done = crepe("validate", "max-force", "--param", "youngs_modulus=0")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "measured" not in done.stdout
    assert "youngs_modulus=0 must be > 0 Pa" in done.stderr


def test_validate_help_lists_every_parameter_with_its_default_and_range(capsys):
    from crepe_model.validation import CASES

    with pytest.raises(SystemExit) as stopped:
        main(["validate", "--help"])
    assert stopped.value.code == 0
    text = capsys.readouterr().out
    for case, (_, parameters) in CASES.items():
        assert f"  {case}:" in text
        for name in parameters:
            assert f"    {name} = " in text
    assert "    angle = 90 (in (0, 180) deg)" in text
    assert "    particles = 501 (an integer >= 3)" in text


@pytest.mark.parametrize("argv, words", [
    (["sweep", "s.toml", "--workers", "0"], ["--workers", "integer >= 1, got 0"]),
    (["unit", "table", "--workers", "-3"], ["--workers", "integer >= 1, got -3"]),
    (["unit", "table-error", "--points", "0"], ["--points", "integer >= 1, got 0"]),
    (["bench", "--repeat", "two"], ["--repeat", "expected an integer, got 'two'"]),
    (["check", "s.toml", "--calibration-steps", "0"], ["--calibration-steps", ">= 1"]),
])
def test_a_count_option_below_one_is_refused_by_the_parser(capsys, argv, words):
    # --workers 0 reached ProcessPoolExecutor and --repeat 0 the benchmark, with tracebacks
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err


def test_a_malformed_scheduler_address_is_a_user_error(tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    (tmp_path / "base.toml").write_text(small_scene_toml())
    sweep.write_text('base = "base.toml"\n[vary]\n"blade.angle" = ["80 deg"]\n')
    code = main(["sweep", str(sweep), "-o", str(tmp_path / "out"), "--scheduler", "nohost"])
    assert code == 2
    assert "--scheduler nohost: cannot reach a Dask scheduler" in capsys.readouterr().err


@pytest.mark.parametrize("argv, words", [
    (["unit", "eval", "--set", "fidelity=0.5"], ["fidelity=0.5", "is an integer"]),
    (["unit", "table", "--axis", "creping_angle"], ["--axis 'creping_angle'", "INPUT=VALUES"]),
    (["unit", "eval", "--set", "fidelity"], ["--set 'fidelity'", "NAME=VALUE"]),
    (["unit", "bench", "--fmu", "{tmp}/not_an.fmu"], ["not_an.fmu", "not a readable FMU"]),
])
def test_unit_command_user_errors(tmp_path, capsys, argv, words):
    # fidelity=0.5 ran fidelity 0, and a file that is not an FMU stopped with a BadZipFile
    (tmp_path / "not_an.fmu").write_text("x")
    assert main([arg.format(tmp=tmp_path) for arg in argv]) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err


@pytest.mark.parametrize("content", ["not hdf5", "hdf5 without a run"])
@pytest.mark.parametrize("command", ["plot", "compare"])
def test_a_run_file_that_is_not_a_run_is_named_in_the_error(tmp_path, capsys, content, command):
    # h5py's "file signature not found" and a KeyError reached the user without the file name
    import h5py

    run = tmp_path / "run.h5"
    if content == "not hdf5":
        run.write_text("x")
    else:
        h5py.File(run, "w").close()
    lab = tmp_path / "lab.csv"
    lab.write_text("strain [%],stress [MPa]\n0,0\n1,1\n")
    argv = [command, str(tmp_path)] + ([str(lab)] if command == "compare" else [])
    assert main(argv) == 2
    assert f"{run}: not a readable crepe_model run file" in capsys.readouterr().err


def test_unit_eval_prints_the_fmu_outputs_in_si():
    out = subprocess.run([sys.executable, "-m", "crepe_model.cli", "unit", "eval", "--set",
                          "yankee_speed=1500 m/min", "--set", "creping_angle=75 deg"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    values = json.loads(out.stdout)
    assert values["yankee_speed"] == pytest.approx(25.0)
    assert values["model_status"] in (1, 3) and values["creping_force"] > 0


@pytest.mark.parametrize("setting, words", [
    ("yankee_speed=-3 m/s", ["--set: input yankee_speed = -180 m/min (set as -3 m/s) is not "
                             "physical", ">= 0 m/min (below 10 m/min it is stopped)"]),
    ("thickness=3", ["thickness", "not an input or parameter"]),
    ("creping_angle=90 kg", ["creping_angle", "angle"]),
    ("fidelity=9", ["fidelity", "[0, 3]"]),
])
def test_unit_eval_bad_setting_exits_2_with_one_line(setting, words):
    out = subprocess.run([sys.executable, "-m", "crepe_model.cli", "unit", "eval", "--set",
                          setting], capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert all(w in out.stderr for w in words), out.stderr
    assert "doStep" not in out.stderr and "reset" not in out.stderr  # no FMU wording here


def test_unit_eval_shows_the_inputs_it_computed_at():
    """18 (kg/m2, meant as g/m2) was clamped to 25 g/m2 with a warning, but the JSON showed
    18 next to outputs computed at 0.025."""
    out = subprocess.run([sys.executable, "-m", "crepe_model.cli", "unit", "eval", "--set",
                          "basis_weight=18"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["basis_weight"] == 0.025
    assert ("warning: input basis_weight = 18000 g/m2 is outside the valid range "
            "[15 g/m2, 25 g/m2]; clamped to 25 g/m2") in out.stderr


def test_a_failed_run_keeps_what_it_computed(tmp_path):
    # the plastic scene of test_plasticity that goes unstable once yielded links shorten
    from conftest import unstable_plastic_dict

    data = unstable_plastic_dict()
    path = tmp_path / "soft.toml"
    path.write_text(to_toml(data))
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.h5").write_bytes(b"an earlier good run")
    done = crepe("run", str(path), "-o", str(out))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "energy balance broken" in done.stderr
    assert str(out / "failed" / "run.h5") in done.stderr
    assert (out / "run.h5").read_bytes() == b"an earlier good run"
    failed = json.loads((out / "failed" / "summary.json").read_text())
    assert "energy balance broken" in failed["error"]
    assert 0 < failed["steps"] < round(20e-6 / data["numerics"]["time_step"])
    plotted = crepe("plot", str(out / "failed"))
    assert plotted.returncode == 0, plotted.stderr
    assert (out / "failed" / "snapshots.png").stat().st_size > 0


def test_bench_says_where_a_step_goes_for_the_effects_each_case_runs():
    done = crepe("bench", "--duration", "4 us", "--repeat", "1")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    breakdown = {}
    for label in ("with self-contact", "without self-contact", "elasto-plastic, n = 20"):
        row = next(i for i, line in enumerate(lines) if line.startswith(label))
        assert "ns/particle-step" in lines[row]
        breakdown[label] = dict(item.rsplit(" ", 1) for item in lines[row + 1].strip().split(", "))
    assert list(breakdown["with self-contact"]) == [
        "axial links", "bending", "cohesive zone", "self-contact", "rest of the step"]
    # a scene that does not enable self-contact does not run (or time) it
    assert list(breakdown["without self-contact"]) == [
        "axial links", "bending", "cohesive zone", "rest of the step"]
    assert list(breakdown["elasto-plastic, n = 20"])[:2] == [
        "elasto-plastic axial links", "elasto-plastic bending"]
    for costs in breakdown.values():
        assert all(float(cost) > 0 for name, cost in costs.items() if name != "rest of the step")
    assert lines[-2].startswith("self-contact costs ")


def test_a_reader_that_goes_away_ends_the_command_quietly(tmp_path):
    """`crepe check SCENE | head -3` ended with "error: [Errno 32] Broken pipe"."""
    scene = tmp_path / "scene.toml"
    scene.write_text(small_scene_toml())
    writer = subprocess.Popen([sys.executable, "-m", "crepe_model.cli", "check", str(scene)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    writer.stdout.close()  # the reader is gone before the first line
    assert writer.wait() == 141  # 128 + SIGPIPE, as a shell tool would end
    assert writer.stderr.read() == b""


def test_bench_shows_a_negative_rest_of_the_step_as_noise():
    from crepe_model.bench import REST
    from crepe_model.cli import effect_cost

    assert effect_cost("axial", 3.21) == "axial 3.2"
    assert effect_cost(REST, -2.2) == f"{REST} ~0"


@pytest.mark.parametrize("argv, quoted", [
    (["check", "--set", "numerics.duration=10", "us", "{scene}"],
     '--set "numerics.duration=10 us"'),
    (["run", "{scene}", "-o", "{tmp}/out", "--set", "blade.angle=90", "deg"],
     '--set "blade.angle=90 deg"'),
    (["unit", "table", "--axis", "creping_angle=75,", "80,", "85", "deg"],
     '--axis "creping_angle=75, 80, 85 deg"'),
    (["validate", "cantilever", "--param", "thickness=1", "mm", "--param", "length=12", "mm"],
     '--param "thickness=1 mm"'),  # two values split: the first is told
])
def test_an_unquoted_value_with_a_space_is_told_to_be_quoted(tmp_path, capsys, argv, quoted):
    # "unrecognized arguments: SCENE" blamed the scene file for the value's unit
    scene = tmp_path / "scene.toml"
    scene.write_text(small_scene_toml())
    with pytest.raises(SystemExit) as stopped:
        main([arg.format(scene=scene, tmp=tmp_path) for arg in argv])
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert f"the value seems to contain a space and must be quoted: {quoted}" in err, err
    assert "unrecognized" not in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_a_stray_word_that_is_not_part_of_a_value_is_still_unrecognized(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(small_scene_toml())
    with pytest.raises(SystemExit):
        main(["check", str(scene), "stray"])
    assert "unrecognized arguments: stray" in capsys.readouterr().err


def test_a_run_refused_before_it_starts_leaves_no_folder_behind(tmp_path):
    # the records' memory is refused after -o DIR (and --summary's folder) were made
    path = tmp_path / "big.toml"
    path.write_text(small_scene_toml())
    kept = tmp_path / "kept"
    kept.mkdir()
    for out in (tmp_path / "new" / "out", kept):
        done = crepe("run", path, "-o", out, "--summary", tmp_path / "sums" / "s.json",
                     "--set", "numerics.duration=1000 s", "--set",
                     "numerics.snapshot_interval=1 ns")
        assert done.returncode == 2 and "GiB" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "new").exists() and not (tmp_path / "sums").exists()
    assert kept.is_dir()  # a folder that was there stays


def test_check_refuses_a_scene_whose_records_do_not_fit_without_calibrating(
        tmp_path, monkeypatch, capsys):
    # it said "(does NOT fit)" after a calibration run, with status 0; crepe run refused it
    from crepe_model import check

    def calibration(*args, **kwargs):
        raise AssertionError("a calibration run of a scene that cannot run")

    monkeypatch.setattr(check, "run_system", calibration)
    path = tmp_path / "big.toml"
    path.write_text(small_scene_toml())
    sets = ["--set", "numerics.duration=1000 s", "--set", "numerics.snapshot_interval=1 ns"]
    assert main(["check", str(path), *sets]) == 2
    shown = capsys.readouterr()
    assert "(does NOT fit: refused)" in shown.out
    assert "cost: not measured: the run would be refused for its memory (below)" in shown.out
    refusal = crepe("run", path, "-o", tmp_path / "out", *sets).stderr.strip()
    assert shown.err.strip().split(" GiB of memory")[0] == refusal.split(" GiB of memory")[0]
    assert shown.err.startswith("error: the records of a 1000 s run")


def unfinished_run(out):
    """A small run stopped at its second chunk, as a kill or a stop leaves it in ``out``:
    its state in out/checkpoint.pkl (--checkpoint-every), or its records and checkpoint in
    out/interrupted (a stop); the scene file."""
    from crepe_model.errors import UserInterruptError
    from crepe_model.scene import load_scene
    from crepe_model.simulate import run_scene

    scene = out.parent / "scene.toml"
    scene.write_text(small_scene_toml())
    with pytest.raises(UserInterruptError) as stopped:
        run_scene(load_scene(scene), progress=interrupt_at_chunk(2)[0])
    return scene, stopped.value


def test_plot_of_an_unfinished_run_tells_how_to_resume_it(tmp_path, capsys):
    # "no run.h5 here (make one with 'crepe run SCENE -o DIR')" beside a checkpoint
    from crepe_model.api import save_partial_run
    from crepe_model.checkpoint import save_checkpoint

    out = tmp_path / "out"
    scene, stop = unfinished_run(out)
    save_checkpoint(stop.state, out / "checkpoint.pkl")
    assert main(["plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert (f"error: {out}: no run.h5 here, but the checkpoint of an unfinished run "
            f"({out / 'checkpoint.pkl'}): 'crepe run SCENE -o {out} --resume'") in err, err
    assert "make one" not in err
    save_partial_run(stop, out)
    (out / "checkpoint.pkl").unlink()
    assert main(["plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"the records of a stopped run: 'crepe plot {out / 'interrupted'}' draws them" in err
    assert main(["run", str(scene), "-o", str(out), "--resume"]) == 0
    assert main(["plot", str(out)]) == 0


def test_plot_of_a_failed_run_points_to_its_records(tmp_path, capsys):
    # "no run.h5 here (make one ...)" where DIR/failed/ held the failed run's records
    from conftest import unstable_plastic_dict

    out = tmp_path / "out"
    scene = tmp_path / "unstable.toml"
    scene.write_text(to_toml(unstable_plastic_dict()))
    assert main(["run", str(scene), "-o", str(out)]) == 2
    assert (out / "failed" / "run.h5").is_file()
    capsys.readouterr()
    assert main(["plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert (f"error: {out}: no run.h5 here, but the records of a failed run: 'crepe plot "
            f"{out / 'failed'}' draws them") in err, err
    assert main(["plot", str(out / "failed")]) == 0


def test_a_complete_run_removes_the_checkpoints_of_an_unfinished_one(tmp_path, capsys):
    # a stale interrupted/ (and a --checkpoint-every checkpoint) survived a later complete run
    # of the folder, without --resume: a later --resume went on from that old stop
    from crepe_model.api import save_partial_run
    from crepe_model.checkpoint import save_checkpoint

    out = tmp_path / "out"
    scene, stop = unfinished_run(out)
    save_partial_run(stop, out)
    save_checkpoint(stop.state, out / "checkpoint.pkl")
    assert main(["run", str(scene), "-o", str(out)]) == 0
    assert sorted(path.name for path in out.iterdir()) == ["run.h5", "summary.json"]
    capsys.readouterr()
    assert main(["run", str(scene), "-o", str(out), "--resume"]) == 2
    assert "no checkpoint here" in capsys.readouterr().err


def test_crepe_run_into_another_scene_s_folder_needs_overwrite(tmp_path, capsys):
    # a typo in -o replaced a long run's run.h5 without a word
    scene = tmp_path / "scene.toml"
    scene.write_text(small_scene_toml())
    out = tmp_path / "out"
    assert main(["run", str(scene), "-o", str(out)]) == 0
    assert main(["run", str(scene), "-o", str(out)]) == 0  # the same scene, again: allowed
    kept = (out / "run.h5").read_bytes()
    capsys.readouterr()
    longer = ["--set", "numerics.duration=6 us"]
    assert main(["run", str(scene), "-o", str(out), *longer]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {out}: holds the run of another scene ") and err.count(
        "\n") == 1, err
    assert 'numerics.duration = "5 us" there, "6 us" here' in err
    assert "give another -o DIR (output_dir), or --overwrite" in err
    assert (out / "run.h5").read_bytes() == kept
    assert main(["run", str(scene), "-o", str(out), *longer, "--overwrite"]) == 0
    assert json.loads((out / "summary.json").read_text())["duration"] == pytest.approx(6e-6)


def test_ctrl_c_exits_130_after_an_earlier_command_stopped_by_sigterm():
    # run_command (a study script's main too) kept the first stop's signal: 143 for Ctrl-C
    from crepe_model.cli import run_command, stop_like_ctrl_c

    def terminated() -> None:
        stop_like_ctrl_c(signal.SIGTERM, None)

    def ctrl_c() -> None:
        raise KeyboardInterrupt

    assert run_command(terminated) == 143
    assert run_command(ctrl_c) == 130
