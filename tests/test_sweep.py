"""Parametric sweeps: local processes, a real Dask scheduler and worker, resuming."""

import contextlib
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import crepe, small_scene_toml, start_crepe

SWEEP = """
base = "base.toml"
[vary]
"blade.angle" = ["80 deg", "90 deg"]
"adhesive.mode_II_energy" = [50, 100]
"""


def make_sweep(tmp_path: Path, duration: str = "8 us") -> Path:
    (tmp_path / "base.toml").write_text(small_scene_toml("creping_ratio = 0.3", duration))
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    return path


def last_line(done) -> str:
    return done.stdout.strip().splitlines()[-1]


def test_local_sweep_writes_tables_and_resumes(tmp_path):
    sweep = make_sweep(tmp_path)
    out = tmp_path / "out"
    first = crepe("sweep", str(sweep), "-o", str(out), "--workers", "2")
    assert first.returncode == 0, first.stderr
    assert last_line(first) == "points: total 4, computed 4, cached 0"
    for name in ("points.csv", "points.parquet", "impact.md", "impact.png"):
        assert (out / name).stat().st_size > 0
    rows = (out / "points.csv").read_text().splitlines()
    assert len(rows) == 5
    impact = (out / "impact.md").read_text()
    assert "adhesive.mode_II_energy" in impact
    # Table 2.1: a higher fracture energy raises the mean creping force
    import csv

    table = list(csv.DictReader((out / "points.csv").open()))
    by_energy = {}
    for row in table:
        by_energy.setdefault(row["adhesive.mode_II_energy"], []).append(
            float(row["creping_force_mean"]))
    assert sum(by_energy["100"]) > sum(by_energy["50"])
    # trends.png: each output against each key, one line per value of the other key
    from crepe_model.sweep import load_sweep, trend_series

    assert (out / "trends.png").stat().st_size > 0
    rows = [{**row, **{k: float(row[k]) for k in ("creping_force_mean",)},
             "adhesive.mode_II_energy": int(row["adhesive.mode_II_energy"])} for row in table]
    lines = trend_series(load_sweep(sweep), rows)["adhesive.mode_II_energy"]["creping_force_mean"]
    assert sorted(label for label, _, _ in lines) == ["blade.angle = 80 deg",
                                                      "blade.angle = 90 deg"]
    for label, x, y in lines:
        assert x == [50.0, 100.0]
        force = {row["adhesive.mode_II_energy"]: float(row["creping_force_mean"])
                 for row in table if row["blade.angle"] == label.split(" = ")[1]}
        assert y == [force["50"], force["100"]]
    again = crepe("sweep", str(sweep), "-o", str(out), "--workers", "2")
    assert last_line(again) == "points: total 4, computed 0, cached 4"


def test_a_dry_run_lists_the_points_and_runs_nothing(tmp_path):
    sweep = make_sweep(tmp_path)
    out = tmp_path / "out"
    before = crepe("sweep", str(sweep), "-o", str(out), "--dry-run")
    assert before.returncode == 0, before.stderr
    assert last_line(before) == "points: total 4, to compute 4, cached 0"
    to_run = [line for line in before.stdout.splitlines() if line.startswith("to run")]
    assert len(to_run) == 4 and all("creping about" in line for line in to_run)
    assert '"blade.angle": "90 deg"' in before.stdout
    assert not out.exists()  # nothing written
    crepe("sweep", str(sweep), "-o", str(out), "--workers", "2")
    after = crepe("sweep", str(sweep), "-o", str(out), "--dry-run")
    assert last_line(after) == "points: total 4, to compute 0, cached 4"
    assert sum(line.startswith("stored") for line in after.stdout.splitlines()) == 4


def test_a_dry_run_names_a_point_whose_calibration_run_fails(tmp_path):
    # it added a NaN creping time to the total and printed "creping about nan s"
    from conftest import to_toml, unstable_plastic_dict

    data = unstable_plastic_dict()
    (tmp_path / "base.toml").write_text(to_toml(data))
    sweep = tmp_path / "sweep.toml"
    unstable = data["numerics"]["time_step"]
    sweep.write_text(f'base = "base.toml"\n[vary]\n"numerics.time_step" = [1e-9, {unstable!r}]\n')
    done = crepe("sweep", sweep, "-o", tmp_path / "out", "--dry-run")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    failed = [line for line in lines if "calibration run failed: the run will fail the same "
              "way: energy balance broken" in line]
    assert len(failed) == 1 and repr(unstable) in failed[0]
    assert sum("creping about" in line for line in lines if line.startswith("to run")) == 1
    total = next(line for line in lines if line.startswith("creping of the points to run"))
    assert "(1 not estimated: " in total and "nan" not in total


def test_bad_sweep_key_is_refused_before_running(tmp_path):
    sweep = make_sweep(tmp_path)
    sweep.write_text(SWEEP.replace("blade.angle", "blade.angel"))
    done = crepe("sweep", str(sweep), "-o", str(tmp_path / "out"))
    assert done.returncode == 2 and "angel" in done.stderr
    assert not (tmp_path / "out" / "points").exists()


def test_an_unwritable_output_directory_is_refused_before_any_point_runs(tmp_path):
    sweep = make_sweep(tmp_path)
    (tmp_path / "taken").write_text("")
    done = crepe("sweep", str(sweep), "-o", str(tmp_path / "taken" / "out"))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert str(tmp_path / "taken") in done.stderr and "choose another" in done.stderr
    assert "points: total" not in done.stdout


def test_a_failing_point_does_not_stop_the_others(tmp_path):
    sweep = make_sweep(tmp_path)
    # 1 us is far above this scene's stability limit: that point is refused, not run
    sweep.write_text(SWEEP.replace('"blade.angle" = ["80 deg", "90 deg"]',
                                   '"numerics.time_step" = ["auto", "1 us"]'))
    out = tmp_path / "out"
    first = crepe("sweep", str(sweep), "-o", str(out), "--workers", "2")
    assert first.returncode == 2
    assert last_line(first) == "points: total 4, computed 2, cached 0, failed 2"
    base = tmp_path / "base.toml"  # the refusal names the scene file
    assert first.stderr.count(f"failed: {base}: [numerics] time_step = 1e-06 s") == 2
    assert "Traceback" not in first.stderr
    # each failure says how to run that point alone; the command given reproduces it
    reruns = [line for line in first.stderr.splitlines() if "to look at it alone" in line]
    folders = {shlex.split(line)[-1] for line in reruns}  # one folder for each point
    assert len(folders) == 2 and all(f.startswith(str(out / "failed_points")) for f in folders)
    command = shlex.split(reruns[0].split(": ", 1)[1])
    assert command[:2] == ["crepe", "run"]
    done = crepe(*command[1:])
    assert done.returncode == 2 and "[numerics] time_step" in done.stderr
    assert len((out / "points.csv").read_text().splitlines()) == 3
    again = crepe("sweep", str(sweep), "-o", str(out), "--workers", "2")
    assert last_line(again) == "points: total 4, computed 0, cached 2, failed 2"


