"""Long runs and big records: the memory they peak at against what ``crepe check`` and the
refusal estimate, and saving them where the disk is full or another run was saved before."""

import errno
import subprocess
import sys
import tracemalloc
from pathlib import Path

import h5py
import pytest
from conftest import creping_dict, kernel_interrupt_at_chunk

from crepe_model.errors import CrepeError
from crepe_model.integrator import RECORDED_SERIES, recorder_sizes, steps_per
from crepe_model.memory import record_bytes, system_bytes
from crepe_model.results import RUN_FIGURES, RUN_FILE, load_run, save_run, write_summary
from crepe_model.scene import scene_from_dict
from crepe_model.simulate import run_scene


def snapshot_heavy_scene():
    """101 particles for 3 us with a snapshot every step: 3000 snapshots, 5 MB of records,
    ten times the particle system."""
    return scene_from_dict(creping_dict(duration="3 us", time_step="1 ns",
                                        snapshot_interval="1 ns", record_interval="0.1 us"))


def test_a_run_with_many_snapshots_peaks_at_the_memory_its_records_are_estimated_at():
    # the records were copied out of the recorder at the end of the run: twice the estimate
    scene = snapshot_heavy_scene()
    run_scene(scene)  # compiled (or loaded from the cache) outside the measurement
    numerics = scene.numerics
    n_steps = steps_per(numerics.duration, numerics.time_step)
    rows, shots = recorder_sizes(n_steps, steps_per(numerics.record_interval,
                                                    numerics.time_step), 1)
    estimate = (record_bytes(scene.particle_count, rows, shots, RECORDED_SERIES)
                + system_bytes(scene))
    tracemalloc.start()
    try:
        result = run_scene(scene)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert result.snapshot_time.size == shots - 1  # every step and the start
    assert peak <= 1.25 * estimate, (peak, estimate)


