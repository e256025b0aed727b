"""The CrepingUnit without FMI: input checks, clamping, the reel delay line, state, the
response table and its provenance, and live evaluation."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import constant_fast_table, crepe, window_table

from crepe_model import unit
from crepe_model.errors import UserInterruptError
from crepe_model.fmi import ForeignStateError
from crepe_model.response_table import (
    COMPARED,
    DEFAULT_GRID,
    OFF_GRID,
    build_table,
    check_table,
    grid_points,
    load_table,
    provenance,
    stored_point_path,
    table_path,
)
from crepe_model.unit import CrepingUnit, UnitInputError

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def initialised(**values) -> CrepingUnit:
    model = CrepingUnit()
    model.values.update(values)
    messages = model.initialize(0.0)
    assert not model.problem, messages
    return model


def test_interface_names_are_the_public_contract():
    assert unit.INPUTS == ("yankee_speed", "creping_ratio", "creping_angle", "adhesion_energy",
                           "basis_weight")
    assert unit.PARAMETERS == ("youngs_modulus", "plastic_modulus", "yield_stress",
                               "viscosity", "mode_ratio", "fidelity", "reel_delay")
    outputs = tuple(v.name for v in unit.VARIABLES if v.causality == "output")
    assert outputs == ("creping_force", "creping_force_peak", "crepe_wavelength",
                       "crepe_amplitude", "stretch", "initial_modulus", "model_status",
                       "reel_status")  # appended: the value references before it hold


def test_valid_box_covers_table_1_1():
    by = unit.BY_NAME
    assert by["yankee_speed"].minimum <= 900 / 60 and by["yankee_speed"].maximum >= 3000 / 60
    assert by["creping_ratio"].minimum <= 0.20 and by["creping_ratio"].maximum >= 0.40
    assert by["creping_angle"].minimum <= math.radians(70)
    assert by["creping_angle"].maximum >= math.radians(100)
    assert by["adhesion_energy"].minimum <= 20 and by["adhesion_energy"].maximum >= 200
    assert by["basis_weight"].minimum <= 0.015 and by["basis_weight"].maximum >= 0.025


@pytest.mark.parametrize("name, value", [
    ("yankee_speed", math.nan), ("yankee_speed", -3.0),  # 0 is a stop (below)
    ("creping_ratio", -0.1), ("creping_ratio", 1.0), ("creping_angle", math.inf),
    ("creping_angle", 0.0), ("creping_angle", math.pi), ("adhesion_energy", 0.0),
    ("basis_weight", -0.01),
])
def test_impossible_inputs_refuse_the_step_and_keep_the_outputs(name, value):
    model = initialised()
    before = dict(model.values)
    model.values[name] = value
    with pytest.raises(UnitInputError) as refusal:
        model.step(0.0, 0.1)
    # the value as a user reads it, in its display unit
    assert f"{name} = {unit.BY_NAME[name].shown(value)}" in str(refusal.value)
    assert all(model.values[k] == before[k] for k in unit.RESPONSE)
    model.values[name] = before[name]  # usable again with a good value
    assert model.step(0.1, 0.1)[0]


def test_an_impossible_start_input_is_refused_and_the_status_says_so():
    """The start outputs read 0 with model_status 0, "computed", after an impossible start
    input; an angle set in degrees was shown as 4583.66 deg with no hint of the unit."""
    model = CrepingUnit()
    model.values["creping_angle"] = 80.0  # degrees where radians are due
    with pytest.raises(UnitInputError, match=re.escape(
            "creping_angle = 4583.66 deg (set as 80 rad) is not physical")):
        model.initialize(0.0)
    assert model.values["model_status"] == unit.REFUSED and not model.problem
    model.values["creping_angle"] = math.radians(80.0)
    assert model.step(0.0, 0.1)[0]  # usable with a possible input
    assert model.values["model_status"] in (unit.INTERPOLATED, unit.NO_CREPE)


def test_a_clamp_warning_shows_the_value_apart_from_its_bound():
    """0.4000001 was shown as "40 % is outside [15 %, 40 %]; clamped to 40 %"."""
    model = CrepingUnit()
    model.values["creping_ratio"] = 0.4000001
    (level, text), = model.initialize(0.0)
    assert level == "warning" and "creping_ratio = 40.00001 % is outside" in text
    assert text.endswith("; clamped to 40 %")
    model.values["creping_ratio"] = 0.4 * (1 + 1e-15)  # a rounding step over, as drives send
    assert model.step(0.0, 0.1) == (True, [])
    assert model.inputs["creping_ratio"] == 0.4


def test_a_held_clamped_input_is_warned_of_once():
    """A 120 s plant run with an input held outside the window logged 2471 warnings, one
    per step; model_status flags every clamped step, the log the change."""
    model = initialised()
    model.values["yankee_speed"] = 60.0  # above 3000 m/min
    warned = [model.step(0.1 * k, 0.1) for k in range(5)]
    assert [len(messages) for _, messages in warned] == [1, 0, 0, 0, 0]
    assert model.values["model_status"] == unit.CLAMPED
    model.values["yankee_speed"] = 25.0  # back inside: no warning, and clamped again later
    assert model.step(0.5, 0.1) == (True, [])
    model.values["yankee_speed"] = 60.0
    assert len(model.step(0.6, 0.1)[1]) == 1
    saved = model.state()  # the FMU state carries what was warned of
    model.values["yankee_speed"] = 25.0
    model.step(0.7, 0.1)
    model.restore(saved)
    assert model.step(0.8, 0.1)[1] == []


def formed_node() -> dict[str, float]:
    """Inputs of a table node where a crepe formed."""
    table = load_table()
    points = grid_points(table.meta["axes"])
    return points[next(i for i, f in enumerate(table.formed) if f == 1.0)]


def test_status_says_interpolated_or_no_crepe():
    model = initialised(**formed_node())
    assert model.values["model_status"] == unit.INTERPOLATED
    assert model.values["crepe_wavelength"] > 0 and model.values["crepe_amplitude"] > 0
    table = load_table()
    points = grid_points(table.meta["axes"])
    flat = points[next(i for i, f in enumerate(table.formed) if f == 0.0)]
    model = initialised(**flat)
    assert model.values["model_status"] == unit.NO_CREPE
    assert model.values["crepe_wavelength"] == 0 and model.values["crepe_amplitude"] == 0
    assert model.values["creping_force"] > 0 and model.values["stretch"] > 0


def test_outside_the_valid_box_is_clamped_warned_and_flagged():
    model = initialised(**formed_node())
    node_speed = model.values["yankee_speed"]
    model.values["yankee_speed"] = 55.0 if node_speed == 50.0 else 1.0
    ok, messages = model.step(0.0, 0.1)
    assert ok and model.values["model_status"] == unit.CLAMPED
    assert any(level == "warning" and "yankee_speed" in text and "clamped" in text
               for level, text in messages)
    clamped = {k: model.values[k] for k in unit.RESPONSE}
    edge = unit.BY_NAME["yankee_speed"].maximum if node_speed == 50.0 else \
        unit.BY_NAME["yankee_speed"].minimum
    model.values["yankee_speed"] = edge  # the edge of the box gives the same outputs
    model.step(0.1, 0.1)
    assert {k: model.values[k] for k in unit.RESPONSE} == clamped
    assert model.values["model_status"] == unit.INTERPOLATED


def test_bad_parameters_refuse_every_step_until_reset():
    model = CrepingUnit()
    model.values["plastic_modulus"] = 2e9  # above E1
    with pytest.raises(UnitInputError, match="plastic_modulus"):
        model.initialize(0.0)
    assert "plastic_modulus" in model.problem
    with pytest.raises(UnitInputError, match="plastic_modulus"):
        model.step(0.0, 0.1)
    model = CrepingUnit()
    model.values["fidelity"] = 7
    with pytest.raises(UnitInputError):
        model.initialize(0.0)
    assert "fidelity = 7" in model.problem and "[0, 3]" in model.problem
    assert model.values["model_status"] == unit.REFUSED  # the outputs say it too


def test_table_mode_refuses_material_the_table_was_not_made_for():
    model = CrepingUnit()
    model.values["youngs_modulus"] = 5e8
    with pytest.raises(UnitInputError):
        model.initialize(0.0)
    assert "youngs_modulus" in model.problem and "fidelity >= 1" in model.problem


@pytest.mark.parametrize(("reel_delay", "reel_change"),
                         [(1.0, 1.1), (0.1, 0.2), (0.25, 0.3), (0.0, 0.1)])
def test_reel_side_outputs_follow_after_the_reel_delay(reel_delay, reel_change):
    """A setpoint changed at t = 0 shows on the blade side at the end of the first 0.1 s
    step; the reel side is that series reel_delay later: first at the first communication
    point after 0 + reel_delay (a delay of one step shows as one step)."""
    model = initialised(reel_delay=reel_delay)
    first = {k: model.values[k] for k in unit.RESPONSE}
    model.values["creping_ratio"] = 0.35
    t, trace = 0.0, []
    for _ in range(20):
        model.step(t, 0.1)
        t += 0.1
        trace.append((round(t, 6), model.values["creping_force"], model.values["stretch"]))
    changed_force = [time for time, force, _ in trace if force != first["creping_force"]]
    changed_stretch = [time for time, _, s in trace if s != first["stretch"]]
    assert changed_force[0] == pytest.approx(0.1)  # blade side: at once
    assert changed_stretch[0] == pytest.approx(reel_change)
    assert changed_stretch == [time for time, _, _ in trace if time >= reel_change - 1e-9]
    assert len(model.history) <= 2  # records no step can see any more are dropped


def test_state_round_trip_replays_identically():
    model = initialised(reel_delay=0.5)
    model.values["creping_angle"] = math.radians(90)
    model.step(0.0, 0.1)
    saved = json.loads(json.dumps(model.state()))  # survives serialisation
    outputs = []
    for k in range(8):
        model.values["yankee_speed"] = 20.0 + k
        model.step(0.1 * (k + 1), 0.1)
        outputs.append({n: model.values[n] for n in unit.RESPONSE})
    model.restore(saved)
    for k in range(8):
        model.values["yankee_speed"] = 20.0 + k
        model.step(0.1 * (k + 1), 0.1)
        assert {n: model.values[n] for n in unit.RESPONSE} == outputs[k]


def test_a_failing_live_run_is_reported_with_its_traceback(monkeypatch):
    def broken(*args):
        raise RuntimeError("kernel exploded")

    monkeypatch.setattr(unit, "evaluate", broken)
    model = initialised(fidelity=1)  # initialise reports the failure, does not raise
    ok, messages = model.step(0.0, 0.1)
    assert not ok and "Traceback" in messages[0][1] and "kernel exploded" in messages[0][1]


def test_live_results_are_cached_per_quantized_setpoint(monkeypatch):
    calls = []

    def fake(inputs, material, fidelity):
        calls.append(inputs)
        return ({k: inputs["yankee_speed"] for k in unit.RESPONSE}, True)

    monkeypatch.setattr(unit, "evaluate", fake)
    model = initialised(fidelity=1)
    for speed in (20.0, 20.01, 20.02, 25.0, 20.0):  # 20.0x lie in one 5 m/min cell
        model.values["yankee_speed"] = speed
        model.step(0.0, 0.1)
    assert len(calls) == 2 and model.values["model_status"] == unit.COMPUTED


# ----------------------------------------------------------------------------- the table


def test_table_records_its_provenance():
    table = load_table()
    meta = table.meta
    for key in ("command", "created", "code_version", "source_hash", "fidelity", "axes",
                "material", "fidelity_settings"):
        assert meta[key] not in (None, "", {})
    assert meta["fidelity"] in unit.FIDELITIES
    assert meta["material"] == unit.default_material()
    points = grid_points(meta["axes"])
    assert len(points) == table.outputs.shape[1] == table.formed.size
    assert np.isfinite(table.formed).mean() > 0.9, meta["failures"]


def test_table_interpolation_is_exact_at_nodes_and_linear_between():
    table = load_table()
    points = grid_points(table.meta["axes"])
    k = next(i for i, f in enumerate(table.formed) if f == 1.0)
    response, formed = table.interpolate(points[k])
    assert formed
    for j, name in enumerate(unit.RESPONSE):
        assert response[name] == pytest.approx(table.outputs[j, k], rel=1e-12)
    # halfway along the speed axis between two finite nodes: the mean of the two forces
    axis = table.axes[0]
    stride = int(np.prod([a.size for a in table.axes[1:]]))
    k = next(i for i in range(table.formed.size - stride) if points[i]["yankee_speed"] == axis[0]
             and np.isfinite(table.outputs[0, [i, i + stride]]).all())
    middle = dict(points[k], yankee_speed=0.5 * (axis[0] + axis[1]))
    expected = 0.5 * (table.outputs[0, k] + table.outputs[0, k + stride])
    assert table.interpolate(middle)[0]["creping_force"] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("which", ["first", "middle"])
def test_table_points_are_what_the_model_computes(which):
    """Recompute grid nodes with the particle model at the table's fidelity."""
    table = load_table()
    points = grid_points(table.meta["axes"])
    k = 0 if which == "first" else len(points) // 2
    response, formed = unit.evaluate(points[k], table.material, table.meta["fidelity"])
    assert formed == bool(table.formed[k])
    for j, name in enumerate(unit.RESPONSE):
        assert response[name] == pytest.approx(table.outputs[j, k], rel=1e-6, abs=1e-12), name


