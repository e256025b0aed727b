"""The CrepingUnit FMU as importers see it: built by build_fmu.py, checked by fmpy validate,
run by fmpy (low level and simulate_fmu) and libcosim with identical outputs, with
independent instances, reset, FMU state, bad inputs, clean exits and reused numba kernels."""

import json
import math
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import window_table

from crepe_model import unit
from crepe_model.response_table import load_table, table_path
from crepe_model.unit_bench import check_fmu, startup

sys.path.insert(0, str(Path(__file__).parent))
import fmu_hosts  # noqa: E402
from fmu_hosts import SCHEDULE, LowLevel  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def build_fmu_module():
    """The repository's build_fmu.py, imported."""
    sys.path.insert(0, str(ROOT))
    import build_fmu

    return build_fmu


@pytest.fixture(scope="session")
def fmu(tmp_path_factory) -> str:
    build_fmu = build_fmu_module()
    spec = next(s for s in build_fmu.FMUS if s.name == "CrepingUnit")
    return str(build_fmu.build(spec, tmp_path_factory.mktemp("dist")))


def test_fmpy_validate_reports_no_problems(fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(fmu) == []
    completed = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", fmu],
                               capture_output=True, text=True)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    check_fmu(fmu)  # what crepe unit bench asks of the file it measures


def test_model_description_carries_units_ranges_and_structure(fmu):
    description, vars_ = fmu_hosts.variables(fmu)
    units = {u.name: u for u in description.unitDefinitions}
    displays = {d.name for u in units.values() for d in u.displayUnits}
    assert {"m/min", "deg", "g/m2", "um", "%", "MPa"} <= displays
    for v in vars_.values():
        if v.type == "Real":
            assert v.unit in units, v.name
        spec = unit.BY_NAME[v.name]
        assert v.causality == spec.causality and v.description
        if v.causality in ("input", "parameter"):  # min/max: what is taken without Discard
            low, high = spec.declared_range
            assert float(v.start) == pytest.approx(spec.start)
            assert float(v.min) == low and (v.max is None if high is None
                                            else float(v.max) == high)
            assert low <= float(v.start) <= (high if high is not None else math.inf)
    assert vars_["yankee_speed"].min == "0.0" and vars_["yankee_speed"].max is None
    assert "valid range [900 m/min, 3000 m/min]: a value outside it is clamped" in vars_[
        "yankee_speed"].description
    assert vars_["model_status"].variability == vars_["reel_status"].variability == "discrete"
    assert all(vars_[n].variability == "fixed" for n in unit.PARAMETERS)
    outputs = [v for v in description.modelVariables if v.causality == "output"]
    assert [u.variable for u in description.outputs] == outputs
    assert [u.variable for u in description.initialUnknowns] == outputs
    assert description.defaultExperiment.stepSize is not None
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
        requirements = archive.read("resources/requirements.txt").decode()
    assert "resources/crepe_model/unit.py" in names
    assert "resources/crepe_model/data/response_table.json" in names
    assert "numba" in requirements and "numpy" in requirements
    assert "needsExecutionTool=\"false\"" in zipfile.ZipFile(fmu).read(
        "modelDescription.xml").decode()


def ecos_loads() -> bool:
    try:
        import ecospy  # noqa: F401 (its native library needs Debian's libtbb12)
    except (ImportError, OSError):
        return False
    return True


NEEDS_ECOS = pytest.mark.skipif(not ecos_loads(), reason="ecospy's library does not load "
                                "here (it needs Debian's libtbb12; .ci/run installs it)")
HOST_PARAMS = [pytest.param(name, marks=NEEDS_ECOS) if name == "ecos" else name
               for name in sorted(fmu_hosts.HOSTS)]


def test_fmpy_and_libcosim_give_identical_outputs(fmu):
    rows = {name: fmu_hosts.HOSTS[name](fmu, SCHEDULE, 6)
            for name in ("low-level", "simulate", "libcosim")}
    assert rows["low-level"] == rows["simulate"] == rows["libcosim"]
    assert {r["model_status"] for r in rows["low-level"]} <= {unit.INTERPOLATED, unit.NO_CREPE}
    assert rows["low-level"][2]["creping_force"] != rows["low-level"][0]["creping_force"]


def test_instances_in_one_process_are_independent(fmu):
    slow = LowLevel(fmu, "slow", start={"reel_delay": 0.5})
    fast = LowLevel(fmu, "fast", unzipdir=slow.unzipdir)
    alone = fmu_hosts.run_low_level(fmu, [{"yankee_speed": 18.0}], 4)
    for k in range(4):
        slow.set({"yankee_speed": 18.0})
        fast.set({"yankee_speed": 45.0, "creping_ratio": 0.35})
        slow.fmu.doStep(k * 0.1, 0.1)
        fast.fmu.doStep(k * 0.1, 0.1)
        assert slow.get()["creping_force"] == alone[k]["creping_force"]
        assert fast.get()["creping_force"] != slow.get()["creping_force"]
    slow.free()
    fast.free()


def test_reset_returns_to_the_start_values(fmu):
    host = LowLevel(fmu)
    at_start = host.get()
    host.fmu.doStep(0.0, 0.1)
    first = host.get()
    host.set({"yankee_speed": 40.0})
    host.fmu.doStep(0.1, 0.1)
    assert host.get() != first
    host.fmu.reset()
    assert host.get() == at_start  # the outputs at the start values, as after instantiation
    host.initialise({})
    host.fmu.doStep(0.0, 0.1)
    assert host.get() == first
    host.free()


