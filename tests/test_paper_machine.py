"""The paper-machine co-simulation (examples/paper_machine): the plant FMUs, the fmpy and
libcosim masters on a shortened grade change, their agreement, and the written files.

The FMUs are built once per session into a temporary folder (a few seconds); both masters
then run the scenario over 120 s at 0.1 s steps (events at 12, 48 and 84 s)."""

import importlib.util
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper_machine"
sys.path.insert(0, str(EXAMPLE))
sys.path.insert(0, str(ROOT))

import paper_machine as pm  # noqa: E402

from crepe_model.fmi import first_order_lag  # noqa: E402

SHORT = pm.Scenario(duration=120.0, step=0.1)
PLANT = ("YankeeReelDrive", "SprayBoom", "StretchController")


def unit_module(name: str):
    """A unit script as a module, under its own name (as the FMUs import it)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, EXAMPLE / "units" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def default(module, name: str) -> float:
    return next(v.start for v in module.VARIABLES if v.name == name)


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    import build_fmu

    dest = tmp_path_factory.mktemp("fmus")
    for spec in build_fmu.FMUS:
        build_fmu.build(spec, dest)
    return dest


@pytest.fixture(scope="session")
def runs(fmu_dir, tmp_path_factory) -> tuple[dict[str, pm.Result], Path]:
    """Both masters through the command line, in a fresh process (it must exit with 0;
    see the exit workaround at the end of paper_machine.py), read back from their CSVs."""
    out = tmp_path_factory.mktemp("paper_machine")
    command = [sys.executable, str(EXAMPLE / "paper_machine.py"), "--master", "both",
               "--duration", str(SHORT.duration), "--step", str(SHORT.step),
               "--fmu-dir", str(fmu_dir), "-o", str(out)]
    host_tmp = tmp_path_factory.mktemp("host_tmp")  # what an aborted host leaves, removed
    done = subprocess.run(command, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "TMPDIR": str(host_tmp)})
    assert done.returncode == 0, done.stdout + done.stderr
    assert list(host_tmp.iterdir()) == []  # fmpy's and libcosim's extractions removed
    assert "fmpy vs libcosim: largest difference 0 " in done.stdout, done.stdout
    return {master: pm.Result.read_csv(out / f"paper_machine_{master}.csv", master)
            for master in ("fmpy", "libcosim")}, out


@pytest.fixture(scope="session")
def fmpy_run(runs) -> pm.Result:
    return runs[0]["fmpy"]


def at(result: pm.Result, t: float) -> int:
    """Row index of time t."""
    k = int(round(t / SHORT.step))
    assert math.isclose(result.time[k], t, abs_tol=1e-9)
    return k


def event_time(signal: str) -> float:
    event = next(e for e in pm.EVENTS if e.signal == signal)
    return round(event.at * SHORT.steps) * SHORT.step


# ----------------------------------------------------------------------------- the FMUs


def open_fmu(path: Path, tmp_path: Path, instance: str):
    """An instantiated FMU2Slave and its value references by name."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    pm.pin_crepe_model()
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid,
                    unzipDirectory=extract(str(path), unzipdir=str(tmp_path / instance)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance)
    fmu.instantiate(loggingOn=False)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def test_fmus_older_than_their_sources_are_kept_with_a_warning(fmu_dir, tmp_path, capsys):
    import os
    import shutil

    copy = tmp_path / "fmus"
    shutil.copytree(fmu_dir, copy)
    for fmu in copy.glob("*.fmu"):
        os.utime(fmu, (0, 0))  # built in 1970: every source is newer
    before = {fmu.name: fmu.read_bytes() for fmu in copy.glob("*.fmu")}
    pm.ensure_fmus(copy)
    warning = capsys.readouterr().err
    assert "is older than" in warning and "--rebuild" in warning
    assert {fmu.name: fmu.read_bytes() for fmu in copy.glob("*.fmu")} == before
    for fmu in copy.glob("*.fmu"):
        os.utime(fmu)  # built now
    pm.ensure_fmus(copy)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("argv, words", [
    (["--duration", "-5"], ["--duration -5: must be a positive number of seconds"]),
    (["--step", "0"], ["--step 0: must be a positive number of seconds"]),
    (["--duration", "10", "--step", "0.3"], ["not a whole number of 0.3 s steps"]),
    (["--duration", "0.2"], ["falls on step 0 of 2", "more steps"]),
    (["-o", "{tmp}/file/out"], ["--output {tmp}/file/out: cannot write there"]),
    (["--step", "fast"], ["argument --step: invalid float value: 'fast'"]),
])
def test_a_bad_command_line_is_refused_before_any_fmu_is_loaded(tmp_path, capsys, argv, words):
    # a negative duration and a zero step ended in a ValueError or a ZeroDivisionError
    (tmp_path / "file").write_text("a file, not a folder")
    args = [a.format(tmp=tmp_path) for a in argv]
    out = [] if "-o" in args else ["-o", str(tmp_path / "out")]
    with pytest.raises(SystemExit) as stopped:
        pm.main(out + args + ["--fmu-dir", str(tmp_path / "no_fmus")])
    assert stopped.value.code == 2
    error = capsys.readouterr().err
    assert error.startswith("error: ") and error.count("\n") == 1, error  # one line
    for word in words:
        assert word.format(tmp=tmp_path) in error
    assert not (tmp_path / "no_fmus").exists()  # nothing was built