def store_made_up_nodes(work_dir, points, material, skip: int, base: int = 0) -> None:
    """Grid nodes as a finished build stores them, all but ``skip``, with outputs made up
    from the node's index plus ``base`` (so a table's layout can be checked)."""
    for index, inputs in enumerate(points):
        if index == skip:
            continue
        path = stored_point_path(work_dir, unit.FAST, material, inputs)
        path.parent.mkdir(parents=True, exist_ok=True)
        response = {name: float(base + index + j / 10) for j, name in enumerate(unit.RESPONSE)}
        path.write_text(json.dumps({"inputs": inputs, "response": response,
                                    "formed": index % 2 == 0, "wall_time": 1.0,
                                    "material": material}))


def test_table_build_resumes_and_is_made_for_the_given_material(tmp_path):
    """A build computes only the nodes it has not stored, lays them out in grid order and
    records the material it was made for (here a more viscous web than the default)."""
    material = unit.default_material() | {"viscosity": 30.0}
    grid = {name: [unit.BY_NAME[name].minimum, unit.BY_NAME[name].maximum]
            for name in unit.INPUTS}
    points = grid_points(grid)
    store_made_up_nodes(tmp_path / "work", points, material, skip=0)
    store_made_up_nodes(tmp_path / "work", points, unit.default_material(), skip=-1)
    computed = []
    out = tmp_path / "table.json"
    build_table(out, tmp_path / "work", grid, unit.FAST, material, workers=1,
                progress=lambda done, total: computed.append(done))
    assert computed == [len(points)]  # node 0 alone was run
    table = load_table(out)
    assert table.material == material and table.meta["fidelity"] == unit.FAST
    for index in range(1, len(points)):
        assert table.outputs[:, index].tolist() == [index + j / 10
                                                    for j in range(len(unit.RESPONSE))]
        assert table.formed[index] == (index % 2 == 0)
    response, formed = unit.evaluate(points[0], material, unit.FAST)
    assert table.outputs[:, 0].tolist() == [response[name] for name in unit.RESPONSE]
    assert table.formed[0] == formed
    computed.clear()
    build_table(out, tmp_path / "work", grid, unit.FAST, material, workers=1,
                progress=lambda done, total: computed.append(done))
    assert computed == [] and np.array_equal(load_table(out).outputs, table.outputs)


