"""Relaxation and the virtual tensile test of the creped sheet (Secs. 3.4-3.5)."""

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from crepe_model.analysis import analyse
from crepe_model.results import load_run, save_run, summary
from crepe_model.scene import load_scene
from crepe_model.simulate import run_scene
from crepe_model.system import build_creping_system
from crepe_model.tensile import creped_range, cut_sheet, stop_curve, zero_speed_curve

SCENE = Path(__file__).parents[1] / "examples" / "scenes" / "fig3_7_creping_ratio.toml"


@pytest.fixture(scope="module")
def tested():
    return run_scene(load_scene(SCENE, {"tensile_test.pulling_speed": "2 m/s"}))


def test_tensile_curve_reaches_the_stop_stress(tested):
    test = tested.tensile
    stop = 0.3 * tested.scene.web.plasticity.yield_stress
    assert test.stress[-1] >= stop > test.stress[-2]
    assert np.all(np.diff(test.strain) > 0.0)  # displacement control
    assert 0.0 < test.stretch <= test.strain[-1]
    # the creped sheet is far softer than its base sheet (thesis: ~20 MPa from E1 = 1 GPa;
    # measured 14.7 MPa)
    assert 0.0 < test.initial_modulus < 0.1 * tested.scene.web.youngs_modulus
    assert test.residual_kinetic_fraction < 1e-3  # relaxed to rest before the pull
    # it stiffens as the folds open: the last slope exceeds the initial modulus
    last_slope = (test.stress[-1] - test.stress[-3]) / (test.strain[-1] - test.strain[-3])
    assert last_slope > test.initial_modulus


class SyntheticPull:
    """A pull whose stress is s0(strain) + c V g(strain): rate-dependent, linear in V."""

    def __init__(self, speed, stop_stress=1.0):
        self.speed, self.stop_stress, self.fit_rise = speed, stop_stress, 0.1 * stop_stress
        self.strains, self.stresses = [0.0], [self.stress(0.0)]

    def stress(self, strain):
        return 4.0 * strain**2 + 0.3 * self.speed * np.sqrt(strain) * (1.0 - strain)

    def carry_on(self, samples):
        while len(self.strains) < samples:
            self.strains.append(len(self.strains) * 0.01)
            self.stresses.append(self.stress(self.strains[-1]))


def test_the_zero_speed_extrapolation_removes_a_linear_rate_effect():
    fast, slow = SyntheticPull(2.0), SyntheticPull(1.0)
    curve = zero_speed_curve(fast, slow)
    np.testing.assert_allclose(curve.stress, 4.0 * curve.strain**2, atol=1e-12)
    assert curve.stretch == pytest.approx(0.5, rel=1e-9)  # where 4 e^2 reaches the stop, 1
    start = np.arange(16) * 0.01  # the samples until the stress has risen by 0.1 x the stop
    assert curve.initial_modulus == pytest.approx(np.polyfit(start, 4.0 * start**2, 1)[0])
    # both pulls were carried on past their own stops, the slower one's at e = 0.472
    own = stop_curve(np.array(slow.strains), np.array(slow.stresses), 1.0, 0.1)
    assert own.stretch == pytest.approx(0.472, abs=1e-3)
    assert len(fast.strains) == len(slow.strains) == curve.strain.size


def test_the_automatic_curve_is_quasi_static():
    # issue 3: halving the pulling speed changes the stretch and the initial modulus by less
    # than 2%. The default speed is automatic: pulls at 2 m/s and at 1 m/s are extrapolated to
    # zero speed, and the speed is halved until the extrapolation from one pair changes both
    # by less than 2% against the pair before. Checked against a plain pull at a quarter of
    # the slowest speed it used (measured: 2, 1 and 0.5 m/s pulled, 0.78% change, modulus
    # 14.49 MPa; plain pulls give 14.58 MPa at 0.5 m/s and 14.53 at 0.25 m/s).
    automatic = run_scene(load_scene(SCENE)).tensile
    assert automatic.rate_extrapolated
    assert automatic.quasi_static_change < 0.02
    assert automatic.pulling_speed <= 0.5
    slower = run_scene(load_scene(
        SCENE, {"tensile_test.pulling_speed": automatic.pulling_speed / 4})).tensile
    assert not slower.rate_extrapolated
    assert slower.stretch == pytest.approx(automatic.stretch, rel=0.02)
    assert slower.initial_modulus == pytest.approx(automatic.initial_modulus, rel=0.02)


def test_the_pulls_in_parallel_threads_give_the_same_curve_as_one_after_another(monkeypatch):
    from crepe_model import tensile
    from crepe_model.simulate import run_creping

    base = Path(__file__).parents[1] / "examples" / "scenes" / "table3_1_base.toml"
    scene = load_scene(base, {"web.length": "2 mm", "numerics.particles": 51,
                              "numerics.duration": "150 us", "numerics.time_step": "auto"})
    system, _ = run_creping(scene)
    ready = tensile.relaxed_sheet(system, scene)
    curves = {}
    for threads in ("1", "2"):
        monkeypatch.setenv(tensile.PULL_THREADS, threads)
        assert tensile.pull_threads() == int(threads)
        curves[threads], last, change, _ = tensile.quasi_static_pull(
            ready.sheet, scene, ready.stop_stress, ready.dt, ready.limit)
        assert last.speed <= 0.5 and change < scene.tensile_test.quasi_static_tolerance
    assert np.array_equal(curves["1"].strain, curves["2"].strain)
    assert np.array_equal(curves["1"].stress, curves["2"].stress)
    assert curves["1"].initial_modulus == curves["2"].initial_modulus