def test_only_the_missing_fmus_are_built(fmu_dir, tmp_path, capsys):
    """A missing FMU is built alone: the user's own CrepingUnit.fmu (e.g. one built with
    ``build_fmu.py --table``) is kept (all four used to be rebuilt)."""
    import shutil

    copy = tmp_path / "fmus"
    shutil.copytree(fmu_dir, copy)
    (copy / "SprayBoom.fmu").unlink()
    own = copy / "CrepingUnit.fmu"
    own.write_bytes(own.read_bytes() + b"\0")  # a different build, still a zip
    before = {fmu.name: fmu.read_bytes() for fmu in copy.glob("*.fmu")}
    pm.ensure_fmus(copy)
    assert capsys.readouterr().out == f"building {copy / 'SprayBoom.fmu'}\n"
    after = {fmu.name: fmu.read_bytes() for fmu in copy.glob("*.fmu")}
    assert "SprayBoom.fmu" in after
    assert {name: data for name, data in after.items() if name != "SprayBoom.fmu"} == before


@pytest.mark.parametrize("case", ["fmu dir is a file", "corrupt FMU", "FMU of another model"])
def test_unusable_fmus_are_one_line_errors(fmu_dir, tmp_path, case):
    """A --fmu-dir that is a regular file (FileExistsError from build_fmu.build) and an
    FMU that is not one (zipfile.BadZipFile from fmpy) were tracebacks with exit status 1."""
    import shutil

    if case == "fmu dir is a file":
        where = tmp_path / "afile"
        where.write_text("not a folder")
        words = [f"--fmu-dir {where}: not a folder"]
    else:
        where = tmp_path / "fmus"
        shutil.copytree(fmu_dir, where)
        if case == "corrupt FMU":
            (where / "CrepingUnit.fmu").write_text("not a zip file")
        else:
            shutil.copyfile(where / "SprayBoom.fmu", where / "CrepingUnit.fmu")
        words = [f"--fmu-dir {where}: ", "CrepingUnit.fmu"]
    command = [sys.executable, str(EXAMPLE / "paper_machine.py"), "--duration", "10",
               "--no-plots", "--fmu-dir", str(where), "-o", str(tmp_path / "out")]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "TMPDIR": str(tmp_path)})
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.startswith("error: ") and done.stderr.count("\n") == 1, done.stderr
    for word in words:
        assert word in done.stderr
    assert "Traceback" not in done.stderr


def test_help_describes_the_whole_first_paragraph(capsys):
    """--help gave the docstring's first line, cut off mid-sentence ("... FMUs (the
    Yankee")."""
    with pytest.raises(SystemExit) as stopped:
        pm.main(["--help"])
    assert stopped.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    first = pm.__doc__.split("\n\n")[0]
    assert " ".join(first.split()) in text
    assert first.rstrip().endswith(".")  # a whole sentence
    assert "run through a grade change" in text


