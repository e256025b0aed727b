"""Tests of run storage (HDF5, summary JSON), the energy balance and the figures."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
import pytest
from PIL import Image

from crepe_model import plots
from crepe_model.errors import CrepeError
from crepe_model.results import (
    RUN_FILE,
    energy_balance,
    energy_balance_error,
    load_run,
    run_data,
    save_run,
    summary,
    write_summary,
)
from crepe_model.scene import resolved_dict, scene_from_dict
from crepe_model.simulate import RunResult

SCENE = {
    "web": {"thickness": "50 um", "density": 300, "youngs_modulus": "100 MPa", "length": "1 mm"},
    "adhesive": {"mode_I_energy": 100, "mode_II_energy": 100},
    "blade": {"angle": "90 deg"},
    "process": {"yankee_speed": 20},
    "numerics": {"particles": 11, "duration": "1 us"},
}
ENERGY_NAMES = (
    "kinetic", "axial_strain", "bending_strain", "cohesive_stored", "fracture", "wall_stored",
    "self_contact_stored", "work_substrate", "work_prescribed", "dissipated_axial",
    "dissipated_bending", "dissipated_friction", "work_wall_normal",
)


def balanced_energies(t: np.ndarray) -> dict[str, np.ndarray]:
    """A ledger that balances exactly: every joule put in is stored or dissipated."""
    x = t / t[-1]
    e = {name: np.zeros_like(t) for name in ENERGY_NAMES}
    e["kinetic"] = 1e-6 + 2e-7 * np.sin(3 * x) ** 2
    e["axial_strain"] = 3e-7 * x
    e["bending_strain"] = 1e-7 * x**2
    e["fracture"] = 4e-7 * x
    e["dissipated_axial"] = 1e-7 * x**3
    e["dissipated_friction"] = 5e-8 * x
    e["work_wall_normal"] = -2e-8 * x
    stored = sum(e[k] for k in ENERGY_NAMES if not k.startswith("work")) - e["kinetic"][0]
    e["work_substrate"] = stored - e["work_wall_normal"]
    return e


def make_result(n_snapshots: int = 5) -> RunResult:
    """Small synthetic run: an 11-particle web debonding and buckling up the blade face."""
    scene = scene_from_dict(SCENE)
    n = scene.numerics.particles
    a0 = scene.rest_spacing
    dt = 1e-9
    time = np.arange(0, 1001) * dt
    snapshot_time = np.linspace(0.0, 1e-6, n_snapshots)
    positions, bonded = [], []
    for k, ts in enumerate(snapshot_time):
        x = -2 * a0 - (n - 1 - np.arange(n)) * a0 + 20.0 * ts
        free = np.arange(n) >= n - 1 - k
        y = np.where(free, 30e-6 * np.sin(np.arange(n)) ** 2 * (k + 1), 0.0)
        positions.append(np.column_stack([np.minimum(x, -10e-6), y]))
        bonded.append(~free)
    rng = np.random.default_rng(1)
    return RunResult(
        scene=scene, effects=["axial", "bending", "cohesive", "yankee", "blade"],
        time_step=dt, stability_limit=2e-9, steps=time.size - 1, particles=n,
        wall_time=0.5, compile_time=3.0, time=time,
        creping_force=np.abs(np.sin(time * 1e7)), creping_force_peak=np.abs(np.sin(time * 1e7)),
        delamination_length=1e-4 * time / time[-1],
        energies=balanced_energies(time),
        snapshot_time=snapshot_time, snapshot_position=np.array(positions),
        snapshot_bonded=np.array(bonded), final_position=positions[-1],
        final_velocity=rng.normal(size=(n, 2)), final_bonded=bonded[-1].copy(),
        blade_tip=np.zeros(2), blade_direction=np.array([0.0, 1.0]),
        blade_normal=np.array([-1.0, 0.0]), edge_length=3.5e-3,
        max_blade_penetration=1e-7, max_yankee_penetration=2e-8, min_self_contact_gap=1.0,
        neighbour_rebuilds=3,
    )


def make_analysis(crepe: bool = True) -> SimpleNamespace:
    """Stand-in for ``CrepeAnalysis`` with the same fields."""
    if not crepe:
        empty = np.zeros(0)
        return SimpleNamespace(
            profile_s=empty, profile_z=empty, wavenumber=empty, spectrum=empty,
            wavelength=math.nan, amplitude=math.nan, creping_force_mean=0.5,
            creping_force_max=1.0, first_stage_force_max=0.8, delamination_length_max=1e-4,
            first_contact_time=math.nan,
        )
    s = np.linspace(0, 1e-3, 64, endpoint=False)
    z = 20e-6 * np.sin(2 * np.pi * s / 2.5e-4)
    k = np.fft.rfftfreq(s.size, s[1] - s[0])
    spec = np.abs(np.fft.rfft(z)) * 2 / s.size
    return SimpleNamespace(
        profile_s=s, profile_z=z, wavenumber=k, spectrum=spec, wavelength=2.5e-4,
        amplitude=20e-6, creping_force_mean=0.6, creping_force_max=1.0,
        first_stage_force_max=0.8, delamination_length_max=1e-4, first_contact_time=1e-7,
    )


def test_save_load_round_trip(tmp_path: Path) -> None:
    result, analysis = make_result(), make_analysis()
    path = save_run(result, analysis, tmp_path / "out")
    assert path == tmp_path / "out" / RUN_FILE and path.is_file()
    data = load_run(path.parent)
    np.testing.assert_array_equal(data.snapshot_time, result.snapshot_time)
    np.testing.assert_array_equal(data.snapshot_position, result.snapshot_position)
    np.testing.assert_array_equal(data.snapshot_bonded, result.snapshot_bonded)
    assert data.snapshot_bonded.dtype == bool
    np.testing.assert_array_equal(data.time, result.time)
    for name in ("creping_force", "creping_force_peak", "delamination_length"):
        np.testing.assert_array_equal(data.observables[name], getattr(result, name))
    assert set(data.energies) == set(result.energies)
    for name, values in result.energies.items():
        np.testing.assert_array_equal(data.energies[name], values)
    for name in ("profile_s", "profile_z", "wavenumber", "spectrum"):
        np.testing.assert_array_equal(data.analysis[name], getattr(analysis, name))
    assert data.analysis["wavelength"] == analysis.wavelength
    assert data.scene == resolved_dict(result.scene)
    assert scene_from_dict(data.scene) == result.scene
    np.testing.assert_array_equal(data.final_position, result.final_position)
    np.testing.assert_array_equal(data.final_velocity, result.final_velocity)
    np.testing.assert_array_equal(data.final_bonded, result.final_bonded)
    np.testing.assert_array_equal(data.blade["normal"], result.blade_normal)
    assert data.blade["edge_length"] == result.edge_length
    assert data.run["effects"] == result.effects
    assert data.run["steps"] == result.steps
    assert data.run["particle_steps_per_second"] == pytest.approx(
        result.particle_steps_per_second
    )
    assert load_run(path).path == path

    with h5py.File(path, "r") as f:
        assert f.attrs["creator"] == "crepe_model"
        assert "version" in f.attrs
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert "name" in f["h5md/author"].attrs and "name" in f["h5md/creator"].attrs
        for group in ("particles/web/position", "particles/web/bonded",
                      "observables/creping_force", "observables/energy_kinetic"):
            assert {"step", "time", "value"} <= set(f[group])
        assert f["particles/web/bonded/value"].dtype == np.uint8
        np.testing.assert_array_equal(f["particles/web/position/step"][()], [0, 250, 500, 750,
                                                                             1000])
        assert f["particles/web/box"].attrs["dimension"] == 2
        assert [b.decode() if isinstance(b, bytes) else b
                for b in f["particles/web/box"].attrs["boundary"]] == ["none", "none"]
        assert {"tip", "direction", "normal", "edge_length"} <= set(f["blade"].attrs)


def test_load_run_tells_a_missing_folder_from_one_without_a_run(tmp_path: Path) -> None:
    # `crepe plot nonexist` said "no run.h5 here", as if the folder existed
    from crepe_model.errors import CrepeError

    with pytest.raises(CrepeError, match="nope: no such run folder or file$"):
        load_run(tmp_path / "nope")
    with pytest.raises(CrepeError, match="no run.h5 here"):
        load_run(tmp_path)


def test_atomic_write_leaves_no_temp_files(tmp_path: Path) -> None:
    save_run(make_result(), make_analysis(), tmp_path)
    save_run(make_result(), make_analysis(crepe=False), tmp_path)  # overwrite in place
    write_summary(summary(make_result(), make_analysis()), tmp_path / "summary.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5", "summary.json"]
    assert math.isnan(load_run(tmp_path).analysis["wavelength"])


def test_results_are_written_with_the_usual_permissions(tmp_path: Path) -> None:
    """An atomic write makes its file as open() would (0666 less the umask: 0644 under the
    usual 022), not private as the temporary file it starts from (0600)."""
    import stat

    from crepe_model import results

    save_run(make_result(), make_analysis(), tmp_path)
    write_summary(summary(make_result(), make_analysis()), tmp_path / "summary.json")
    for name in ("run.h5", "summary.json"):
        mode = stat.S_IMODE((tmp_path / name).stat().st_mode)
        assert mode == 0o666 & ~results.UMASK, oct(mode)


def test_failed_write_keeps_old_file(tmp_path: Path) -> None:
    save_run(make_result(), make_analysis(), tmp_path)
    before = (tmp_path / RUN_FILE).read_bytes()
    bad = make_analysis()
    bad.profile_s = object()  # cannot be stored
    with pytest.raises((TypeError, ValueError)):
        save_run(make_result(), bad, tmp_path)
    assert (tmp_path / RUN_FILE).read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == [RUN_FILE]


def test_summary_keys_and_nan_to_null(tmp_path: Path) -> None:
    result = make_result()
    values = summary(result, make_analysis(crepe=False))
    for key in ("creping_force_mean", "creping_force_max", "wavelength", "amplitude",
                "delamination_length_max", "effects", "particles", "steps", "time_step",
                "wall_time", "particle_steps_per_second", "compile_time", "stability_limit",
                "energy_balance_error", "max_blade_penetration", "min_self_contact_gap"):
        assert key in values
    assert values["wavelength"] is None and values["amplitude"] is None
    assert values["energy_balance_error"] == pytest.approx(0.0, abs=1e-12)
    path = write_summary(values, tmp_path / "summary.json")
    text = path.read_text()
    assert "NaN" not in text
    loaded = json.loads(text)
    assert loaded["wavelength"] is None
    assert loaded["effects"] == result.effects
    assert loaded["particles"] == 11
    assert write_summary({"x": float("nan"), "y": [np.inf, 1.0]}, tmp_path / "s2.json")
    assert json.loads((tmp_path / "s2.json").read_text()) == {"x": None, "y": [None, 1.0]}


def test_energy_balance_zero_when_balanced_and_detects_errors() -> None:
    t = np.linspace(0, 1e-6, 200)
    energies = balanced_energies(t)
    residual = energy_balance(energies)
    assert residual.shape == t.shape
    assert np.max(np.abs(residual)) < 1e-20
    assert energy_balance_error(energies) < 1e-12
    perturbed = dict(energies)
    perturbed["dissipated_bending"] = energies["dissipated_bending"] + 1e-8 * t / t[-1]
    assert np.max(np.abs(energy_balance(perturbed))) == pytest.approx(1e-8)
    assert energy_balance_error(perturbed) > 1e-3
    assert math.isnan(energy_balance_error({}))


def test_plot_all_writes_files_and_gif(tmp_path: Path) -> None:
    save_run(make_result(), make_analysis(), tmp_path)
    data = load_run(tmp_path)
    paths = plots.plot_all(data, tmp_path / "figures")
    names = {p.name for p in paths}
    assert {"snapshots.png", "traces.png", "spectrum.png", "energy.png", "crepe.gif"} <= names
    for p in paths:
        assert p.is_file() and p.stat().st_size > 0
    with Image.open(tmp_path / "figures" / "crepe.gif") as gif:
        assert gif.n_frames > 1


def test_each_gif_frame_is_its_snapshot_drawn_whole(tmp_path: Path) -> None:
    # the frames redraw only the web and the time over a background drawn once (blitting):
    # each must be the figure drawn from scratch for that snapshot, on a white background
    save_run(make_result(), make_analysis(), tmp_path)
    data = load_run(tmp_path)
    plots.animate(data, tmp_path)
    indices = plots.snapshot_indices(len(data.snapshot_time), 80)
    with Image.open(tmp_path / "crepe.gif") as gif:
        assert gif.n_frames == indices.size
        for frame in (0, indices.size // 2, indices.size - 1):
            gif.seek(frame)
            drawn = np.asarray(gif.convert("RGB")).astype(int)
            whole = whole_frame(data, int(indices[frame])).astype(int)
            assert drawn.shape == whole.shape
            assert (drawn[2, 2] == 255).all()
            differing = np.abs(drawn - whole).sum(axis=2) > 30  # beyond the palette's error
            # measured: 13-18 pixels of 335 340; a time not redrawn gives 224, a background
            # not restored 641
            assert differing.sum() <= 60, (frame, differing.sum())
        gif.seek(0)
        first = np.asarray(gif.convert("RGB")).astype(int)
        gif.seek(indices.size - 1)
        assert (np.abs(np.asarray(gif.convert("RGB")).astype(int) - first).sum(axis=2)
                > 30).mean() > 0.001, "the web moves"


def whole_frame(data, index: int) -> np.ndarray:
    """Snapshot ``index`` as the animation lays it out, drawn from scratch."""
    window = plots.zoom_window(data)
    fig = plots._figure(6.0, min(max(6.0 * window.aspect, 2.0), 6.0) + 0.9)
    fig.set_dpi(90)
    ax = fig.add_subplot()
    artist = plots.WebArtist(ax, data, window, legend=True)
    ax.set_title("t = 0.00 us", fontsize=9)
    fig.tight_layout()
    artist.show(index)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3]


def test_plots_handle_no_crepe_and_no_debonding(tmp_path: Path) -> None:
    result = make_result(n_snapshots=2)
    result.snapshot_bonded[:] = True
    save_run(result, make_analysis(crepe=False), tmp_path)
    data = load_run(tmp_path)
    window = plots.zoom_window(data)
    assert window.x0 <= -2e-3 and window.x1 > 0 and window.y0 < 0
    paths = plots.plot_all(data, tmp_path / "figures")
    assert all(p.stat().st_size > 0 for p in paths)


def test_zoom_window_contains_debonded_web(tmp_path: Path) -> None:
    save_run(make_result(), make_analysis(), tmp_path)
    data = load_run(tmp_path)
    w = plots.zoom_window(data)
    free = data.snapshot_position[~data.snapshot_bonded]
    assert np.all((free[:, 0] >= w.x0) & (free[:, 0] <= w.x1))
    assert np.all((free[:, 1] >= w.y0) & (free[:, 1] <= w.y1))
    assert w.x0 < 0 < w.x1 and w.y0 < 0


def test_with_real_analysis(tmp_path: Path) -> None:
    analysis_module = pytest.importorskip("crepe_model.analysis")
    result = make_result()
    analysis = analysis_module.analyse(result)
    save_run(result, analysis, tmp_path)
    data = load_run(tmp_path)
    assert set(analysis.scalars()) <= set(data.analysis)
    values = summary(result, analysis)
    json.dumps(values, allow_nan=False)
    assert values["creping_force_max"] == pytest.approx(analysis.creping_force_max)
    assert all(p.stat().st_size > 0 for p in plots.plot_all(data, tmp_path / "figures"))


def test_summary_counts_the_periods_the_profile_holds_and_warns_below_two() -> None:
    """A 2.3 mm profile holding one fold gave "wavelength 1.528 mm" without a word."""
    from crepe_model.results import crepe_periods, headline

    assert crepe_periods(np.linspace(0.0, 3e-3, 31), 1e-3) == pytest.approx(3.0)
    assert math.isnan(crepe_periods(np.linspace(0.0, 3e-3, 31), math.nan))
    assert math.isnan(crepe_periods(None, 1e-3))
    short = headline({"wavelength": 1.528e-3, "crepe_periods": 2.3 / 1.528})
    assert short[-1] == ("  note: the final profile holds 1.5 periods of this wavelength; a "
                         "longer web or run makes it surer")
    assert not any("note" in line for line in headline({"wavelength": 1e-3,
                                                         "crepe_periods": 3.0}))


def drawn(monkeypatch, draw) -> object:
    """The figure a plots function draws (instead of saving it)."""
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    draw()
    return figures[0]


def test_trends_keep_a_colour_per_combination_and_name_them_all(monkeypatch) -> None:
    """trends.png coloured each panel on its own (blue meant another combination in another
    row), labelled only the top row's lines, and drew Young's modulus in Pa with an offset."""
    series = {"web.youngs_modulus": {
        "wavelength": [("blade.angle = 80 deg", [1e9, 2e9], [1e-3, 2e-3])],
        "creping_force_mean": [("blade.angle = 85 deg", [1e9, 2e9], [500.0, 600.0]),
                               ("blade.angle = 80 deg", [1e9, 2e9], [400.0, 450.0])]}}
    fig = drawn(monkeypatch, lambda: plots.plot_trends(series, Path("trends.png")))
    top, bottom = fig.axes
    colour = {line.get_color() for line in top.lines}
    assert colour == {bottom.lines[1].get_color()} != {bottom.lines[0].get_color()}
    assert [t.get_text() for t in top.get_legend().get_texts()] == [
        "blade.angle = 80 deg", "blade.angle = 85 deg"]
    assert bottom.get_xlabel() == "web.youngs_modulus (MPa)"
    assert list(bottom.lines[0].get_xdata()) == [1000.0, 2000.0]


def test_trends_of_a_small_length_keep_their_ticks_apart(monkeypatch) -> None:
    """An amplitude of 0-20 um drawn in mm got ticks 0.0000, 0.0025, ... run together."""
    amplitudes = [0.0, 5e-6, 10e-6, 20e-6]
    series = {"forming_fabric.amplitude": {
        "stretch": [("", amplitudes, [0.205, 0.231, 0.242, 0.256])]}}
    fig = drawn(monkeypatch, lambda: plots.plot_trends(series, Path("trends.png")))
    fig.canvas.draw()
    low, high = fig.axes[0].get_xlim()
    ticks = [t for t in fig.axes[0].get_xticklabels() if low <= t.get_position()[0] <= high]
    assert 2 <= len(ticks) <= 5
    boxes = [t.get_window_extent() for t in ticks]
    assert all(a.x1 < b.x0 for a, b in zip(boxes, boxes[1:], strict=False))  # none overlap


def test_impact_marks_a_missing_pair_apart_from_an_impact_of_zero(monkeypatch) -> None:
    impacts = {"blade.angle": {"wavelength": 0.0, "stretch": 0.5}, "web.length": {"stretch": 0.2}}
    fig = drawn(monkeypatch, lambda: plots.plot_impact(impacts, Path("impact.png")))
    assert [t.get_text() for t in fig.axes[0].texts] == ["n/a"]  # web.length's wavelength


def test_a_wavelength_of_noise_is_not_called_a_crepe() -> None:
    """At creping ratio 0 a 0.35 um ripple (1% of h) was reported as a 0.427 mm crepe."""
    from crepe_model.results import crepe_formed, headline

    assert not crepe_formed(0.35e-6, 30e-6) and crepe_formed(10e-6, 30e-6)
    assert not crepe_formed(math.nan, 30e-6)
    lines = headline({"wavelength": 0.427e-3, "amplitude": 0.35e-6, "crepe_formed": False})
    assert lines[-1].startswith("  note: the amplitude is below a quarter of the web's")
    assert not any("note" in line for line in headline(
        {"wavelength": 1e-3, "amplitude": 1e-4, "crepe_formed": True}))


def test_a_fresh_run_converts_in_memory_to_what_its_file_reads_back(tmp_path: Path) -> None:
    from crepe_model.api import Run
    from crepe_model.results import as_run_data

    result, analysis = with_a_tensile_test(), make_analysis()
    digest = summary(result, analysis)
    save_run(result, analysis, tmp_path)
    write_summary(digest, tmp_path / "summary.json")
    saved, fresh = load_run(tmp_path), as_run_data(Run(result, analysis, digest))
    assert fresh.path is None and saved.summary == fresh.summary == json.loads(
        (tmp_path / "summary.json").read_text())
    for name in ("observables", "energies", "analysis", "scene", "blade", "run", "tensile",
                 "properties", "final_plastic"):
        a, b = getattr(saved, name), getattr(fresh, name)
        assert a.keys() == b.keys(), name
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{name}[{key}]")
            assert type(a[key]) is type(b[key]), f"{name}[{key}]"
    for name in ("time", "snapshot_time", "snapshot_position", "snapshot_bonded",
                 "final_position", "final_velocity", "final_bonded"):
        np.testing.assert_array_equal(getattr(saved, name), getattr(fresh, name))
    with pytest.raises(CrepeError, match="run = dict: expected a crepe_model.Run"):
        plots.plot_energy({}, tmp_path)


def make_tensile() -> SimpleNamespace:
    """Stand-in for a ``TensileResult``."""
    strain = np.linspace(0.0, 0.2, 30)
    position = np.column_stack([np.linspace(0.0, 1e-3, 11), np.zeros(11)])
    return SimpleNamespace(
        strain=strain, stress=9e6 * (strain / 0.2) ** 2 + 1e5, stretch=0.2,
        initial_modulus=5e6, inflection_strain=math.nan, relaxed_position=position,
        stretched_position=position * 1.2, residual_kinetic_fraction=1e-5,
        relaxation_time=1e-4, relaxation_wall_time=1.0, wall_time=2.0, pulling_speed=1.0,
        rate_extrapolated=True, quasi_static_change=0.01, start_stress=1e5,
        zero_load_strain=0.0)


def with_a_tensile_test() -> RunResult:
    """:func:`make_result` of a plastic web with a [tensile_test] and its curve."""
    result = make_result()
    given = {**SCENE, "web": {**SCENE["web"], "plasticity": {"plastic_modulus": "10 MPa",
                                                              "yield_stress": "3 MPa"}},
             "tensile_test": {}}
    result.scene, result.tensile = scene_from_dict(given), make_tensile()
    spec = result.scene
    result.tensile.stop_stress = (spec.tensile_test.stop_stress_ratio
                                  * spec.web.plasticity.yield_stress)
    return result


def test_every_dataset_of_the_records_names_its_unit(tmp_path: Path) -> None:
    result = with_a_tensile_test()
    save_run(result, make_analysis(), tmp_path)
    with h5py.File(tmp_path / RUN_FILE) as f:
        for name, element in f["observables"].items():
            expected = "J" if name.startswith("energy_") else (
                "m" if name == "delamination_length" else "N m-1")
            assert element["value"].attrs["unit"] == expected, name
            assert element["time"].attrs["unit"] == "s", name
        assert {name: f["analysis"][name].attrs["unit"] for name in f["analysis"]} == {
            "profile_s": "m", "profile_z": "m", "wavenumber": "m-1", "spectrum": "m"}
        assert {name: f["tensile"][name].attrs["unit"] for name in f["tensile"]} == {
            "strain": "1", "stress": "Pa", "relaxed_position": "m", "stretched_position": "m"}


def test_the_readme_documents_the_energy_ledger_and_the_balance_scale() -> None:
    from crepe_model.integrator import ENERGY_ROLES
    from crepe_model.results import headline

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    rows = {line.split("|")[1].strip(" `"): line.split("|")[2].strip()
            for line in readme.splitlines() if line.startswith("| `") and line.count("|") >= 5}
    for column, role in ENERGY_ROLES.items():
        assert rows.get(column) == role, column
    shown = headline({"energy_balance_error": 0.01})[0]
    assert "initial stored energy" in shown  # not "% of the work done": kinetic counts too


def test_plotting_into_a_folder_removes_another_run_s_figures(tmp_path: Path) -> None:
    (tmp_path / "tensile.png").write_bytes(b"an earlier run's test")
    (tmp_path / "notes.png").write_bytes(b"the user's own")
    save_run(make_result(), make_analysis(), tmp_path)
    drawn = plots.plot_all(load_run(tmp_path), tmp_path)
    assert not (tmp_path / "tensile.png").exists()  # this run has no tensile test
    assert (tmp_path / "notes.png").exists()  # not a figure plot_all draws
    assert all(path.exists() for path in drawn)


def test_tall_folds_too_far_apart_for_a_period_are_not_called_no_crepe(tmp_path) -> None:
    # Fig. 3.7 at creping ratio 0.1: folds of 0.1-0.17 mm, "no crepe formed"
    from crepe_model.analysis import dominant_wave
    from crepe_model.results import headline

    s = np.arange(0.0, 3.45e-3, 20e-6)
    z = 1.5e-4 * np.sin(np.pi * s / s[-1]) ** 2  # one fold as long as the profile
    wavenumber, spectrum, wavelength, amplitude = dominant_wave(s, z)
    assert math.isnan(wavelength)
    analysis = SimpleNamespace(**{**vars(make_analysis(crepe=False)), "profile_s": s,
                                  "profile_z": z, "wavenumber": wavenumber,
                                  "spectrum": spectrum})
    result = make_result()
    digest = summary(result, analysis)
    assert digest["crepe_formed"] is False and digest["wavelength"] is None  # as defined
    assert digest["fold_height"] == pytest.approx(7.5e-5)
    assert digest["folds_without_period"] is True
    assert any("further apart than a period" in line for line in headline(digest))
    save_run(result, analysis, tmp_path)
    title = plots.no_wavelength_title(load_run(tmp_path))
    assert title.startswith("no wavelength: folds 0.075 mm tall (1.5 h)")
    flat = summary(result, make_analysis(crepe=False))
    assert flat["folds_without_period"] is False


def test_a_comparison_with_no_laboratory_file_is_refused(tmp_path: Path) -> None:
    import crepe_model

    save_run(make_result(), make_analysis(), tmp_path)  # it raised IndexError
    for lab in ([], ()):
        with pytest.raises(CrepeError, match=r"^lab = (\[\]|\(\)): expected at least one "
                           "laboratory CSV file"):
            crepe_model.compare_to_lab(tmp_path, lab)


def test_a_run_rounded_to_whole_steps_did_not_end_early() -> None:
    """A full run takes round(duration / dt) steps, so it can reach up to half a step short
    of its duration: that is no early end (the note said the whole web had debonded)."""
    from crepe_model.results import ended_early_note

    dt = 80e-6 / 1000.4  # a full run: 1000 steps, 0.4 of a step short of the duration
    full = {"simulated_time": 1000 * dt, "duration": 80e-6, "time_step": dt, "steps": 1000}
    assert full["simulated_time"] < 80e-6 * (1.0 - 1e-9)
    assert ended_early_note(full) == []
    early = dict(full, simulated_time=600 * dt, steps=600)
    assert ended_early_note(early) == [
        "  note: creping ended at 47.98 us of the 80 us duration: the whole web had debonded "
        "(simulated_time)"]


def test_the_summary_gives_crepes_per_length_and_the_stretch_s_stop_load() -> None:
    """The mill counts crepes per cm or inch; the stretch is the strain at the stop load."""
    from crepe_model.results import headline

    result = with_a_tensile_test()
    values = summary(result, make_analysis())
    assert values["crepe_frequency"] == pytest.approx(4000.0)  # 1 / (0.25 mm)
    assert values["tensile_start_stress"] == 1e5 and values["zero_load_strain"] == 0.0
    stop = result.scene.tensile_test.stop_stress_ratio * result.scene.web.plasticity.yield_stress
    assert values["tensile_stop_stress"] == pytest.approx(stop)
    assert values["tensile_stop_tension"] == pytest.approx(stop * 50e-6)
    lines = {line.split()[0]: line for line in headline(values)}
    assert lines["crepe_frequency"].endswith("4000 crepes/m (40 per cm, 101.6 per inch)")
    assert lines["stretch"].endswith(
        f"20 % at the stop load {stop / 1e6:.4g} MPa ({stop * 50e-6:.4g} N/m)")
    assert summary(make_result(), make_analysis(crepe=False))["crepe_frequency"] is None


def test_tensile_and_spectrum_figures_name_the_stop_load_and_crepes_per_mm(monkeypatch) -> None:
    result = with_a_tensile_test()
    tensile = drawn(monkeypatch, lambda: plots.plot_tensile(result, Path(".")))
    stop = result.scene.tensile_test.stop_stress_ratio * result.scene.web.plasticity.yield_stress
    labels = [t.get_text() for t in tensile.axes[0].get_legend().get_texts()]
    assert (f"stretch 20% at the stop load {stop / 1e6:.3g} MPa ({stop * 50e-6:.3g} N/m)"
            in labels)
    spectrum = drawn(monkeypatch, lambda: plots.plot_spectrum(
        run_data(result, make_analysis()), Path(".")))
    assert spectrum.axes[1].get_xlabel() == "wavenumber 1/wavelength (crepes per mm)"


def test_trends_say_how_many_points_had_no_value(monkeypatch) -> None:
    series = {"blade.angle": {"stretch": [("", [1.4, 1.5], [0.2, 0.25])]}}
    fig = drawn(monkeypatch, lambda: plots.plot_trends(
        series, Path("trends.png"), {"wavelength": 3, "stretch": 0}, 4))
    assert [t.get_text() for t in fig.texts] == [
        "of 4 points, without a value (not drawn): wavelength 3"]


def test_crepe_plot_says_when_the_gif_shows_only_some_of_the_snapshots(tmp_path: Path,
                                                                          capsys) -> None:
    # 80 frames of 1002 snapshots, without a word
    from crepe_model.cli import main

    for count, note in ((200, "crepe.gif shows 80 of the 200 snapshots, evenly spaced (about "
                               "one in 2.5); run.h5 holds them all"), (5, None)):
        folder = tmp_path / str(count)
        save_run(make_result(n_snapshots=count), make_analysis(), folder)
        assert main(["plot", str(folder)]) == 0
        lines = capsys.readouterr().out.splitlines()
        after = lines[lines.index(str(folder / "crepe.gif")) + 1:]
        assert (after[:1] == [note]) if note else not any("snapshots" in line for line in after)
        with Image.open(folder / "crepe.gif") as gif:
            assert gif.n_frames == min(count, 80)