def test_a_given_pulling_speed_is_used_unchecked(tested):
    assert tested.tensile.pulling_speed == 2.0
    assert not tested.tensile.rate_extrapolated
    assert np.isnan(tested.tensile.quasi_static_change)


def test_an_automatic_speed_that_never_settles_stops_and_says_so(monkeypatch):
    from crepe_model import tensile
    from crepe_model.errors import SimulationError

    monkeypatch.setattr(tensile, "AUTO_SLOWEST_SPEED", 0.5)  # pulls at 2, 1 and 0.5 m/s only
    scene = load_scene(SCENE, {"tensile_test.quasi_static_tolerance": 1e-9})
    lines = []
    with pytest.raises(SimulationError, match=re.escape(
            "not quasi-static down to 0.5 m/s: extrapolated to zero speed from 1 and 0.5 m/s"
    )) as info:
        run_scene(scene, report=lines.append)
    assert "against 2 and 1 m/s" in str(info.value)
    assert "quasi_static_tolerance = 1e-09" in str(info.value)
    # the run says what each halving showed, as it goes
    assert len(lines) == 3
    assert lines[0].startswith("tensile test: pulling the relaxed sheet at 2, 1, 0.5 m/s (")
    assert lines[1].startswith("tensile test: extrapolated to zero speed from 2 and 1 m/s: "
                               "stretch ")
    assert lines[2].startswith("tensile test: extrapolated to zero speed from 1 and 0.5 m/s: "
                               "stretch ")
    assert info.value.partial is not None  # the creping run is kept


def test_summary_and_results_carry_the_test(tested, tmp_path):
    digest = summary(tested, analyse(tested))
    for key in ("stretch", "initial_modulus", "amplitude_to_wavelength"):
        assert digest[key] is not None and digest[key] > 0.0
    assert digest["pulling_speed"] == 2.0 and digest["quasi_static_change"] is None
    assert digest["rate_extrapolated"] is False
    save_run(tested, analyse(tested), tmp_path)
    data = load_run(tmp_path)
    np.testing.assert_allclose(data.tensile["stress"], tested.tensile.stress)
    assert data.tensile["stretch"] == pytest.approx(tested.tensile.stretch)


def test_the_tensile_plot_shows_the_curve(tested, tmp_path, monkeypatch):
    from crepe_model import plots

    saved = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, dpi=plots.DPI: saved.append(fig))
    save_run(tested, None, tmp_path)
    plots.plot_tensile(load_run(tmp_path), tmp_path)
    top = saved[0].axes[0]
    peak = tested.tensile.stress.max() / 1e6  # MPa, as the axis is labelled
    low, high = top.get_ylim()
    assert low == 0.0 and peak < high < 1.2 * peak  # the curve fills the axes


def test_results_keep_the_plastic_state(tested, tmp_path):
    # issue 3: the stress state per link and per sublayer is saved with the results
    save_run(tested, None, tmp_path)
    state = load_run(tmp_path).final_plastic
    n = tested.particles
    sublayers = tested.scene.web.plasticity.sublayers
    assert state["link_stress"].shape == (n - 1,)
    assert state["sublayer_stress"].shape == state["sublayer_back"].shape == (n - 2, sublayers)
    for name, value in tested.final_plastic.items():
        np.testing.assert_array_equal(state[name], value)
    # the creped web yielded: plastic strain where the back stress moved, none where it did not
    yielded = np.abs(state["link_back"]) > 0.0
    assert yielded.any() and not yielded.all()
    assert np.abs(state["link_plastic_strain"][yielded]).max() > 1e-3
    np.testing.assert_allclose(state["link_plastic_strain"][~yielded], 0.0, atol=1e-12)
    # kinematic hardening: |sigma - alpha| never exceeds sigma_y
    yield_stress = tested.scene.web.plasticity.yield_stress
    assert np.abs(state["sublayer_stress"] - state["sublayer_back"]).max() <= yield_stress * (
        1.0 + 1e-9)


def test_the_cut_sheet_keeps_its_plastic_history():
    scene = load_scene(SCENE, {"numerics.duration": "30 us"})
    system = build_creping_system(scene)
    from crepe_model.simulate import run_system
    from crepe_model.timestep import choose_time_step

    dt, limit = choose_time_step(system, 1e-9)
    run_system(system, scene, 30e-6, dt, limit, 1e-7, 1e-5)
    start, stop = creped_range(system)
    sheet = cut_sheet(system, start, stop, 0.3)
    assert np.abs(system.plastic.link_back[start:stop - 1]).max() > 0.0  # it did yield
    np.testing.assert_array_equal(sheet.plastic.link_back, system.plastic.link_back[start:stop - 1])
    np.testing.assert_array_equal(sheet.plastic.sublayer_stress,
                                  system.plastic.sublayer_stress[:, start:stop - 2])
    np.testing.assert_array_equal(sheet.particles.pos, system.particles.pos[start:stop])