@pytest.mark.parametrize("model", PLANT)
def test_plant_fmu_validates(fmu_dir, model):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_dir / f"{model}.fmu")) == []


def test_unit_updates_do_not_depend_on_the_step_split():
    """Held inputs: one step of 30 s equals many small (and uneven) ones, to rounding."""
    drive, spray, controller = (unit_module(n) for n in ("pm_drive", "pm_spray",
                                                         "pm_controller"))
    args = dict(speed_setpoint=1600 / 60, ratio_setpoint=0.25, ramp_rate=1 / 3,
                tau_yankee=2.0, tau_draw=1.0)
    splits = ([30.0], [0.1] * 300, [0.7, 3.3, 12.0, 0.05, 13.95])
    results = []
    for steps in splits:
        state = (20.0, 20.0, 0.2)
        for dt in steps:
            state = drive.drive_step(*state, dt=dt, **args)
        results.append(state)
    for other in results[1:]:
        np.testing.assert_allclose(other, results[0], rtol=1e-12)
    # the reference met the setpoint after 20 s; the speed lags it (closed form)
    ref, speed, ratio = results[0]
    assert ref == 1600 / 60
    a, tau = 1 / 3, 2.0
    v20 = 20 + a * 20 - a * tau + a * tau * math.exp(-20 / tau)
    assert math.isclose(speed, 1600 / 60 + (v20 - 1600 / 60) * math.exp(-10 / tau),
                        rel_tol=1e-12)
    assert math.isclose(ratio, 0.25 - 0.05 * math.exp(-30.0), rel_tol=1e-12)
    g = [first_order_lag(25.0, 40.0, 0.0, 10.0)]
    for steps in splits:
        x = 25.0
        for dt in steps:
            x = first_order_lag(x, 40.0, dt, 10.0)
        g.append(x)
    np.testing.assert_allclose(g[1:], 40 - 15 * math.exp(-3.0), rtol=1e-12)
    integrals = []
    for steps in splits:
        integral = 0.0
        for dt in steps:
            integral, _ = controller.pi_step(integral, 0.01, 0.2, dt, 0.3, 0.1, 0.15, 0.4)
        integrals.append(integral)
    np.testing.assert_allclose(integrals, 0.01 * 0.1 * 30.0, rtol=1e-12)


def test_pi_anti_windup():
    """Saturated for a long time, the integral stays bounded; when the error changes
    sign the output leaves the limit at once."""
    c = unit_module("pm_controller")
    integral, out = 0.0, None
    for _ in range(10_000):
        integral, out = c.pi_step(integral, 0.5, 0.2, 0.1, 0.3, 0.1, 0.15, 0.4)
    assert out == 0.4
    assert integral <= 0.4 - 0.2 + 1e-15
    integral, out = c.pi_step(integral, -0.05, 0.2, 0.1, 0.3, 0.1, 0.15, 0.4)
    assert out < 0.4
    # without anti-windup the integral would be 0.5 * 0.1 * 1000 s = 50
    assert integral < 0.25


@pytest.mark.parametrize("error, limit", [(-0.1, 0.15), (0.1, 0.40)])
def test_pi_saturates_at_the_limit_whatever_the_step(error, limit):
    """When one step's Ki e dt alone would carry the output past a limit, the integral is
    clamped so that the output sits at the limit (it was left unchanged: with dt = 20 s the
    output stayed at base + Kp e for ever, with dt = 1 s it reached the limit)."""
    c = unit_module("pm_controller")
    base, kp, ki, lo, hi = 0.2, 0.3, 0.1, 0.15, 0.40
    ends = []
    for dt in (1.0, 20.0):
        integral, out = 0.0, None
        for _ in range(round(200 / dt)):
            integral, out = c.pi_step(integral, error, base, dt, kp, ki, lo, hi)
        ends.append((integral, out))
    np.testing.assert_allclose(ends[0], ends[1], rtol=0, atol=1e-15)
    assert ends[1][1] == pytest.approx(limit, abs=1e-15)
    assert ends[1][0] == pytest.approx(limit - base - kp * error, abs=1e-15)
    # the integral never moves against the error to reach the limit: with the P part alone
    # past the limit it stays where it was
    integral, out = c.pi_step(0.01, 10 * error, base, 20.0, kp, ki, lo, hi)
    assert out == limit and (integral - 0.01) * error >= 0