def test_an_interrupted_table_build_keeps_the_nodes_it_finished(tmp_path):
    material = unit.default_material()
    grid = {name: [unit.BY_NAME[name].minimum, unit.BY_NAME[name].maximum]
            for name in unit.INPUTS}
    points = grid_points(grid)
    store_made_up_nodes(tmp_path / "work", points, material, skip=0)
    stored_point_path(tmp_path / "work", unit.FAST, material, points[1]).unlink()

    def ctrl_c(done: int, total: int) -> None:
        raise KeyboardInterrupt  # after the first of the two nodes to run has finished

    with pytest.raises(UserInterruptError) as stopped:
        build_table(tmp_path / "table.json", tmp_path / "work", grid, unit.FAST, material,
                    progress=ctrl_c)
    stored = tmp_path / "work" / "points"
    assert str(stopped.value) == (f"table build interrupted: 31 of 32 grid points are stored in "
                                  f"{stored}; the same command resumes without computing them "
                                  "again")
    assert not (tmp_path / "table.json").exists()
    computed = []
    build_table(tmp_path / "table.json", tmp_path / "work", grid, unit.FAST, material,
                progress=lambda done, total: computed.append(done))
    assert computed == [32] and load_table(tmp_path / "table.json").meta["nodes_computed"] == 1


def test_a_refined_grid_reuses_the_nodes_it_keeps(tmp_path):
    """Nodes are stored by their inputs: a grid with a node added to one axis runs only the
    new nodes, and the old ones keep their values at their new places."""
    material = unit.default_material()
    coarse = {name: [unit.BY_NAME[name].minimum, unit.BY_NAME[name].maximum]
              for name in unit.INPUTS}
    fine = dict(coarse, creping_ratio=[0.15, 0.2, 0.4])
    store_made_up_nodes(tmp_path / "work", grid_points(coarse), material, skip=-1)
    added = [p for p in grid_points(fine) if p["creping_ratio"] == 0.2]
    store_made_up_nodes(tmp_path / "work", added, material, skip=0, base=1000)
    computed = []
    out = tmp_path / "table.json"
    build_table(out, tmp_path / "work", fine, unit.FAST, material, workers=1,
                progress=lambda done, total: computed.append(done))
    assert computed == [48]  # the first added node alone was run
    table = load_table(out)
    assert table.meta["nodes_computed"] == 1
    for index, inputs in enumerate(grid_points(fine)):
        if inputs["creping_ratio"] != 0.2:
            old = grid_points(coarse).index(inputs)
            assert table.outputs[0, index] == old and table.formed[index] == (old % 2 == 0)
        elif inputs != added[0]:
            assert table.outputs[0, index] == 1000 + added.index(inputs)


def small_grid() -> dict[str, list[float]]:
    """The smallest grid a table can have: each input's valid range, 32 nodes."""
    return {name: [unit.BY_NAME[name].minimum, unit.BY_NAME[name].maximum]
            for name in unit.INPUTS}


MADE_UP_FORCE = 123.0
"""The creping force :func:`made_up_node` gives."""

DYING = {"marker": None, "always": False}
"""How :func:`dying_node` dies: once per ``marker`` file, or ``always``."""


def made_up_node(inputs: dict, material: dict, fidelity: int) -> dict:
    """A grid node's record as evaluate_point makes it, its outputs made up (MADE_UP_FORCE)
    instead of a particle run."""
    response = dict.fromkeys(unit.RESPONSE, 0.0) | {"creping_force": MADE_UP_FORCE}
    return {"inputs": inputs, "response": response, "formed": True, "wall_time": 0.5}


def dying_node(inputs: dict, material: dict, fidelity: int) -> dict:
    """A grid node whose worker process is killed while it runs it: the first time (its
    DYING marker file not made yet), or every time; else :func:`made_up_node`."""
    import os
    import signal

    marker = DYING["marker"]
    if DYING["always"] or not marker.exists():
        marker.write_text("died")
        os.kill(os.getpid(), signal.SIGKILL)
    return made_up_node(inputs, material, fidelity)


