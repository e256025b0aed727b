"""Parametric sweeps: local processes, a real Dask scheduler and worker, resuming."""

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
    rerun = next(line for line in first.stderr.splitlines() if "to look at it alone" in line)
    command = shlex.split(rerun.split(": ", 1)[1])
    assert command[:2] == ["crepe", "run"]
    done = crepe(*command[1:])
    assert done.returncode == 2 and "[numerics] time_step" in done.stderr
    assert len((out / "points.csv").read_text().splitlines()) == 3
    again = crepe("sweep", str(sweep), "-o", str(out), "--workers", "2")
    assert last_line(again) == "points: total 4, computed 0, cached 2, failed 2"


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

    (tmp_path / "base.toml").write_text(small_scene_toml("creping_ratio = 0.3"))
    sweep = tmp_path / "sweep.toml"  # one short point, then three of about 4 s each
    sweep.write_text('base = "base.toml"\n[vary]\n'
                     '"numerics.duration" = ["8 us", "3 ms"]\n'
                     '"adhesive.mode_II_energy" = [50, 100]\n')
    out = tmp_path / "out"
    proc = start_crepe("sweep", sweep, "-o", out, "--scheduler", dask_cluster)
    deadline = time.time() + 300
    while time.time() < deadline and not list((out / "points").glob("*.json")):
        time.sleep(0.05)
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
