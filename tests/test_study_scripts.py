"""The example study scripts refuse bad arguments and inputs before they compute anything
(status 2, the error on one line naming the argument and the value, no traceback), and their
--help shows the whole docstring and a help text for every argument."""

import ast
import csv
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import crepe, small_scene_toml

from crepe_model.sweep import load_sweep

ROOT = Path(__file__).parents[1]
STUDIES = sorted((ROOT / "examples" / "studies").glob("*.py"))
SCENES = ROOT / "examples" / "scenes"
SMALL_SHEET = [SCENES / "table3_1_base.toml", "--set", "web.length=2 mm",
               "--set", "numerics.particles=51", "--set", "numerics.duration=150 us",
               "--set", "numerics.time_step=auto"]
"""pulling_speeds.py's scene, creped and pulled in seconds if it is not refused."""
ROWS = ROOT / "docs" / "window_study.json"
TABLE = ROOT / "examples" / "tables" / "paper_machine_window.json"
SWEEP_OUTPUTS = {"wall_time": 1.0, "creping_force_mean": 700.0, "first_stage_force_max": 1e3,
                 "wavelength": 7e-4, "amplitude": 1e-4, "stretch": 0.2,
                 "initial_modulus": 1e7}
"""A sweep point's outputs, as points.csv has them (SI)."""