def test_stretch_controller_fmu_end_state_does_not_depend_on_the_step(fmu_dir):
    """The tester's case through the FMU: h = 1 s ended at 0.1500 / -0.0200, h = 20 s at
    0.1700 / 0.0000."""
    from fmpy import simulate_fmu

    pm.pin_crepe_model()
    ends = []
    for h in (1.0, 20.0):
        r = simulate_fmu(str(fmu_dir / "StretchController.fmu"), stop_time=200, step_size=h,
                         output_interval=h, start_values={
                             "stretch": 0.5, "stretch_target": 0.4, "creping_ratio_base": 0.2})
        ends.append((r["creping_ratio_setpoint"][-1], r["integral"][-1]))
    np.testing.assert_allclose(ends, [(0.15, -0.02)] * 2, rtol=0, atol=1e-12)


def test_plant_fmu_rollback_and_bad_input(fmu_dir, tmp_path):
    """The drive FMU: get/set FMU state replays identically; a NaN setpoint is refused
    (fmi2Discard) without breaking the instance."""
    from fmpy.fmi1 import FMICallException

    fmu, vr = open_fmu(fmu_dir / "YankeeReelDrive.fmu", tmp_path, "drive")
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.setReal([vr["yankee_speed_setpoint"]], [25.0])
        outs = [vr[n] for n in ("yankee_speed_reference", "yankee_speed", "creping_ratio")]
        for k in range(5):
            fmu.doStep(k * 0.1, 0.1)
        state = fmu.getFMUstate()
        for k in range(5, 15):
            fmu.doStep(k * 0.1, 0.1)
        first = fmu.getReal(outs)
        fmu.setFMUstate(state)
        for k in range(5, 15):
            fmu.doStep(k * 0.1, 0.1)
        assert fmu.getReal(outs) == first
        fmu.freeFMUstate(state)
        fmu.setReal([vr["yankee_speed_setpoint"]], [float("nan")])
        with pytest.raises(FMICallException, match="discard"):
            fmu.doStep(1.5, 0.1)
        assert fmu.getReal(outs) == first  # state kept
        fmu.setReal([vr["yankee_speed_setpoint"]], [25.0])
        fmu.doStep(1.5, 0.1)
        assert fmu.getReal(outs)[0] > first[0]
    finally:
        fmu.terminate()
        fmu.freeInstance()