def test_a_dry_run_lists_every_point_when_some_cannot_run(tmp_path):
    # a time step above one point's stability limit stopped the whole dry run, unnamed
    sweep = make_sweep(tmp_path)
    sweep.write_text(SWEEP.replace('"blade.angle" = ["80 deg", "90 deg"]',
                                   '"numerics.time_step" = ["auto", "1 us"]'))
    done = crepe("sweep", str(sweep), "-o", str(tmp_path / "out"), "--dry-run")
    assert done.returncode == 0, done.stderr
    listed = [line for line in done.stdout.splitlines() if line.startswith("to run")]
    refused = [line for line in listed if "refused: " in line and "time_step = 1e-06 s" in line]
    assert len(listed) == 4 and len(refused) == 2
    assert all('"1 us"' in line for line in refused)
    assert last_line(done) == "points: total 4, to compute 4, cached 0"


@pytest.mark.parametrize("command", [["sweep", "SWEEP"], ["unit", "table", "-o", "OUT"],
                                     ["unit", "table-error", "-o", "OUT"]])
def test_workers_are_refused_with_a_scheduler(tmp_path, command):
    sweep = make_sweep(tmp_path)
    out = tmp_path / "table.json"
    args = [str(sweep) if a == "SWEEP" else str(out) if a == "OUT" else a for a in command]
    done = crepe(*args, "--workers", "2", "--scheduler", "tcp://127.0.0.1:9")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "--workers 2 with --scheduler tcp://127.0.0.1:9" in done.stderr
    assert not out.exists() and not (tmp_path / "runs").exists()


def test_ctrl_c_in_a_dry_run_says_which_calibration_it_stopped(tmp_path):
    sweep = make_sweep(tmp_path)  # 3001 and 30001 particles: calibration runs of seconds
    sweep.write_text('base = "base.toml"\n[vary]\n"numerics.particles" = [3001, 30001]\n')
    # each line as it comes, into a pipe, without PYTHONUNBUFFERED (it came at the end)
    quiet = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    proc = start_crepe("sweep", sweep, "--dry-run", "-o", tmp_path / "out", env=quiet)
    try:
        first = proc.stdout.readline()
        assert first.startswith("to run  "), proc.stderr.read()
        time.sleep(0.5)  # the first point's line is printed whole
        proc.send_signal(signal.SIGINT)  # in the second point's calibration run
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    # in the calibration run itself, or while its system is built
    assert re.fullmatch(r"dry run stopped at point 2 of 2 to run \(\w{16}\)(: the calibration "
                        r"run was interrupted at t = .* \(step \d+ of \d+\))?; nothing was "
                        r"written\n", stderr), stderr
    assert not (tmp_path / "out").exists()


