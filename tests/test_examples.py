"""Every example scene loads."""

from pathlib import Path

import pytest

from crepe_model.scene import load_scene

SCENES = sorted((Path(__file__).parents[1] / "examples" / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_example_scene_loads(path):
    scene = load_scene(path)
    assert scene.numerics.particles >= 3


SWEEPS = sorted((Path(__file__).parents[1] / "examples" / "sweeps").glob("*.toml"))


@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_example_sweep_loads(path):
    from crepe_model.sweep import load_sweep

    assert len(load_sweep(path).points()) >= 2


def test_work_precision_study_plots_a_sweep(tmp_path):
    import csv
    import subprocess
    import sys

    columns = ["point", "numerics.particles", "wall_time", "creping_force_mean",
               "first_stage_force_max", "wavelength", "amplitude"]
    rows = [["a", 201, 0.5, 700.0, 1030.0, "", ""], ["b", 401, 2.0, 760.0, 1031.0, 7e-4, 1e-4],
            ["c", 801, 9.0, 770.0, 1031.0, 8e-4, 1.1e-4]]
    with (tmp_path / "points.csv").open("w", newline="") as f:
        csv.writer(f).writerows([columns, *rows])
    script = Path(__file__).parents[1] / "examples" / "studies" / "work_precision.py"
    done = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    assert "| 401 | 2.0 | 760 |" in done.stdout
    assert (tmp_path / "work_precision.png").stat().st_size > 0


def test_region_forces_average_each_basis_weight_region():
    import importlib.util

    import numpy as np

    script = Path(__file__).parents[1] / "examples" / "studies" / "region_forces.py"
    spec = importlib.util.spec_from_file_location("region_forces", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    s = np.array([-1.0, 0.5, 1.5, 2.5, 3.5, 9.0])
    force = np.array([9.0, 1.0, 2.0, 3.0, 4.0, 9.0])
    rows = module.region_means(s, force, length=2.0, offset=0.0, web_length=4.0)
    assert rows == [(0, "low", 1.5, 2), (1, "high", 3.5, 2)]


def test_pulling_speeds_study_extrapolates_each_pair():
    import subprocess
    import sys

    root = Path(__file__).parents[1]
    script = root / "examples" / "studies" / "pulling_speeds.py"
    # the Table 3.1 base on a 2 mm web of 51 particles, pulled at 4 and 2 m/s: seconds
    done = subprocess.run(
        [sys.executable, str(script), str(root / "examples" / "scenes" / "table3_1_base.toml"),
         "--speeds", "4,2", "--set", "web.length=2 mm", "--set", "numerics.particles=51",
         "--set", "numerics.duration=150 us", "--set", "numerics.time_step=auto"],
        capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    plain = [line.split() for line in lines[1:3]]
    assert [float(row[0]) for row in plain] == [4.0, 2.0]
    extrapolated = lines[4].replace(",", " ").split()
    assert [float(v) for v in extrapolated[:2]] == [4.0, 2.0]
    # the stretch of the zero-speed curve stays near the plain pulls' (it hardly moves with V)
    assert float(extrapolated[2]) == pytest.approx(float(plain[1][1]), rel=0.05)


def test_table5_1_study_sets_the_model_against_the_grades(tmp_path):
    import csv
    import importlib.util
    import subprocess
    import sys

    script = Path(__file__).parents[1] / "examples" / "studies" / "table5_1_grades.py"
    spec = importlib.util.spec_from_file_location("table5_1_grades", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.ranks([3.0, 1.0, 3.0, 2.0]) == [3.5, 1.0, 3.5, 2.0]
    assert module.spearman([1.0, 2.0, 3.0, 4.0], [10.0, 20.0, 25.0, 40.0]) == pytest.approx(1.0)
    assert module.spearman([1.0, 2.0, 3.0, 4.0], [4.0, 3.0, 2.0, 1.0]) == pytest.approx(-1.0)
    # a modulus is a tension over a thickness, the model's over its h = 34.3 um (the stop
    # tension over the stop stress), the lab's over its caliper; the stretch counts from the
    # zero load the laboratory starts at
    model = module.model_figures({"stretch": 0.26, "zero_load_strain": 0.05,
                                  "initial_modulus": 13.65e6, "wavelength": 864e-6,
                                  "tensile_stop_tension": 97.95,
                                  "tensile_stop_stress": 97.95 / 34.3e-6})
    assert model["tension_stiffness"] == pytest.approx(13.65 * 34.3)  # N/m, not x 50 um
    assert model["thickness"] == pytest.approx(34.3)
    assert model["stretch"] == pytest.approx(100.0 * (1.26 / 1.05 - 1.0))
    lab = module.lab_figures(module.LABORATORY["grade 1"])
    assert lab["tension_stiffness"] == pytest.approx((15.81 * 50.0, 1.33 * 50.0))
    # a "model" that returns the laboratory's means (in SI), with the caliper as its
    # thickness (the stop tension over the stop stress), ranks the grades as they are
    columns = ["point", "web.basis_weight", "stretch", "zero_load_strain", "initial_modulus",
               "wavelength", "tensile_stop_tension", "tensile_stop_stress"]
    rows = [[name, f"{lab['basis_weight']} g/m^2", lab["stretch"][0] / 100.0, 0.0,
             lab["initial_modulus"][0] * 1e6, lab["wavelength"][0] * 1e-6,
             lab["strength"][0], lab["strength"][0] / (lab["caliper"] * 1e-6)]
            for name, lab in module.LABORATORY.items()]
    with (tmp_path / "points.csv").open("w", newline="") as f:
        csv.writer(f).writerows([columns, *rows])
    done = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    assert "| model against laboratory | +1.00 | +1.00 | +1.00 |" in done.stdout
    # grade 1: 15.81 +- 1.33 MPa over its 50 um caliper is 790.5 +- 66.5 N/m
    assert ("| grade 1 | 14.3 | 97.95 +- 7.05 | 18.32 +- 2.02 | 18.32 (+0.0 sd) | "
            "790.5 +- 66.5 | 790.5 (+0.0 sd) | 249 +- 45 | 249 (+0.0 sd) | "
            "15.81 +- 1.33 (over 50) | 15.81 (over 50) |") in done.stdout
    assert (tmp_path / "grades.md").read_text() == done.stdout


STUDIES = [p for p in sorted((Path(__file__).parents[1] / "examples" / "studies").glob("*.py"))
           if p.stem != "inflection_noise"]  # it reads no input
MISSING_INPUT = {"model_roughness": ["{tmp}/rows.json", "{tmp}/t.json"],
                 "pulling_speeds": ["{tmp}/scene.toml"]}  # the others read a results folder


@pytest.mark.parametrize("script", STUDIES, ids=[p.stem for p in STUDIES])
def test_a_study_given_a_missing_input_says_so_in_one_line(tmp_path, script):
    import subprocess
    import sys

    args = MISSING_INPUT.get(script.stem, ["{tmp}/no_results"])
    done = subprocess.run([sys.executable, str(script), *(a.format(tmp=tmp_path) for a in args)],
                          capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and done.stderr.startswith("error: ")
    assert str(tmp_path) in done.stderr
