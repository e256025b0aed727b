"""Ctrl-C (SIGINT): a run keeps what it computed, a sweep keeps its finished points, and the
command says so and exits with status 130, without a traceback."""

import json
import os
import re
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import (
    constant_fast_table,
    crepe,
    creping_dict,
    interrupt_at_chunk,
    small_scene_toml,
    start_crepe,
)

from crepe_model.errors import UserInterruptError
from crepe_model.scene import load_scene, scene_from_dict
from crepe_model.simulate import run_scene

TABLE3_1_BASE = Path(__file__).parents[1] / "examples" / "scenes" / "table3_1_base.toml"
TIMINGS = {"wall_time", "compile_time", "particle_steps_per_second", "tensile_wall_time",
           "relaxation_wall_time"}  # summary keys that differ between two runs of one scene


def test_an_interrupted_run_keeps_its_records_up_to_the_stop():
    scene = scene_from_dict(creping_dict(duration="20 us"))
    progress, calls = interrupt_at_chunk(5)
    with pytest.raises(UserInterruptError, match=r"interrupted at t = .* s of 2e-05 s") as caught:
        run_scene(scene, progress=progress)
    partial = caught.value.partial
    assert partial.steps == calls[-1]  # every step the loop ran before the stop is recorded
    assert 0 < partial.time[-1] < 20e-6
    assert partial.time.size > 1 and partial.snapshot_position.shape[0] >= 1
    assert np.all(np.isfinite(partial.final_position))


def small_tensile_scene():
    return load_scene(TABLE3_1_BASE, {"web.length": "2 mm", "numerics.particles": 51,
                                      "numerics.duration": "150 us",
                                      "numerics.time_step": "auto"})


def test_ctrl_c_in_the_threaded_pulls_stops_them_and_keeps_the_creping_run(monkeypatch):
    """SIGINT while the automatic test's three pulls run in their threads: the main thread
    hears it, the pulling threads stop at their next sample, the creping run is kept."""
    from crepe_model import tensile

    monkeypatch.setenv(tensile.PULL_THREADS, "2")
    pulls, sent, sending = [], threading.Event(), threading.Lock()
    init, carry_on = tensile.Pull.__init__, tensile.Pull.carry_on

    def init_and_keep(self, *args):
        init(self, *args)
        pulls.append(self)

    def carry_on_then_ctrl_c(self, samples):
        with sending:  # one Ctrl-C, soon after the first pull has started
            if threading.current_thread() is not threading.main_thread() and not sent.is_set():
                sent.set()
                threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
        carry_on(self, samples)

    monkeypatch.setattr(tensile.Pull, "__init__", init_and_keep)
    monkeypatch.setattr(tensile.Pull, "carry_on", carry_on_then_ctrl_c)
    # Python's own Ctrl-C handler, even where this process was started with SIGINT ignored
    # (a background job of a non-interactive shell)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(UserInterruptError, match="during the tensile test") as caught:
            run_scene(small_tensile_scene())
    finally:
        signal.signal(signal.SIGINT, previous)
    partial = caught.value.partial
    assert partial.tensile is None and partial.steps > 0
    assert sent.is_set() and len(pulls) == 3
    assert all(pull.stopped.is_set() for pull in pulls)
    # none was pulled to its stop stress: they were stopped, not waited for
    assert all(pull.stresses[-1] < pull.stop_stress for pull in pulls)
    assert not [t for t in threading.enumerate() if t.name.startswith("ThreadPoolExecutor")]


def test_a_stopped_pull_takes_no_further_sample():
    from crepe_model import tensile
    from crepe_model.simulate import run_creping

    scene = small_tensile_scene()
    system, _ = run_creping(scene)
    ready = tensile.relaxed_sheet(system, scene)
    pull = tensile.Pull(ready.sheet, scene, 2.0, ready.stop_stress, ready.dt, ready.limit)
    pull.carry_on(3)
    pull.stopped.set()
    with pytest.raises(UserInterruptError, match="was stopped"):
        pull.carry_on(10)
    assert len(pull.strains) == 3