def test_a_damaged_stored_node_is_warned_about_and_computed_again(tmp_path, monkeypatch):
    # a truncated node file stopped crepe unit table with a JSONDecodeError traceback
    from crepe_model import response_table

    monkeypatch.setattr(response_table, "evaluate_point", made_up_node)
    material, grid = unit.default_material(), small_grid()
    points = grid_points(grid)
    store_made_up_nodes(tmp_path / "work", points, material, skip=-1)
    truncated = stored_point_path(tmp_path / "work", unit.FAST, material, points[0])
    truncated.write_text(truncated.read_text()[:20])
    partial = stored_point_path(tmp_path / "work", unit.FAST, material, points[1])
    partial.write_text(json.dumps({"inputs": points[1]}))  # whole JSON, parts missing
    out = tmp_path / "table.json"
    with pytest.warns(UserWarning) as caught:
        build_table(out, tmp_path / "work", grid, unit.FAST, material, workers=1)
    messages = [str(w.message) for w in caught]
    assert [m.split(": ")[0] for m in messages] == [str(truncated), str(partial)]
    assert all("a damaged stored point" in m and "computing it again" in m for m in messages)
    table = load_table(out)
    assert table.meta["nodes_computed"] == 2
    assert table.outputs[0, :2].tolist() == [MADE_UP_FORCE] * 2
    assert table.outputs[0, 2] == 2  # store_made_up_nodes's, kept
    assert json.loads(truncated.read_text())["response"]["creping_force"] == MADE_UP_FORCE
    assert truncated.name.startswith(f"f{unit.FAST}-")  # the node's name, as before


def test_a_table_node_whose_worker_dies_is_run_once_more(tmp_path, monkeypatch):
    # the sweep ran a point lost with its worker once more; the table build re-raised
    from crepe_model import response_table

    monkeypatch.setattr(response_table, "evaluate_point", dying_node)
    monkeypatch.setitem(DYING, "marker", tmp_path / "died")
    material, grid = unit.default_material(), small_grid()
    store_made_up_nodes(tmp_path / "work", grid_points(grid), material, skip=0)
    out = tmp_path / "table.json"
    with pytest.warns(UserWarning, match="a table build worker process died: running its 1 "
                                         "lost grid points once more"):
        build_table(out, tmp_path / "work", grid, unit.FAST, material, workers=1)
    assert (tmp_path / "died").exists()  # it did die once
    table = load_table(out)
    assert table.meta["nodes_computed"] == 1 and table.outputs[0, 0] == MADE_UP_FORCE


def test_a_table_node_whose_worker_dies_twice_stops_the_build_keeping_the_others(
        tmp_path, monkeypatch):
    from crepe_model import response_table
    from crepe_model.errors import CrepeError

    monkeypatch.setattr(response_table, "evaluate_point", dying_node)
    monkeypatch.setitem(DYING, "marker", tmp_path / "died")
    monkeypatch.setitem(DYING, "always", True)
    material, grid = unit.default_material(), small_grid()
    store_made_up_nodes(tmp_path / "work", grid_points(grid), material, skip=0)
    out = tmp_path / "table.json"
    with pytest.warns(UserWarning, match="running its 1 lost grid points once more"), \
            pytest.raises(CrepeError) as refused:
        build_table(out, tmp_path / "work", grid, unit.FAST, material, workers=1)
    assert str(refused.value) == (
        "table build: 1 of 32 grid points could not be computed: its worker process died "
        "(killed from outside, or out of memory), and again when it was run once more; 31 of "
        f"32 grid points are stored in {tmp_path / 'work' / 'points'}; the same command "
        "resumes without computing them again")
    assert not out.exists()


def test_table_command_makes_the_table_for_the_set_material(tmp_path):
    material = unit.default_material() | {"viscosity": 30.0}
    store_made_up_nodes(tmp_path / "work", grid_points(DEFAULT_GRID), material, skip=-1)
    out = tmp_path / "table.json"
    done = crepe("unit", "table", "--set", "viscosity=30 Pa s", "--fidelity", "1",
                 "--workers", "1", "-o", out, "--work-dir", tmp_path / "work")
    assert done.returncode == 0, done.stderr
    assert f"{out}: 243 points (0 computed, 243 stored), 0 failed" in done.stdout
    table = load_table(out)
    assert table.material == material
    assert '--set "viscosity=30 Pa s"' in table.meta["command"]
    check_table(out)


def test_a_unit_starts_with_the_material_of_its_table(tmp_path):
    data = json.loads(table_path().read_text())
    data["material"]["youngs_modulus"] = 2e9
    other = tmp_path / "table.json"
    other.write_text(json.dumps(data))
    model = CrepingUnit(table_file=str(other))
    assert model.values["youngs_modulus"] == 2e9
    assert not model.initialize(0.0) and model.values["model_status"] in (
        unit.INTERPOLATED, unit.NO_CREPE)
    assert CrepingUnit().values["youngs_modulus"] == unit.BY_NAME["youngs_modulus"].start


@pytest.mark.parametrize("option, value, words", [
    ("--set", "fidelity=2", ["--set fidelity", "not a material parameter", "youngs_modulus"]),
    ("--set", "plastic_modulus=2 GPa", ["plastic_modulus", "E2 <= E1"]),
    ("--set", "yield_stress=5 kg", ["yield_stress", "5 kg"]),
    ("--axis", "creping_angle=60, 80 deg", ["--axis", "creping_angle = [60 deg, 80 deg]",
                                            "within the valid range [70 deg, 100 deg]"]),
    ("--axis", "creping_ratio=30, 20 %", ["creping_ratio = [30 %, 20 %]", "2 increasing"]),
    ("--axis", "creping_ratio=0.2", ["creping_ratio = [20 %]", "2 increasing values"]),
    ("--axis", "fidelity=1, 2", ["--axis fidelity", "not an input", "yankee_speed"]),
    ("--axis", "yankee_speed=1200, 1500 kg", ["yankee_speed", "1200 kg", "speed"]),
])
def test_table_build_refuses_what_it_cannot_be_made_for(tmp_path, option, value, words):
    done = crepe("unit", "table", option, value, "-o", tmp_path / "t.json",
                 "--work-dir", tmp_path / "work")
    assert done.returncode == 2, done.stderr
    assert all(word in done.stderr for word in words), done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "work").exists()


def test_table_command_builds_the_grid_of_an_operating_window(tmp_path):
    """--axis sets an input's nodes (display units, the last value's unit for all); the table
    is made on that grid, ships, and says which window it covers."""
    grid = dict(DEFAULT_GRID, yankee_speed=[1100 / 60, 1400 / 60, 1700 / 60],
                creping_angle=[math.radians(75.0), math.radians(88.0)])
    material = unit.default_material()
    store_made_up_nodes(tmp_path / "work", grid_points(grid), material, skip=-1)
    out = tmp_path / "table.json"
    done = crepe("unit", "table", "--axis", "yankee_speed=1100, 1400, 1700 m/min",
                 "--axis", 'creping_angle=["75 deg", "88 deg"]', "--fidelity", "1",
                 "--workers", "1", "-o", out, "--work-dir", tmp_path / "work")
    assert done.returncode == 0, done.stderr
    assert f"{out}: 162 points (0 computed, 162 stored), 0 failed" in done.stdout  # 3x3x2x3x3
    table = check_table(out)
    for name, axis in grid.items():
        assert table.meta["axes"][name] == pytest.approx(axis, rel=1e-12), name
    assert '--axis "yankee_speed=1100, 1400, 1700 m/min"' in table.meta["command"]
    line = provenance(table)
    assert "operating window: yankee_speed 1100 m/min to 1700 m/min; creping_angle 75 deg " \
           "to 88 deg" in line and "creping_ratio" not in line
    assert "operating window" not in provenance(load_table())