def test_a_points_warning_names_the_point(tmp_path):
    # 20 m/s for 8 us: a leading end 1 mm from the blade never reaches it
    sweep = make_sweep(tmp_path)
    sweep.write_text(SWEEP.replace('"blade.angle" = ["80 deg", "90 deg"]',
                                   '"blade.initial_gap" = ["40 um", "1 mm"]'))
    done = crepe("sweep", str(sweep), "-o", str(tmp_path / "out"), "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert last_line(done) == "points: total 4, computed 4, cached 0"
    warned = re.findall(r"warning: \S+base.toml \(point (\{.*?\})\): \[blade\] initial_gap = "
                        r"1000 um: .* nothing is creped", done.stderr)
    assert sorted(json.loads(point)["adhesive.mode_II_energy"] for point in warned) == [50, 100]
    assert all(json.loads(point)["blade.initial_gap"] == "1 mm" for point in warned)


def test_killed_sweep_restarts_without_recomputing(tmp_path):
    sweep = make_sweep(tmp_path, duration="40 us")
    out = tmp_path / "out"
    points = out / "points"
    proc = subprocess.Popen([sys.executable, "-m", "crepe_model.cli", "sweep", str(sweep),
                             "-o", str(out), "--workers", "1"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.time() + 300
    while time.time() < deadline and not list(points.glob("*.json")):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {p.name for p in points.glob("*.json")}
    assert finished, "no point finished before the kill"
    assert not list(points.glob(".*.tmp"))  # never a half-written result
    for path in points.glob("*.json"):
        json.loads(path.read_text())
    again = crepe("sweep", str(sweep), "-o", str(out), "--workers", "1")
    assert again.returncode == 0, again.stderr
    cached = len(finished)
    assert last_line(again) == f"points: total 4, computed {4 - cached}, cached {cached}"


def test_sweep_on_a_dask_cluster(tmp_path, dask_cluster):
    assert dask_cluster.startswith("tcp://127.0.0.1:")
    sweep = make_sweep(tmp_path)
    out = tmp_path / "out"
    done = crepe("sweep", str(sweep), "-o", str(out), "--scheduler", dask_cluster, timeout=600)
    assert done.returncode == 0, done.stderr
    assert last_line(done) == "points: total 4, computed 4, cached 0"
    assert len(list((out / "points").glob("*.json"))) == 4


def test_ctrl_c_cancels_a_sweeps_points_on_a_dask_cluster(tmp_path, dask_cluster):
    """The sweep stops at once, says what is stored, and leaves nothing of its own on the
    cluster: no queued point is left to run for nothing."""
    from distributed import Client

    proc, out = sweeping_on_the_cluster(tmp_path, dask_cluster)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    stored = len(list((out / "points").glob("*.json")))
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert f"sweep interrupted: {stored} of 4 points are stored" in stderr
    assert stored < 4
    with Client(dask_cluster, timeout="30s") as client:  # the one it was running may finish
        deadline = time.time() + 60
        while client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)):
            assert time.time() < deadline, "the cluster still holds the sweep's points"
            time.sleep(0.2)


TIED = """
base = "base.toml"
[vary]
"web.youngs_modulus" = ["100 MPa", "1 GPa"]
"blade.angle" = ["80 deg", "90 deg"]
[tie."web.youngs_modulus"]
"adhesive.mode_I_energy" = ["25 N/m", "100 N/m"]
"adhesive.mode_II_energy" = ["30 N/m", "120 N/m"]
"""


def test_tied_keys_move_with_their_key(tmp_path):
    from crepe_model.scene import load_scene, resolved_dict
    from crepe_model.sweep import load_sweep

    make_sweep(tmp_path)
    path = tmp_path / "tied.toml"
    path.write_text(TIED)
    sweep = load_sweep(path)
    points = sweep.points()
    assert len(points) == 4  # tied keys add no points
    seen = set()
    for point in points:
        resolved = resolved_dict(load_scene(sweep.base, point))
        e1, adhesive = resolved["web"]["youngs_modulus"], resolved["adhesive"]
        expected = (25.0, 30.0) if e1 == pytest.approx(1e8) else (100.0, 120.0)
        assert (adhesive["mode_I_energy"], adhesive["mode_II_energy"]) == expected
        seen.add((e1, resolved["blade"]["angle"]))
    assert len(seen) == 4


def test_impact_factors_follow_the_leading_key(tmp_path):
    from crepe_model.scene import load_scene, resolved_dict, scene_hash
    from crepe_model.sweep import SweepOutcome, impact_factors, load_sweep, write_tables

    make_sweep(tmp_path)
    path = tmp_path / "tied.toml"
    path.write_text(TIED)
    sweep = load_sweep(path)
    rows = []
    for point in sweep.points():
        resolved = resolved_dict(load_scene(sweep.base, point))
        # an output proportional to the (tied) mode-II energy, independent of the angle
        rows.append({"point": scene_hash(load_scene(sweep.base, point)), **point,
                     "wavelength": resolved["adhesive"]["mode_II_energy"]})
    table = impact_factors(sweep, rows)
    # E1 100 MPa -> 1 GPa (+900%) moves G_IIC 30 -> 120 N/m (+300%): impact 1/3
    assert table["web.youngs_modulus"]["wavelength"] == pytest.approx(1 / 3)
    assert table["blade.angle"]["wavelength"] == pytest.approx(0.0)
    (tmp_path / "out").mkdir()
    write_tables(sweep, SweepOutcome(rows, 0, 4), tmp_path / "out")
    impact = (tmp_path / "out" / "impact.md").read_text()
    assert ("| web.youngs_modulus (with adhesive.mode_I_energy, adhesive.mode_II_energy) "
            "| 33.3% |") in impact
    header = (tmp_path / "out" / "points.csv").read_text().splitlines()[0]
    assert "adhesive.mode_II_energy" in header


def test_impact_table_gives_mean_median_and_positive_pairs(tmp_path):
    from crepe_model.scene import load_scene, scene_hash
    from crepe_model.sweep import SweepOutcome, impact_pairs, load_sweep, write_tables

    make_sweep(tmp_path)
    path = tmp_path / "tied.toml"
    path.write_text(TIED)
    sweep = load_sweep(path)
    # amplitude by (E1, angle): E1 doubles it at 80 deg and halves it at 90 deg
    amplitude = {("100 MPa", "80 deg"): 1.0, ("1 GPa", "80 deg"): 2.0,
                 ("100 MPa", "90 deg"): 4.0, ("1 GPa", "90 deg"): 2.0}
    rows = [{"point": scene_hash(load_scene(sweep.base, point)), **point,
             "amplitude": amplitude[point["web.youngs_modulus"], point["blade.angle"]]}
            for point in sweep.points()]
    # E1 +900%: the pairs give +100%/900% and -50%/900%
    assert sorted(impact_pairs(sweep, rows)["web.youngs_modulus"]["amplitude"]) == \
        pytest.approx([-0.5 / 9, 1.0 / 9])
    (tmp_path / "out").mkdir()
    write_tables(sweep, SweepOutcome(rows, 0, 4), tmp_path / "out")
    mean, median = (tmp_path / "out" / "impact.md").read_text().split("Median over the pairs")
    e1 = "| web.youngs_modulus (with adhesive.mode_I_energy, adhesive.mode_II_energy) | "
    assert e1 + "2.8% |" in mean
    assert e1 + "2.8% (1/2) |" in median
    # angle 80 -> 90 deg (+12.5%): x4 at 100 MPa, x1 at 1 GPa
    assert "| blade.angle | 1200.0% (1/2) |" in median


@pytest.mark.parametrize("tie, message", [
    ('[tie."blade.length"]\n"adhesive.mode_I_energy" = [1, 2]', "not a key of [vary]"),
    ('[tie."blade.angle"]\n"adhesive.mode_I_energy" = [1, 2, 3]', "a list of 2 values"),
    ('[tie."blade.angle"]\n"web.youngs_modulus" = ["1 GPa", "2 GPa"]', "already varied"),
])
def test_bad_ties_are_refused(tmp_path, tie, message):
    from crepe_model.errors import CrepeError
    from crepe_model.sweep import load_sweep

    make_sweep(tmp_path)
    path = tmp_path / "tied.toml"
    path.write_text(TIED.split("[tie.")[0] + tie + "\n")
    with pytest.raises(CrepeError, match=message.replace("[", r"\[")):
        load_sweep(path)


ONE_AT_A_TIME = """
base = "base.toml"
design = "one_at_a_time"
[vary]
"blade.angle" = ["80 deg", "90 deg"]
"adhesive.mode_II_energy" = [50, 100]
"""


def test_one_at_a_time_varies_each_key_alone_from_the_base(tmp_path):
    from crepe_model.scene import load_scene, resolved_dict, scene_hash
    from crepe_model.sweep import impact_pairs, load_sweep

    make_sweep(tmp_path)
    path = tmp_path / "oat.toml"
    path.write_text(ONE_AT_A_TIME)
    sweep = load_sweep(path)
    points = sweep.points()
    assert points == [{"blade.angle": "80 deg"}, {"blade.angle": "90 deg"},
                      {"adhesive.mode_II_energy": 50}, {"adhesive.mode_II_energy": 100}]
    rows = []
    for point in points:
        resolved = resolved_dict(load_scene(sweep.base, point))
        assert resolved["blade"]["angle"] == pytest.approx(
            {"80 deg": 80, "90 deg": 90}.get(point.get("blade.angle"), 85) * 3.141592653589793
            / 180)  # the base scene's 85 deg where the point leaves the angle alone
        # an output equal to G_IIC x angle: each key alone has impact exactly 1
        rows.append({"point": scene_hash(load_scene(sweep.base, point)), **point,
                     "wavelength": resolved["adhesive"]["mode_II_energy"]
                     * resolved["blade"]["angle"]})
    pairs = impact_pairs(sweep, rows)
    assert pairs["blade.angle"]["wavelength"] == pytest.approx([1.0])
    assert pairs["adhesive.mode_II_energy"]["wavelength"] == pytest.approx([1.0])


def test_one_at_a_time_sweep_runs_a_shared_scene_once(tmp_path):
    make_sweep(tmp_path)
    path = tmp_path / "oat.toml"
    # 85 deg and 100 N/m are the base scene's values: those two points are one scene; the
    # file asks for the product, the command line for one at a time
    path.write_text(SWEEP.replace('"90 deg"', '"85 deg"'))
    out = tmp_path / "out"
    done = crepe("sweep", str(path), "-o", str(out), "--workers", "2",
                 "--design", "one_at_a_time")
    assert done.returncode == 0, done.stderr
    assert last_line(done) == "points: total 3, computed 3, cached 0"
    assert len(list((out / "points").glob("*.json"))) == 3
    assert len((out / "points.csv").read_text().splitlines()) == 1 + 4
    impact = (out / "impact.md").read_text()
    assert impact.startswith("Design: each parameter alone, the others at the base scene's")
    assert "| blade.angle |" in impact and "| adhesive.mode_II_energy |" in impact
    again = crepe("sweep", str(path), "-o", str(out), "--design", "one_at_a_time")
    assert last_line(again) == "points: total 3, computed 0, cached 3"


def test_an_unknown_design_is_refused(tmp_path):
    make_sweep(tmp_path)
    path = tmp_path / "oat.toml"
    path.write_text(ONE_AT_A_TIME.replace('"one_at_a_time"', '"latin_hypercube"'))
    done = crepe("sweep", str(path), "-o", str(tmp_path / "out"))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert ("design = 'latin_hypercube' (in the file or --design): expected one of 'product', "
            "'one_at_a_time'") in done.stderr


def test_keys_given_one_value_are_settings_not_trends(tmp_path):
    from crepe_model.sweep import load_sweep, trend_series

    (tmp_path / "base.toml").write_text(small_scene_toml("creping_ratio = 0.3"))
    path = tmp_path / "sweep.toml"
    path.write_text('base = "base.toml"\n[vary]\n"numerics.time_step" = ["auto"]\n'
                    '"blade.angle" = ["80 deg", "90 deg"]\n')
    rows = [{"point": str(i), "numerics.time_step": "auto", "blade.angle": angle,
             "creping_force_mean": force} for i, (angle, force) in
            enumerate([("80 deg", 800.0), ("90 deg", 900.0)])]
    series = trend_series(load_sweep(path), rows)
    assert list(series) == ["blade.angle"]
    (label, x, y), = series["blade.angle"]["creping_force_mean"]
    assert label == "base" and y == [800.0, 900.0]
    assert x == pytest.approx([1.3962634, 1.5707963])


def test_a_sweep_switching_an_effect_on_and_off_runs_both_scenes(tmp_path):
    """[vary] "self_contact" = [false, true]: the effect left out of one scene and in the
    other (an override of a table to false or true); no numbers, so no impact factors, and
    impact.md says why instead of an empty table."""
    make_sweep(tmp_path, duration="3 us")
    path = tmp_path / "toggle.toml"
    path.write_text('base = "base.toml"\n[vary]\n"self_contact" = [false, true]\n')
    done = crepe("sweep", str(path), "-o", str(tmp_path / "out"), "--workers", "1")
    assert done.returncode == 0, done.stderr
    assert last_line(done) == "points: total 2, computed 2, cached 0"
    rows = (tmp_path / "out" / "points.csv").read_text().splitlines()
    effects = {row.split(",")[1]: "self_contact" in row for row in rows[1:]}
    assert effects == {"False": False, "True": True}
    impact = (tmp_path / "out" / "impact.md").read_text()
    assert "No impact factors: they need a varied key that takes two or more numbers" in impact


def failing_sweep(tmp_path: Path) -> Path:
    """A sweep whose every point is refused (1 us and 2 us are far above the stability limit)."""
    sweep = make_sweep(tmp_path)
    sweep.write_text('base = "base.toml"\n[vary]\n"numerics.time_step" = ["1 us", "2 us"]\n')
    return sweep


def test_a_sweep_where_every_point_fails_lists_them_and_writes_the_tables(tmp_path):
    out = tmp_path / "out"
    done = crepe("sweep", failing_sweep(tmp_path), "-o", out, "--workers", "2")
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert last_line(done) == "points: total 2, computed 0, cached 0, failed 2"
    assert done.stderr.count("failed: ") == 2
    assert (out / "points.csv").read_text().splitlines() == ["point,numerics.time_step"]
    assert "No impact factors" in (out / "impact.md").read_text()


def test_a_dask_worker_started_elsewhere_finds_the_base_scene(tmp_path, dask_cluster):
    study = tmp_path / "study"  # the worker runs in tmp_path: base.toml is not there
    study.mkdir()
    make_sweep(study)
    done = crepe("sweep", "sweep.toml", "-o", "out", "--scheduler", dask_cluster, cwd=study,
                 timeout=600)
    assert done.returncode == 0, done.stderr
    assert last_line(done) == "points: total 4, computed 4, cached 0"


def session_processes(leader: int, children_only: bool = False) -> list[int]:
    """The live (not zombie) processes of the session ``leader`` started, but the leader;
    with ``children_only``, its direct children (the local sweep's workers)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == leader:
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            if os.getsid(int(entry.name)) != leader or fields[0] == "Z":
                continue
        except (OSError, IndexError):  # gone meanwhile
            continue
        if not children_only or int(fields[1]) == leader:
            found.append(int(entry.name))
    return found


def start_sweep_with_workers(sweep: Path, out: Path, workers: int = 2) -> subprocess.Popen:
    """A local sweep in a session of its own, once its worker processes are running."""
    proc = start_crepe("sweep", sweep, "-o", out, "--workers", str(workers),
                       start_new_session=True)
    deadline = time.time() + 60
    while len(session_processes(proc.pid, children_only=True)) < workers:
        assert time.time() < deadline and proc.poll() is None, "no workers started"
        time.sleep(0.02)
    return proc


def test_a_killed_local_worker_loses_no_point(tmp_path):
    sweep = make_sweep(tmp_path, duration="40 us")
    proc = start_sweep_with_workers(sweep, tmp_path / "out")
    try:
        time.sleep(0.3)
        os.kill(session_processes(proc.pid, children_only=True)[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert "a sweep worker process died: running its" in stderr
    assert stdout.strip().splitlines()[-1] == "points: total 4, computed 4, cached 0"
    assert len((tmp_path / "out" / "points.csv").read_text().splitlines()) == 5


def die_at_once(sweep, overrides: dict, planned_hash: str, planned_code: str) -> dict:
    """A point whose worker process is killed while it runs it."""
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_point_whose_worker_dies_twice_is_counted_as_failed(tmp_path, monkeypatch):
    from crepe_model import sweep as sweep_module

    monkeypatch.setattr(sweep_module, "run_planned_point", die_at_once)
    plan = sweep_module.load_sweep(failing_sweep(tmp_path))
    with pytest.warns(UserWarning, match="running its 2 lost point"):
        outcome = sweep_module.run_sweep(plan, tmp_path / "out", workers=2)
    assert (outcome.computed, outcome.cached, outcome.rows) == (0, 0, [])
    assert [message for _, message in outcome.failed] == [sweep_module.WORKER_DIED] * 2


def test_a_killed_sweep_leaves_no_worker_behind(tmp_path):
    sweep = make_sweep(tmp_path, duration="40 us")
    proc = start_sweep_with_workers(sweep, tmp_path / "out")
    try:
        proc.kill()
        proc.wait(timeout=60)  # its workers hold its pipes open: do not read to their end
        deadline = time.time() + 10
        while session_processes(proc.pid) and time.time() < deadline:
            time.sleep(0.05)
        assert not session_processes(proc.pid), "the workers outlived the sweep"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)


def test_a_damaged_stored_point_is_warned_about_and_computed_again(tmp_path):
    from crepe_model.scene import load_scene, scene_hash
    from crepe_model.sweep import load_sweep, planned_points

    sweep = load_sweep(make_sweep(tmp_path))
    points = tmp_path / "out" / "points"
    points.mkdir(parents=True)
    damaged = [points / f"{scene_hash(load_scene(sweep.base, point))}.json"
               for point in sweep.points()[:2]]
    damaged[0].write_text("")
    damaged[1].write_text('{"overrides": {}}')
    with pytest.warns(UserWarning) as caught:
        todo, done = planned_points(sweep, points)
    assert (len(todo), done) == (4, {})
    messages = [str(w.message) for w in caught]
    assert [m.split(": ")[0] for m in messages] == [str(path) for path in damaged]
    assert all("damaged stored point" in m and "computing it again" in m for m in messages)


@pytest.mark.parametrize("vary, message", [
    ('"blade.angle" = ["80 deg", "80 deg", "85 deg"]',
     """[vary] "blade.angle": the value '80 deg' is listed twice"""),
    ('blade.angle = ["80 deg", "85 deg"]',
     '[vary] blade.angle = ...: quote a dotted key, "blade.angle" = [...]'),
    ('"blades.angle" = ["80 deg"]',
     """sweep.toml: [vary] "blades.angle" = '80 deg': """),
    # spelt two ways (it ran as one point, silently)
    ('"blade.angle" = ["80 deg", 1.3962634015954636]',
     """[vary] "blade.angle": the values '80 deg' and 1.3962634015954636 are the same scene"""),
])
def test_a_bad_vary_entry_is_named(tmp_path, vary, message):
    sweep = make_sweep(tmp_path)
    sweep.write_text(f'base = "base.toml"\n[vary]\n{vary}\n')
    done = crepe("sweep", sweep, "-o", tmp_path / "out", "--dry-run")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert len(done.stderr.splitlines()) == 1 and message in done.stderr, done.stderr


def test_a_scene_file_given_as_a_sweep_is_named_so(tmp_path):
    make_sweep(tmp_path)
    done = crepe("sweep", tmp_path / "base.toml", "-o", tmp_path / "out")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "base.toml: a scene file, not a sweep file" in done.stderr
    assert "unknown key" not in done.stderr


def synthetic_rows(sweep, output=None) -> list[dict]:
    """A points-table row per point, its wavelength the product of its resolved creping ratio
    and blade angle (each key alone has impact 1), or ``output(point)``."""
    from crepe_model.scene import load_scene, resolved_dict, scene_hash

    rows = []
    for point in sweep.points():
        resolved = resolved_dict(load_scene(sweep.base, point))
        value = (output(point) if output else
                 resolved["process"]["creping_ratio"] * resolved["blade"]["angle"])
        rows.append({"point": scene_hash(load_scene(sweep.base, point)), **point,
                     "wavelength": value})
    return rows


def write_sweep(tmp_path: Path, vary: str, design: str = "product"):
    """A loaded sweep over the small scene (creping ratio 0.3, 85 deg) with this [vary]."""
    from crepe_model.sweep import load_sweep

    make_sweep(tmp_path)
    path = tmp_path / "study.toml"
    path.write_text(f'base = "base.toml"\ndesign = "{design}"\n[vary]\n{vary}\n')
    return load_sweep(path)


def test_one_at_a_time_pairs_the_keys_own_values_when_the_base_lies_outside(tmp_path):
    from crepe_model.sweep import impact_pairs

    # the base's creping ratio 0.3 is above both varied values
    sweep = write_sweep(tmp_path, '"process.creping_ratio" = [0.1, 0.2]\n'
                                  '"blade.angle" = ["80 deg", "90 deg"]', "one_at_a_time")
    pairs = impact_pairs(sweep, synthetic_rows(sweep))
    assert pairs["process.creping_ratio"]["wavelength"] == pytest.approx([1.0])
    assert pairs["blade.angle"]["wavelength"] == pytest.approx([1.0])


def test_one_at_a_time_trends_draw_each_key_on_its_own_points(tmp_path):
    # the creping-ratio points were drawn in the angle's panel at the base's angle
    from crepe_model.sweep import trend_series

    sweep = write_sweep(tmp_path, '"process.creping_ratio" = [0.1, 0.2]\n'
                                  '"blade.angle" = ["80 deg", "90 deg"]', "one_at_a_time")
    series = trend_series(sweep, synthetic_rows(sweep))
    for key in ("process.creping_ratio", "blade.angle"):
        (label, x, _), = series[key]["wavelength"]
        assert label == "the other keys at the base's values" and len(x) == 2


def test_a_table_switched_off_and_on_is_a_trend_from_0_to_1(tmp_path):
    from crepe_model.sweep import trend_series

    sweep = write_sweep(tmp_path, '"self_contact" = [false, true]\n'
                                  '"blade.angle" = ["80 deg", "90 deg"]')
    lines = trend_series(sweep, synthetic_rows(sweep))["self_contact"]["wavelength"]
    assert len(lines) == 2 and all(x == [0.0, 1.0] for _, x, _ in lines)


def test_a_key_starting_at_zero_gets_an_undefined_impact_row(tmp_path):
    from crepe_model.sweep import SweepOutcome, write_tables

    sweep = write_sweep(tmp_path, '"blade.friction" = [0.0, 0.3]\n'
                                  '"blade.angle" = ["80 deg", "90 deg"]')
    (tmp_path / "out").mkdir()
    write_tables(sweep, SweepOutcome(synthetic_rows(sweep), 0, 4), tmp_path / "out")
    impact = (tmp_path / "out" / "impact.md").read_text()
    assert "| blade.friction | undefined (from 0) |" in impact
    assert "blade.friction start(s) at 0, so the relative change" in impact
    assert "| blade.angle | 100.0% |" in impact


def test_tables_are_replaced_together_and_stale_figures_removed(tmp_path, monkeypatch):
    from crepe_model import plots
    from crepe_model.sweep import SweepOutcome, write_tables

    sweep = write_sweep(tmp_path, '"blade.angle" = ["80 deg", "90 deg"]')
    out = tmp_path / "out"
    out.mkdir()
    write_tables(sweep, SweepOutcome(synthetic_rows(sweep), 0, 2), out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"points.csv", "points.parquet", "impact.md", "impact.png",
                           "trends.png"}

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "plot_trends", interrupted)  # a Ctrl-C while they are made
    other = write_sweep(tmp_path, '"blade.angle" = ["70 deg", "90 deg"]')
    with pytest.raises(KeyboardInterrupt):
        write_tables(other, SweepOutcome(synthetic_rows(other), 0, 2), out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # the earlier set, whole
    monkeypatch.undo()
    single = write_sweep(tmp_path, '"blade.angle" = ["80 deg"]')
    written = write_tables(single, SweepOutcome(synthetic_rows(single), 0, 1), out)
    assert not (out / "trends.png").exists()  # one value: no trends, none left from before
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in written)


def test_no_impact_factors_draw_no_empty_impact_figure(tmp_path):
    import warnings

    from crepe_model.sweep import SweepOutcome, write_tables

    sweep = write_sweep(tmp_path, '"blade.angle" = ["80 deg", "90 deg"]')
    rows = [{k: v for k, v in row.items() if k != "wavelength"}  # no crepe found
            for row in synthetic_rows(sweep)]
    (tmp_path / "out").mkdir()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_tables(sweep, SweepOutcome(rows, 0, 2), tmp_path / "out")
    assert not (tmp_path / "out" / "impact.png").exists()
    assert "so no impact.png either" in (tmp_path / "out" / "impact.md").read_text()


def test_points_parquet_has_the_varied_keys_in_si_units(tmp_path):
    import pyarrow.parquet as pq

    from crepe_model.sweep import SweepOutcome, write_tables

    sweep = write_sweep(tmp_path, '"blade.angle" = ["80 deg", "90 deg"]\n'
                                  '"process.creping_ratio" = [0.2, 0.3]\n'
                                  '"numerics.time_step" = ["auto"]')
    (tmp_path / "out").mkdir()
    write_tables(sweep, SweepOutcome(synthetic_rows(sweep), 0, 4), tmp_path / "out")
    table = pq.read_table(tmp_path / "out" / "points.parquet")
    assert table.column_names[:6] == ["point", "blade.angle", "process.creping_ratio",
                                      "numerics.time_step", "blade.angle [rad]",
                                      "process.creping_ratio [-]"]
    data = table.to_pydict()
    assert data["blade.angle"][0] == "80 deg"
    assert data["blade.angle [rad]"] == pytest.approx([1.3962634] * 2 + [1.5707963] * 2)
    assert data["process.creping_ratio [-]"] == pytest.approx([0.2, 0.3] * 2)


def stored_hashes(points: Path) -> dict[str, str]:
    """Each stored point's file name (its scene hash) to the scene hash its summary gives."""
    return {path.stem: json.loads(path.read_text())["summary"]["scene_hash"]
            for path in points.glob("*.json")}


def planned_hashes(sweep: Path) -> set[str]:
    """The scene hashes of a sweep's points, as planned from its base file now."""
    from crepe_model.scene import load_scene, scene_hash
    from crepe_model.sweep import load_sweep

    plan = load_sweep(sweep)
    return {scene_hash(load_scene(plan.base, point)) for point in plan.points()}


def test_a_base_edited_while_the_sweep_runs_changes_none_of_its_points(tmp_path):
    # the workers re-read the base file as each point started: after the edit, points ran
    # another scene and were stored under the planned hash
    sweep = make_sweep(tmp_path, duration="40 us")
    planned = planned_hashes(sweep)
    out = tmp_path / "out"
    proc = start_crepe("sweep", sweep, "-o", out, "--workers", "1")
    deadline = time.time() + 300
    while time.time() < deadline and not list((out / "points").glob("*.json")):
        time.sleep(0.02)
    (tmp_path / "base.toml").write_text(small_scene_toml("creping_ratio = 0.2", "40 us"))
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert stdout.strip().splitlines()[-1] == "points: total 4, computed 4, cached 0"
    hashes = stored_hashes(out / "points")
    assert set(hashes) == planned
    assert all(stem == summary for stem, summary in hashes.items())


def small_sweep(tmp_path: Path, vary: str = '"blade.angle" = ["80 deg", "90 deg"]') -> Path:
    """A sweep of short points (3 us) over the small scene."""
    (tmp_path / "base.toml").write_text(small_scene_toml("creping_ratio = 0.3", "3 us"))
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "base.toml"\n[vary]\n{vary}\n')
    return path


def test_a_misfiled_or_other_version_stored_point_is_computed_again(tmp_path):
    sweep = small_sweep(tmp_path)
    out = tmp_path / "out"
    assert crepe("sweep", sweep, "-o", out, "--workers", "2").returncode == 0
    first, second = sorted((out / "points").glob("*.json"))
    record = json.loads(first.read_text())
    second.write_text(json.dumps(record))  # another scene's results under this file name
    record["summary"]["version"] = "0.0.1"
    first.write_text(json.dumps(record))
    again = crepe("sweep", sweep, "-o", out, "--workers", "2")
    assert again.returncode == 0, again.stderr
    assert last_line(again) == "points: total 2, computed 2, cached 0"
    assert "1 stored point(s) hold another scene's results" in again.stderr
    assert "1 stored point(s) were made by another crepe_model version" in again.stderr
    assert all(stem == summary for stem, summary in stored_hashes(out / "points").items())


def test_a_point_stored_by_modified_code_is_computed_again(tmp_path):
    from crepe_model.results import code_hash

    sweep = small_sweep(tmp_path)
    out = tmp_path / "out"
    assert crepe("sweep", sweep, "-o", out, "--workers", "2").returncode == 0
    first, second = sorted((out / "points").glob("*.json"))
    assert json.loads(second.read_text())["summary"]["code_hash"] == code_hash()
    record = json.loads(first.read_text())
    record["summary"]["code_hash"] = "0" * 16  # the same version, its source edited since
    first.write_text(json.dumps(record))
    again = crepe("sweep", sweep, "-o", out, "--workers", "2")
    assert again.returncode == 0, again.stderr
    assert last_line(again) == "points: total 2, computed 1, cached 1"
    assert "1 stored point(s) were made by other crepe_model code" in again.stderr
    assert json.loads(first.read_text())["summary"]["code_hash"] == code_hash()


def test_a_worker_running_other_code_or_resolving_another_scene_refuses_the_point(tmp_path):
    from crepe_model import sweep as sweep_module
    from crepe_model.errors import CrepeError
    from crepe_model.results import code_hash
    from crepe_model.scene import scene_hash

    plan = sweep_module.load_sweep(small_sweep(tmp_path))
    point = next(iter(plan.points()))
    planned = scene_hash(plan.scene(point))
    with pytest.raises(CrepeError, match=r"this worker runs crepe_model .* not the sweep's "
                                         r"code 0{16} \(another version, or a modified"):
        sweep_module.run_planned_point(plan, point, planned, "0" * 16)
    with pytest.raises(CrepeError,
                       match=f"resolves it to scene {planned}, not the planned f{{16}}"):
        sweep_module.run_planned_point(plan, point, "f" * 16, code_hash())


def cluster_process(tmp_path: Path, role: str) -> int:
    """The pid of the dask_cluster fixture's ``dask scheduler`` or ``dask worker`` leader
    (a child of this process: killed, it stays a zombie the fixture's teardown can signal)."""
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            with contextlib.suppress(OSError):
                command = (entry / "cmdline").read_bytes().split(b"\0")
                stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                if int(stat[1]) == os.getpid() and role.encode() in command:
                    return int(entry.name)
    raise AssertionError(f"no dask {role} process")


def sweeping_on_the_cluster(tmp_path: Path, scheduler: str):
    """``crepe sweep`` started on the cluster over two short points and two of about 4 s
    each, once its first point is stored: (the process, its output folder)."""
    (tmp_path / "base.toml").write_text(small_scene_toml("creping_ratio = 0.3"))
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('base = "base.toml"\n[vary]\n'
                     '"numerics.duration" = ["8 us", "3 ms"]\n'
                     '"adhesive.mode_II_energy" = [50, 100]\n')
    out = tmp_path / "out"
    proc = start_crepe("sweep", sweep, "-o", out, "--scheduler", scheduler)
    deadline = time.time() + 300
    while time.time() < deadline and not list((out / "points").glob("*.json")):
        time.sleep(0.02)
    return proc, out


def test_a_scheduler_killed_mid_sweep_keeps_the_stored_points(tmp_path, dask_cluster):
    # a FutureCancelledError traceback, status 1 and no tables
    proc, out = sweeping_on_the_cluster(tmp_path, dask_cluster)
    os.kill(cluster_process(tmp_path, "scheduler"), signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1, stderr
    stored = len(list((out / "points").glob("*.json")))
    assert stored < 4
    assert (f"the connection to the Dask scheduler was lost; {stored} of 4 points are stored"
            in errors[0])
    assert "their tables in" in errors[0] and "points.csv" in errors[0]
    assert len((out / "points.csv").read_text().splitlines()) == 1 + stored


def test_a_cluster_no_worker_has_joined_yet_is_waited_for(tmp_path, dask_cluster, monkeypatch):
    # it waited at 0% forever, in silence; a batch cluster's workers may still be queued
    import threading

    from crepe_model import sweep as sweep_module

    os.kill(cluster_process(tmp_path, "worker"), signal.SIGKILL)  # its nanny: no worker left
    monkeypatch.setattr(sweep_module, "NO_WORKER_WAIT", 1.0)
    plan = sweep_module.load_sweep(small_sweep(tmp_path))
    joined = []

    def join_late() -> None:
        time.sleep(4.0)
        joined.append(subprocess.Popen(
            [str(Path(sys.executable).parent / "dask"), "worker", dask_cluster, "--nworkers",
             "1", "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True, cwd=tmp_path))

    late = threading.Thread(target=join_late)
    late.start()
    try:
        with pytest.warns(UserWarning, match=r"no worker has joined the Dask cluster in 1 s; "
                                             r"the sweep waits for one"):
            outcome = sweep_module.run_sweep(plan, tmp_path / "out", scheduler=dask_cluster)
    finally:
        late.join()
        for worker in joined:
            os.killpg(worker.pid, signal.SIGKILL)
    assert outcome.computed == 2 and not outcome.failed


class Pending:
    """A Dask future that never finishes."""

    def done(self) -> bool:
        return False


class LosingClient:
    """A Dask client whose cluster has a worker for its first call, then none."""

    def __init__(self) -> None:
        self.calls = 0

    def scheduler_info(self, n_workers: int) -> dict:
        self.calls += 1
        return {"workers": {"w": {}} if self.calls == 1 else {}}


def test_a_cluster_that_loses_its_last_worker_stops_the_sweep(monkeypatch):
    from crepe_model import sweep as sweep_module

    monkeypatch.setattr(sweep_module, "NO_WORKER_WAIT", 1.5)
    started = time.time()
    with pytest.raises(sweep_module.ClusterLostError,
                       match=r"--scheduler tcp://h:1: the Dask cluster has had no worker for "
                             r"1.5 s; start one \(dask worker tcp://h:1\)"):
        list(sweep_module.dask_completed(LosingClient(), "tcp://h:1", [Pending()]))
    assert time.time() - started < 10


def test_a_server_that_is_not_a_dask_scheduler_is_refused(tmp_path, monkeypatch):
    # a Dask client waited forever for its handshake
    import socket

    from crepe_model import sweep as sweep_module
    from crepe_model.errors import CrepeError

    monkeypatch.setattr(sweep_module, "CONNECT_WAIT", 1.0)
    plan = sweep_module.load_sweep(small_sweep(tmp_path))
    with socket.create_server(("127.0.0.1", 0)) as silent:  # connections accepted, no answer
        address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        with pytest.raises(CrepeError, match=f"--scheduler {address}: cannot reach a Dask "
                                             r"scheduler there \(no Dask answer within 1 s\)"):
            sweep_module.run_sweep(plan, tmp_path / "out", scheduler=address)


def test_an_empty_scheduler_address_is_refused(tmp_path):
    # it ran in local processes
    done = crepe("sweep", small_sweep(tmp_path), "-o", tmp_path / "out", "--scheduler", "")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.splitlines()[-1].startswith("error: --scheduler '': an empty address")
    assert not (tmp_path / "out" / "points").exists()


def test_keys_with_stray_spaces_are_the_same_key(tmp_path):
    # "blade.angle " was a key of its own: KeyError 'angle ' in the tables, and no impact
    from crepe_model import sweep as sweep_module
    from crepe_model.errors import CrepeError
    from crepe_model.sweep import load_sweep

    sweep = load_sweep(small_sweep(tmp_path, '"blade.angle " = ["80 deg", "90 deg"]\n'
                                             '" process . creping_ratio" = [0.2, 0.3]'))
    assert list(sweep.vary) == ["blade.angle", "process.creping_ratio"]
    twice = small_sweep(tmp_path, '"blade.angle" = ["80 deg"]\n" blade.angle" = ["90 deg"]')
    done = crepe("sweep", twice, "-o", tmp_path / "out", "--dry-run")
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done.stderr
    assert """[vary] "blade.angle" is given twice (as ' blade.angle' too)""" in done.stderr
    with pytest.raises(CrepeError, match=r'\[vary\] key 5: expected a dotted scene key'):
        sweep_module.make_sweep(tmp_path / "base.toml", {5: [1, 2]})  # a script's vary


def test_a_dry_run_labels_stored_points_with_this_sweeps_keys(tmp_path):
    # both sweeps' one point is the base scene: the dry run showed the other sweep's key
    out = tmp_path / "out"
    angle = small_sweep(tmp_path, '"blade.angle" = ["85 deg"]')
    assert crepe("sweep", angle, "-o", out, "--workers", "1").returncode == 0
    ratio = small_sweep(tmp_path, '"process.creping_ratio" = [0.3]')
    done = crepe("sweep", ratio, "-o", out, "--dry-run")
    assert done.returncode == 0, done.stderr
    stored, = [line for line in done.stdout.splitlines() if line.startswith("stored")]
    assert stored.endswith('{"process.creping_ratio": 0.3}')


@pytest.mark.parametrize("sweep, message", [
    ('base = "missing.toml"\n[vary]\n"blade.angle" = ["80 deg"]',
     "sweep.toml: base = '{dir}/missing.toml': {dir}/missing.toml: scene file not found"),
    ('base = "base.toml"\n[vary]\n"foo" = [1, 2]', 'sweep.toml: [vary] "foo": not a scene key'),
    ('base = "base.toml"\n[vary]\n"web.youngs_modulus" = ["100 MPa", "1 GPa"]\n'
     '[tie."web.youngs_modulus"]\n"adhesive.mode_I_energy" = ["25 N/m", "-1 N/m"]',
     """sweep.toml: [tie."web.youngs_modulus"] "adhesive.mode_I_energy" = '-1 N/m' (with """
     """"web.youngs_modulus" = '1 GPa'): """),
])
def test_a_bad_sweep_names_where_it_is_wrong(tmp_path, sweep, message):
    path = small_sweep(tmp_path)
    path.write_text(sweep)
    done = crepe("sweep", path, "-o", tmp_path / "out", "--dry-run")
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done.stderr
    assert message.format(dir=tmp_path) in done.stderr
    assert "[vary] \"blade.angle\"" not in done.stderr


def test_a_directory_given_as_the_sweep_is_named_so(tmp_path):
    done = crepe("sweep", tmp_path, "-o", tmp_path / "out")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip() == f"error: {tmp_path}: a directory, not a sweep file"


def test_impact_md_marks_a_missing_pair_n_a_and_claims_no_table_number(tmp_path):
    from crepe_model.sweep import MISSING_PAIR, SweepOutcome, write_tables

    sweep = write_sweep(tmp_path, '"process.creping_ratio" = [0.2, 0.3]\n'
                                  '"blade.angle" = ["80 deg", "90 deg"]')
    rows = synthetic_rows(sweep)
    for row in rows:  # an amplitude at one creping ratio only: no creping-ratio pair has it
        if row["process.creping_ratio"] == 0.2:
            row["amplitude"] = 1.0 if row["blade.angle"] == "80 deg" else 2.0
    (tmp_path / "out").mkdir()
    write_tables(sweep, SweepOutcome(rows, 0, 4), tmp_path / "out")
    impact = (tmp_path / "out" / "impact.md").read_text()
    assert MISSING_PAIR == "n/a"
    assert "| process.creping_ratio | 100.0% | n/a |" in impact
    assert "Table 2.1" not in impact and "| - " not in impact


class BrokenPool:
    """A local pool broken by a worker's death (what ProcessPoolExecutor sets)."""

    _broken = "A child process terminated abruptly"


def test_a_point_a_broken_pool_never_settles_is_counted_lost(monkeypatch):
    # CPython 3.11's pool, a worker killed, left a future pending: the sweep waited forever
    from concurrent.futures import Future
    from concurrent.futures.process import BrokenProcessPool

    from crepe_model import sweep as sweep_module

    monkeypatch.setattr(sweep_module, "BROKEN_POOL_GRACE", 0.5)
    settled, never = Future(), Future()
    settled.set_result({"summary": 1})
    started = time.time()
    finished = list(sweep_module.local_completed(BrokenPool(), [settled, never]))
    assert finished[0] is settled and finished[1] is never
    with pytest.raises(BrokenProcessPool):
        never.result()
    assert sweep_module.worker_died(never.exception()) and time.time() - started < 10


def test_impact_md_keeps_every_output_and_counts_the_points_without_a_wavelength(tmp_path):
    """No pair had a wavelength or an amplitude, and impact.md silently left both out. The
    outputs the runs do not give (stretch and modulus without [tensile_test]) stay out."""
    from crepe_model.sweep import SweepOutcome, write_tables

    sweep = write_sweep(tmp_path, '"process.creping_ratio" = [0.2, 0.3]\n'
                                  '"blade.angle" = ["80 deg", "90 deg"]')
    rows = synthetic_rows(sweep)
    for number, row in enumerate(rows):  # a crepe at one point only: no pair has one
        row["creping_force_mean"] = 100.0 * (1 + number)
        row["wavelength"] = 1e-3 if number == 0 else (None if number % 2 else float("nan"))
        row["amplitude"] = 1e-4 if number == 0 else None
    (tmp_path / "out").mkdir()
    write_tables(sweep, SweepOutcome(rows, 0, 4), tmp_path / "out")
    impact = (tmp_path / "out" / "impact.md").read_text()
    assert "| parameter | wavelength | amplitude | creping_force_mean |\n" in impact
    assert "| blade.angle | n/a | n/a | " in impact
    assert ("3 of 4 points had no crepe wavelength (no crepe formed, or folds further apart "
            "than the final profile can tell); points without amplitude 3.") in impact