def study(name: str, *args) -> subprocess.CompletedProcess:
    """Run examples/studies/NAME.py to its end."""
    return subprocess.run([sys.executable, str(ROOT / "examples" / "studies" / f"{name}.py"),
                           *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)


def error_line(done: subprocess.CompletedProcess) -> str:
    """The error of a refused study: status 2, nothing computed, no traceback, and one line
    ``error: ...`` (an argument's too, as ``crepe`` prints it)."""
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    return lines[0]


def load_study(name: str):
    """examples/studies/NAME.py as a module."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / "studies"
                                                  / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_points(folder: Path, key: str, values: list, **outputs) -> Path:
    """A sweep's points.csv in ``folder``: one point per value of ``key``, with the
    SWEEP_OUTPUTS (``outputs`` replace them; None drops a column)."""
    columns = {**SWEEP_OUTPUTS, **outputs}
    columns = {name: value for name, value in columns.items() if value is not None}
    with (folder / "points.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["point", key, *columns])
        for k, value in enumerate(values):
            writer.writerow([f"p{k}", value, *columns.values()])
    return folder


@pytest.mark.parametrize("speeds", ["abc", ",,", "0", "-1,2", "2,0.7"])
def test_pulling_speeds_refuses_speeds_it_cannot_extrapolate(speeds):
    line = error_line(study("pulling_speeds", *SMALL_SHEET, f"--speeds={speeds}"))
    assert "--speeds" in line and repr(speeds) in line


def test_pulling_speeds_are_pulled_fastest_first_in_any_order():
    assert load_study("pulling_speeds").halving_speeds("0.5, 2,1") == [2.0, 1.0, 0.5]


@pytest.mark.parametrize("strain", ["-1", "nan"])
def test_pulling_speeds_refuses_a_strain_out_of_range(strain):
    line = error_line(study("pulling_speeds", *SMALL_SHEET, "--strain", strain))
    assert "--strain" in line and repr(strain) in line


@pytest.mark.parametrize("scene, tables", [("fig2_10_periodic_folding", "[web.plasticity]"),
                                           ("fig3_10_three_layers", "[layers]")])
def test_pulling_speeds_refuses_a_scene_it_cannot_pull_before_creping(scene, tables):
    path = SCENES / f"{scene}.toml"
    line = error_line(study("pulling_speeds", path, "--set", "numerics.duration=20 us"))
    assert str(path) in line and tables in line


@pytest.mark.parametrize("option", [["--workers", "0"], ["--seed", "-1"], ["--shift", "0"],
                                    ["--shift", "1.5"]])
def test_model_roughness_refuses_an_option_out_of_range(tmp_path, option):
    line = error_line(study("model_roughness", ROWS, tmp_path / "no_table.json", *option))
    assert option[0] in line and option[1] in line


@pytest.mark.parametrize("table", ["missing", "rows"])
def test_model_roughness_refuses_a_table_that_is_not_one(tmp_path, table):
    path = tmp_path / "no_table.json" if table == "missing" else ROWS
    line = error_line(study("model_roughness", ROWS, path))
    assert "table" in line and str(path) in line


@pytest.mark.parametrize("text, words", [
    ("not JSON", "not the JSON"), ("{}", "no model runs"),
    ('[{"inputs": {}, "response": {}}]', "row 0 is not a model run")])
def test_model_roughness_refuses_rows_that_are_not_a_report(tmp_path, text, words):
    rows = tmp_path / "rows.json"
    rows.write_text(text)
    line = error_line(study("model_roughness", rows, TABLE))
    assert line.startswith(f"error: rows {rows}: ") and words in line


@pytest.mark.parametrize("name", ["work_precision", "table5_1_grades"])
def test_a_folder_without_points_csv_is_not_a_finished_sweep(tmp_path, name):
    line = error_line(study(name, tmp_path))
    assert f"{tmp_path}: not a finished sweep" in line and "crepe sweep SWEEP.toml" in line


def test_work_precision_refuses_a_key_the_sweep_does_not_vary(tmp_path):
    write_points(tmp_path, "numerics.particles", [101, 201])
    line = error_line(study("work_precision", tmp_path, "--key", "foo"))
    assert "--key foo" in line and "numerics.particles" in line


def test_work_precision_sorts_a_key_given_with_units(tmp_path):
    write_points(tmp_path, "numerics.duration", ["50 us", "100 us", "20 us"])
    done = study("work_precision", tmp_path, "--key", "numerics.duration")
    assert done.returncode == 0, done.stderr
    rows = [line.split(" | ")[0] for line in done.stdout.splitlines()[2:5]]
    assert rows == ["| 20 us", "| 50 us", "| 100 us"]


@pytest.mark.parametrize("key, option, order", [
    ("numerics.time_step", [], ["1 ns", "0.5 ns", "0.25 ns"]),  # the smallest step is finest
    ("numerics.particles", [], ["101", "201", "401"]),
    ("numerics.particles", ["--finest", "smallest"], ["401", "201", "101"]),
])
def test_work_precision_takes_the_finest_run_as_its_reference(tmp_path, key, option, order):
    values = ["0.5 ns", "0.25 ns", "1 ns"] if "time_step" in key else [201, 401, 101]
    write_points(tmp_path, key, values)
    done = study("work_precision", tmp_path, "--key", key, *option)
    assert done.returncode == 0, done.stderr
    rows = [line.split(" | ")[0] for line in done.stdout.splitlines()[2:5]]
    assert rows == [f"| {value}" for value in order]  # finest last


@pytest.mark.parametrize("values, outputs, words", [
    ([], {}, "no points"), ([101, 201], {"amplitude": None}, "no column amplitude"),
    ([101, 201], {"wall_time": "fast"}, "wall_time = 'fast'")])
def test_work_precision_refuses_points_it_cannot_read(tmp_path, values, outputs, words):
    write_points(tmp_path, "numerics.particles", values, **outputs)
    line = error_line(study("work_precision", tmp_path))
    assert str(tmp_path / "points.csv") in line and words in line


GRADE_1_STOP = {"zero_load_strain": 0.0, "tensile_stop_tension": 97.95,
                "tensile_stop_stress": 97.95 / 34.3e-6}
"""The tensile outputs table5_1_grades.py reads besides SWEEP_OUTPUTS: grade 1 (14.3 g/m^2,
h = 34.3 um) stopped at its Table 5.1 strength."""


@pytest.mark.parametrize("key, values, outputs, words", [
    ("blade.angle", ["80 deg", "85 deg"], {}, ["web.basis_weight", "varies blade.angle"]),
    ("web.basis_weight", ["14.3 g/m^2"], {}, ["no point for", "grade 2"]),
    ("web.basis_weight", ["14.3 g/m^2"], {"stretch": None}, ["no column stretch"]),
    ("web.basis_weight", ["14.3 g/m^2"], {"tensile_stop_tension": None},
     ["no column tensile_stop_tension"])])
def test_table5_1_refuses_a_sweep_of_other_points(tmp_path, key, values, outputs, words):
    write_points(tmp_path, key, values, **(GRADE_1_STOP | outputs))
    line = error_line(study("table5_1_grades", tmp_path))
    assert str(tmp_path / "points.csv") in line
    for word in words:
        assert word in line


def test_table5_1_stops_each_grade_at_its_breaking_load():
    """The laboratory's stretch is at break, the model's at its stop load: the sweep stopped
    every grade at the base's 0.3 sigma_y h (309-361 N/m), 3-4x the grades' strengths
    (85-112 N/m). Each grade's stop_stress_ratio is now its strength / (sigma_y h)."""
    module = load_study("table5_1_grades")
    ratios = module.grade_stop_ratios()
    # Table 5.1 strengths over sigma_y = 30 MPa x h = BW + 20 um
    assert ratios["grade 1"] == pytest.approx(97.95 / (30e6 * 34.3e-6))
    assert ratios["grade 2"] == pytest.approx(107.14 / (30e6 * 40.1e-6))
    assert ratios["grade 3"] == pytest.approx(111.76 / (30e6 * 36.9e-6))
    assert ratios["grade 4"] == pytest.approx(85.4 / (30e6 * 37.9e-6))
    sweep = load_sweep(module.SWEEP_FILE)
    by_weight = {f"{lab['basis_weight']} g/m^2": grade for grade, lab in module.LABORATORY.items()}
    points = sweep.points()
    assert sorted(by_weight[p["web.basis_weight"]] for p in points) == sorted(module.LABORATORY)
    for point in points:
        stop = sweep.scene(point).tensile_test.stop_stress_ratio
        grade = by_weight[point["web.basis_weight"]]
        assert stop == pytest.approx(ratios[grade], rel=module.STOP_TOLERANCE)


def test_table5_1_refuses_points_stopped_above_the_breaking_load(tmp_path):
    """The old sweep's points, stopped at 0.3 sigma_y h = 308.7 N/m for grade 1, were compared
    with the laboratory's stretch at break (97.95 N/m)."""
    module = load_study("table5_1_grades")
    weights = [f"{lab['basis_weight']} g/m^2" for lab in module.LABORATORY.values()]
    write_points(tmp_path, "web.basis_weight", weights,
                 **(GRADE_1_STOP | {"tensile_stop_tension": 308.7}))
    line = error_line(study("table5_1_grades", tmp_path))
    assert ("grade 1 (14.3 g/m^2) was pulled to 308.7 N/m, not to its breaking load 97.95 N/m"
            in line)
    assert f"stop_stress_ratio = {97.95 / (30e6 * 34.3e-6):.6g} for grade 1" in line


def test_region_forces_refuses_a_run_without_basis_weight_variation(tmp_path):
    scene = tmp_path / "small.toml"
    scene.write_text(small_scene_toml())
    assert crepe("run", scene, "-o", tmp_path / "run").returncode == 0
    line = error_line(study("region_forces", tmp_path / "run"))
    assert str(tmp_path / "run") in line and "[basis_weight_variation]" in line


@pytest.mark.parametrize("draws", ["0", "-3"])
def test_inflection_noise_needs_a_draw(draws):
    line = error_line(study("inflection_noise", "--draws", draws))
    assert "--draws" in line and draws in line


@pytest.mark.parametrize("script", STUDIES, ids=[p.stem for p in STUDIES])
def test_help_shows_the_whole_docstring_and_explains_every_argument(script):
    done = study(script.stem, "--help")
    assert done.returncode == 0, done.stderr
    docstring = ast.get_docstring(ast.parse(script.read_text()))
    assert " ".join(docstring.split()) in " ".join(done.stdout.split())
    parser = load_study(script.stem).parser()
    assert [a.dest for a in parser._actions if not a.help] == []


@pytest.mark.parametrize("args, words", [
    (["--nodes", "243"], ["--nodes 243", "243 nodes (0 to 242)"]),
    (["--nodes", "-1"], ["--nodes", "-1"]),
    (["--table", "missing.json"], ["missing.json", "cannot read a response table"])])
def test_table_nodes_refuses_nodes_or_a_table_it_cannot_check(tmp_path, args, words):
    line = error_line(study("table_nodes", *args, "--work-dir", tmp_path))
    for word in words:
        assert word in line