def wait_for(condition, what: str, seconds: float = 300.0) -> None:
    deadline = time.time() + seconds
    while not condition():
        assert time.time() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def run_has_progressed(progress: str) -> bool:
    """A run's progress bar shows simulated time past 0."""
    return "t=" in progress and "t=0.0/" not in progress[-80:]


def stop_once_running(proc: subprocess.Popen, stop: int,
                      ready: Callable[[str], bool] = run_has_progressed) -> str:
    """Send ``stop`` once the progress bar on stderr is ``ready``; its stderr."""
    progress = []  # the bar's output, read as it comes
    reader = threading.Thread(target=lambda: progress.extend(iter(
        lambda: proc.stderr.read(1), "")), daemon=True)
    reader.start()
    wait_for(lambda: ready("".join(progress)), "the command to make progress")
    proc.send_signal(stop)
    proc.wait(timeout=60)
    reader.join(timeout=10)
    return "".join(progress)


def assert_same_summary(got: Path, expected: Path) -> None:
    """Two runs' summaries agree in everything but their timings."""
    a, b = (json.loads((d / "summary.json").read_text()) for d in (got, expected))
    assert {k: v for k, v in a.items() if k not in TIMINGS} == {
        k: v for k, v in b.items() if k not in TIMINGS}


@pytest.mark.parametrize("stop, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_crepe_run_interrupted_saves_what_it_computed(tmp_path, stop, status):
    """Ctrl-C, or SIGTERM as a batch scheduler sends it at its time limit."""
    scene = tmp_path / "long.toml"
    scene.write_text(small_scene_toml(duration="20 ms", yankee_speed="0.02 m/s"))
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.h5").write_bytes(b"an earlier good run")
    proc = start_crepe("run", scene, "-o", out)
    stderr = stop_once_running(proc, stop)
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    assert "interrupted at t = " in stderr and str(out / "interrupted" / "run.h5") in stderr
    assert (out / "run.h5").read_bytes() == b"an earlier good run"
    stopped = json.loads((out / "interrupted" / "summary.json").read_text())
    assert stopped["interrupted"].startswith("interrupted at t = ")
    assert 0 < stopped["steps"] < round(20e-3 / stopped["time_step"])
    plotted = crepe("plot", out / "interrupted")
    assert plotted.returncode == 0, plotted.stderr


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_an_interrupted_sweep_stops_its_workers_and_resumes(tmp_path):
    (tmp_path / "base.toml").write_text(small_scene_toml("creping_ratio = 0.3",
                                                         yankee_speed="0.02 m/s"))
    sweep = tmp_path / "sweep.toml"  # one short point, which finishes; three long ones
    sweep.write_text('base = "base.toml"\n[vary]\n'
                     '"numerics.duration" = ["8 us", "20 ms"]\n'
                     '"adhesive.mode_II_energy" = [50, 100]\n')
    out = tmp_path / "out"
    points = out / "points"
    proc = start_crepe("sweep", sweep, "-o", out, "--workers", "2", start_new_session=True)
    wait_for(lambda: len(list(points.glob("*.json"))) >= 1, "the short points to be stored")
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    stored = len(list(points.glob("*.json")))
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert f"sweep interrupted: {stored} of 4 points are stored in {points}" in stderr
    assert not list(points.glob(".*.tmp"))
    # the tables of what is stored are written, row for row
    assert f"the tables of the {stored} stored points are in {out}" in stderr
    with (out / "points.csv").open() as table:
        assert len(table.read().strip().splitlines()) == 1 + stored
    wait_for(lambda: not group_alive(proc.pid), "the workers to end", 10.0)  # none left over
    sweep.write_text(sweep.read_text().replace('"20 ms"', '"10 us"'))  # the rest, short now
    again = crepe("sweep", sweep, "-o", out, "--workers", "2")
    assert again.returncode == 0, again.stderr
    computed = 4 - stored
    assert again.stdout.strip().splitlines()[-1] == (
        f"points: total 4, computed {computed}, cached {stored}")


def assert_same_run(resumed, whole):
    """Every record of the resumed run is the uninterrupted run's, to the last bit."""
    assert resumed.steps == whole.steps
    for name in ("time", "creping_force", "delamination_length", "snapshot_time",
                 "snapshot_position", "final_position", "final_velocity"):
        assert np.array_equal(getattr(resumed, name), getattr(whole, name)), name
    for name, column in whole.energies.items():
        assert np.array_equal(resumed.energies[name], column), name


def test_a_run_ends_at_the_same_step_however_its_chunks_are_cut():
    """The end at full debonding was looked for at chunk ends, and chunks are cut by wall
    time: a loaded machine, a stop and resume or a paused process ended the run at another
    step, with other records (Fig. 3.7: 198000, 198160 or 198560 steps, stretch 19.14% or
    18.91%)."""
    from crepe_model.simulate import collect_result, drive, start_run
    from crepe_model.system import build_creping_system
    from crepe_model.timestep import choose_time_step

    scene = scene_from_dict(creping_dict(duration="150 us"))  # debonded at about 100 us

    def run(chunk_divisor: int):
        system = build_creping_system(scene)
        dt, limit = choose_time_step(system, scene.numerics.time_step)
        numerics = scene.numerics
        state = start_run(system, scene, numerics.duration, dt, limit, numerics.record_interval,
                          numerics.snapshot_interval, until_debonded=True)
        state.chunk = state.chunk // chunk_divisor + 1  # as a busy machine cuts them
        drive(state)
        return collect_result(state)

    whole = run(1)
    assert whole.steps < round(150e-6 / whole.time_step)  # it ended at full debonding
    assert_same_run(run(7), whole)


def test_a_run_resumed_from_its_checkpoint_gives_the_uninterrupted_records(tmp_path):
    from crepe_model.checkpoint import load_checkpoint, save_checkpoint

    scene = scene_from_dict(creping_dict(duration="20 us"))
    whole = run_scene(scene)
    progress, _ = interrupt_at_chunk(40)
    with pytest.raises(UserInterruptError) as caught:
        run_scene(scene, progress=progress)
    path = save_checkpoint(caught.value.state, tmp_path / "checkpoint.pkl")
    resumed = run_scene(scene, resume=load_checkpoint(path, scene))
    assert_same_run(resumed, whole)


@pytest.mark.parametrize("stage", ["creping", "tensile"])
def test_a_run_stopped_in_either_stage_resumes_to_the_same_tensile_curve(monkeypatch, stage):
    from crepe_model import tensile

    scene = load_scene(TABLE3_1_BASE, {"web.length": "2 mm", "numerics.particles": 51,
                                       "numerics.duration": "150 us",
                                       "numerics.time_step": "auto",
                                       "tensile_test.pulling_speed": "4 m/s"})
    whole = run_scene(scene)
    progress = None
    if stage == "creping":
        progress, _ = interrupt_at_chunk(30)
    else:  # Ctrl-C at the pull's fifth sample (a given speed pulls in this thread)
        carry_on = tensile.Pull.carry_on

        def carry_on_until_ctrl_c(self, samples):
            if len(self.strains) == 5 and not getattr(self, "interrupted", False):
                self.interrupted = True
                raise KeyboardInterrupt
            carry_on(self, samples)

        monkeypatch.setattr(tensile.Pull, "carry_on", carry_on_until_ctrl_c)
    with pytest.raises(UserInterruptError) as caught:
        run_scene(scene, progress=progress)
    monkeypatch.undo()
    assert (caught.value.partial.tensile is None) and caught.value.state is not None
    resumed = run_scene(scene, resume=caught.value.state)
    assert_same_run(resumed, whole)
    assert np.array_equal(resumed.tensile.strain, whole.tensile.strain)
    assert np.array_equal(resumed.tensile.stress, whole.tensile.stress)


def test_a_checkpoint_is_refused_for_another_scene_other_code_or_a_bad_file(tmp_path,
                                                                             monkeypatch):
    from crepe_model import checkpoint
    from crepe_model.errors import CrepeError

    scene = scene_from_dict(creping_dict(duration="20 us"))
    progress, _ = interrupt_at_chunk(3)
    with pytest.raises(UserInterruptError) as caught:
        run_scene(scene, progress=progress)
    path = checkpoint.save_checkpoint(caught.value.state, tmp_path / "checkpoint.pkl")
    other = scene_from_dict(creping_dict(duration="30 us"))
    with pytest.raises(CrepeError, match="made for another scene"):
        checkpoint.load_checkpoint(path, other)
    with pytest.raises(CrepeError, match="no checkpoint here"):
        checkpoint.load_checkpoint(tmp_path / "none.pkl", scene)
    (tmp_path / "bad.pkl").write_bytes(b"not a pickle")
    with pytest.raises(CrepeError, match="not a crepe_model checkpoint"):
        checkpoint.load_checkpoint(tmp_path / "bad.pkl", scene)
    from crepe_model.effects import compiled

    monkeypatch.setattr(compiled, "source_tree_hash", lambda every_module: "0123456789abcdef")
    with pytest.raises(CrepeError, match="made by other code"):
        checkpoint.load_checkpoint(path, scene)


@pytest.fixture
def unstopped(tmp_path) -> tuple[Path, Path]:
    """A 6 ms scene (a few seconds: the progress bar shows from 2 s on) and the results
    directory of its unstopped run."""
    scene = tmp_path / "scene.toml"
    scene.write_text(small_scene_toml(duration="6 ms", yankee_speed="0.1 m/s"))
    whole = crepe("run", scene, "-o", tmp_path / "whole")
    assert whole.returncode == 0, whole.stderr
    return scene, tmp_path / "whole"


def test_crepe_run_resume_goes_on_to_the_records_of_an_unstopped_run(tmp_path, unstopped):
    scene, whole = unstopped
    out = tmp_path / "out"
    proc = start_crepe("run", scene, "-o", out)
    stderr = stop_once_running(proc, signal.SIGINT)
    assert proc.returncode == 130 and "with --resume goes on from there" in stderr
    resumed = crepe("run", scene, "-o", out, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert not (out / "interrupted").exists()  # superseded by the whole run
    assert_same_summary(out, whole)
    again = crepe("run", scene, "-o", out, "--resume")
    assert again.returncode == 2 and "no checkpoint here" in again.stderr
    assert "Traceback" not in again.stderr


def test_a_killed_run_resumes_from_its_periodic_checkpoint(tmp_path, unstopped):
    """SIGKILL leaves no chance to save: --checkpoint-every saves as the run goes."""
    scene, whole = unstopped
    out = tmp_path / "out"
    proc = start_crepe("run", scene, "-o", out, "--checkpoint-every", "0.2 s")
    wait_for(lambda: (out / "checkpoint.pkl").exists(), "a periodic checkpoint")
    proc.kill()
    proc.communicate(timeout=60)
    assert not (out / "run.h5").exists()
    resumed = crepe("run", scene, "-o", out, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert not (out / "checkpoint.pkl").exists()  # superseded by the whole run
    assert_same_summary(out, whole)


def test_a_bad_checkpoint_interval_is_refused_before_the_run(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(small_scene_toml())
    for value, words in (("5 kg", "a time"), ("0 s", "a positive time")):
        done = crepe("run", scene, "-o", tmp_path / "out", "--checkpoint-every", value)
        assert done.returncode == 2 and "--checkpoint-every" in done.stderr, done.stderr
        assert words in done.stderr and "Traceback" not in done.stderr
        assert not (tmp_path / "out" / "run.h5").exists()


def test_an_interrupted_table_error_resumes_from_its_finished_runs(tmp_path):
    table, report, work = tmp_path / "window.json", tmp_path / "error.md", tmp_path / "work"
    constant_fast_table(table)
    command = ("unit", "table-error", table, "--points", "3", "--workers", "1", "-o", report,
               "--work-dir", work)
    proc = start_crepe(*command)
    stderr = stop_once_running(proc, signal.SIGINT,
                               lambda progress: re.search(r" [12]/3 \[", progress))
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and not report.exists()
    stored = re.search(r"table-error interrupted: (\d) of 3 model runs are stored in (.+); the "
                       r"same command resumes without computing them again", stderr)
    assert stored and stored.group(2) == str(work / "points"), stderr
    kept = int(stored.group(1))
    assert 1 <= kept < 3 and len(list((work / "points").glob("*.json"))) == kept
    assert not list((work / "points").glob(".*.tmp"))
    again = crepe(*command)
    assert again.returncode == 0, again.stderr
    assert f"3 model runs ({3 - kept} computed, {kept} stored in {work / 'points'})" in again.stdout
    assert re.search(r"^\| creping_force \| .+ \| 3 \|$", again.stdout, re.M)


@pytest.mark.parametrize("stage, stop, status", [("analysis", signal.SIGINT, 130),
                                                 ("save", signal.SIGTERM, 143),
                                                 ("plots", signal.SIGINT, 130)])
def test_a_stop_after_creping_keeps_the_finished_creping_for_resume(tmp_path, monkeypatch,
                                                                     capsys, stage, stop,
                                                                     status):
    """Ctrl-C or SIGTERM once creping had finished, while the run was analysed or saved,
    printed only "interrupted" and kept nothing (for a big web that lasts many seconds, where
    a batch time limit may land). Now the finished creping is kept, and --resume only
    analyses and saves it; a stop while the plots are drawn keeps the saved run."""
    from conftest import to_toml

    from crepe_model import api, plots, results, simulate
    from crepe_model.cli import main

    scene = tmp_path / "scene.toml"
    scene.write_text(to_toml(creping_dict(duration="20 us")))
    assert main(["run", str(scene), "-o", str(tmp_path / "whole")]) == 0
    out = tmp_path / "out"
    module, name = {"analysis": (api, "analysed"), "save": (results, "save_run"),
                    "plots": (plots, "plot_all")}[stage]
    carry_on = getattr(module, name)

    def signalled_then(*args, **kwargs):  # the signal as the scheduler or the terminal sends it
        os.kill(os.getpid(), stop)
        time.sleep(10)  # the handler raises in here
        return carry_on(*args, **kwargs)

    monkeypatch.setattr(module, name, signalled_then)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal
    try:
        capsys.readouterr()
        assert main(["run", str(scene), "-o", str(out), "--plots"]) == status
    finally:
        signal.signal(signal.SIGINT, previous)
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert "Traceback" not in err and "\ninterrupted\n" not in f"\n{err}"
    if stage == "plots":  # the run was saved: it is kept, and nothing is to resume
        assert f"interrupted after the run was saved in {out}: its plots are not all drawn; " \
               f"'crepe plot {out}' draws them" in err, err
        assert_same_summary(out, tmp_path / "whole")
        assert not (out / "interrupted").exists()
        return
    checkpoint = out / "interrupted" / "checkpoint.pkl"
    assert re.search(r"^interrupted after creping had finished \(t = 2(\.0+\d)?e-05 s\), before "
                     r"the run was analysed and saved: the finished creping is in "
                     f"{re.escape(str(checkpoint))}; the same command with --resume analyses "
                     "and saves it without creping again", err), err
    assert sorted(path.name for path in out.rglob("*")) == ["checkpoint.pkl", "interrupted"]
    assert main(["plot", str(out)]) == 2
    assert f"the checkpoint of an unfinished run ({checkpoint})" in capsys.readouterr().err
    steps = []
    advance = simulate.advance

    def counted(todo, *args):
        steps.append(todo)
        return advance(todo, *args)

    monkeypatch.setattr(simulate, "advance", counted)
    assert main(["run", str(scene), "-o", str(out), "--resume"]) == 0
    assert steps == []  # not creped again
    assert not (out / "interrupted").exists()
    assert_same_summary(out, tmp_path / "whole")