def test_table_mode_clamps_inputs_to_the_tables_window(tmp_path):
    """Outside a window table's box, table mode interpolates at its edge, warns naming the
    window and flags the outputs as clamped; the live fidelities are not held to it."""
    data = window_table(json.loads(table_path().read_text()))
    path = tmp_path / "window.json"
    path.write_text(json.dumps(data))
    window = load_table(path)
    low, high = window.window["creping_angle"]
    assert (math.degrees(low), math.degrees(high)) == pytest.approx((70.0, 85.0))
    model = CrepingUnit(table_file=str(path))
    model.values["creping_angle"] = math.radians(95.0)  # inside the valid box, not the window
    messages = model.initialize(0.0)
    assert not [m for m in messages if m[0] == "error"]
    assert any(level == "warning" and "creping_angle" in text and "table's window" in text
               and "clamped to 85 deg" in text for level, text in messages), messages
    ok, messages = model.step(0.0, 0.1)
    assert ok and model.values["model_status"] == unit.CLAMPED
    edge = {name: model.values[name] for name in unit.INPUTS} | {"creping_angle": high}
    expected, _ = window.interpolate(edge)
    assert {name: model.values[name] for name in unit.BLADE_SIDE} == {
        name: expected[name] for name in unit.BLADE_SIDE}
    seen = []
    live = CrepingUnit(evaluator=lambda inputs, material, fidelity: (
        seen.append(inputs) or (dict.fromkeys(unit.RESPONSE, 1.0), True)),
        table_file=str(path))
    live.values.update(fidelity=unit.FAST, creping_angle=math.radians(95.0))
    assert not live.initialize(0.0)
    assert live.values["model_status"] == unit.COMPUTED
    assert seen[0]["creping_angle"] == pytest.approx(math.radians(95.0))


@pytest.mark.parametrize("change, words", [
    (lambda d: d["axes"].update(yankee_speed=[10.0, 30.0, 40.0]),
     ["yankee_speed", "600 m/min", "within the valid range [900 m/min, 3000 m/min]"]),
    (lambda d: d["outputs"]["stretch"].pop(), ["stretch has 242 values", "243 nodes"]),
    (lambda d: d["material"].update(plastic_modulus=5e9), ["plastic_modulus", "E2 <= E1"]),
    (lambda d: d.pop("formed"), ["malformed", "'formed'"]),
    (lambda d: d.update(format="something else"), ["not a"]),
])
def test_a_table_unfit_to_ship_is_refused_naming_why(tmp_path, change, words):
    data = json.loads(table_path().read_text())
    change(data)
    path = tmp_path / "table.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError) as caught:
        check_table(path)
    assert str(path) in str(caught.value)
    assert all(word in str(caught.value) for word in words), caught.value


def made_up_study(factor: float) -> list[dict]:
    """Reference-fidelity rows at the study's points, each output ``factor`` times the
    packaged table's interpolation there."""
    table = load_table()
    rows = []
    for k, inputs in enumerate(OFF_GRID):
        response, formed = table.interpolate(inputs)
        rows.append({"point": k, "fidelity": unit.REFERENCE, "inputs": dict(inputs),
                     "response": {n: factor * response[n] for n in COMPARED},
                     "formed": formed, "wall_time": 3600.0})
    return rows


def test_accuracy_study_scores_the_table_against_stored_runs(tmp_path):
    rows = tmp_path / "study.json"
    rows.write_text(json.dumps(made_up_study(2.0)))
    done = crepe("unit", "accuracy", "--rows", rows, "-o", tmp_path / "new.md")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "new.md").read_text()
    assert "| 0 table |" in text and "| 50.0%, 50.0% | 50.0%, 50.0% | 50.0%, 50.0% |" in text
    assert f"stored in `{rows}`" in text
    stored = json.loads((tmp_path / "new.json").read_text())
    assert sorted((r["point"], r["fidelity"]) for r in stored) == sorted(
        (k, f) for k in range(len(OFF_GRID)) for f in (unit.TABLE, unit.REFERENCE))


@pytest.mark.parametrize("content, words", [
    (lambda rows: rows[1]["inputs"].update(creping_ratio=0.3), ["row 1", "fidelity 3"]),
    (lambda rows: [r.update(fidelity=2) for r in rows], ["no reference-fidelity rows"]),
    (lambda rows: rows.append("a row"), ["not the JSON of a study"]),
])
def test_accuracy_study_refuses_rows_it_cannot_score_against(tmp_path, content, words):
    data = made_up_study(1.0)
    content(data)
    rows = tmp_path / "study.json"
    rows.write_text(json.dumps(data))
    done = crepe("unit", "accuracy", "--rows", rows, "-o", tmp_path / "new.md")
    assert done.returncode == 2 and all(w in done.stderr for w in words), done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "new.md").exists()


@pytest.mark.parametrize("command", [["accuracy", "--rows", "ROWS"],
                                     ["table-error", "--rows", "ROWS"], ["accuracy"]])
def test_a_report_given_as_json_is_refused_before_it_overwrites_the_rows(tmp_path, command):
    # -o rows.json wrote the rows there, then the markdown report over them (rc 0)
    rows = tmp_path / "study.json"
    rows.write_text(json.dumps(made_up_study(2.0)))
    before = rows.read_text()
    args = [str(rows) if word == "ROWS" else word for word in command]
    done = crepe("unit", *args, "-o", rows, timeout=120)  # not the hours of runs
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr == (f"error: -o {rows}: the report is markdown, and the JSON of its "
                           f"rows is written beside it as {rows}: the report would overwrite "
                           f"the rows; give a .md file, e.g. -o {rows.with_suffix('.md')}\n")
    assert rows.read_text() == before and not rows.with_suffix(".md").exists()