@pytest.mark.parametrize("model", PLANT)
def test_plant_fmu_refuses_calls_fmi_does_not_allow(fmu_dir, tmp_path, model):
    """A value for an output is ignored and discards the next step; so do a step of size 0
    and one starting before the end of the last (crepe_model.fmi.GuardedSlave)."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException

    output = next(v for v in read_model_description(str(fmu_dir / f"{model}.fmu")).modelVariables
                  if v.causality == "output")
    fmu, vr = open_fmu(fmu_dir / f"{model}.fmu", tmp_path, model)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 0.1)
        before = fmu.getReal([output.valueReference])
        fmu.setReal([output.valueReference], [before[0] + 1.0])
        for t, h in ((0.1, 0.1), (0.1, 0.0), (0.0, 0.1)):
            with pytest.raises(FMICallException, match="discard"):
                fmu.doStep(t, h)
        assert fmu.getReal([output.valueReference]) == before
        fmu.doStep(0.1, 0.1)
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_plant_fmu_refuses_a_bad_parameter(fmu_dir, tmp_path):
    """A parameter outside its range: logged as an error, every doStep refused (discard),
    no fatal status."""
    from fmpy.fmi1 import FMICallException

    fmu, vr = open_fmu(fmu_dir / "StretchController.fmu", tmp_path, "controller")
    try:
        fmu.setReal([vr["ratio_min"]], [0.5])  # above ratio_max = 0.4
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for k in range(2):
            with pytest.raises(FMICallException, match="discard"):
                fmu.doStep(k * 0.1, 0.1)
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_a_bad_plant_parameter_is_worded_as_the_creping_unit_words_one():
    """The plant FMUs said "outside its range", the CrepingUnit "outside its allowed
    range": one check written twice (now crepe_model.fmi.range_problem for both)."""
    from pythonfmu.enums import Fmi2Status

    from crepe_model import unit

    controller = unit_module("pm_controller").StretchController(instance_name="controller")
    controller.setup_experiment(0.0)
    controller.enter_initialization_mode()
    gain = next(vr for vr, var in controller.vars.items() if var.name == "proportional_gain")
    controller.set_real([gain], [1001.0])
    controller.exit_initialization_mode()
    assert [(m.status, m.msg) for m in controller.log_queue] == [(
        Fmi2Status.error, "parameter proportional_gain = 1001 is outside its allowed range "
                          "[0, 100]; every doStep is refused")]
    with pytest.raises(unit.UnitInputError) as refused:
        unit.check_parameters(unit.start_values(unit.VARIABLES) | {"youngs_modulus": 1e12})
    assert str(refused.value) == ("parameter youngs_modulus = 1e+06 MPa is outside its "
                                  "allowed range [100 MPa, 10000 MPa]")


def test_crossed_controller_limits_are_told_in_their_display_unit():
    """ratio_min above ratio_max was told in SI (0.15, -5.0) beside the range check's
    display units (-500 %) in the same message."""
    from pythonfmu.enums import Fmi2Status

    controller = unit_module("pm_controller").StretchController(instance_name="controller")
    controller.setup_experiment(0.0)
    controller.enter_initialization_mode()
    low, high = (next(vr for vr, var in controller.vars.items() if var.name == name)
                 for name in ("ratio_min", "ratio_max"))
    controller.set_real([low, high], [0.25, 0.2])
    controller.exit_initialization_mode()
    # the FMI logger's message is a printf format: a host prints each %% as %
    assert [(m.status, m.msg) for m in controller.log_queue] == [(
        Fmi2Status.error, "parameter ratio_min = 25 %% exceeds ratio_max = 20 %%; every doStep "
                          "is refused")]


def test_a_plant_input_a_rounding_step_outside_its_range_is_clamped_with_a_warning():
    """The plant units share the CrepingUnit's clamping (crepe_model.fmi.clamp_inputs)
    without its rounding slack (unit.RANGE_TOLERANCE): the next double beyond the range is
    clamped and warned of, a value on the end is taken as it is."""
    spray = unit_module("pm_spray")
    high = next(v.maximum for v in spray.VARIABLES if v.name == "spray_rate")
    model = spray.SprayModel()
    model.values["spray_rate"] = high
    assert model.step(0.1) == []
    model.values["spray_rate"] = math.nextafter(high, math.inf)
    assert model.step(0.1) == ["input spray_rate = 500.0000000000001 mg/m2 is outside its "
                               "range [0 mg/m2, 500 mg/m2]; clamped to 500 mg/m2"]


def test_osp_file_is_current(fmu_dir):
    """The committed OspSystemStructure.xml is what --write-osp generates (FMUs in
    dist/, 0.1 s)."""
    expected = pm.osp_structure(fmu_dir, pm.HERE, pm.Scenario(), source_dir=pm.DIST)
    assert pm.OSP_FILE.read_text() == expected


# ----------------------------------------------------------------------------- physics