def test_fmu_state_rollback_and_serialisation_replay_identically(fmu):
    host = LowLevel(fmu, start={"reel_delay": 0.35})
    inputs = [{"yankee_speed": 20.0 + 2 * k, "creping_ratio": 0.2 + 0.01 * k} for k in range(8)]

    def run(offset):
        rows = []
        for k, values in enumerate(inputs):
            host.set(values)
            host.fmu.doStep((offset + k) * 0.1, 0.1)
            rows.append(host.get())
        return rows

    run(0)
    state = host.fmu.getFMUstate()
    serialized = host.fmu.serializeFMUstate(state)
    reference = run(8)
    host.fmu.setFMUstate(state)  # rollback: the delay line and outputs come back
    assert run(8) == reference
    restored = host.fmu.deSerializeFMUstate(serialized)
    host.fmu.setFMUstate(restored)
    assert run(8) == reference
    host.fmu.freeFMUstate(state)
    host.free()


@pytest.mark.parametrize("name, value", [("yankee_speed", math.nan), ("yankee_speed", -1.0),
                                         ("creping_ratio", 1.0), ("creping_angle", math.inf),
                                         ("adhesion_energy", 0.0)])
def test_impossible_input_discards_the_step_with_a_message(fmu, name, value):
    from fmpy.fmi1 import FMICallException

    host = LowLevel(fmu)
    host.fmu.doStep(0.0, 0.1)
    good = host.get()
    host.set({name: value})
    with pytest.raises(FMICallException, match="discard"):
        host.fmu.doStep(0.1, 0.1)
    discards = [text for status, text in host.messages if status == 2]  # fmi2Discard
    assert discards and name in discards[-1] and "model needs" in discards[-1]
    assert host.categories[-1] == "logStatusDiscard"
    assert host.get() == good  # outputs kept
    host.set({name: unit.BY_NAME[name].start})  # the same instance goes on
    host.fmu.doStep(0.2, 0.1)
    assert host.get() == good
    host.free()


def test_calls_fmi_does_not_allow_are_refused_and_the_instance_goes_on(fmu):
    """Setting an output gave fmi2Fatal (the next call crashed the host); a step of size 0
    or one going back in time was run as if it were valid."""
    from fmpy.fmi1 import FMICallException

    host = LowLevel(fmu)
    vr = {name: v.valueReference for name, v in host.vars.items()}

    def refused_step(t: float, h: float, words: str) -> None:
        with pytest.raises(FMICallException, match="discard"):
            host.fmu.doStep(t, h)
        assert words in host.messages[-1][1] and host.messages[-1][0] == 2

    host.fmu.doStep(0.0, 0.1)
    good = host.get()
    refused_step(0.1, 0.0, "communicationStepSize = 0.0 s; it must be > 0")
    refused_step(0.05, 0.1, "starts before the end of the last accepted step (t = 0.1 s)")
    host.fmu.setReal([vr["creping_force"]], [1.0])  # returns fmi2OK: pythonfmu allows no Error
    assert "creping_force (valueReference" in host.messages[-1][1]
    assert "is an output; only inputs and parameters can be set" in host.messages[-1][1]
    assert host.get() == good
    host.fmu.setInteger([vr["yankee_speed"]], [5])
    assert "yankee_speed (valueReference" in host.messages[-1][1]
    assert "is not of type Integer" in host.messages[-1][1]
    refused_step(0.1, 0.1, "refused after an earlier call: fmi2SetInteger: yankee_speed")
    assert math.isnan(host.fmu.getReal([99999, vr["creping_force"]])[0])  # Fatal before
    assert "fmi2GetReal: no variable has valueReference 99999" in host.messages[-1][1]
    refused_step(0.1, 0.1, "refused after an earlier call: fmi2GetReal")
    state = host.fmu.getFMUstate()
    host.fmu.doStep(0.1, 0.1)  # the same instance goes on
    assert host.get() == good
    host.fmu.setFMUstate(state)  # back to t = 0.1 through a saved state: allowed
    host.fmu.doStep(0.1, 0.1)
    host.fmu.freeFMUstate(state)
    assert host.get() == good
    host.free()


def test_fixed_parameters_cannot_change_after_initialisation(fmu):
    """A fixed parameter set in Step Mode was taken (getReal read it back) while the outputs
    kept the old material's values, and fidelity 7 failed in the worker. FMI 2.0 allows
    fixed parameters only up to exitInitializationMode."""
    from fmpy.fmi1 import FMICallException

    host = LowLevel(fmu)
    vr = {name: v.valueReference for name, v in host.vars.items()}
    host.fmu.doStep(0.0, 0.1)
    good = host.get()
    for setter, name, value in ((host.fmu.setReal, "youngs_modulus", 2e9),
                                (host.fmu.setInteger, "fidelity", 7)):
        setter([vr[name]], [value])
        assert f"{name} (valueReference {vr[name]}) is a fixed parameter" in host.messages[-1][1]
        assert "only before fmi2ExitInitializationMode" in host.messages[-1][1]
        with pytest.raises(FMICallException, match="discard"):
            host.fmu.doStep(0.1, 0.1)
    assert host.fmu.getReal([vr["youngs_modulus"]]) == [1e9]
    assert host.fmu.getInteger([vr["fidelity"]]) == [0]
    host.set({"yankee_speed": 20.0})  # inputs can still be set
    host.fmu.doStep(0.1, 0.1)
    assert host.get() == good
    host.free()


