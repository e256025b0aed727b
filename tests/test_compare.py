"""``crepe compare``'s reading of laboratory files as testers export them, and what it says
about the definitions the two curves share (crepe_model/compare.py)."""

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from crepe_model.compare import TENSION, compare, read_lab_curve
from crepe_model.errors import CrepeError

SCENE = {"web": {"thickness": 30e-6, "plasticity": {"yield_stress": 30e6}},
         "tensile_test": {"stop_stress_ratio": 0.3}}
"""The scene keys compare reads: the Fig. 3.7 sheet, stopped at 9 MPa (270 N/m)."""
STRAIN = np.linspace(0.0, 0.3, 31)
TENSION_N_PER_M = 1500.0 * STRAIN + 4000.0 * STRAIN**2  # reaches 270 N/m at 12.8 %


def lab_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "lab.csv"
    path.write_text(text)
    return path


def test_compare_reads_a_row_of_units_under_the_names(tmp_path):
    """Zwick's testXpert and Instron's Bluehill write the units in a row of their own under
    the names ("Dehnung" over "%"); it was refused: 'name its unit in brackets'."""
    rows = "".join(f"{100 * e:.1f};{t:.3f}\n".replace(".", ",")
                   for e, t in zip(STRAIN, TENSION_N_PER_M, strict=True))
    curve = read_lab_curve(lab_file(tmp_path, '"Dehnung";"Zugkraft"\n"%";"N/m"\n' + rows))
    assert curve.dimension == TENSION
    np.testing.assert_allclose(curve.strain, STRAIN, atol=1e-12)
    np.testing.assert_allclose(curve.load, TENSION_N_PER_M, atol=1e-3)
    # units in brackets, as Bluehill writes them, and a column the load is not read from
    rows = "".join(f'"{k}","{100 * e:.1f}","{t:.3f}"\n'
                   for k, (e, t) in enumerate(zip(STRAIN, TENSION_N_PER_M, strict=True)))
    curve = read_lab_curve(lab_file(tmp_path, '"Time","Strain","Tension"\n'
                                              '"(s)","(%)","(N/m)"\n' + rows))
    np.testing.assert_allclose(curve.strain, STRAIN, atol=1e-12)


def test_compare_passes_over_the_rows_above_the_header(tmp_path):
    """A tester writes the specimen's data above the curve ("Width","50 mm"); the first row
    was taken as the header: 'expected a header row'."""
    rows = "".join(f'"{100 * e:.1f}","{0.05 * t:.4f}"\n'
                   for e, t in zip(STRAIN, TENSION_N_PER_M, strict=True))
    text = ('"Results Table 1"\n"Specimen label","MD-1"\n"Width","50 mm"\n\n'
            '"Tensile strain (%)","Load (N/50mm)"\n' + rows)
    curve = read_lab_curve(lab_file(tmp_path, text))
    np.testing.assert_allclose(curve.load, TENSION_N_PER_M, rtol=1e-3, atol=2e-2)
    # a bad row is still named by its line among the file's rows
    with pytest.raises(CrepeError, match=r"row 6: \['x', '1'\] is not two numbers"):
        read_lab_curve(lab_file(tmp_path, text.replace(rows.splitlines()[1], '"x","1"')))


@pytest.mark.parametrize("header, hinted, message", [
    ("Elongation [%],Force [N]", "Elongation [%],Force [N/50mm]",
     "'N' is a force, not a stress (e.g. MPa) nor a tension per width (e.g. N/m): name the "
     "strip width in the unit, e.g. 'Force [N/50mm]'"),
    ("Elongation [mm],Tension [N/m]", "Elongation [mm/100mm],Tension [N/m]",
     "an elongation in mm is a strain only over the gauge length; name it in the unit, e.g. "
     "'Elongation [mm/100mm]'"),
])
def test_compare_says_how_to_name_a_force_or_an_elongation(tmp_path, header, hinted, message):
    """A force in N (no strip width) was refused as 'neither a stress nor a tension per
    width', an elongation in mm as 'expected a dimensionless number', with no word of the
    width or the gauge length that would make them one; the unit suggested is read."""
    rows = "".join(f"{100 * e:.3f},{t:.4f}\n" for e, t in zip(STRAIN, TENSION_N_PER_M,
                                                              strict=True))
    with pytest.raises(CrepeError, match=re.escape(message)):
        read_lab_curve(lab_file(tmp_path, f"{header}\n{rows}"))
    curve = read_lab_curve(lab_file(tmp_path, f"{hinted}\n{rows}"))
    width = 0.05 if "50mm" in hinted else 1.0
    np.testing.assert_allclose(curve.load, TENSION_N_PER_M / width, rtol=1e-3, atol=2e-2)
    np.testing.assert_allclose(curve.strain, STRAIN, atol=1e-9)  # 1 mm in 100 mm is 1 %