def test_yankee_speed_ramps_at_the_rate_limit(fmpy_run):
    r, drive = fmpy_run, unit_module("pm_drive")
    a = default(drive, "ramp_rate")
    tau = default(drive, "yankee_time_constant")
    t1 = event_time("drive.yankee_speed_setpoint")
    v0, v1 = 1200 / 60, 1600 / 60
    t_end = t1 + (v1 - v0) / a  # 20 s at 20 m/min/s
    k1, k2 = at(r, t1), at(r, t_end)
    ref, speed = r["drive.yankee_speed_reference"], r["drive.yankee_speed"]
    assert np.all(ref[: k1 + 1] == v0) and np.all(speed[: k1 + 1] == v0)
    s = r.time[k1:k2 + 1] - t1
    np.testing.assert_allclose(ref[k1:k2 + 1], v0 + a * s, rtol=1e-12)
    np.testing.assert_allclose(speed[k1:k2 + 1], v0 + a * s - a * tau * (1 - np.exp(-s / tau)),
                               rtol=1e-12)
    assert np.all(ref[k2:] == v1)
    s = r.time[k2:] - t_end
    np.testing.assert_allclose(speed[k2:], v1 + (speed[k2] - v1) * np.exp(-s / tau), rtol=1e-12)
    assert abs(speed[-1] - v1) < 1e-9
    # creping ratio and reel speed are consistent, the ratio lags the controller's setpoint
    ratio, reel = r["drive.creping_ratio"], r["drive.reel_speed"]
    np.testing.assert_allclose(ratio, (speed - reel) / speed, rtol=1e-12)
    sp = r["controller.creping_ratio_setpoint"]
    decay = math.exp(-SHORT.step / default(drive, "draw_time_constant"))
    np.testing.assert_allclose(ratio[1:], sp[:-1] + (ratio[:-1] - sp[:-1]) * decay, rtol=1e-12)


def test_adhesion_follows_the_spray_step_with_its_lag(fmpy_run):
    r, spray = fmpy_run, unit_module("pm_spray")
    gain, base = default(spray, "adhesion_gain"), default(spray, "base_adhesion")
    tau = default(spray, "time_constant")
    t2 = event_time("spray.spray_rate")
    k2 = at(r, t2)
    before = base + gain * pm.INITIAL["spray.spray_rate"]
    after = base + gain * next(e.value for e in pm.EVENTS if e.signal == "spray.spray_rate")
    g = r["spray.adhesion_energy"]
    assert np.all(g[: k2 + 1] == before)
    s = r.time[k2:] - t2
    np.testing.assert_allclose(g[k2:], after + (before - after) * np.exp(-s / tau), rtol=1e-12)
    assert before == pytest.approx(25.0) and after == pytest.approx(40.0)


def test_controller_drives_stretch_to_the_target(fmpy_run):
    r = fmpy_run
    error = r["controller.stretch_target"] - r["creping.stretch"]
    setpoint = r["controller.creping_ratio_setpoint"]
    edges = [0.0, *(event_time(e.signal) for e in pm.EVENTS), SHORT.duration]
    for start, end in zip(edges[1:-1], edges[2:], strict=True):
        phase = np.abs(error[at(r, start):at(r, end)])
        assert phase.max() > 5e-3  # each event disturbs the stretch...
        assert phase[-1] < 0.3 * phase.max()  # ...and the loop brings it back
    assert abs(error[-1]) < 0.1 * np.abs(error[at(r, edges[-2]):]).max()
    # stretch rises with creping ratio: the faster machine needs less, the stickier coating
    # and the steeper blade more
    assert setpoint[at(r, edges[2])] < setpoint[at(r, edges[1])]
    assert setpoint[at(r, edges[3])] > setpoint[at(r, edges[2])]
    assert setpoint[-1] > setpoint[at(r, edges[3])]
    assert np.all((setpoint >= 0.15) & (setpoint <= 0.40))
    assert np.all(r["creping.model_status"] != 2)  # no input left the CrepingUnit's box