def test_saving_a_big_run_peaks_at_about_its_records(tmp_path):
    # the bonded flags were converted twice more on the way to run.h5
    result = run_scene(snapshot_heavy_scene())
    snapshots = result.snapshot_position.nbytes + result.snapshot_bonded.nbytes
    tracemalloc.start()
    try:
        save_run(result, None, tmp_path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak <= 0.05 * snapshots, (peak, snapshots)
    with h5py.File(tmp_path / RUN_FILE) as f:  # the H5MD layout the README gives
        assert f["particles/web/position/value"].shape == result.snapshot_position.shape
        assert (f["particles/web/bonded/value"][()] == result.snapshot_bonded).all()


def short_scene():
    """A 1 us run of the small scene, its web at the blade from the start."""
    data = creping_dict(duration="1 us", snapshot_interval="1 us")
    data["blade"]["initial_gap"] = "5 um"
    return scene_from_dict(data)


def short_run():
    """The records of :func:`short_scene`."""
    return run_scene(short_scene())


def full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_full_disk_is_one_clear_error_naming_the_file_and_the_space(tmp_path, monkeypatch):
    # it was HDF5's own report over two lines ("Can't close file (file write failed: time =
    # ..."), or "[Errno 28] No space left on device" naming no file for the summary
    from crepe_model import results

    result = short_run()
    monkeypatch.setattr(results.h5py, "File", full_disk)
    with pytest.raises(CrepeError) as caught:
        save_run(result, None, tmp_path)
    message = str(caught.value)
    assert message.startswith(f"{tmp_path / RUN_FILE}: cannot write it, the disk is full")
    assert "it needs about " in message and " MiB are free in " in message
    assert "\n" not in message
    monkeypatch.setattr(Path, "write_text", full_disk)
    with pytest.raises(CrepeError, match=r"summary.json: cannot write it, the disk is full \("
                       r"[0-9.e+]+ MiB are free in "):
        write_summary({"steps": 1}, tmp_path / "summary.json")
    assert list(tmp_path.iterdir()) == []  # no temporary files left


def test_saving_a_run_removes_the_figures_of_the_run_saved_there_before(tmp_path):
    # crepe run -o DIR with another scene, without --plots: the first run's figures stayed
    result = short_run()
    for name in RUN_FIGURES:
        (tmp_path / name).write_bytes(b"drawn from the run saved here before")
    (tmp_path / "notes.png").write_bytes(b"the user's own")
    save_run(result, None, tmp_path)
    assert sorted(path.name for path in tmp_path.iterdir()) == ["notes.png", RUN_FILE]
    assert load_run(tmp_path).time.size == result.time.size


def test_a_checkpoint_on_a_full_disk_says_how_much_it_needed(tmp_path, monkeypatch):
    # a Ctrl-C on a full disk ended in "[Errno 28] No space left on device", naming no file
    from crepe_model.checkpoint import save_checkpoint
    from crepe_model.simulate import creping_stage

    state = creping_stage(short_scene())
    monkeypatch.setattr(Path, "write_bytes", full_disk)
    with pytest.raises(CrepeError, match=r"checkpoint.pkl: cannot write it, the disk is full "
                       r"\(it needs about [0-9.e+]+ MiB, [0-9.e+]+ MiB are free in "):
        save_checkpoint(state, tmp_path / "checkpoint.pkl")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("failing", ["records", "checkpoint"])
def test_a_stop_on_a_full_disk_says_it_was_stopped_and_what_is_kept(tmp_path, monkeypatch,
                                                                     failing):
    # the stop's message was only the disk error: not that the run was stopped, nor that the
    # run.h5 saved before was kept (and the command exited 2, not 130)
    import crepe_model
    from crepe_model import api, results
    from crepe_model.errors import UserInterruptError

    data = creping_dict(duration="20 us")
    out = tmp_path / "out"
    crepe_model.run(data, output_dir=out, progress=False)
    earlier = (out / RUN_FILE).read_bytes()

    monkeypatch.setattr(api, "progress_bar", kernel_interrupt_at_chunk(3))
    if failing == "records":
        monkeypatch.setattr(results.h5py, "File", full_disk)
    else:
        monkeypatch.setattr(Path, "write_bytes", full_disk)  # how the checkpoint is written
    with pytest.raises(UserInterruptError) as caught:
        crepe_model.run(data, output_dir=out)
    message = str(caught.value)
    assert message.startswith("interrupted at t = "), message
    assert "the disk is full" in message and "Traceback" not in message
    if failing == "records":
        assert message.endswith(f"; so what was computed up to the stop is not kept; "
                                f"{out / RUN_FILE}, of the run before, is left as it was"), message
        assert not (out / "interrupted").exists()
    else:
        assert f"is in {out / 'interrupted' / RUN_FILE}" in message
        assert "; but its checkpoint is not: " in message and message.endswith(
            "--resume cannot go on from this stop"), message
    assert (out / RUN_FILE).read_bytes() == earlier


def test_a_stop_after_creping_on_a_full_disk_says_what_is_kept(tmp_path, monkeypatch):
    import crepe_model
    from crepe_model import api
    from crepe_model.errors import UserInterruptError

    data = creping_dict(duration="20 us")
    out = tmp_path / "out"
    crepe_model.run(data, output_dir=out, progress=False)

    def stopped(result):
        raise KeyboardInterrupt

    monkeypatch.setattr(api, "analysed", stopped)
    monkeypatch.setattr(Path, "write_bytes", full_disk)
    with pytest.raises(UserInterruptError) as caught:
        crepe_model.run(data, output_dir=out, progress=False)
    message = str(caught.value)
    assert message.startswith("interrupted after creping had finished (t = "), message
    assert "the disk is full" in message and message.endswith(
        f"; so the finished creping is not kept; {out / RUN_FILE}, of the run before, is left "
        "as it was"), message


def test_saving_a_run_without_plots_does_not_import_matplotlib(tmp_path):
    # write_run_data imported crepe_model.plots (and matplotlib, 0.5-2 s) only for the names
    # of the figures it removes
    script = (
        "import sys\n"
        "from conftest import creping_dict\n"
        "import crepe_model\n"
        f"crepe_model.run(creping_dict(duration='2 us'), output_dir={str(tmp_path / 'out')!r},"
        " progress=False)\n"
        "print('matplotlib' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=Path(__file__).parent, timeout=600)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / RUN_FILE).is_file()
    assert done.stdout.split()[-1] == "False"