# --------------------------------------------------------------------- against a lab curve


def write_curve(path: Path, header: str, rows) -> Path:
    text = "\n".join(",".join(repr(float(x)) for x in row) for row in rows)
    path.write_text(header + "\n" + text + "\n")
    return path


def test_compare_finds_its_own_curve_identical(tested, tmp_path):
    import json
    import subprocess
    import sys

    save_run(tested, analyse(tested), tmp_path / "run")
    test = tested.tensile
    rows = [(100 * e, s / 1e6, 1) for e, s in zip(test.strain, test.stress, strict=True)]
    lab = write_curve(tmp_path / "lab.csv", "strain [%],stress [MPa],specimen", rows)
    done = subprocess.run([sys.executable, "-m", "crepe_model.cli", "compare",
                           str(tmp_path / "run"), str(lab), "--json", str(tmp_path / "c.json"),
                           "--plot", str(tmp_path / "c.png")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    figures = json.loads((tmp_path / "c.json").read_text())["figures"]
    assert set(figures) == {"initial_modulus", "stretch", "end_strain", "peak_load",
                            "inflection_strain"}
    inflection = figures.pop("inflection_strain")
    for name in ("initial_modulus", "stretch"):
        assert abs(figures[name]["relative_difference"]) < 1e-9, name
    for name in ("end_strain", "peak_load"):  # the stop load against a break: not compared
        assert figures[name]["relative_difference"] is None
        assert "stops at its stop load" in figures[name]["reason"]
    assert "n/a*: not compared: the simulation stops at its stop load" in done.stdout
    # the run's own inflection (found after the grip's start-up) is the lab's, or neither has
    assert inflection["simulation"] == inflection["laboratory"]
    assert figures["stretch"]["simulation"] == pytest.approx(test.stretch)
    assert figures["initial_modulus"]["simulation"] == pytest.approx(test.initial_modulus)
    assert (tmp_path / "c.png").stat().st_size > 0


def test_compare_to_lab_from_python_is_crepe_compare(tested, tmp_path):
    import crepe_model
    from crepe_model.api import analysed
    from crepe_model.errors import CrepeError

    outcome = analysed(tested)
    test = tested.tensile
    rows = [(100 * e, s / 1e6, 1) for e, s in zip(test.strain, test.stress, strict=True)]
    lab = write_curve(tmp_path / "lab.csv", "strain [%],stress [MPa],specimen", rows)
    with pytest.raises(CrepeError, match="reads a saved run: .*outcome.save"):
        crepe_model.compare_to_lab(outcome, lab)
    outcome.save(tmp_path / "run")
    result = crepe_model.compare_to_lab(outcome, [lab])
    assert result["load"] == "stress" and result["specimens"] == [str(lab)]
    assert result["figures"]["stretch"]["simulation"] == pytest.approx(test.stretch)
    for name in ("initial_modulus", "stretch"):
        assert abs(result["figures"][name]["relative_difference"]) < 1e-9, name
    from crepe_model.compare import as_json

    by_path = crepe_model.compare_to_lab(tmp_path / "run" / "run.h5", lab)
    assert as_json(by_path)["figures"] == as_json(result)["figures"]  # NaN as None


def test_compare_reads_a_tension_per_width_and_stops_at_the_break(tested, tmp_path):
    from crepe_model.compare import compare

    save_run(tested, None, tmp_path)
    data = load_run(tmp_path)
    h = tested.scene.web.thickness
    test = tested.tensile
    # the lab pulls twice as hard at every strain, in N/m, and breaks after its last sample
    rows = [(e, 2.0 * s * h) for e, s in zip(test.strain, test.stress, strict=True)]
    rows += [(test.strain[-1] + 0.01, 0.1 * rows[-1][1]), (test.strain[-1] + 0.02, 0.0)]
    lab = write_curve(tmp_path / "lab.csv", "Strain (-),Tension (N/m)", rows)
    result = compare(data.tensile, data.scene, lab)
    assert result["load"] == "tension"
    figures = result["figures"]
    stop = 0.3 * tested.scene.web.plasticity.yield_stress * h
    assert result["stop_load"] == pytest.approx(stop)
    assert figures["peak_load"]["laboratory"] == pytest.approx(2.0 * test.stress[-1] * h)
    assert figures["end_strain"]["laboratory"] == pytest.approx(test.strain[-1])
    # twice the load: the stop load is reached where the simulation carries half of it
    first = np.nonzero(2.0 * test.stress * h >= stop)[0][0]
    expected = np.interp(stop / 2, test.stress[first - 1 : first + 1] * h,
                         test.strain[first - 1 : first + 1])
    assert figures["stretch"]["laboratory"] == pytest.approx(expected)
    assert figures["stretch"]["simulation"] == pytest.approx(test.stretch)
    # the simulation's peak is its stop load, the lab's its break: no relative difference
    assert np.isnan(figures["peak_load"]["relative_difference"])
    assert figures["peak_load"]["reason"] == figures["end_strain"]["reason"] is not None
    assert figures["stretch"]["reason"] is None


def test_compare_takes_the_mean_over_specimens(tested, tmp_path):
    import json
    import subprocess
    import sys

    save_run(tested, analyse(tested), tmp_path / "run")
    test = tested.tensile
    # three specimens pulling 0.9, 1.0 and 1.1 times as hard as the simulation, the second
    # breaking later: the mean peak is the simulation's, their spread 0.1 of it
    labs = []
    for k, factor in enumerate((0.9, 1.0, 1.1)):
        rows = [(100 * e, factor * s / 1e6) for e, s in zip(test.strain, test.stress,
                                                              strict=True)]
        if k == 1:
            rows.append((100 * test.strain[-1] + 3.0, 1.2 * rows[-1][1]))
        labs.append(write_curve(tmp_path / f"specimen{k}.csv", "strain [%],stress [MPa]", rows))
    done = subprocess.run([sys.executable, "-m", "crepe_model.cli", "compare",
                           str(tmp_path / "run"), *map(str, labs), "--json",
                           str(tmp_path / "c.json"), "--plot", str(tmp_path / "c.png")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "laboratory: the mean of 3 specimens" in done.stdout
    result = json.loads((tmp_path / "c.json").read_text())
    assert result["specimens"] == [str(lab) for lab in labs]
    end = result["figures"]["end_strain"]
    assert end["specimens"] == 3 and len(end["laboratory_values"]) == 3
    assert end["laboratory"] == pytest.approx(test.strain[-1] + 0.01)
    assert end["laboratory_std"] == pytest.approx(0.03 / np.sqrt(3.0))
    peak = result["figures"]["peak_load"]
    peaks = np.array([0.9, 1.2, 1.1]) * test.stress[-1]
    assert peak["laboratory"] == pytest.approx(peaks.mean())
    assert peak["laboratory_std"] == pytest.approx(peaks.std(ddof=1))
    assert peak["relative_difference"] is None and "its break" in peak["reason"]
    assert (tmp_path / "c.png").stat().st_size > 0


def test_compare_refuses_specimens_in_two_kinds_of_load(tmp_path):
    from crepe_model.compare import read_specimens
    from crepe_model.errors import CrepeError

    rows = [(k, k) for k in range(10)]
    stress = write_curve(tmp_path / "a.csv", "strain [%],stress [MPa]", rows)
    tension = write_curve(tmp_path / "b.csv", "strain [%],tension [N/m]", rows)
    with pytest.raises(CrepeError, match=re.escape(
            "b.csv: its load is a tension per width, that of")):
        read_specimens([stress, tension])


def test_compare_averages_a_noisy_lab_curve():
    from crepe_model.compare import Curve, binned, figures

    # a linear 20 MPa sheet sampled 3000 times with noise of 0.5% of its peak stress
    strain = np.linspace(0.0, 0.5, 3000)
    stress = 20e6 * strain
    noisy = stress + 0.005 * stress.max() * np.random.default_rng(3).standard_normal(strain.size)
    averaged = binned(Curve(strain, noisy, "stress"))
    assert averaged.strain.size == 100
    found = figures(averaged, stop=9e6, rise=0.9e6)
    assert found.initial_modulus == pytest.approx(20e6, rel=0.03)
    assert found.stretch == pytest.approx(9e6 / 20e6, rel=0.01)


def inflection_study():
    """examples/studies/inflection_noise.py: the synthetic curves of the docs' table."""
    import importlib.util

    script = Path(__file__).parents[1] / "examples" / "studies" / "inflection_noise.py"
    spec = importlib.util.spec_from_file_location("inflection_noise", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("seed", range(4))
def test_the_inflection_is_found_through_noise_and_noise_makes_none(seed):
    from crepe_model.tensile import inflection_strain

    study = inflection_study()
    straight, convex, softening, _ = study.MODULI.values()
    # Fig. 5.4: "a mild inflection point where the strain is around 7%, and the slope keeps
    # increasing": here at 6.67%, with noise of 1% of the peak load (40 draws: 5.3-8.1%)
    found = study.noisy_lab_curve(softening, 0.01, seed)
    assert inflection_strain(found.strain, found.load) == pytest.approx(0.0667, abs=0.02)
    # no inflection in a straight or a convex curve, noisy as it is (the rule before session 7,
    # the first maximum of the 5-sample smoothed slope, found one at 0.7-1.5% strain in
    # straight curves with this noise)
    for modulus in (straight, convex):
        for noise in (0.0, 0.005, 0.02):
            flat = study.noisy_lab_curve(modulus, noise, seed)
            assert np.isnan(inflection_strain(flat.strain, flat.load))


def test_the_inflection_is_the_first_minimum_of_the_modulus_of_a_clean_curve():
    from crepe_model.tensile import inflection_strain

    study = inflection_study()
    bump = list(study.MODULI.values())[3]  # highest at 7.14%, lowest at 9.55%
    clean = study.noisy_lab_curve(bump, 0.0, 0)
    # the minimum after the bump, not its maximum; 0.0955 less the window's smoothing
    assert inflection_strain(clean.strain, clean.load) == pytest.approx(0.0955, abs=0.003)
    # samples before ``start`` are passed over: a pull's start-up
    start = int(np.searchsorted(clean.strain, 0.1))
    assert np.isnan(inflection_strain(clean.strain, clean.load, start))


@pytest.mark.parametrize("header, rows, message", [
    ("strain,stress [MPa]", [(0.1 * k, k) for k in range(10)], "name its unit in brackets"),
    ("strain [mm],stress [MPa]", [(0.1 * k, k) for k in range(10)], "dimensionless"),
    ("strain [%],stress [mm]", [(0.1 * k, k) for k in range(10)],
     "neither a stress (e.g. MPa) nor a tension per width"),
    ("strain [%],stress [MPa]", [(0.1 * k, k) for k in range(9)] + [("x", 1)], "row 11"),
    ("strain [%],stress [MPa]", [(0.1 * k, k) for k in range(5)], "at least 9"),
    # all in compression: least squares on it failed with a LinAlgError traceback
    ("strain [%],stress [MPa]", [(0.1 * k, -1.0 - k) for k in range(10)],
     "the load (stress [MPa]) never rises above zero"),
])
def test_compare_refuses_a_bad_lab_file(tmp_path, header, rows, message):
    from crepe_model.compare import read_lab_curve
    from crepe_model.errors import CrepeError

    lab = tmp_path / "lab.csv"
    lab.write_text(header + "\n" + "\n".join(",".join(map(str, row)) for row in rows) + "\n")
    with pytest.raises(CrepeError, match=re.escape(message)):
        read_lab_curve(lab)


def test_compare_takes_the_columns_by_their_names(tmp_path):
    """A tester's export with time and force first was read as strain = time: the first two
    columns were taken whatever their names."""
    from crepe_model.compare import read_lab_curve

    lab = tmp_path / "lab.csv"
    lab.write_text("time [s],strain [%],force [N],stress [MPa],comment\n" + "".join(
        f"{k},{0.5 * k},{2 * k},{0.1 * k * k},ok\n" for k in range(12)))
    curve = read_lab_curve(lab)
    np.testing.assert_allclose(curve.strain, [0.005 * k for k in range(12)])
    np.testing.assert_allclose(curve.load, [1e5 * k * k for k in range(12)])


@pytest.mark.parametrize("header", [
    "Time [s],Extension [mm],Tensile strain [%],Tension [N/m]",  # "extension" held "tension"
    "Elongation [mm],Strain [%],Tension [N/m]",  # the elongation was taken as the strain
    "time [s],tensile_strain [%],tensile_tension [N/m]",  # words joined by _ or in camel case
    "Time [s],TensileStrain [%],StandardTension [N/m]",
])
def test_compare_takes_whole_words_and_a_strain_before_an_elongation(tmp_path, header):
    from crepe_model.compare import TENSION, read_lab_curve

    columns = header.count(",") + 1
    lab = tmp_path / "lab.csv"
    lab.write_text(header + "\n" + "".join(
        ",".join([*(str(0.1 * k) for _ in range(columns - 2)), str(0.5 * k), str(k * k)]) + "\n"
        for k in range(12)))
    curve = read_lab_curve(lab)
    assert curve.dimension == TENSION
    np.testing.assert_allclose(curve.strain, [0.005 * k for k in range(12)])
    np.testing.assert_allclose(curve.load, [k * k for k in range(12)])


@pytest.mark.parametrize("unit", ["N/15mm", "N/(15 mm)", "N/15 mm"])
def test_compare_reads_a_tension_per_strip_width(tmp_path, unit):
    """Testers report the tension of a 15 mm strip as N/15mm; it was refused as neither a
    stress nor a tension per width."""
    from crepe_model.compare import TENSION, read_lab_curve

    lab = tmp_path / "lab.csv"
    lab.write_text(f"strain [%],tension [{unit}]\n" + "".join(
        f"{k},{0.3 * k}\n" for k in range(12)))
    curve = read_lab_curve(lab)
    assert curve.dimension == TENSION
    np.testing.assert_allclose(curve.load, [0.3 * k / 0.015 for k in range(12)])


def test_compare_warns_of_fractions_under_a_percent_header(tmp_path):
    """A spreadsheet's strain in fractions (0.33 for 33 %) under 'strain [%]' was read as
    0.33 %, a hundred times too small, without a word."""
    import warnings

    from crepe_model.compare import read_lab_curve

    lab = tmp_path / "lab.csv"
    rows = "".join(f"{0.03 * k},{k}\n" for k in range(12))
    lab.write_text("strain [%],stress [MPa]\n" + rows)
    with pytest.warns(UserWarning, match=re.escape(
            "reaches only 0.33 % at the highest load; if it holds fractions (0.33 meaning "
            "33 %), name its unit [1]")):
        read_lab_curve(lab)
    lab.write_text("strain [1],stress [MPa]\n" + rows)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_lab_curve(lab).strain[-1] == pytest.approx(0.33)


def test_compare_refuses_a_specimen_given_twice(tmp_path):
    from crepe_model.compare import read_specimens
    from crepe_model.errors import CrepeError

    lab = tmp_path / "lab.csv"
    lab.write_text("strain [%],stress [MPa]\n" + "".join(f"{k},{k}\n" for k in range(12)))
    with pytest.raises(CrepeError, match="given more than once; each file is one specimen"):
        read_specimens([lab, tmp_path / "." / "lab.csv"])


SPREADSHEET_EXPORTS = {
    "utf-8, commas": ("utf-8", ",", "."),
    "utf-8 with BOM, semicolons, decimal comma": ("utf-8-sig", ";", ","),
    "utf-16 (Excel unicode text), tabs, decimal comma": ("utf-16", "\t", ","),
    "windows-1252, semicolons, decimal point": ("cp1252", ";", "."),
}


@pytest.mark.parametrize("export", list(SPREADSHEET_EXPORTS))
def test_compare_reads_the_curve_a_spreadsheet_exports(tmp_path, export):
    # a European locale's Excel writes "0,5;1,2"; a UTF-16 or Windows-1252 file failed with a
    # UnicodeDecodeError; the micro sign is 0xb5 in Windows-1252
    from crepe_model.compare import read_lab_curve

    encoding, delimiter, decimal = SPREADSHEET_EXPORTS[export]
    rows = [(0.25 * k, 0.1 * k * k) for k in range(12)]
    lines = [delimiter.join(["strain [%]", "stress [MPa]", "width [\u00b5m]"])] + [
        delimiter.join([f"{e:.2f}".replace(".", decimal), f"{s:.3f}".replace(".", decimal),
                        "15"]) for e, s in rows]
    lab = tmp_path / "lab.csv"
    lab.write_bytes(("\r\n".join(lines) + "\r\n").encode(encoding))
    curve = read_lab_curve(lab)
    np.testing.assert_allclose(curve.strain, [0.0025 * k for k in range(12)])
    np.testing.assert_allclose(curve.load, [1e5 * k * k for k in range(12)])


def test_compare_names_a_workbook_given_for_a_csv(tmp_path):
    import zipfile

    from crepe_model.compare import read_lab_curve
    from crepe_model.errors import CrepeError

    book = tmp_path / "lab.xlsx"
    with zipfile.ZipFile(book, "w") as archive:
        archive.writestr("xl/workbook.xml", "<workbook/>")
    with pytest.raises(CrepeError, match="save the sheet as CSV"):
        read_lab_curve(book)


def test_compare_needs_a_run_with_a_tensile_test(tmp_path):
    import subprocess
    import sys

    from crepe_model.compare import compare
    from crepe_model.errors import CrepeError

    lab = write_curve(tmp_path / "lab.csv", "strain [%],stress [MPa]",
                      [(k, k) for k in range(10)])
    done = subprocess.run([sys.executable, "-m", "crepe_model.cli", "compare", str(tmp_path),
                           str(lab)], capture_output=True, text=True)
    assert done.returncode == 2 and "no run.h5 here" in done.stderr
    assert "Traceback" not in done.stderr
    with pytest.raises(CrepeError, match=re.escape("add [tensile_test] to its scene")):
        compare({}, {}, lab)
    # a failed or interrupted run of a scene with the test was told to add the table
    with pytest.raises(CrepeError, match="it stopped before its tensile test ended"):
        compare({}, {"tensile_test": {"stop_stress_ratio": 0.3}}, lab)


def test_the_summary_says_how_long_the_relaxation_took(tested):
    digest = summary(tested, analyse(tested))
    chunk = tested.scene.tensile_test.relaxation_time
    assert digest["relaxation_time"] == pytest.approx(tested.tensile.relaxation_time)
    assert digest["relaxation_time"] >= chunk * (1 - 1e-9)  # whole chunks of it
    assert digest["relaxation_wall_time"] > 0.0


def test_a_sheet_not_at_rest_after_its_relaxation_is_warned_of():
    from crepe_model.tensile import relaxed_sheet

    # relaxation chunks shorter than the sheet's step relax nothing
    system, scene = creped_for("30 us", **{"tensile_test.relaxation_time": "1e-12 s"})
    with pytest.warns(RuntimeWarning, match=r"not at rest after 2e-11 s of relaxation .*"
                      r"Raise \[tensile_test\] relaxation_time \(1e-12 s, repeated 20 times\); "
                      r"it is shorter than the step"):
        ready = relaxed_sheet(system, scene)
    assert ready.residual_kinetic_fraction > 1e-4


@pytest.mark.parametrize(("overrides", "message"), [
    ({"tensile_test.pulling_speed": "16 m/s"},
     r'pulling_speed = "16 m/s": must be below 12.7 m/s: .* sqrt\(E rho\) V, already reaches '
     r"the stop stress \(9 MPa\): an impact"),
    ({"tensile_test.pulling_speed": "1e-9 m/s"},
     r'pulling_speed = "1e-9 m/s": too slow: a pull of about 0.836 mm at 1e-09 m/s would take '
     r"at least 1.2e\+16 particle-steps .*give at least 1.19e-05 m/s"),
    ({"web.plasticity.plastic_modulus": 0, "tensile_test.stop_stress_ratio": 1},
     r"stop_stress_ratio = 1: must be < 1 with \[web.plasticity\] plastic_modulus = 0"),
    # a bare 100 is 100 s: twenty chunks of it would take days
    ({"tensile_test.relaxation_time": 100}, r"relaxation_time = 100: must be in \[0, 10 ms\]"),
    ({"tensile_test.points": 10}, r"points = 10: must be an integer >= 20"),
    ({"web.plasticity.yield_stress": "10 GPa"},
     r"yield_stress = \"10 GPa\": must be below youngs_modulus \(1e\+09 Pa\): the yield strain"),
])
def test_a_tensile_test_that_cannot_be_one_is_refused(overrides, message):
    from crepe_model.errors import SceneError

    with pytest.raises(SceneError, match=message):
        load_scene(SCENE, overrides)


def test_pulling_speeds_inside_the_bounds_are_taken():
    # the fastest and slowest speeds the two refusals above allow, and a lab speed
    for speed in ("12 m/s", "25 mm/min", "2e-5 m/s"):
        scene = load_scene(SCENE, {"tensile_test.pulling_speed": speed})
        assert scene.tensile_test.pulling_speed > 0.0


def creped_for(duration: str, **overrides):
    """The Fig. 3.7 scene's system creped for ``duration``, or until the whole web has
    debonded."""
    from crepe_model.simulate import run_system
    from crepe_model.timestep import choose_time_step

    scene = load_scene(SCENE, {"numerics.duration": duration, **overrides})
    system = build_creping_system(scene)
    dt, limit = choose_time_step(system, 1e-9)
    run_system(system, scene, scene.numerics.duration, dt, limit, 1e-7, 1e-5,
               until_debonded=True)
    return system, scene


def test_a_sheet_that_already_carries_the_stop_stress_is_refused_with_a_reason():
    """It went on into an AttributeError (a given speed) or a minute of pulling and "the stop
    stress was not reached" (auto): the held relaxation leaves a small tension."""
    from crepe_model.errors import SimulationError
    from crepe_model.tensile import tensile_test

    system, scene = creped_for("200 us", **{"tensile_test.stop_stress_ratio": 1e-4,
                                            "web.length": "2 mm", "numerics.particles": 101})
    assert creped_range(system) == (0, 101)  # the whole web
    with pytest.raises(SimulationError, match=r"the relaxed sheet, held at its ends, already "
                       r"carries .* MPa, at or above the stop stress 0.003 MPa"):
        tensile_test(system, scene)


def test_a_sheet_only_partly_debonded_is_tested_with_a_warning():
    from crepe_model.tensile import relaxed_sheet

    system, scene = creped_for("30 us")
    with pytest.warns(RuntimeWarning, match=r"pulls only the \d+ of 201 particles that "
                      r"debonded by the end of creping \(\[numerics\] duration = 3e-05 s\); "
                      r"the whole web takes about 0.000202 s"):
        relaxed_sheet(system, scene)


def test_a_web_too_short_to_pull_says_so():
    from crepe_model.errors import SimulationError

    scene = load_scene(SCENE, {"numerics.particles": 3, "web.length": "0.1 mm"})
    with pytest.raises(SimulationError, match="the web has 3 particles; the test needs at "
                       "least 5"):
        creped_range(build_creping_system(scene))


def test_no_relaxation_reports_no_residual_and_no_warning():
    import warnings

    from crepe_model.tensile import relaxed_sheet

    system, scene = creped_for("30 us", **{"tensile_test.relaxation_time": 0})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ready = relaxed_sheet(system, scene)
    assert np.isnan(ready.residual_kinetic_fraction) and ready.relaxation_time == 0.0
    assert not [w for w in caught if "not at rest" in str(w.message)]


def test_the_initial_modulus_does_not_move_with_the_stop():
    """It was fitted until the stress had risen by a tenth of the stop stress: on the same
    creped sheet 1.74, 2.89, 5.98 and 11.1 MPa for stop_stress_ratio 0.1, 0.3, 1 and 3."""
    from crepe_model.tensile import FIT_RISE

    strain = np.linspace(0.0, 0.5, 500)
    stress = 2e6 * strain + 4e8 * strain**3  # a creped sheet's J-shaped curve, sigma_y 30 MPa
    rise = FIT_RISE * 30e6
    moduli = [stop_curve(strain, stress, ratio * 30e6, rise).initial_modulus
              for ratio in (0.1, 0.3, 1.0)]
    assert moduli[0] == moduli[1] == moduli[2]
    window = stress <= rise  # the samples until the stress has risen by 0.03 sigma_y
    assert moduli[0] == pytest.approx(np.polyfit(strain[window], stress[window], 1)[0])


def test_the_test_fits_its_initial_modulus_over_the_fixed_rise():
    """The pipeline, not only the definition: at stop_stress_ratio 0.6 a fit over a tenth of
    the stop (the old window) gives another modulus than the one reported."""
    from crepe_model.tensile import FIT_RISE, initial_modulus, tensile_test

    system, scene = creped_for("200 us", **{"tensile_test.stop_stress_ratio": 0.6,
                                            "tensile_test.pulling_speed": "2 m/s",
                                            "web.length": "2 mm", "numerics.particles": 101})
    test = tensile_test(system, scene)
    sigma_y = scene.web.plasticity.yield_stress
    assert test.initial_modulus == initial_modulus(test.strain, test.stress, FIT_RISE * sigma_y)
    old = initial_modulus(test.strain, test.stress, 0.1 * 0.6 * sigma_y)
    assert abs(old - test.initial_modulus) > 0.05 * test.initial_modulus


def test_a_curve_that_starts_in_compression_says_where_its_load_reaches_zero():
    """A held relaxation can leave the sheet compressed (a synthetic curve: -1.51 MPa at zero
    strain, zero load at 6.6%): the stretch counts from the held length, a laboratory's from
    zero load. Below a point of strain taken up, that is not worth a warning (the packaged
    table's nodes: -0.018 MPa, 0.3% strain)."""
    from crepe_model.tensile import (
        stretch_from_zero_load,
        warn_of_a_compressed_start,
        zero_load_strain,
    )

    strain = np.linspace(0.0, 0.3, 31)
    assert zero_load_strain(strain, 1e6 * (strain - 0.066)) == pytest.approx(0.066)
    assert zero_load_strain(strain, 1e6 * strain) == 0.0  # starts at zero: no shift
    assert stretch_from_zero_load(0.312, 0.066) == pytest.approx(1.312 / 1.066 - 1.0)
    with pytest.warns(RuntimeWarning, match=re.escape(
            "scene.toml: the tensile curve starts in compression (-1.51 MPa at zero strain, "
            "the relaxed sheet held at its ends): the stretch 31.20% counts from the held "
            "length; the load reaches zero at 6.60% strain (zero_load_strain), and counted "
            "from there the stretch is 23.08%")):
        warn_of_a_compressed_start(-1.51e6, 0.066, 0.312, "scene.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warn_of_a_compressed_start(-1.84e4, 0.0032, 0.2093, "scene.toml")


def test_the_test_reports_the_stress_it_starts_from(tested):
    test = tested.tensile
    assert test.start_stress == test.stress[0] > 0.0  # the Fig. 3.7 sheet starts in tension
    assert test.zero_load_strain == 0.0
    digest = summary(tested, None)
    assert digest["tensile_start_stress"] == test.start_stress
    assert digest["zero_load_strain"] == 0.0


COMPARED_SCENE = {"web": {"thickness": 38e-6, "plasticity": {"yield_stress": 30e6}},
                  "tensile_test": {"stop_stress_ratio": 0.3}}
"""The scene keys crepe compare reads: an 18 g/m2 sheet stopped at 342 N/m."""


def compared(monkeypatch, capsys, tmp_path, stress, lab_rows, header):
    """``crepe compare`` of a saved run whose curve is ``stress`` against one specimen: the
    printed lines and the JSON written."""
    import json

    import crepe_model.api
    from crepe_model.cli import main
    from crepe_model.compare import compare

    strain = np.linspace(0.0, 0.3, len(stress))
    tensile = {"strain": strain, "stress": np.asarray(stress), "inflection_strain": np.nan}
    monkeypatch.setattr(crepe_model.api, "compare_to_lab",
                        lambda run, lab: compare(tensile, COMPARED_SCENE, lab))
    lab = write_curve(tmp_path / "lab.csv", header, lab_rows)
    assert main(["compare", str(tmp_path), str(lab), "--json", str(tmp_path / "c.json")]) == 0
    return capsys.readouterr().out, json.loads((tmp_path / "c.json").read_text())


def test_compare_counts_a_compressed_simulated_start_from_zero_load(monkeypatch, capsys,
                                                                    tmp_path):
    from crepe_model.tensile import stop_strain

    strain = np.linspace(0.0, 0.3, 61)
    stress = 1e8 * (strain + 0.05) ** 2 - 1.51e6 * 1.25  # -1.64 MPa at 0, zero at 7.8%
    lab = [(100 * e, s / 1e6) for e, s in zip(strain, 1e8 * strain**2, strict=True)]
    out, result = compared(monkeypatch, capsys, tmp_path, stress, lab,
                           "strain [%],stress [MPa]")
    zero = np.sqrt(1.51e6 * 1.25 / 1e8) - 0.05
    start = result["compressed_start"]
    assert start["start_load"] == pytest.approx(stress[0])
    assert start["zero_load_strain"] == pytest.approx(zero, abs=2e-4)
    stretch = stop_strain(strain, stress, 9e6)
    row = result["figures"]["stretch_from_zero_load"]
    assert row["simulation"] == pytest.approx((1 + stretch) / (1 + start["zero_load_strain"]) - 1)
    assert row["laboratory"] == result["figures"]["stretch"]["laboratory"]
    assert f"note: the simulated curve starts in compression ({stress[0] / 1e6:.4g} MPa" in out
    assert f"reaches zero load at {start['zero_load_strain']:.2%} strain" in out
    assert out.count("stretch_from_zero_load") == 2  # its row, and the note that defines it


def test_compare_names_the_stop_ratio_a_specimen_that_breaks_early_reaches(monkeypatch,
                                                                           capsys, tmp_path):
    """A specimen breaking at 140 N/m never reaches the 342 N/m stop load: no stretch."""
    strain = np.linspace(0.0, 0.3, 31)
    lab = [(e, 140.0 * e / 0.3) for e in strain]  # tension per width, breaking at 140 N/m
    out, result = compared(monkeypatch, capsys, tmp_path, 1e8 * strain**2 + 1e5, lab,
                           "strain [1],tension [N/m]")
    assert result["figures"]["stretch"]["laboratory"] is None
    assert result["reachable_stop_ratio"] == pytest.approx(140.0 / (30e6 * 38e-6))
    assert result["compressed_start"] is None and "starts in compression" not in out
    assert ("hint: a laboratory specimen breaks below the stop load, so it has no stretch; "
            "rerun with [tensile_test] stop_stress_ratio at most 0.1228 (the lowest "
            "specimen peak load / (yield_stress x thickness))") in out