def test_outputs_follow_the_inputs_in_initialization_mode(fmu):
    """The outputs are InitialUnknowns: a master iterating in Initialization Mode reads them
    at the values set so far (they read 0 until exitInitializationMode)."""
    reference = LowLevel(fmu, start={"yankee_speed": 30.0})
    after_exit = reference.get()
    reference.free()
    host = LowLevel(fmu)  # initialised at the start values
    at_start = host.get()
    host.fmu.reset()
    host.fmu.setupExperiment(startTime=0.0)
    host.fmu.enterInitializationMode()
    assert host.get() == at_start
    host.set({"yankee_speed": 30.0})
    assert host.get() == after_exit != at_start
    host.fmu.exitInitializationMode()
    assert host.get() == after_exit
    host.free()


def test_a_state_this_fmu_did_not_save_is_refused_and_the_instance_goes_on(fmu):
    """Damaged or foreign serialized states gave fmi2Fatal, and the next call crashed the
    host."""
    from fmpy.fmi1 import FMICallException

    host = LowLevel(fmu, start={"reel_delay": 0.3})
    host.set({"yankee_speed": 30.0})
    host.fmu.doStep(0.0, 0.1)
    good = host.get()
    serialized = host.fmu.serializeFMUstate(host.fmu.getFMUstate())
    broken = {"bytes that do not parse": b"not json", "a cut serialization": serialized[:40],
              "another FMU's state": b"{}",
              "a state missing a variable": json.dumps(
                  {"unit": {"values": {}, "cache": {}, "history": [], "problem": ""},
                   "clock": 0.0}).encode()}
    for what, data in broken.items():
        state = host.fmu.deSerializeFMUstate(data)
        host.fmu.setFMUstate(state)  # fmi2OK: pythonfmu lets it return nothing in between
        host.fmu.freeFMUstate(state)
        assert "fmi2SetFMUstate: not a state of this FMU" in host.messages[-1][1], what
        assert host.get() == good, what
        with pytest.raises(FMICallException, match="discard"):
            host.fmu.doStep(0.1, 0.1)
    host.fmu.doStep(0.1, 0.1)  # the instance kept its own state and goes on
    assert host.get() == good
    host.free()


def test_steps_run_in_step_mode_and_from_where_the_last_one_ended(fmu):
    """doStep before the experiment's start time or after fmi2Terminate was run as if it
    were valid; a step over a gap (a master going on after a discarded step) is taken and
    says so."""
    from fmpy.fmi1 import FMICallException

    host = LowLevel(fmu)
    host.fmu.reset()
    host.fmu.setupExperiment(startTime=5.0)
    host.fmu.enterInitializationMode()
    host.fmu.exitInitializationMode()
    with pytest.raises(FMICallException, match="discard"):
        host.fmu.doStep(0.0, 0.1)
    assert "starts before the experiment's start (t = 5 s" in host.messages[-1][1]
    host.fmu.doStep(5.0, 0.1)
    good = host.get()
    host.fmu.doStep(100.0, 0.1)
    assert host.messages[-1][0] == 1  # fmi2Warning
    assert ("starts after the end of the last accepted step (t = 5.1 s): the inputs are taken "
            "as held over [5.1, 100] s") in host.messages[-1][1]
    assert host.get() == good
    host.fmu.terminate()
    with pytest.raises(FMICallException, match="discard"):
        host.fmu.doStep(100.1, 0.1)
    assert "in terminated mode" in host.messages[-1][1]
    host.fmu.freeInstance()


def fmu_with_table(tmp_path, data: dict):
    """A CrepingUnit FMU built by ``build_fmu.py --table`` with the table ``data``: the table
    file, the FMU's path, its model description and variables."""
    table = tmp_path / "table.json"
    table.write_text(json.dumps(data))
    assert build_fmu_module().main(["--dest", str(tmp_path / "dist"), "--only", "CrepingUnit",
                                    "--table", str(table)]) == 0
    path = str(tmp_path / "dist" / "CrepingUnit.fmu")
    return (table, path, *fmu_hosts.variables(path))


def test_an_fmu_built_with_its_own_table_starts_with_that_table_and_material(tmp_path):
    """build_fmu.py --table: the FMU interpolates the table it was given, and its material
    parameters start at that table's, in the modelDescription and in the instance."""
    data = json.loads(table_path().read_text())
    data["material"]["youngs_modulus"] = 2e9
    data["outputs"]["creping_force"] = [None if f is None else 2.0 * f
                                        for f in data["outputs"]["creping_force"]]
    table, path, description, vars_ = fmu_with_table(tmp_path, data)
    assert "response table of 243 nodes" in description.description
    assert "E1 = 2000 MPa" in description.description
    assert float(vars_["youngs_modulus"].start) == 2e9
    assert float(vars_["plastic_modulus"].start) == unit.BY_NAME["plastic_modulus"].start
    host = LowLevel(path)
    host.fmu.doStep(0.0, 0.1)
    assert not [text for status, text in host.messages if status >= 2]
    start = {name: unit.BY_NAME[name].start for name in unit.INPUTS}
    expected, formed = load_table(table).interpolate(start)
    got = host.get()
    assert got["creping_force"] == pytest.approx(expected["creping_force"], rel=1e-12)
    assert got["model_status"] == (unit.INTERPOLATED if formed else unit.NO_CREPE)
    host.free()
    # another E1 is refused in table mode; a reset returns to the table's material
    host = LowLevel(path, start={"youngs_modulus": 1e9})
    assert any(status == 3 and "youngs_modulus" in text for status, text in host.messages)
    host.fmu.reset()
    host.messages.clear()
    host.initialise({})
    host.fmu.doStep(0.0, 0.1)
    assert not [text for status, text in host.messages if status >= 2]
    assert host.get()["creping_force"] == got["creping_force"]
    host.free()


