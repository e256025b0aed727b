"""What a researcher using the Python API from a notebook meets: a saved run's scene re-run
with overrides, Ctrl-C in a loop, plots of a fresh run, errors by their names."""

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import creping_dict, kernel_interrupt_at_chunk

import crepe_model
from crepe_model import api
from crepe_model.scene import load_scene, resolved_dict, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
FIG3_7 = ROOT / "examples" / "scenes" / "fig3_7_creping_ratio.toml"
QUICK = {"process.creping_ratio": 0.1, "numerics.duration": "4 us", "tensile_test": False}


@pytest.fixture(scope="module")
def fig3_7_saved(tmp_path_factory) -> Path:
    """The Fig. 3.7 scene, briefly (4 us, no tensile test), saved with its plots."""
    out = tmp_path_factory.mktemp("fig3_7") / "run"
    crepe_model.run(FIG3_7, QUICK, out, plots=True, progress=False)
    return out


@pytest.mark.parametrize("overrides", [{"web.thickness": "60 um"},
                                       {"process.yankee_speed": "25 m/s"}])
def test_a_saved_run_s_given_scene_reruns_as_its_file_does(fig3_7_saved, overrides):
    # the resolved dict kept 0.01 h of the old h (critical_separation 3e-7), and a new
    # yankee_speed was refused: the resolved dict holds creping_ratio and reel_speed both
    data = crepe_model.load_run(fig3_7_saved)
    again = scene_from_dict(data.given_scene, overrides=overrides)
    assert again == load_scene(FIG3_7, {**QUICK, **overrides})
    with pytest.raises(crepe_model.SceneError, match=r"resolved scene dict .* given_scene"):
        scene_from_dict(data.scene, overrides=overrides)
    assert scene_from_dict(data.scene) == load_scene(FIG3_7, QUICK)  # as it is, still fine


def test_the_given_scene_leaves_scene_equality_and_hash_alone():
    a = load_scene(FIG3_7, {"web.viscosity": 20})  # the file's "20 Pa*s", given otherwise
    b = load_scene(FIG3_7)
    assert a.given != b.given and a == b and hash(a) == hash(b)
    assert a.given["web"]["viscosity"] == 20
    assert scene_from_dict(resolved_dict(a)).given is None  # a resolved dict gives none


def test_ctrl_c_is_not_swallowed_by_a_notebook_s_except_exception(tmp_path, monkeypatch):
    assert issubclass(crepe_model.UserInterruptError, KeyboardInterrupt)
    assert not issubclass(crepe_model.UserInterruptError, Exception)
    monkeypatch.setattr(api, "progress_bar", kernel_interrupt_at_chunk(5))
    went_on = []
    with pytest.raises(crepe_model.UserInterruptError, match="goes on from there") as stopped:
        for angle in ("80 deg", "85 deg"):
            try:
                crepe_model.run(creping_dict(duration="20 us"), {"blade.angle": angle},
                                output_dir=tmp_path / angle)
            except Exception:  # noqa: BLE001 - what the notebook loop does
                went_on.append(angle)
    assert not went_on
    # what it carries survives the message that says where the records are
    assert stopped.value.partial is not None and stopped.value.state is not None
    assert (tmp_path / "80 deg" / "interrupted" / "checkpoint.pkl").is_file()


def test_the_plots_take_a_fresh_run_as_they_take_a_saved_one(fig3_7_saved, tmp_path):
    from crepe_model import plots

    outcome = crepe_model.run(FIG3_7, QUICK, progress=False)
    assert plots.plot_energy(outcome, tmp_path) == [tmp_path / "energy.png"]
    drawn = plots.plot_all(outcome, tmp_path / "all")
    assert {path.name for path in drawn} == {
        path.name for path in fig3_7_saved.iterdir() if path.name in plots.RUN_FIGURES}
    assert not (tmp_path / "all" / "run.h5").exists()  # converted in memory
    fresh, saved = outcome.data(), crepe_model.load_run(fig3_7_saved)
    assert fresh.summary == outcome.summary
    assert saved.summary == json.loads((fig3_7_saved / "summary.json").read_text())
    assert fresh.given_scene == saved.given_scene and fresh.scene == saved.scene
    np.testing.assert_array_equal(fresh.snapshot_position, saved.snapshot_position)


def test_the_errors_are_named_by_the_package():
    for name in ("CrepeError", "SceneError", "SimulationError", "UserInterruptError"):
        assert getattr(crepe_model, name) is getattr(crepe_model.errors, name)


def test_an_unstable_time_step_is_a_scene_error_before_the_first_step(tmp_path):
    # it was a SimulationError, though the README calls it a scene error
    with pytest.raises(crepe_model.SceneError, match=r"time_step = 1e-08 s is above the "
                       "stability limit"):
        crepe_model.run(creping_dict(), {"numerics.time_step": "10 ns"}, tmp_path / "out",
                        progress=False)
    assert not (tmp_path / "out" / "failed").exists()  # refused: nothing was computed


def test_crepe_check_reports_an_unstable_time_step_as_a_refusal(tmp_path, capsys):
    from conftest import to_toml

    from crepe_model.cli import main

    path = tmp_path / "scene.toml"
    path.write_text(to_toml(creping_dict(time_step="10 ns")))
    assert main(["check", str(path)]) == 2
    shown = capsys.readouterr()
    assert "time step: 1e-08 s (given)" in shown.out  # the check is printed, then refused
    assert "cost: not measured: the run would be refused for its time step" in shown.out
    assert "memory: " in shown.out and "(fits)" in shown.out
    assert "error: " in shown.err and "above the stability limit" in shown.err


def test_the_summary_says_when_creping_ended(fig3_7_saved):
    from crepe_model.results import headline

    digest = crepe_model.load_run(fig3_7_saved).summary
    assert digest["simulated_time"] == pytest.approx(digest["steps"] * digest["time_step"])
    assert digest["simulated_time"] == pytest.approx(4e-6)
    assert any(line.split()[0] == "simulated_time" for line in headline(digest))
    early = headline({"simulated_time": 193.5e-6, "duration": 300e-6})
    assert early[-1] == ("  note: creping ended at 193.5 us of the 300 us duration: the whole "
                         "web had debonded (simulated_time)")


def test_the_package_s_warnings_point_at_the_caller():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        crepe_model.load_scene(FIG3_7, {"web.density": 0.5})  # a bare 0.5: in kg/m3
    assert caught and all(Path(w.filename) == Path(__file__) for w in caught), \
        [(w.filename, w.lineno) for w in caught]


def test_overrides_of_a_scene_made_from_a_resolved_one_point_at_the_given_scene():
    scene = scene_from_dict(resolved_dict(load_scene(FIG3_7)))
    assert scene.given is None
    with pytest.raises(crepe_model.SceneError, match=re.escape(
            "run(load_run(DIR).given_scene, overrides)")):
        crepe_model.run(scene, {"web.thickness": "60 um"})