def test_compare_names_decimal_commas_in_a_comma_separated_file(tmp_path):
    """A comma-separated file with quoted decimal commas ("0,5","1,3") was refused as having
    no header row and numbers, without saying why."""
    rows = "".join(f'"{100 * e:.1f}","{t:.2f}"\n'.replace(".", ",")
                   for e, t in zip(STRAIN, TENSION_N_PER_M, strict=True))
    with pytest.raises(CrepeError, match=re.escape(
            "its numbers have decimal commas, read only in a file separated by semicolons or "
            "tabs: save it with ';' as the separator")):
        read_lab_curve(lab_file(tmp_path, "Strain [%],Tension [N/m]\n" + rows))


def tensile(stress: np.ndarray) -> dict:
    return {"strain": STRAIN, "stress": stress, "inflection_strain": float("nan")}


def test_compare_warns_that_a_stress_depends_on_the_laboratory_caliper(tmp_path):
    """A lab stress is F/w over the lab's caliper, the simulation's over the scene's
    thickness; the comparison of MPa figures said nothing of it."""
    stress = TENSION_N_PER_M / 30e-6
    rows = "".join(f"{100 * e:.3f},{s / 1e6:.5f}\n" for e, s in zip(STRAIN, stress,
                                                                   strict=True))
    lab = lab_file(tmp_path, "strain [%],stress [MPa]\n" + rows)
    with pytest.warns(UserWarning, match=re.escape(
            "the simulation's is F/(w h) with the scene's web.thickness = 30 um, the "
            "laboratory's F/w over the caliper it measured")):
        assert compare(tensile(stress), SCENE, lab)["load"] == "stress"
    tension = lab_file(tmp_path, "strain [%],tension [N/m]\n" + "".join(
        f"{100 * e:.3f},{t:.4f}\n" for e, t in zip(STRAIN, TENSION_N_PER_M, strict=True)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert compare(tensile(stress), SCENE, tension)["load"] == "tension"


def test_compare_gives_the_stop_ratio_of_the_laboratory_break(tmp_path):
    """The laboratory's stretch is its strain at break; the simulation's at its stop load:
    the stop ratio at the specimens' mean peak load lets a rerun read both at one load."""
    paths = []
    for k, factor in enumerate((1.0, 1.2)):  # peaks 1.0 and 1.2 x 810 N/m
        path = tmp_path / f"specimen{k}.csv"
        path.write_text("strain [1],tension [N/m]\n" + "".join(
            f"{e},{factor * t}\n" for e, t in zip(STRAIN, TENSION_N_PER_M, strict=True)))
        paths.append(path)
    result = compare(tensile(TENSION_N_PER_M / 30e-6), SCENE, paths)
    per_ratio = 30e6 * 30e-6  # yield_stress x thickness, N/m
    assert result["break_stop_ratio"] == pytest.approx(1.1 * TENSION_N_PER_M[-1] / per_ratio)
    assert result["reachable_stop_ratio"] is None  # both reach the 270 N/m stop load


@pytest.mark.parametrize("header", ["Time [s],Strain [%],Tensile [N/m]",
                                    "Zeit [s],Dehnung [%],Zugkraft [N/m]"])
def test_compare_takes_unnamed_columns_by_their_units(tmp_path, header):
    """A load column no word names ("Tensile", "Zugkraft") fell back to the second column,
    the strain ('the unit % is neither a stress nor a tension'), and a strain no word names
    to the first, the time ('expected a dimensionless number, got s')."""
    rows = "".join(f"{0.1 * k},{100 * e:.3f},{t:.4f}\n"
                   for k, (e, t) in enumerate(zip(STRAIN, TENSION_N_PER_M, strict=True)))
    curve = read_lab_curve(lab_file(tmp_path, f"{header}\n{rows}"))
    assert curve.dimension == TENSION
    np.testing.assert_allclose(curve.strain, STRAIN, atol=1e-9)
    np.testing.assert_allclose(curve.load, TENSION_N_PER_M, atol=1e-3)


# ------------------------------------------------- the initial modulus's window, the break

PROBE_STRAIN = np.linspace(0.0, 0.24, 401)  # a tester's 400 samples to a 24 % break
PROBE_TENSION = 4500.0 * PROBE_STRAIN - 6e4 * PROBE_STRAIN**2 + 1e6 * PROBE_STRAIN**3
"""Rises by the fit's 27 N/m (0.03 x 30 MPa x 30 um) at 0.65 % strain, and bends there."""


def probe_file(tmp_path: Path, strain=PROBE_STRAIN, tension=PROBE_TENSION) -> Path:
    path = tmp_path / "probe.csv"
    path.write_text("strain [1],tension [N/m]\n" + "".join(
        f"{float(e)!r},{float(t)!r}\n" for e, t in zip(strain, tension, strict=True)))
    return path


def test_compare_fits_the_lab_modulus_over_the_samples_within_the_rise(tmp_path):
    """A lab curve of 400 samples was averaged into 100 bins before its modulus was fitted:
    the four bins fitted ran to 0.81 % strain where the load rise of the definition ends at
    0.65 %, 4034 N/m against 4173 N/m from the samples (-3 %). The same samples as the
    simulation's curve now give the simulation's modulus, over the same window."""
    from crepe_model.compare import as_json
    from crepe_model.tensile import initial_fit

    simulated = {"strain": PROBE_STRAIN, "stress": PROBE_TENSION / 30e-6,
                 "inflection_strain": float("nan")}
    result = compare(simulated, SCENE, probe_file(tmp_path))
    modulus = result["figures"]["initial_modulus"]
    own = initial_fit(PROBE_STRAIN, PROBE_TENSION, 27.0)
    assert modulus["laboratory"] == pytest.approx(own[0], rel=1e-12)
    assert modulus["simulation"] == pytest.approx(own[0], rel=1e-12)
    windows = as_json(result)["fit_windows"]
    rise_strain = np.interp(27.0, PROBE_TENSION, PROBE_STRAIN)
    for window in (windows["simulation"], windows["laboratory"][0]):
        assert window == {"strain_from": 0.0, "strain_to": PROBE_STRAIN[own[2] - 1],
                          "samples": own[2], "averaged": False}
        assert window["strain_to"] <= rise_strain
    assert as_json(result)["fit_rise"] == pytest.approx(27.0)


def test_compare_fits_a_noisy_lab_curve_on_bin_means():
    """A curve whose samples scatter by more than NOISE_SHARE of the rise would end its fit
    where the noise of the first samples crosses the rise: it is fitted on bin means that
    scatter by about NOISE_SHARE of it, and the window says so."""
    from crepe_model.compare import NOISE_SHARE, Curve, fit_window, lab_samples, load_noise

    strain = np.linspace(0.0, 0.25, 3000)
    tension = 4500.0 * strain + 3000.0 * strain**2
    noisy = tension + 3.0 * np.random.default_rng(0).standard_normal(strain.size)
    assert load_noise(noisy) == pytest.approx(3.0, rel=0.1)
    assert lab_samples(Curve(strain, tension, TENSION), 27.0)[1] is False
    fitted, averaged = lab_samples(Curve(strain, noisy, TENSION), 27.0)
    assert averaged and 100 < fitted.strain.size < strain.size
    assert load_noise(fitted.load) <= 1.2 * NOISE_SHARE * 27.0
    window = fit_window(fitted, 27.0, averaged)
    assert window.averaged and window.samples >= 4
    assert window.strain_to == pytest.approx(np.interp(27.0, tension, strain), abs=1e-3)


def test_compare_reads_the_lab_break_at_its_highest_sample(tmp_path):
    """The peak load and end strain were the last of 100 bin means, below the tester's
    tensile strength (the highest sample): 0.5 % low on a 400-sample curve."""
    result = compare(tensile(TENSION_N_PER_M / 30e-6), SCENE, probe_file(tmp_path))
    assert result["figures"]["peak_load"]["laboratory"] == PROBE_TENSION.max()
    assert result["figures"]["end_strain"]["laboratory"] == PROBE_STRAIN[-1]


def test_compare_prints_a_break_ratio_that_reaches_the_break(tmp_path, monkeypatch, capsys):
    """The stop ratio printed for a rerun at the laboratory's break is rounded down: rounded
    to the nearest (0.3896 to 0.39) or typed as it is, a specimen's own peak is not reached
    at it (0.39 x 900 N/m = 351 N/m above its 350.64) and it has no stretch."""
    import crepe_model.api
    from crepe_model.cli import main

    lab = probe_file(tmp_path, STRAIN, TENSION_N_PER_M * 350.64 / TENSION_N_PER_M[-1])

    def printed(stop_ratio: float) -> str:
        scene = {**SCENE, "tensile_test": {"stop_stress_ratio": stop_ratio}}
        monkeypatch.setattr(crepe_model.api, "compare_to_lab", lambda run, lab: compare(
            tensile(TENSION_N_PER_M / 30e-6), scene, lab))
        assert main(["compare", str(tmp_path), str(lab)]) == 0
        return capsys.readouterr().out

    out = printed(0.3)
    assert ("break: the specimens' mean peak load is stop_stress_ratio 0.3896 x yield_stress "
            "x thickness; rerun with --set tensile_test.stop_stress_ratio=0.3895: ") in out
    assert ("initial modulus: the least-squares slope from the first sample until the load "
            "has risen by 27 N/m (0.03 x yield_stress x thickness), over at least 4 samples; "
            "fitted over:\n  simulation: strain 0 to ") in out
    assert re.search(r"\n  specimen probe\.csv: strain 0 to [0-9.]+ %, \d+ samples\n", out)
    rerun = printed(0.3895)
    assert "breaks below the stop load" not in rerun
    assert re.search(r"\nstretch +[0-9.]+ +29\.9\d +- +1 ", rerun)  # found, at its break


# ------------------------------------------------------------- the README's worked example

ROOT = Path(__file__).parents[1]
EXAMPLE_LAB = ROOT / "examples" / "lab" / "synthetic_specimen_1.csv"
EXAMPLE_SCENE = ROOT / "examples" / "scenes" / "fig3_7_creping_ratio.toml"


def readme_example() -> list[str]:
    """The lines of the code block of README.md's "Comparing with your laboratory"."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Comparing with your laboratory"):]
    block = section[section.index("```\n") + 4:]
    return block[:block.index("\n```")].splitlines()


def laboratory_column(lines: list[str], name: str) -> list[str]:
    """The laboratory column of the table rows named ``name``."""
    return [line.split()[2] for line in lines if line.split()[:1] == [name]]


def test_the_readme_laboratory_example_runs_as_quoted(tmp_path):
    """README.md's worked example: `crepe compare` on examples/lab/synthetic_specimen_1.csv
    against a run of examples/scenes/fig3_7_creping_ratio.toml (here a short one: the
    laboratory's figures and the break ratio depend on the scene, not on the run), then at
    the break ratio it prints. The laboratory's numbers the README quotes are printed."""
    from conftest import crepe

    from crepe_model.compare import notes
    from crepe_model.results import load_run

    quoted = readme_example()
    run = tmp_path / "fig3_7"
    done = crepe("run", EXAMPLE_SCENE, "-o", run, "--set", "numerics.duration=20 us",
                 "--set", "tensile_test.pulling_speed=2 m/s")
    assert done.returncode == 0, done.stderr
    done = crepe("compare", run, EXAMPLE_LAB, "--json", tmp_path / "compare.json")
    assert done.returncode == 0, done.stderr
    printed = done.stdout.splitlines()
    first_stretch, rerun_stretch = laboratory_column(quoted, "stretch")
    for name in ("initial_modulus", "end_strain"):
        assert laboratory_column(printed, name) == laboratory_column(quoted, name), name
    assert laboratory_column(printed, "stretch") == [first_stretch]
    for line in quoted:
        if line.startswith(("  specimen", "break:")):
            assert line.removesuffix("...") in done.stdout, line
    assert "warn" not in done.stderr.lower()
    # the rerun at the printed break ratio: the laboratory's stretch, now found near its break
    typed = re.search(r"stop_stress_ratio=([0-9.]+)", quoted[-3]).group(1)
    assert f"--set tensile_test.stop_stress_ratio={typed}" in quoted[-3]
    data = load_run(run)
    scene = {**data.scene, "tensile_test": {**data.scene["tensile_test"],
                                            "stop_stress_ratio": float(typed)}}
    result = compare(data.tensile, scene, EXAMPLE_LAB)
    assert f"{100 * result['figures']['stretch']['laboratory']:.4g}" == rerun_stretch
    assert result["reachable_stop_ratio"] is None
    assert any(line.startswith("break:") for line in notes(result, 1.0, "N/m"))