def test_an_fmu_with_a_window_table_clamps_to_the_window_and_says_so(tmp_path):
    """build_fmu.py --table with a table over an operating window: the description names the
    window; an input outside it (inside the valid box) is clamped to it, with a warning and
    model_status 2; the valid box the descriptions name stays, for the live fidelities."""
    data = window_table(json.loads(table_path().read_text()))
    table, path, description, vars_ = fmu_with_table(tmp_path, data)
    assert "response table of 32 nodes" in description.description
    assert "operating window: yankee_speed 900 m/min to 1950 m/min" in description.description
    assert "valid range [70 deg, 100 deg]" in vars_["creping_angle"].description
    host = LowLevel(path)
    host.set({"creping_angle": math.radians(95.0)})
    host.fmu.doStep(0.0, 0.1)
    got = host.get()
    assert got["model_status"] == unit.CLAMPED
    assert any(status == 1 and "creping_angle" in text and "table's window" in text
               for status, text in host.messages), host.messages
    edge = {name: unit.BY_NAME[name].start for name in unit.INPUTS}
    edge["creping_angle"] = math.radians(85.0)
    expected, _ = load_table(table).interpolate(edge)
    assert got["creping_force"] == pytest.approx(expected["creping_force"], rel=1e-12)
    host.free()


def test_build_fmu_refuses_a_table_unfit_to_ship(tmp_path, capsys):
    build_fmu = build_fmu_module()

    data = json.loads(table_path().read_text())
    data["material"]["plastic_modulus"] = 5e9
    table = tmp_path / "table.json"
    table.write_text(json.dumps(data))
    with pytest.raises(SystemExit) as exit_status:
        build_fmu.main(["--dest", str(tmp_path / "dist"), "--table", str(table)])
    assert exit_status.value.code == 2
    error = capsys.readouterr().err
    assert error.startswith("error: --table") and error.count("\n") == 1  # one line
    assert "plastic_modulus" in error and "E2 <= E1" in error
    assert not (tmp_path / "dist").exists()


@pytest.mark.parametrize("argv, words", [
    (["--only", "CrepingUnit", "Nope"], ["--only Nope: no such FMU", "SprayBoom"]),
    (["--dest", "{tmp}/file/dist"], ["--dest {tmp}/file/dist: cannot write there"]),
    (["--cross-check", "{tmp}/file/cc"], ["--cross-check {tmp}/file/cc: cannot write there"]),
    # these were ignored: --only alone built all four, the last --only won, and the
    # CrepingUnit's options were dropped when --only left it out
    (["--only"], ["--only: name at least one FMU"]),
    (["--only", "SprayBoom", "--only", "Nope"], ["--only Nope: no such FMU"]),
    (["--only", "SprayBoom", "--table", "t.json"], ["--table t.json: is for the CrepingUnit"]),
    (["--only", "SprayBoom", "--cross-check", "x"], ["--cross-check x: is for the CrepingUnit"]),
])
def test_build_fmu_refuses_bad_arguments_before_building(tmp_path, capsys, argv, words):
    # an unknown --only name built nothing and said nothing; an unwritable --dest stopped
    # with a traceback after the build
    (tmp_path / "file").write_text("a file, not a folder")
    args = [a.format(tmp=tmp_path) for a in argv]
    dest = [] if "--dest" in args else ["--dest", str(tmp_path / "dist")]
    with pytest.raises(SystemExit) as exit_status:
        build_fmu_module().main(dest + args)
    assert exit_status.value.code == 2
    error = capsys.readouterr().err
    assert error.startswith("error: ") and error.count("\n") == 1  # one line
    for word in words:
        assert word.format(tmp=tmp_path) in error
    assert not (tmp_path / "dist").exists()


def test_a_machine_stop_is_a_state_not_an_error(fmu):
    """A Yankee at 0 was discarded (fmpy's simulate_fmu ended the run) and one decaying
    towards 0 was clamped to 900 m/min: 15 minutes of full-speed creping force reported."""
    host = LowLevel(fmu)
    host.fmu.doStep(0.0, 0.1)
    running = host.get()
    for t, speed in ((0.1, 1e-200), (0.2, 0.0), (0.3, 5.0 / 60.0)):
        host.set({"yankee_speed": speed})
        host.fmu.doStep(t, 0.1)  # fmi2OK
        stopped = host.get()
        assert stopped["model_status"] == unit.STOPPED
        assert all(value == 0.0 for name, value in stopped.items() if name != "model_status")
    warned = [text for status, text in host.messages if "the Yankee is stopped" in text]
    assert len(warned) == 1 and "below 10 m/min" in warned[0]  # once, at the stop
    host.set({"yankee_speed": unit.BY_NAME["yankee_speed"].start})
    host.fmu.doStep(0.4, 0.1)
    assert host.get() == running
    assert "the Yankee runs again" in host.messages[-1][1]
    host.free()