def test_the_run_is_told_in_figures(fmpy_run):
    lines = pm.what_happened(fmpy_run)
    stretch, force = fmpy_run["creping.stretch"], fmpy_run["creping.creping_force"]
    assert lines[0].startswith(f"stretch {100 * stretch[0]:.1f}% at the start")
    assert [line.split(":")[0] for line in lines[1:-1]] == [e.label for e in pm.EVENTS]
    # events 36 s apart: the first two recoveries (39-46 s in the one-hour run) are not done
    # when the next event starts, the last is (the summary claimed all three)
    error = np.abs(fmpy_run["creping.stretch"] - fmpy_run["controller.stretch_target"])
    ends = [at(fmpy_run, event_time(e.signal)) - 1 for e in pm.EVENTS[1:]] + [SHORT.steps]
    recovered = [bool(error[k] < 0.001) for k in ends]
    assert recovered == [False, False, True]
    for line, back in zip(lines[1:-1], recovered, strict=True):
        assert ("back within 0.1% after" in line) == back, line
        assert ("not back within 0.1% before the next event" in line) == (not back), line
    assert lines[-1].startswith(f"creping force {force[0]:.0f} -> {force[-1]:.0f} N/m")


def synthetic_run(stretch_error) -> pm.Result:
    """A Result of SHORT with the stretch ``stretch_error(t)`` above a 40 % target."""
    t = SHORT.times()
    columns = {"creping.stretch": 0.40 + stretch_error(t),
               "controller.stretch_target": np.full(t.size, 0.40),
               "controller.creping_ratio_setpoint": np.full(t.size, 0.2),
               "creping.creping_force": np.full(t.size, 900.0),
               "creping.model_status": np.ones(t.size)}
    return pm.Result("synthetic", t, list(columns), np.column_stack(list(columns.values())),
                     0.0)


def test_the_summary_does_not_report_recoveries_that_did_not_happen():
    """An error still outside 0.1 % when the next event starts was reported as "back within
    0.1% after <the time to the next event>"; never within 0.2 % read "after never"."""
    events = [event_time(e.signal) for e in pm.EVENTS]  # 12, 48, 84 s
    lines = pm.what_happened(synthetic_run(lambda t: np.full(t.size, 0.005)))
    assert "never within 0.2% of the target" in lines[0] and "after never" not in lines[0]
    assert all("back within 0.1% after" not in line for line in lines[1:-1]), lines
    assert all("not back within 0.1% before the next event" in line for line in lines[1:-2])
    assert "not back within 0.1% by the end of the run" in lines[-2]

    def error(t):  # off by 1 % after each event; back at once only after the second
        e = np.where(t >= events[0], 0.01, 0.0)
        return np.where((t >= events[1] + 10) & (t < events[2]), 0.0, e)

    lines = pm.what_happened(synthetic_run(error))
    assert "within 0.2% of the target after 0.0 s" in lines[0]
    assert "not back within 0.1% before the next event" in lines[1]
    assert "back within 0.1% after 10 s" in lines[2]
    assert "not back within 0.1% by the end of the run" in lines[3]


# ----------------------------------------------------------------------------- masters


def test_masters_agree(runs):
    """fmpy and libcosim run the same FMUs with the same inputs, times and step sizes (the
    fmpy master uses libcosim's nanosecond clock): identical arithmetic, so every signal
    agrees to rounding. Tolerance 1e-12 relative to each signal's largest magnitude
    (measured: bit-identical)."""
    fmpy_result, libcosim_result = runs[0]["fmpy"], runs[0]["libcosim"]
    assert fmpy_result.columns == libcosim_result.columns
    np.testing.assert_array_equal(fmpy_result.time, libcosim_result.time)
    varying = 0
    for name in fmpy_result.columns:
        a, b = fmpy_result[name], libcosim_result[name]
        scale = max(np.abs(a).max(), np.abs(b).max())
        assert np.abs(a - b).max() <= 1e-12 * scale, name
        varying += bool(np.ptp(a) > 0)
    assert varying >= 15  # the comparison is not between constants


def test_files_written(runs):
    results, out = runs
    setpoints = list(pm.INITIAL)
    for master, result in results.items():
        assert result.columns[: len(setpoints)] == setpoints
        assert "creping.stretch" in result.columns and "drive.reel_speed" in result.columns
        assert result.data.shape == (SHORT.steps + 1, len(result.columns))
        np.testing.assert_array_equal(result.time, SHORT.times())
        for name in (f"setpoints_{master}.png", f"outputs_{master}.png"):
            png = out / name
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert png.stat().st_size > 20_000
    assert (out / "OspSystemStructure.xml").exists()