def test_table_build_runs_its_nodes_on_a_dask_cluster(tmp_path, dask_cluster):
    """--scheduler: the nodes not yet stored run on a real Dask scheduler and worker."""
    material = unit.default_material()
    grid = {name: [unit.BY_NAME[name].minimum, unit.BY_NAME[name].maximum]
            for name in unit.INPUTS}
    points = grid_points(grid)
    store_made_up_nodes(tmp_path / "work", points, material, skip=0)
    out = tmp_path / "table.json"
    done = crepe("unit", "table", "--scheduler", dask_cluster, "--fidelity", "1",
                 "--axis", "yankee_speed=900, 3000 m/min", "--axis", "creping_ratio=15, 40 %",
                 "--axis", "creping_angle=70, 100 deg", "--axis", "adhesion_energy=20, 200",
                 "--axis", "basis_weight=15, 25 g/m2", "-o", out, "--work-dir",
                 tmp_path / "work", timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"{out}: 32 points (1 computed, 31 stored), 0 failed" in done.stdout
    table = load_table(out)
    assert f"--scheduler {dask_cluster}" in table.meta["command"]
    response, formed = unit.evaluate(points[0], material, unit.FAST)
    assert table.outputs[:, 0].tolist() == [response[name] for name in unit.RESPONSE]
    assert table.formed[0] == formed and table.outputs[0, 1] == 1.0  # node 1 was stored
    assert "operating window" not in provenance(table)


def test_table_error_scores_a_table_against_the_model_inside_its_window(tmp_path):
    """crepe unit table-error: model runs at the table's fidelity at points spread over its
    window, the table's error there; --rows scores a table against stored runs."""
    table = tmp_path / "window.json"
    constant_fast_table(table)
    report = tmp_path / "error.md"
    done = crepe("unit", "table-error", table, "--points", "2", "--workers", "2",
                 "-o", report, "--work-dir", tmp_path / "work", timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"2 model runs (2 computed, 0 stored in {tmp_path / 'work' / 'points'})" in done.stdout
    rows = json.loads(report.with_suffix(".json").read_text())
    window = load_table(table).window
    assert len(rows) == 2 and all(r["fidelity"] == unit.FAST for r in rows)
    for name, (low, high) in window.items():  # one point in each half of every range
        halves = sorted(int(2 * (r["inputs"][name] - low) / (high - low)) for r in rows)
        assert halves == [0, 1], name
    force = [abs(1.0 / r["response"]["creping_force"] - 1.0) for r in rows]
    assert (f"| creping_force | {100 * np.median(force):.1f}%, {100 * max(force):.1f}% | 2 |"
            in report.read_text())
    response, _ = unit.evaluate(rows[0]["inputs"], unit.default_material(), unit.FAST)
    assert rows[0]["response"] == response
    # the same runs score another table of the same fidelity and material
    constant_fast_table(table, value=2.0)
    again = crepe("unit", "table-error", table, "--rows", report.with_suffix(".json"),
                  "-o", tmp_path / "again.md")
    assert again.returncode == 0, again.stderr
    force = [abs(2.0 / r["response"]["creping_force"] - 1.0) for r in rows]
    assert (f"| creping_force | {100 * np.median(force):.1f}%, {100 * max(force):.1f}% | 2 |"
            in (tmp_path / "again.md").read_text())


@pytest.mark.parametrize("change, words", [
    (lambda rows: rows[0]["inputs"].update(creping_angle=math.radians(95.0)),
     ["row 0", "inside the table's window"]),
    (lambda rows: rows[1].update(fidelity=unit.STANDARD), ["row 1", "fidelity 2", "fidelity 1"]),
    (lambda rows: rows.append("a row"), ["row 2"]),
])
def test_table_error_refuses_runs_it_cannot_score_against(tmp_path, change, words):
    table = tmp_path / "window.json"
    constant_fast_table(table)
    inputs = {name: low for name, (low, high) in load_table(table).window.items()}
    rows = [{"point": k, "fidelity": unit.FAST, "material": unit.default_material(),
             "inputs": dict(inputs), "formed": True, "wall_time": 1.0,
             "response": dict.fromkeys(unit.RESPONSE, 1.0)} for k in range(2)]
    change(rows)
    stored = tmp_path / "rows.json"
    stored.write_text(json.dumps(rows))
    done = crepe("unit", "table-error", table, "--rows", stored, "-o", tmp_path / "e.md")
    assert done.returncode == 2 and all(w in done.stderr for w in words), done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "e.md").exists()


def test_the_shipped_window_table_ships_and_names_its_window():
    """examples/tables/paper_machine_window.json: fit for build_fmu.py --table, over the
    window the example's grade change runs in."""
    table = check_table(Path(__file__).parents[1] / "examples/tables/paper_machine_window.json")
    assert table.meta["fidelity"] == unit.STANDARD and table.material == unit.default_material()
    assert "operating window: yankee_speed 1100 m/min to 1700 m/min" in provenance(table)
    low, high = table.window["yankee_speed"]
    assert low <= 1200 / 60 and 1600 / 60 <= high  # the speed change of the scenario


ORPHANING_HOST = """
import json, sys, time
from crepe_model import unit
from crepe_model.unit_worker import WORKER
process = WORKER.process_for(sys.argv[1])
inputs = {name: unit.BY_NAME[name].start for name in unit.INPUTS}
process.stdin.write(json.dumps({"inputs": unit.quantized(inputs),
                                "material": unit.default_material(),
                                "fidelity": unit.REFERENCE}) + "\\n")
process.stdin.flush()
print(process.pid, flush=True)
time.sleep(600)
"""


def test_a_killed_host_takes_its_busy_worker_with_it():
    """A master killed during a live evaluation left the worker computing for minutes."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from crepe_model.unit_worker import PACKAGE_ROOT

    host = subprocess.Popen([sys.executable, "-c", ORPHANING_HOST, PACKAGE_ROOT],
                            stdout=subprocess.PIPE, text=True)
    worker = int(host.stdout.readline())
    time.sleep(3.0)  # the worker is importing or already running the engine
    host.send_signal(signal.SIGKILL)
    host.wait()
    deadline = time.monotonic() + 10.0  # a fidelity-3 evaluation takes minutes
    while time.monotonic() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.2)
    os.kill(worker, signal.SIGKILL)
    pytest.fail(f"the worker {worker} kept running after its host was killed")


def test_a_worker_that_dies_says_what_it_last_wrote(tmp_path):
    from crepe_model.unit_worker import Worker

    package = tmp_path / "crepe_model"
    package.mkdir()
    (package / "__init__.py").write_text("raise ImportError('a broken copy of the package')")
    inputs = {name: unit.BY_NAME[name].start for name in unit.INPUTS}
    with pytest.raises(RuntimeError, match="(?s)worker stopped.*its last output:.*a broken "
                       "copy of the package"):
        Worker().evaluate(inputs, unit.default_material(), unit.FAST,
                          package_root=str(tmp_path))


def test_a_live_pull_stays_below_the_impact_speed_of_a_weak_web():
    """At sigma_y = 1 MPa and E1 = 10 GPa (both allowed) the fast fidelity's 2 m/s pull is an
    impact (the scene refuses it): the unit pulls at half the fastest speed the scene allows."""
    from crepe_model.scene import load_scene

    base = load_scene(unit.base_scene_path())
    assert base.tensile_test.stop_stress_ratio == unit.STOP_STRESS_RATIO
    inputs = {v.name: v.start for v in unit.VARIABLES if v.causality == "input"}
    usual = unit.scene_overrides(inputs, unit.default_material(), unit.FAST)
    assert usual["tensile_test.pulling_speed"] == unit.FIDELITIES[unit.FAST].pulling_speed
    weak = unit.default_material() | {"yield_stress": 1e6, "youngs_modulus": 1e10}
    overrides = unit.scene_overrides(inputs, weak, unit.FAST)
    scene = load_scene(unit.base_scene_path(), overrides)  # not refused
    density = scene.web.density
    fastest = 0.3 * 1e6 / (1e10 * density) ** 0.5
    assert scene.tensile_test.pulling_speed == pytest.approx(0.5 * fastest)


def test_a_stopped_yankee_is_warned_of_once_and_the_state_keeps_it():
    model = initialised()
    model.values["yankee_speed"] = 0.0
    ok, messages = model.step(0.0, 0.1)
    assert ok and [level for level, _ in messages] == ["warning"]
    assert "the Yankee is stopped" in messages[0][1]
    assert model.values["model_status"] == unit.STOPPED
    assert all(model.values[name] == 0.0 for name in unit.RESPONSE)
    resumed = CrepingUnit()
    resumed.restore(model.state())
    assert resumed.step(0.1, 0.1) == (True, [])  # still stopped: no second warning
    assert resumed.inputs["yankee_speed"] == 0.0  # as it is, not clamped to 900 m/min


def test_a_yield_stress_not_below_the_modulus_is_refused_as_a_parameter():
    """Both within their ranges, but every scene refuses sigma_y >= E1: each live doStep
    failed with a traceback instead of the unit being refused at initialisation."""
    values = unit.start_values(unit.VARIABLES) | {"youngs_modulus": 1e8, "yield_stress": 2e8,
                                                  "plastic_modulus": 1e7}
    with pytest.raises(UnitInputError, match=re.escape(
            "parameter yield_stress = 200 MPa is not below youngs_modulus = 100 MPa")):
        unit.check_parameters(values)


def test_a_discarded_step_leaves_the_warnings_it_did_not_give():
    """A failed live run after a stop lost the "runs again" warning for good: the stop state
    changed though the step was discarded."""
    calls = []

    def evaluator(setpoint, material, fidelity):
        calls.append(setpoint)
        if len(calls) == 2:
            raise RuntimeError("the worker died")
        return dict.fromkeys(unit.RESPONSE, 1.0), True

    model = CrepingUnit(evaluator=evaluator)
    model.values["fidelity"] = unit.FAST
    model.initialize(0.0)
    model.values["yankee_speed"] = 0.0
    assert "the Yankee is stopped" in model.step(0.0, 0.1)[1][0][1]
    model.values["yankee_speed"] = 25.0
    ok, messages = model.step(0.1, 0.1)
    assert not ok and messages[0][0] == "error"
    ok, messages = model.step(0.1, 0.1)  # the master retries
    assert ok and any("the Yankee runs again" in text for _, text in messages)


def test_a_table_build_whose_cluster_is_lost_keeps_its_stored_points(tmp_path, monkeypatch):
    # a lost scheduler surfaced as a traceback; now it is told, with what is stored
    import contextlib

    from crepe_model import sweep
    from crepe_model.errors import CrepeError
    from crepe_model.response_table import evaluate_stored

    def lost(futures):
        raise sweep.scheduler_lost("tcp://h:1")
        yield  # a generator, as the pool's is

    @contextlib.contextmanager
    def pool(workers, scheduler):
        yield (lambda fn, *args: object()), lost

    monkeypatch.setattr(sweep, "worker_pool", pool)
    with pytest.raises(CrepeError, match=r"--scheduler tcp://h:1: the connection to the Dask "
                                         r"scheduler was lost; 0 of 1 grid points are stored"):
        evaluate_stored([{"yankee_speed": 20.0}], {}, 1, tmp_path, scheduler="tcp://h:1")


def table_file(tmp_path, change) -> str:
    """A copy of the packaged response table, changed by ``change(data)``."""
    data = json.loads(table_path().read_text())
    change(data)
    path = tmp_path / "table.json"
    path.write_text(json.dumps(data))
    return str(path)


def test_a_state_of_other_code_table_or_build_is_refused_naming_what_differs(tmp_path):
    """A state from an FMU with another table (E1 = 2 GPa) was restored silently: the unit
    then reported youngs_modulus 1 GPa while interpolating the 2 GPa table, and a live cache
    of other code could be served."""
    model = initialised(reel_delay=0.2)
    model.step(0.0, 0.1)
    saved = json.loads(json.dumps(model.state()))
    stiffer = table_file(tmp_path, lambda d: d["material"].update(youngs_modulus=2e9))
    other = CrepingUnit(table_file=stiffer)
    own = other.state()
    with pytest.raises(ForeignStateError, match=re.escape(
            "response table's material youngs_modulus = 1000 MPa")) as refusal:
        other.restore(saved)
    assert "youngs_modulus = 2000 MPa" in str(refusal.value)
    assert other.state() == own  # unchanged
    window = CrepingUnit(table_file=table_file(tmp_path, window_table))
    with pytest.raises(ForeignStateError, match="saved with response table '"):
        window.restore(saved)
    for key, words in (("code", "code hash"), ("crepe_model", "crepe_model version")):
        changed = {**saved, "origin": {**saved["origin"], key: "other"}}
        with pytest.raises(ForeignStateError, match=f"saved with {words} 'other'"):
            model.restore(changed)
    with pytest.raises(ForeignStateError, match="records no origin"):
        model.restore({k: v for k, v in saved.items() if k != "origin"})
    built = CrepingUnit(origin=lambda: unit.unit_origin(None, guid="{one}"))
    rebuilt = CrepingUnit(origin=lambda: unit.unit_origin(None, guid="{two}"))
    with pytest.raises(ForeignStateError, match="saved with FMU GUID '{one}'"):
        rebuilt.restore(built.state())
    model.restore(saved)  # its own state is restored


def test_reel_status_is_the_status_of_the_outputs_the_reel_side_shows():
    """After a stop and restart, stretch read 0 for reel_delay with model_status 1: a
    stretch controller holding on model_status integrated a stretch of 0."""
    model = initialised(reel_delay=0.3)
    assert model.values["reel_status"] == model.values["model_status"] == unit.INTERPOLATED
    trace = []
    for k, speed in enumerate([0.0, 0.0, 20.0, 20.0, 20.0, 20.0]):  # stopped over [0, 0.2]
        model.values["yankee_speed"] = speed
        model.step(0.1 * k, 0.1)
        trace.append((model.values["model_status"], model.values["reel_status"],
                      model.values["stretch"] > 0.0))
    stopped, formed = unit.STOPPED, unit.INTERPOLATED
    # at the ends of the steps: 0.1, 0.2 stopped; the reel side from after 0.3 to 0.5
    assert trace == [(stopped, formed, True), (stopped, formed, True), (formed, formed, True),
                     (formed, stopped, False), (formed, stopped, False), (formed, formed, True)]


def test_a_clamped_input_is_warned_of_again_when_it_is_clamped_to_another_bound():
    """Adhesion 300 N/m ("clamped to 200 N/m"), then 1 N/m: no new warning, though the
    outputs were those at 20 N/m."""
    model = initialised()
    warnings = []
    for k, adhesion in enumerate((300.0, 1.0, 1.0, 250.0)):
        model.values["adhesion_energy"] = adhesion
        warnings.append([text for _, text in model.step(0.1 * k, 0.1)[1]])
    assert [len(w) for w in warnings] == [1, 1, 0, 1]
    assert warnings[1][0].endswith("clamped to 20 N/m")
    assert warnings[3][0].endswith("clamped to 200 N/m")


def test_the_table_material_refusal_is_in_display_units():
    model = CrepingUnit()
    model.values["youngs_modulus"] = 2e9
    with pytest.raises(UnitInputError, match=re.escape(
            "parameter youngs_modulus = 2000 MPa: the response table (fidelity 0) was "
            "computed for youngs_modulus = 1000 MPa")):
        model.initialize(0.0)


@pytest.mark.parametrize("name, raw, meant", [
    ("yankee_speed", "1500", '"1500 m/min"'), ("basis_weight", "20", '"20 g/m2"'),
    ("youngs_modulus", "2000", '"2000 MPa"'), ("creping_angle", "85", '"85 deg"'),
    ("creping_ratio", "25", '"25 %"')])
def test_a_bare_number_set_in_the_display_unit_is_warned_of(name, raw, meant):
    """--set yankee_speed=1500 was 90000 m/min, clamped to 3000 m/min without a hint."""
    warning = unit.bare_number_warning(name, raw, float(raw))
    assert warning and f"did you mean {meant}?" in warning
    v = unit.BY_NAME[name]
    assert unit.bare_number_warning(name, f"{raw} {v.display_unit}", float(raw)) is None
    assert unit.bare_number_warning(name, repr(v.start), v.start) is None  # typical SI


@pytest.mark.parametrize("name, raw", [("yankee_speed", "14"), ("basis_weight", "0.03"),
                                       ("creping_ratio", "0.1"), ("creping_angle", "1.2")])
def test_a_bare_si_number_near_the_range_is_not_taken_for_a_unit_left_out(name, raw):
    """A value just off the valid range in SI, and off it in the display unit too, is no
    unit left out: it was warned of as one (yankee_speed=14: "usually 900-3000 m/min")."""
    assert unit.bare_number_warning(name, raw, float(raw)) is None


def test_a_bare_fraction_is_named_so():
    assert "a bare number is a plain fraction, so this is 25" in unit.bare_number_warning(
        "creping_ratio", "25", 25.0)


def test_the_declared_input_ranges_are_what_the_unit_takes_without_a_discard():
    """min/max were the clamping box (900-3000 m/min): a strict master refused a stop."""
    for name in unit.INPUTS:
        v = unit.BY_NAME[name]
        low, high = v.declared_range
        assert low <= v.minimum <= v.start <= v.maximum <= (high or math.inf)
        for value in (low, high or 1e300):  # taken, clamped to the valid box
            unit.check_inputs({**unit.start_values(unit.VARIABLES), name: value})
        beyond = [math.nextafter(low, -math.inf)] + ([math.nextafter(high, math.inf)]
                                                      if high is not None else [])
        for value in beyond:
            with pytest.raises(UnitInputError, match=f"input {name} = "):
                unit.check_inputs({**unit.start_values(unit.VARIABLES), name: value})
        assert f"valid range {v.range_text()}" in v.fmi_description
    assert unit.BY_NAME["yankee_speed"].declared_range == (0.0, None)


@pytest.mark.parametrize("command", ["eval", "table"])
def test_unit_set_warns_of_a_bare_number_meant_in_the_display_unit(tmp_path, command):
    """--set basis_weight=20 was 20000 g/m2, taken silently (exit 0)."""
    setting = "basis_weight=20" if command == "eval" else "youngs_modulus=2000"
    extra = [] if command == "eval" else ["--workers", "1", "-o", tmp_path / "t.json",
                                          "--work-dir", tmp_path, "--axis", "yankee_speed=a"]
    done = crepe("unit", command, "--set", setting, *extra)
    meant = '"20 g/m2"' if command == "eval" else '"2000 MPa"'
    assert f"warning: --set {setting}:" in done.stderr and meant in done.stderr, done.stderr


def test_a_worker_interrupted_during_an_evaluation_is_dropped(monkeypatch, tmp_path):
    """Ctrl-C while the host waited for a reply left the worker registered, its reply
    pending: it would have answered the next request with this one's outputs."""
    import io

    from crepe_model import unit_worker

    class Interrupted:
        killed = False
        stdin = io.StringIO()

        class stdout:  # noqa: N801 (the pipe's attribute name)
            @staticmethod
            def readline() -> str:
                raise KeyboardInterrupt

        def poll(self) -> int | None:
            return -9 if self.killed else None

        def kill(self) -> None:
            self.killed = True

        def wait(self) -> int:
            return -9

    worker, process, root = unit_worker.Worker(), Interrupted(), str(tmp_path)
    worker.processes[root] = process
    monkeypatch.setattr(worker, "start", lambda root: pytest.fail("no new worker here"))
    with pytest.raises(KeyboardInterrupt):
        worker.evaluate({}, {}, 1, package_root=root)
    assert process.killed and root not in worker.processes


def test_no_crepe_threshold_is_a_quarter_of_the_scenes_thickness_to_the_bit():
    """unit.thickness repeated scene.sheet_from_basis_weight (h[um] = BW[g/m2] + 20): a
    crepe forms at an amplitude of NO_CREPE_AMPLITUDE of that thickness, not one ulp below."""
    from crepe_model.scene import sheet_from_basis_weight

    summary = {"wavelength": 1e-3, "creping_force_mean": 1.0, "creping_force_max": 2.0}
    for basis_weight in (0.012, 0.015, 0.0123456789, 0.02, 0.025):
        thickness, _ = sheet_from_basis_weight(basis_weight)
        at = unit.NO_CREPE_AMPLITUDE * thickness
        assert unit.response_of(summary | {"amplitude": at}, basis_weight)[1]
        below = summary | {"amplitude": math.nextafter(at, 0.0)}
        assert not unit.response_of(below, basis_weight)[1]