def test_log_categories_are_those_the_wrapper_passes(fmu):
    """"logAll" was offered and showed nothing (pythonfmu's wrapper matches categories
    exactly); a discarded step's message came as fmi2Error in logStatusError."""
    import zipfile
    from xml.etree import ElementTree

    with zipfile.ZipFile(fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    offered = {c.get("name") for c in root.iter("Category")}
    assert offered == {"logStatusWarning", "logStatusDiscard", "logStatusError",
                       "logStatusFatal"}
    host = LowLevel(fmu)
    host.fmu.setDebugLogging(True, ["logStatusDiscard"])
    host.fmu.doStep(0.0, 0.1)
    host.set({"creping_ratio": 1.5})
    with pytest.raises(Exception, match="discard"):
        host.fmu.doStep(0.1, 0.1)
    assert host.messages and host.categories == ["logStatusDiscard"] * len(host.messages)
    assert "creping_ratio" in host.messages[-1][1]
    host.free()


def test_steps_on_a_large_clock_are_told_apart(fmu):
    """At an epoch start time (1.7e9 s) a relative tolerance of 1e-9 let a step 1 s back in
    time through, and the gap warning read [1.7e+09, 1.7e+09] s."""
    start = 1.7e9
    host = LowLevel(fmu, start_time=start)
    host.fmu.doStep(start, 0.1)
    host.fmu.doStep(start + 0.1, 0.1)
    with pytest.raises(Exception, match="discard"):
        host.fmu.doStep(start - 1.0, 0.1)
    assert ("doStep at t = 1699999999 s starts before the end of the last accepted step "
            "(t = 1700000000.2 s)") in host.messages[-1][1]
    host.fmu.doStep(start + 0.2 + 1e-7, 0.1)  # rounding of a master adding its steps: on time
    host.fmu.doStep(start + 1.0, 0.1)  # a gap
    assert "held over [1700000000.3, 1700000001] s" in host.messages[-1][1]
    host.free()


def test_input_outside_the_valid_box_is_clamped_with_a_warning(fmu):
    host = LowLevel(fmu)
    host.set({"yankee_speed": 60.0})
    host.fmu.doStep(0.0, 0.1)
    assert host.get()["model_status"] == unit.CLAMPED
    assert any(status == 1 and "yankee_speed" in text and "clamped" in text
               for status, text in host.messages)
    host.free()


def test_bad_parameter_is_reported_and_refused_until_reset(fmu):
    from fmpy.fmi1 import FMICallException

    host = LowLevel(fmu, start={"yield_stress": -5.0})
    assert any(status == 3 and "yield_stress" in text
               and text.endswith("; every doStep is refused until reset")
               for status, text in host.messages), host.messages
    assert host.get()["model_status"] == unit.REFUSED  # not 0, "computed"
    with pytest.raises(FMICallException, match="discard"):
        host.fmu.doStep(0.0, 0.1)
    assert "yield_stress" in host.messages[-1][1]
    assert host.messages[-1][1].endswith("; reset the instance")
    host.fmu.reset()
    host.initialise({})
    host.fmu.doStep(0.0, 0.1)  # accepted again
    assert host.get()["creping_force"] > 0
    host.set({"creping_ratio": 1.5})  # an impossible input refuses that step only
    with pytest.raises(FMICallException, match="discard"):
        host.fmu.doStep(0.1, 0.1)
    status, text = host.messages[-1]  # a percent sign arrives as written (printf-escaped)
    assert status == 2, text
    assert ("creping_ratio = 150 % (set as 1.5) is not physical: the model needs a value in "
            "[0 %, 100 %); step at t = 0.1 s refused") in text
    host.set({"creping_ratio": 0.2})
    host.fmu.doStep(0.1, 0.1)
    host.free()


@NEEDS_ECOS
def test_ecos_gives_the_same_outputs_and_leaves_later_instances_working(fmu):
    """ecos deletes its extraction folder when its instance is freed, while the crepe_model
    package imported from there stays in the process: later instances must still work."""
    first = fmu_hosts.run_ecos(fmu, SCHEDULE, 6)
    assert fmu_hosts.run_low_level(fmu, SCHEDULE, 6) == first
    assert fmu_hosts.run_ecos(fmu, SCHEDULE, 6) == first


def host_environment(tmp_path: Path) -> dict[str, str]:
    """The environment of a host process: its temporary files (fmpy's and libcosim's
    extraction folders) in a folder of ``tmp_path``, which pytest removes, since a host
    that aborts or ends with os._exit(0) cannot remove them."""
    folder = tmp_path / "host_tmp"
    folder.mkdir(exist_ok=True)
    return {**os.environ, "TMPDIR": str(folder)}


@pytest.mark.parametrize("host", HOST_PARAMS)
def test_host_processes_exit_cleanly_twenty_times(fmu, host, tmp_path):
    """... and remove what they extracted (the low-level host left an FMU folder in the
    temporary directory at every run: 1183 of them, 1.7 GB, had piled up)."""
    script = str(Path(__file__).parent / "fmu_hosts.py")
    env = host_environment(tmp_path)
    codes = [subprocess.run([sys.executable, script, host, fmu], capture_output=True,
                            env=env).returncode for _ in range(20)]
    assert codes == [0] * 20
    assert list((tmp_path / "host_tmp").iterdir()) == []


# pythonfmu 0.6.9's finalizer can abort a host at exit after a correct run ("corrupted
# double-linked list", README: Exit of a Python host; once in CI here, table mode): the
# hosts of tests not about exits end as the README tells a script to, with os._exit(0)
TABLE_HOST = """
import os, sys
sys.path.insert(0, sys.argv[2])
from fmu_hosts import LowLevel
host = LowLevel(sys.argv[1])
host.fmu.doStep(0.0, 0.1)
print(host.get()["model_status"], "numba" in sys.modules)
host.free()
sys.stdout.flush()
os._exit(0)  # what the test reads is printed; exits are test_host_processes_exit_cleanly's
"""


def test_table_mode_compiles_nothing(fmu, tmp_path):
    """fidelity 0 interpolates with numpy: numba is not even imported in the host."""
    out = subprocess.run([sys.executable, "-c", TABLE_HOST, fmu, str(Path(__file__).parent)],
                         capture_output=True, text=True, env=host_environment(tmp_path))
    assert out.returncode == 0, out.stderr
    status, numba_loaded = out.stdout.split()
    assert int(status) in (unit.INTERPOLATED, unit.NO_CREPE) and numba_loaded == "False"


LIVE_HOST = """
import sys
sys.path.insert(0, sys.argv[2])
from fmu_hosts import LowLevel
host = LowLevel(sys.argv[1], start={"fidelity": 1}, unzipdir=sys.argv[3])
worker = sys.modules["crepe_model.unit_worker"].WORKER
print(worker.last_cache["hits"], worker.last_cache["misses"], host.get()["creping_force"])
host.free()
"""


def run_live_host(fmu: str, folder: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", LIVE_HOST, fmu, str(Path(__file__).parent),
                          folder], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_live_evaluation_reuses_kernels_across_extractions_and_exits_cleanly(fmu, tmp_path):
    """Importers extract to a new folder per load. Live evaluations (fidelity 1, in the
    FMU's worker process) from fresh folders find the compiled kernels in the cache (hits,
    no misses), equal unit.evaluate in this process, and their hosts exit with code 0."""
    from fmpy import extract

    runs = [run_live_host(fmu, extract(fmu, unzipdir=str(tmp_path / f"extracted{k}")))
            for k in range(4)]  # run_live_host asserts the exit code
    assert all(int(hits) > 0 and int(misses) == 0 for hits, misses, _ in runs[1:]), runs
    inputs = {name: unit.BY_NAME[name].start for name in unit.INPUTS}
    response, _ = unit.evaluate(unit.quantized(inputs), unit.default_material(), unit.FAST)
    assert {force for _, _, force in runs} == {repr(response["creping_force"])}


RELOADING_HOST = """
import os, shutil, sys
sys.path.insert(0, sys.argv[2])
from fmpy import extract
from fmu_hosts import LowLevel
forces = []
for _ in range(2):
    folder = extract(sys.argv[1])
    host = LowLevel(sys.argv[1], start={"fidelity": 1}, unzipdir=folder)
    forces.append(host.get()["creping_force"])
    host.free()
    shutil.rmtree(folder)  # as simulate_fmu does at the end of each run
print(*forces)
sys.stdout.flush()
os._exit(0)
"""


def test_live_evaluation_works_again_after_the_first_extraction_is_deleted(fmu, tmp_path):
    """A host that loads the FMU again (simulate_fmu twice) got zeros from the second load
    on: the warm worker read its scene from the first extraction, deleted since."""
    out = subprocess.run([sys.executable, "-c", RELOADING_HOST, fmu,
                          str(Path(__file__).parent)], capture_output=True, text=True,
                         env=host_environment(tmp_path))
    assert out.returncode == 0, out.stderr
    first, second = (float(x) for x in out.stdout.split())
    assert first > 0 and second == first


def test_build_fmu_takes_every_only_given(tmp_path):
    built = build_fmu_module().main(["--dest", str(tmp_path), "--only", "SprayBoom",
                                     "--only", "StretchController"])
    assert built == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["SprayBoom.fmu",
                                                          "StretchController.fmu"]


def test_cross_check_folder_reproduces_its_reference(fmu, tmp_path):
    """The committed fmi-cross-check files, re-simulated with a freshly built FMU, pass
    fmpy's result validation (no signal outside the band around the reference)."""
    import shutil

    from fmpy.util import read_csv, validate_result

    build_fmu = build_fmu_module()
    committed = build_fmu.cross_check_folder(ROOT / "examples" / "cross-check")
    folder = tmp_path / "CrepingUnit"
    shutil.copytree(committed, folder, ignore=shutil.ignore_patterns("*.fmu"))
    shutil.copy2(fmu, folder / "CrepingUnit.fmu")
    for name in ("CrepingUnit_in.csv", "CrepingUnit_ref.csv", "CrepingUnit_ref.opt",
                 "README.md"):
        assert (folder / name).is_file(), name
    reference = read_csv(folder / "CrepingUnit_ref.csv")
    result = build_fmu.simulate_cross_check(folder)
    assert validate_result(result, reference, stop_time=10.0) == 0
    assert set(reference.dtype.names) == {"time", *fmu_hosts.OUTPUTS, "model_status",
                                          "reel_status"}
    assert {int(s) for s in reference["model_status"]} >= {unit.CLAMPED}
    first_clamped = reference["time"][reference["model_status"] == unit.CLAMPED][0]
    assert f"`model_status` 2 from the output at t = {first_clamped:g} s on" in (
        folder / "README.md").read_text().replace("\n", " ")


def test_every_fmi_unit_has_the_base_units_and_display_factors_pint_gives():
    """N.m/kg (the SprayBoom's adhesion gain, N/m per kg/m2 = m2/s2) was declared m3/s2."""
    import pint

    from crepe_model.fmi import UNITS

    registry = pint.UnitRegistry()
    written = lambda name: re.sub(r"([a-z])(\d)", r"\1**\2", name.replace(".", "*"))  # noqa: E731
    dimensions = {"kg": "[mass]", "m": "[length]", "s": "[time]"}
    for name, (base, displays) in UNITS.items():
        unit = registry.Quantity(1.0, written(name)) if name != "1" else registry.Quantity(1.0)
        expected = {dimensions[k]: v for k, v in base.items() if k != "rad"}
        assert dict(unit.dimensionality) == expected, name
        for display, factor in displays.items():
            shown = unit.to(written(display).replace("%", "percent").replace("um", "micrometer"))
            assert shown.magnitude == pytest.approx(factor, rel=1e-12), (name, display)


def test_a_state_of_another_build_is_refused_naming_what_differs(fmu, tmp_path):
    """A state serialized by the packaged FMU was restored into one built with another table
    (the window, or E1 = 2 GPa) or another build: the instance then reported youngs_modulus
    1e9 while interpolating the 2 GPa table."""
    host = LowLevel(fmu, start={"reel_delay": 0.3})
    host.fmu.doStep(0.0, 0.1)
    serialized = host.fmu.serializeFMUstate(host.fmu.getFMUstate())
    host.free()
    data = json.loads(table_path().read_text())
    stiffer = json.loads(json.dumps(data))
    stiffer["material"]["youngs_modulus"] = 2e9
    spec = next(s for s in build_fmu_module().FMUS if s.name == "CrepingUnit")
    builds = {"response table's material youngs_modulus = 1000 MPa": stiffer,
              "response table '": window_table(data), "FMU GUID '": None}  # None: packaged
    for k, (words, table) in enumerate(builds.items()):
        folder = tmp_path / str(k)
        folder.mkdir()
        other = (str(build_fmu_module().build(spec, folder)) if table is None
                 else fmu_with_table(folder, table)[1])
        host = LowLevel(other)
        host.fmu.doStep(0.0, 0.1)
        own = host.get()
        state = host.fmu.deSerializeFMUstate(serialized)
        host.fmu.setFMUstate(state)
        host.fmu.freeFMUstate(state)
        assert f"fmi2SetFMUstate: not a state of this FMU (the state was saved with {words}" in (
            host.messages[-1][1]), words
        assert host.messages[-1][1].endswith("the instance keeps its own state")
        assert host.get() == own
        youngs = host.vars["youngs_modulus"].valueReference
        assert host.fmu.getReal([youngs]) == [(table or data)["material"]["youngs_modulus"]]
        host.free()


def test_reel_status_says_what_the_reel_side_outputs_are(fmu):
    """After a stop and restart the reel side read stretch 0 for reel_delay while
    model_status said 1."""
    host = LowLevel(fmu, start={"reel_delay": 0.2})
    reel_status = [host.vars["reel_status"].valueReference]
    rows = []
    for k, speed in enumerate((0.0, 20.0, 20.0, 20.0, 20.0)):
        host.set({"yankee_speed": speed})
        host.fmu.doStep(0.1 * k, 0.1)
        rows.append((host.get()["model_status"], host.fmu.getInteger(reel_status)[0],
                     host.get()["stretch"] > 0.0))
    stopped, formed = unit.STOPPED, unit.INTERPOLATED
    assert rows == [(stopped, formed, True), (formed, formed, True), (formed, stopped, False),
                    (formed, formed, True), (formed, formed, True)]
    _, vars_ = fmu_hosts.variables(fmu)
    assert int(vars_["reel_status"].valueReference) > max(
        int(v.valueReference) for name, v in vars_.items() if name != "reel_status")
    host.free()


def test_an_impossible_start_input_is_worded_for_initialisation(fmu):
    host = LowLevel(fmu, start={"creping_angle": 80.0})  # degrees where radians are due
    errors = [text for status, text in host.messages if status == 3]
    assert errors and "at initialisation (t = 0 s): no outputs, model_status 4" in errors[-1]
    assert "refused" not in errors[-1].split("not physical")[1]  # no step was taken
    host.free()


def test_bench_times_the_evaluation_itself_in_the_warm_worker(fmu):
    """crepe unit bench timed "the evaluation itself" with a second extraction, which
    started a second worker process: a warm overhead of -0.738 s."""
    measured = startup(fmu)
    assert measured["workers"] == 1  # the second instance evaluates in the first's worker
    assert measured["first"] > 0.0 and measured["evaluation"] > 0.0


def changes(rows: list[dict], name: str) -> list[int]:
    """The steps (0-based) at whose end ``name`` differs from the step before."""
    return [k for k in range(1, len(rows)) if rows[k][name] != rows[k - 1][name]]


@pytest.mark.parametrize("start", [0.0, 1.7e9])
def test_the_reel_side_is_the_blade_side_reel_delay_later_on_any_clock(fmu, start):
    """On an epoch clock (1.7e9 s) the reel side lagged one 1 ms step more than reel_delay
    (5 ms): the delay line's "just after a record" slack was relative, 1.7 ms there."""
    host = LowLevel(fmu, start={"reel_delay": 0.005}, start_time=start)
    rows = []
    for k in range(12):
        if k == 2:
            host.set({"yankee_speed": 25.0})
        host.fmu.doStep(start + k * 1e-3, 1e-3)
        rows.append(host.get())
    host.free()
    assert changes(rows, "creping_force") == [2]  # the blade side at the end of the step
    assert changes(rows, "stretch") == [7]  # 5 steps (reel_delay) later, at any clock


def test_a_long_delay_line_is_saved_compactly_without_an_object_per_record(fmu):
    """getFMUstate deep-copied the delay line, lists per record (0.156 s after 20000 changing
    1 ms steps with reel_delay 3600 s, serializeFMUstate 0.241 s and 1.4 MB: ~100 bytes a
    record). Its records are all needed (each shows at the reel later), so a state is linear
    in them, but at 41 bytes a record in memory and 55 serialised."""
    import tracemalloc

    host = LowLevel(fmu, start={"reel_delay": 3600.0})
    steps = 5000
    for k in range(steps):
        host.set({"yankee_speed": 20.0 + 1e-3 * (k % 1000)})  # a new reel side at each step
        host.fmu.doStep(k * 1e-3, 1e-3)
    host.fmu.freeFMUstate(host.fmu.getFMUstate())  # the state's origin is found once
    tracemalloc.start()  # the slave runs in this interpreter: its allocations are traced
    state = host.fmu.getFMUstate()
    copied = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert copied / steps < 48  # bytes a record: the columns copied, nothing per record
    serialized = host.fmu.serializeFMUstate(state)
    assert len(serialized) / steps < 60
    host.fmu.freeFMUstate(state)
    host.free()


def test_fmu_state_is_exact_across_a_dropping_delay_line(fmu):
    """Rollback and a serialize round trip replay identically after the delay line has
    dropped (and compacted away) records no step can see any more."""
    host = LowLevel(fmu, start={"reel_delay": 0.5})
    vr = host.vars["reel_status"].valueReference

    def run(first: int, steps: int) -> list:
        rows = []
        for k in range(first, first + steps):
            host.set({"yankee_speed": 20.0 + 0.01 * (k % 7), "creping_ratio": 0.2 + 1e-4 * k})
            host.fmu.doStep(k * 1e-3, 1e-3)
            rows.append((host.get(), host.fmu.getInteger([vr])[0]))
        return rows

    run(0, 2500)  # 2000 records dropped, the front compacted away
    state = host.fmu.getFMUstate()
    serialized = host.fmu.serializeFMUstate(state)
    reference = run(2500, 700)
    assert len(changes([row for row, _ in reference], "stretch")) > 600
    host.fmu.setFMUstate(state)
    assert run(2500, 700) == reference
    restored = host.fmu.deSerializeFMUstate(serialized)
    assert host.fmu.serializeFMUstate(restored) == serialized  # a state read back, again
    host.fmu.setFMUstate(restored)
    assert run(2500, 700) == reference
    host.fmu.freeFMUstate(state)
    host.fmu.freeFMUstate(restored)
    host.free()


def test_a_second_terminate_is_refused_with_an_error(fmu):
    """fmi2Terminate in the Terminated state returned fmi2OK without a word; FMI 2.0 does
    not allow it (pythonfmu cannot return fmi2Error there: it is logged)."""
    host = LowLevel(fmu)
    host.fmu.doStep(0.0, 0.1)
    host.fmu.terminate()
    assert host.messages == []
    host.fmu.terminate()
    assert host.messages == [(3, "fmi2Terminate: the instance is already terminated; after "
                                 "fmi2Terminate only fmi2FreeInstance or fmi2Reset may follow "
                                 "(and the getters and FMU state calls)")]
    assert host.categories == ["logStatusError"]
    host.fmu.reset()  # a reset instance can be terminated again, once
    host.initialise({})
    host.fmu.doStep(0.0, 0.1)
    host.fmu.terminate()
    assert len(host.messages) == 1
    host.fmu.freeInstance()
    host.remove_extraction()


def test_do_step_is_one_template_around_each_slaves_take_step():
    """doStep was written twice (the CrepingUnit slave and fmi.PlantSlave): refusal, gap
    warning, traceback to Discard and the clock are GuardedSlave.do_step's, the step itself
    the slave's take_step."""
    from pythonfmu import Fmi2Slave
    from pythonfmu.enums import Fmi2Status

    from crepe_model.fmi import GuardedSlave, PlantSlave

    class Toy(GuardedSlave, Fmi2Slave):
        outcome: object = True  # take_step's answer, or "raise"

        def exit_initialization_mode(self):
            self.enter_step_mode()

        def take_step(self, current_time: float, step_size: float) -> bool:
            self.calls.append(current_time)
            if self.outcome == "raise":
                raise RuntimeError("boom")
            return self.outcome

    def step(t: float) -> tuple[bool, list]:
        taken = toy.do_step(t, 0.1)
        logged = [(m.status, m.msg) for m in toy.log_queue]
        toy.log_queue.clear()
        return taken, logged

    toy = Toy(instance_name="toy")
    toy.calls = []
    taken, logged = step(0.0)
    assert not taken and logged[0][0] == Fmi2Status.discard and "instantiated mode" in logged[0][1]
    toy.setup_experiment(0.0)
    toy.enter_initialization_mode()
    toy.exit_initialization_mode()
    assert step(0.0) == (True, []) and toy.clock == 0.1
    toy.outcome = False  # discarded by the slave: the clock stays
    assert step(0.1) == (False, []) and toy.clock == 0.1
    toy.outcome = "raise"
    taken, [(status, text)] = step(0.1)
    assert not taken and status == Fmi2Status.discard and toy.clock == 0.1
    assert text.startswith("doStep at t = 0.1 s: Traceback") and "RuntimeError: boom" in text
    toy.outcome = True
    taken, [(status, text)] = step(0.5)
    assert taken and status == Fmi2Status.warning and "starts after the end" in text
    assert toy.clock == 0.6 and toy.calls == [0.0, 0.1, 0.1, 0.5]
    sys.path.insert(0, str(ROOT / "fmu_src"))
    import crepingunit_slave

    for slave in (PlantSlave, crepingunit_slave.CrepingUnit):  # neither writes its own
        assert "take_step" in vars(slave) and "do_step" not in vars(slave)
