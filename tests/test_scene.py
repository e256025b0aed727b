"""Tests for scene loading, validation, defaults, overrides and hashing."""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import json
import math
from pathlib import Path

import pytest
from conftest import to_toml
from hypothesis import given, settings
from hypothesis import strategies as st

from crepe_model.errors import CrepeError, SceneError, SimulationError
from crepe_model.scene import (
    SCHEMA,
    AdhesionVariationSpec,
    AdhesiveSpec,
    BasisWeightVariationSpec,
    BladeSpec,
    FormingFabricSpec,
    LayersSpec,
    NumericsSpec,
    PlasticitySpec,
    ProcessSpec,
    Scene,
    SelfContactSpec,
    TensileTestSpec,
    WebSpec,
    load_scene,
    parse_override_args,
    resolved_dict,
    scene_from_dict,
    scene_hash,
)
from crepe_model.units import format_value, to_si

FULL = {
    "web": {
        "thickness": "50 um",
        "density": "500 kg/m^3",
        "youngs_modulus": "1 GPa",
        "viscosity": "20 Pa s",
        "length": "5 mm",
        "width": "10 cm",
    },
    "adhesive": {
        "mode_I_energy": "150 N/m",
        "mode_II_energy": "300 J/m^2",
        "strength": "10 MPa",
        "critical_separation": "0.5 um",
    },
    "blade": {
        "angle": "85 deg",
        "friction": 0.25,
        "edge_length": "3 mm",
        "contact_stiffness": "1e9 N/m",
        "initial_gap": "10 um",
    },
    "process": {"yankee_speed": "1200 m/min", "creping_ratio": 0.2},
    "self_contact": {"stiffness": "100 N", "critical_distance": "1 um"},
    "numerics": {
        "particles": 101,
        "time_step": "1 ns",
        "duration": "50 us",
        "record_interval": "0.1 us",
        "snapshot_interval": "1 us",
        "seed": 7,
    },
}

MINIMAL = {
    "web": {"thickness": 50e-6, "density": 500.0, "youngs_modulus": 1e9, "length": 5e-3},
    "adhesive": {"mode_I_energy": 150.0, "mode_II_energy": 150.0},
    "blade": {"angle": "85 deg"},
    "process": {"yankee_speed": 20.0},
}


def write(tmp_path: Path, data: dict | str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else to_toml(data), encoding="utf-8")
    return path


def modified(base: dict, table: str, key: str | None, value: object) -> dict:
    """Copy of ``base`` with ``[table] key`` set (or deleted if value is DELETE)."""
    data = copy.deepcopy(base)
    if key is None:
        if value is DELETE:
            del data[table]
        else:
            data[table] = value
    elif value is DELETE:
        del data[table][key]
    else:
        data.setdefault(table, {})[key] = value
    return data


DELETE = object()


# --------------------------------------------------------------------------- errors module


def test_error_hierarchy() -> None:
    assert issubclass(SceneError, CrepeError)
    assert issubclass(SimulationError, CrepeError)
    assert issubclass(CrepeError, Exception)


# --------------------------------------------------------------------------- units


@pytest.mark.parametrize(
    ("value", "dimension", "expected"),
    [
        ("1200 m/min", "[length]/[time]", 20.0),
        ("50 um", "[length]", 50e-6),
        ("50 µm", "[length]", 50e-6),
        ("50 μm", "[length]", 50e-6),
        ("150 N/m", "[mass]/[time]**2", 150.0),
        ("150 J/m^2", "[mass]/[time]**2", 150.0),
        ("1 ns", "[time]", 1e-9),
        ("20 Pa s", "[mass]/[length]/[time]", 20.0),
        ("20 Pa*s", "[mass]/[length]/[time]", 20.0),
        ("12 g/m2", "[mass]/[length]**2", 0.012),
        ("12 g/m^2", "[mass]/[length]**2", 0.012),
        ("12 g/m**2", "[mass]/[length]**2", 0.012),
        ("12 g/m²", "[mass]/[length]**2", 0.012),
        # the paper industry's shorthands; a tissue ream is 3000 ft^2
        ("15 gsm", "[mass]/[length]**2", 0.015),
        ("10 lb/ream", "[mass]/[length]**2", 10 * 0.45359237 / (3000 * 0.3048**2)),
        ("4000 fpm", "[length]/[time]", 4000 * 0.3048 / 60),
        ("1200 mpm", "[length]/[time]", 20.0),
        ("1e3 kg/m3", "[mass]/[length]**3", 1000.0),
        ("0.5 N", "[mass]*[length]/[time]**2", 0.5),
        ("2 GPa", "[mass]/[length]/[time]**2", 2e9),
        ("20 %", "", 0.2),
        ("0.3", "", 0.3),
        ("50", "[length]", 50.0),
        (0.3, "", 0.3),
        (7, "[length]", 7.0),
        ("85 deg", "angle", math.radians(85)),
        ("85°", "angle", math.radians(85)),
        ("1.2 rad", "angle", 1.2),
        (1.2, "angle", 1.2),
        ("0.3 1", "", 0.3),
        ("150 N/15mm", "[mass]/[time]**2", 1e4),
        ("5 s^-1", "1/[time]", 5.0),
    ],
)
def test_to_si_converts(value: object, dimension: str, expected: float) -> None:
    result = to_si(value, dimension, "[t] k")
    assert isinstance(result, float)
    assert result == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("value", "dimension", "fragment"),
    [
        ("50 kg", "[length]", "expected a length"),
        ("50 m", "angle", "expected an angle"),
        ("5 blorbs", "[length]", "unknown unit"),
        ("5 m/", "[length]", "cannot parse the unit"),
        ("fifty um", "[length]", "cannot read"),
        (True, "[length]", "not a boolean"),
        ([1, 2], "[length]", "expected a length"),
        (float("nan"), "[length]", "finite"),
        (float("inf"), "[time]", "finite"),
        # these were read as something else without a word: 5 mm, 30 mm, 1.396 deg, 240 deg,
        # 45.8 deg, 0.349 and 0.297
        ("1,5 mm", "[length]", 'write the decimal with a point ("1.5 mm")'),
        ("10 mm + 2 mm", "[length]", "one number, then its unit"),
        ("80 deg deg", "angle", "expected an angle"),
        ("80 deg=3", "angle", "one number, then its unit"),
        ("80 %", "angle", "expected an angle"),
        ("20 deg", "", "expected a dimensionless number"),
        ("17 deg", "", "got 'deg'"),
    ],
)
def test_to_si_refuses(value: object, dimension: str, fragment: str) -> None:
    with pytest.raises(SceneError) as info:
        to_si(value, dimension, "[t] k", "src.toml")
    message = str(info.value)
    assert message.startswith(f"src.toml: [t] k = {format_value(value)}: ")
    assert fragment in message


# --------------------------------------------------------------------------- valid scenes


def test_full_scene_si_values(tmp_path: Path) -> None:
    path = write(tmp_path, FULL)
    scene = load_scene(path)
    assert scene.source == str(path)
    web = scene.web
    assert web.thickness == pytest.approx(50e-6)
    assert web.density == pytest.approx(500.0)
    assert web.youngs_modulus == pytest.approx(1e9)
    assert web.viscosity == pytest.approx(20.0)
    assert web.length == pytest.approx(5e-3)
    assert web.width == pytest.approx(0.1)
    assert web.basis_weight is None
    assert scene.adhesive == AdhesiveSpec(
        mode_I_energy=pytest.approx(150.0),
        mode_II_energy=pytest.approx(300.0),
        strength=pytest.approx(1e7),
        critical_separation=pytest.approx(0.5e-6),
    )
    assert scene.blade.angle == pytest.approx(85 * math.pi / 180)
    assert scene.blade.friction == 0.25
    assert scene.blade.edge_length == pytest.approx(3e-3)
    assert scene.blade.contact_stiffness == pytest.approx(1e9)
    assert scene.blade.initial_gap == pytest.approx(10e-6)
    assert scene.process.yankee_speed == pytest.approx(20.0)
    assert scene.process.creping_ratio == 0.2
    assert scene.process.reel_speed == pytest.approx(16.0)
    assert scene.self_contact == SelfContactSpec(
        stiffness=pytest.approx(100.0), critical_distance=pytest.approx(1e-6)
    )
    n = scene.numerics
    assert (n.particles, n.seed) == (101, 7)
    assert isinstance(n.particles, int) and isinstance(n.seed, int)
    assert n.time_step == pytest.approx(1e-9)
    assert n.duration == pytest.approx(50e-6)
    assert n.record_interval == pytest.approx(0.1e-6)
    assert n.snapshot_interval == pytest.approx(1e-6)
    assert scene.rest_spacing == pytest.approx(5e-3 / 100)
    assert scene.axial_stiffness == pytest.approx(1e9 * 0.1 * 50e-6 / 5e-5)


def test_all_values_are_floats(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, FULL))
    for table, values in resolved_dict(scene).items():
        for key, value in values.items():
            expected = int if SCHEMA[table].fields[key].dimension == "integer" else float
            assert type(value) is expected, (table, key)


def test_defaults(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, MINIMAL))
    E, h, L = 1e9, 50e-6, 5e-3
    n = scene.numerics
    assert n == NumericsSpec(
        record_interval=100e-6 / 2000, snapshot_interval=100e-6 / 100, particles=601
    )
    assert n.time_step is None and n.duration == 100e-6 and n.seed == 0
    a0 = L / 600
    k_a = E * 1.0 * h / a0
    assert scene.rest_spacing == pytest.approx(a0)
    assert scene.axial_stiffness == pytest.approx(k_a)
    assert scene.web.viscosity == 20.0
    assert scene.web.width == 1.0
    assert scene.adhesive.strength == pytest.approx(0.01 * E)
    assert scene.adhesive.critical_separation == pytest.approx(0.01 * h)
    assert scene.blade.friction == 0.3
    assert scene.blade.edge_length == 3.5e-3
    assert scene.blade.contact_stiffness == pytest.approx(1000 * k_a)
    assert scene.blade.initial_gap == pytest.approx(2 * a0)
    assert scene.process == ProcessSpec(yankee_speed=20.0, creping_ratio=None, reel_speed=None)
    assert scene.self_contact is None


@pytest.mark.parametrize("given", ["500 k_a", "500*k_a", " 5e2 * k_a "])
def test_a_stiffness_given_in_multiples_of_the_axial_stiffness(tmp_path: Path, given) -> None:
    scene = load_scene(write(tmp_path, modified(MINIMAL, "blade", "contact_stiffness", given)))
    assert scene.blade.contact_stiffness == pytest.approx(500 * scene.axial_stiffness)
    layered = modified(MINIMAL, "layers", None, {"bond_stiffness": "0.2 k_a"})
    layers = load_scene(write(tmp_path, layered)).layers
    assert layers.bond_stiffness == pytest.approx(0.2 * scene.axial_stiffness)


@pytest.mark.parametrize(("given", "message"), [
    ("-3 k_a", 'contact_stiffness = "-3 k_a": must be > 0'),
    ("0 k_a", 'contact_stiffness = "0 k_a": must be > 0'),
    ("500 ka", "got 'ka'; a multiple of k_a = E w h / a0 (\"1000 k_a\") is read too"),
])
def test_a_bad_multiple_of_the_axial_stiffness_is_refused(tmp_path: Path, given,
                                                          message) -> None:
    with pytest.raises(SceneError) as caught:
        load_scene(write(tmp_path, modified(MINIMAL, "blade", "contact_stiffness", given)))
    assert message in str(caught.value)


def test_empty_self_contact_table_enables_defaults(tmp_path: Path) -> None:
    data = modified(MINIMAL, "self_contact", None, {})
    data["numerics"] = {"particles": 51}
    scene = load_scene(write(tmp_path, data))
    a0 = 5e-3 / 50
    assert scene.self_contact == SelfContactSpec(
        stiffness=pytest.approx(1e9 * a0 * 1.0), critical_distance=pytest.approx(50e-6 / 50)
    )


def test_reel_speed_derived_from_ratio_and_back() -> None:
    scene = scene_from_dict(modified(MINIMAL, "process", "creping_ratio", 0.25))
    assert scene.process.reel_speed == pytest.approx(15.0)
    scene = scene_from_dict(modified(MINIMAL, "process", "reel_speed", "900 m/min"))
    assert scene.process.reel_speed == pytest.approx(15.0)
    assert scene.process.creping_ratio == pytest.approx(0.25)
    scene = scene_from_dict(modified(MINIMAL, "process", "reel_speed", 20.0))
    assert scene.process.creping_ratio == 0.0


@pytest.mark.parametrize(("bw", "h_um", "rho"), [(12, 32, 375.0), (18, 38, 18e-3 / 38e-6)])
def test_basis_weight_relation(bw: int, h_um: int, rho: float) -> None:
    web = dict(MINIMAL["web"])
    del web["thickness"], web["density"]
    web["basis_weight"] = f"{bw} g/m2"
    scene = scene_from_dict({**MINIMAL, "web": web})
    assert scene.web.thickness == pytest.approx(h_um * 1e-6)
    assert scene.web.density == pytest.approx(rho)
    assert round(scene.web.density) == {12: 375, 18: 474}[bw]
    assert scene.web.basis_weight == pytest.approx(bw * 1e-3)


def test_angle_plain_number_is_radians() -> None:
    scene = scene_from_dict(modified(MINIMAL, "blade", "angle", 1.0))
    assert scene.blade.angle == 1.0


def test_time_step_auto_and_viscosity_zero() -> None:
    data = modified(MINIMAL, "numerics", "time_step", "auto")
    data["web"]["viscosity"] = 0
    scene = scene_from_dict(data)
    assert scene.numerics.time_step is None
    assert scene.web.viscosity == 0.0


def test_schema_matches_dataclasses() -> None:
    specs = {
        "web": WebSpec,
        "adhesive": AdhesiveSpec,
        "blade": BladeSpec,
        "process": ProcessSpec,
        "self_contact": SelfContactSpec,
        "numerics": NumericsSpec,
        "web.plasticity": PlasticitySpec,
        "tensile_test": TensileTestSpec,
        "adhesive.variation": AdhesionVariationSpec,
        "forming_fabric": FormingFabricSpec,
        "basis_weight_variation": BasisWeightVariationSpec,
        "layers": LayersSpec,
    }
    assert set(specs) == set(SCHEMA)
    scene_fields = {f.name for f in dataclasses.fields(Scene)}
    assert {name for name in SCHEMA if "." not in name} <= scene_fields
    for name, cls in specs.items():
        fields = {f.name: f for f in dataclasses.fields(cls)}
        nested = {key.split(".")[1] for key in SCHEMA if key.startswith(f"{name}.")}
        assert set(fields) == set(SCHEMA[name].fields) | nested, name
        for key, spec in SCHEMA[name].fields.items():
            default = fields[key].default
            if default is not dataclasses.MISSING and default is not None:
                assert spec.default == default, (name, key)


# --------------------------------------------------------------------------- errors


def _basis_weight_web(**extra: object) -> dict:
    web = {k: v for k, v in MINIMAL["web"].items() if k not in ("thickness", "density")}
    return {**web, "basis_weight": "12 g/m2", **extra}


# (table, key, value, fragment expected in the message besides key and value)
ERROR_CASES = [
    ("web", "thickness", "50 kg", "expected a length"),
    ("web", "thickness", "50 blorbs", "unknown unit"),
    ("web", "thickness", "50 m/", "cannot parse"),
    ("web", "thickness", "thick", "cannot read"),
    ("web", "thickness", [1, 2], "expected a length"),
    ("web", "thickness", 0, "> 0"),
    ("web", "thickness", -1e-6, "> 0"),
    ("web", "thickness", float("nan"), "finite"),
    ("web", "density", 0.0, "> 0"),
    ("web", "density", True, "boolean"),
    ("web", "density", "500 kg/m^2", "expected a density"),
    ("web", "youngs_modulus", "-1 GPa", "> 0"),
    ("web", "youngs_modulus", "1 GPa/s", "expected a pressure"),
    ("web", "viscosity", -0.1, ">= 0"),
    ("web", "viscosity", "20 Pa", "expected a viscosity"),
    ("web", "length", "0 mm", "> 0"),
    ("web", "width", 0, "> 0"),
    ("web", "thicknes", "50 um", "allowed keys: thickness"),
    ("adhesive", "mode_I_energy", 0, "> 0"),
    ("adhesive", "mode_II_energy", "-5 N/m", "> 0"),
    ("adhesive", "mode_I_energy", "150 N", "expected an energy per area"),
    ("adhesive", "strength", 0, "> 0"),
    ("adhesive", "critical_separation", 0, "> 0"),
    ("adhesive", "critical_separation", "40 um", "2 G / sigma_c"),
    ("adhesive", "critical_separation", 2 * 150 / 1e7, "delta_c < delta_m"),
    ("blade", "angle", "0 deg", "(0, 180) deg"),
    ("blade", "angle", "180 deg", "(0, 180) deg"),
    ("blade", "angle", "190 deg", "(0, 180) deg"),
    ("blade", "angle", 3.5, "200.535 deg"),
    ("blade", "angle", -0.1, "(0, 180) deg"),
    ("blade", "angle", "85 m", "expected an angle"),
    ("blade", "friction", -0.1, ">= 0"),
    ("blade", "edge_length", 0, "> 0"),
    ("blade", "contact_stiffness", -1.0, "> 0"),
    ("blade", "initial_gap", "-1 um", ">= 0"),
    ("blade", "edge_length", "50 um",
     "> the web thickness (5e-05 m = 50 um), or the web passes over"),
    ("process", "yankee_speed", 0, "> 0"),
    ("process", "yankee_speed", "-1200 m/min", "> 0"),
    ("process", "yankee_speed", "1200 m", "expected a speed"),
    ("process", "creping_ratio", 1.2, "must be in [0, 1)"),
    ("process", "creping_ratio", 1.0, "must be in [0, 1)"),
    ("process", "creping_ratio", -0.1, "must be in [0, 1)"),
    ("process", "reel_speed", "1300 m/min", "<= yankee_speed"),
    ("process", "reel_speed", 0, "> 0"),
    ("self_contact", "critical_distance", "50 um", "thickness"),
    ("self_contact", "critical_distance", "60 um", "thickness"),
    ("self_contact", "stiffness", "1 N/m", "expected a force"),
    ("self_contact", "stiffness", 0, "> 0"),
    ("numerics", "particles", 2, ">= 3"),
    ("numerics", "particles", 600.5, "integer"),
    ("numerics", "particles", 601.5, "integer"),
    ("numerics", "particles", True, "integer"),
    ("numerics", "particles", "many", "integer"),
    ("numerics", "time_step", 0, "> 0"),
    ("numerics", "time_step", "soon", "cannot read"),
    ("numerics", "time_step", "1 ms", "<= duration"),
    ("numerics", "duration", "-1 us", "> 0"),
    ("numerics", "record_interval", "1 ms", "<= duration"),
    ("numerics", "snapshot_interval", "1 ms", "<= duration"),
    ("numerics", "record_interval", 0, "> 0"),
    ("numerics", "seed", -1, ">= 0"),
    ("numerics", "seed", 1.5, "integer"),
]


@pytest.mark.parametrize(("table", "key", "value", "fragment"), ERROR_CASES)
def test_error_cases(tmp_path: Path, table: str, key: str, value: object, fragment: str) -> None:
    path = write(tmp_path, modified(FULL, table, key, value))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    assert f"[{table}] {key} = {format_value(value)}" in message
    assert fragment in message


def test_example_messages(tmp_path: Path) -> None:
    path = write(tmp_path, modified(FULL, "web", "thickness", "50 kg"))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value).startswith(
        f'{path}: [web] thickness = "50 kg": expected a length (e.g. "50 um", or a number in m)'
    )
    path = write(tmp_path, modified(FULL, "process", "creping_ratio", 1.2))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value) == (f"{path}: [process] creping_ratio = 1.2: must be in [0, 1); a "
                               'bare number is a plain fraction: did you mean "1.2 %"?')


@pytest.mark.parametrize(
    ("data", "fragments"),
    [
        (modified(FULL, "web", "youngs_modulus", DELETE), ["[web] youngs_modulus", "missing"]),
        (modified(FULL, "adhesive", "mode_II_energy", DELETE), ["mode_II_energy", "missing"]),
        (modified(FULL, "blade", "angle", DELETE), ["[blade] angle", "missing"]),
        (modified(FULL, "process", "yankee_speed", DELETE), ["yankee_speed", "missing"]),
        (modified(FULL, "blade", None, DELETE), ["[blade]", "missing required table"]),
        (modified(FULL, "web", "thickness", DELETE), ["[web] thickness", "basis_weight"]),
        (modified(FULL, "web", "density", DELETE), ["[web] density", "basis_weight"]),
        (
            modified(FULL, "blad", None, {"angle": 1.0}),
            ["[blad]", "unknown table", "web, adhesive, blade"],
        ),
        (modified(FULL, "title", None, "x"), ["title", "unknown top-level key"]),
        (modified(FULL, "web", None, 5), ["[web] must be a table"]),
        (
            modified(FULL, "process", "reel_speed", "1000 m/min"),
            ["creping_ratio", "reel_speed", '"1000 m/min"', "not both"],
        ),
        (
            {**FULL, "web": _basis_weight_web(thickness="50 um")},
            ["[web] thickness", '"50 um"', "basis_weight"],
        ),
        (
            {**FULL, "web": _basis_weight_web(density=500)},
            ["[web] density = 500", "basis_weight"],
        ),
        (
            {**FULL, "web": _basis_weight_web(thickness="32 um", density=400)},
            ["[web] thickness", "basis_weight", "375 kg/m^3"],
        ),
        (
            modified(FULL, "adhesive", "mode_II_energy", "1 N/m"),
            ["critical_separation", '"0.5 um"', "mode_II_energy", "2 G / sigma_c"],
        ),
        (
            modified(MINIMAL, "adhesive", "strength", "1 GPa"),
            ["critical_separation", "defaults to 0.01 * thickness", '"1 GPa"', "delta_m"],
        ),
    ],
)
def test_structural_errors(tmp_path: Path, data: dict, fragments: list[str]) -> None:
    path = write(tmp_path, data)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    for fragment in fragments:
        assert fragment in message


def test_array_of_tables_is_refused(tmp_path: Path) -> None:
    path = write(tmp_path, to_toml(FULL) + "[[layers]]\ncount = 2\n")
    with pytest.raises(SceneError, match=r"\[layers\] must be a table"):
        load_scene(path)


def test_toml_syntax_error(tmp_path: Path) -> None:
    path = write(tmp_path, "[web\nthickness = 1\n")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value).startswith(f"{path}: invalid TOML")


def test_missing_file_and_directory(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(SceneError, match="nope.toml: scene file not found"):
        load_scene(missing)
    with pytest.raises(SceneError, match="a directory, not a scene file"):
        load_scene(tmp_path)


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "bin.toml"
    path.write_bytes(b"\xff\xfe\x00x")
    with pytest.raises(SceneError, match="UTF-8"):
        load_scene(path)


def test_dict_source_in_message() -> None:
    with pytest.raises(SceneError, match=r"^<dict>: \[process\] creping_ratio = 2"):
        scene_from_dict(modified(MINIMAL, "process", "creping_ratio", 2))
    with pytest.raises(SceneError, match="^<dict>: a scene must be a table"):
        scene_from_dict([1, 2])  # type: ignore[arg-type]


# --------------------------------------------------------------------------- round trip


@pytest.mark.parametrize(
    "data",
    [
        FULL,
        MINIMAL,
        modified(MINIMAL, "process", "reel_speed", "1000 m/min"),
        modified(MINIMAL, "process", "creping_ratio", "15 %"),
        {**MINIMAL, "web": _basis_weight_web(), "self_contact": {}},
        {**MINIMAL, "web": {**_basis_weight_web(), "basis_weight": "18 g/m^2"}},
    ],
)
def test_round_trip(tmp_path: Path, data: dict) -> None:
    scene = load_scene(write(tmp_path, data))
    resolved = resolved_dict(scene)
    again = scene_from_dict(resolved)
    assert again == scene
    assert resolved_dict(again) == resolved
    assert scene_from_dict(json.loads(json.dumps(resolved))) == scene
    assert all(value is not None for table in resolved.values() for value in table.values())


def test_resolved_dict_contents() -> None:
    resolved = resolved_dict(scene_from_dict(MINIMAL))
    assert set(resolved) == {"web", "adhesive", "blade", "process", "numerics"}
    assert "time_step" not in resolved["numerics"]
    assert "creping_ratio" not in resolved["process"]
    assert "basis_weight" not in resolved["web"]
    assert resolved["adhesive"]["strength"] == pytest.approx(1e7)
    full = resolved_dict(scene_from_dict(FULL))
    assert full["self_contact"]["stiffness"] == pytest.approx(100.0)
    assert full["process"]["reel_speed"] == pytest.approx(16.0)


@settings(max_examples=60, deadline=None)
@given(
    ratio=st.floats(0.0, 0.999),
    angle=st.floats(1.0, 179.0),
    bw=st.floats(5.0, 60.0),
    particles=st.integers(3, 2000),
    use_reel=st.booleans(),
)
def test_round_trip_property(
    ratio: float, angle: float, bw: float, particles: int, use_reel: bool
) -> None:
    process: dict[str, object] = {"yankee_speed": "1500 m/min"}
    if use_reel:
        process["reel_speed"] = 25.0 * (1.0 - ratio) or 1e-3
    else:
        process["creping_ratio"] = ratio
    data = {
        "web": {"basis_weight": f"{bw} g/m2", "youngs_modulus": "2 GPa", "length": "4 mm"},
        "adhesive": {"mode_I_energy": 100.0, "mode_II_energy": 200.0},
        "blade": {"angle": f"{angle} deg"},
        "process": process,
        "self_contact": {},
        "numerics": {"particles": particles},
    }
    scene = scene_from_dict(data)
    assert scene_from_dict(resolved_dict(scene)) == scene
    assert scene_hash(scene_from_dict(resolved_dict(scene))) == scene_hash(scene)


# --------------------------------------------------------------------------- overrides


def test_overrides(tmp_path: Path) -> None:
    path = write(tmp_path, FULL)
    scene = load_scene(
        path,
        overrides={
            "blade.angle": "90 deg",
            "process.creping_ratio": 0.3,
            "numerics.particles": 201,
            "web.width": 1,
        },
    )
    assert scene.blade.angle == pytest.approx(math.pi / 2)
    assert scene.process.creping_ratio == 0.3
    assert scene.process.reel_speed == pytest.approx(14.0)
    assert scene.numerics.particles == 201
    assert scene.web.width == 1.0
    # the untouched rest is as in the file
    assert scene.adhesive == load_scene(path).adhesive


def test_overrides_create_optional_tables() -> None:
    scene = scene_from_dict(MINIMAL, overrides={"self_contact.stiffness": "5 N"})
    assert scene.self_contact is not None
    assert scene.self_contact.stiffness == 5.0
    scene = scene_from_dict(MINIMAL, overrides={"self_contact": {}})
    assert scene.self_contact is not None
    scene = scene_from_dict(MINIMAL, overrides={"numerics.seed": 3})
    assert scene.numerics.seed == 3
    assert "numerics" not in MINIMAL  # the input dict is not modified


def test_override_string_forms() -> None:
    scene = scene_from_dict(MINIMAL, overrides={"numerics.particles": "301", "blade.friction": "0"})
    assert scene.numerics.particles == 301
    assert scene.blade.friction == 0.0


def test_an_override_switches_an_optional_table_on_or_off(tmp_path: Path) -> None:
    """``--set self_contact=false`` leaves a table of the file out (the effect off),
    ``=true`` switches it on with its defaults: effects toggled without editing the file."""
    path = write(tmp_path, FULL)
    with_contact = load_scene(path)
    assert with_contact.self_contact is not None
    assert load_scene(path, overrides={"self_contact": False}).self_contact is None
    assert load_scene(path, overrides={"self_contact": False, "self_contact.stiffness": 5.0}
                      ).self_contact.stiffness == 5.0  # in the order given
    on = scene_from_dict(MINIMAL, overrides={"self_contact": True})
    assert on.self_contact.critical_distance == pytest.approx(on.web.thickness / 50)
    with pytest.raises(SceneError, match=r"\(override blade\): \[blade\] = false: is required"):
        load_scene(path, overrides={"blade": False})


@pytest.mark.parametrize(
    ("overrides", "fragments"),
    [
        ({"blade.anlge": "90 deg"}, ["override blade.anlge", "[blade] anlge", "allowed keys"]),
        ({"blad.angle": "90 deg"}, ["[blad]", "unknown table"]),
        ({"blade": "90 deg"}, ["override blade", "table", "true to switch it on"]),
        ({"": 1}, ["override ''"]),
        ({"blade..angle": 1}, ["override 'blade..angle'"]),
        ({"blade.angle.x": 1}, ["blade.angle", "not a table"]),
        ({"layers.count": 1}, ["[layers] count", ">= 2"]),
        ({"web.plasticity.yield": 1}, ["[web.plasticity] yield", "unknown key"]),
        ({"web.plasticity.plastic_modulus": "100 MPa", "web.plasticity.yield_stress": "10 MPa",
          "web.plasticity.sublayers": 1001},  # it ran: 1001 stress updates a link and step
         ["[web.plasticity] sublayers = 1001", "an integer in [2, 1000]"]),
        ({"blade.angle": "200 deg"}, ["override blade.angle", '"200 deg"', "(0, 180) deg"]),
        ({"web.plasticity.plastic_modulus": "100 MPa", "web.plasticity.yield_stress": "10 m"},
         # a nested table's unit error names its override too
         ["override web.plasticity.yield_stress", '"10 m"', "expected a pressure"]),
        ({"process.reel_speed": 10.0, "process.creping_ratio": 0.3},
         ["override process.reel_speed", "not both", "implies reel_speed = 14 m/s"]),
    ],
)
def test_bad_overrides(tmp_path: Path, overrides: dict, fragments: list[str]) -> None:
    path = write(tmp_path, FULL)
    with pytest.raises(SceneError) as info:
        load_scene(path, overrides=overrides)
    message = str(info.value)
    assert message.startswith(str(path))
    for fragment in fragments:
        assert fragment in message


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [  # an override of one way to give a quantity replaces the file's other way
        ({"process.reel_speed": "15 m/s"}, {"creping_ratio": 0.25}),
        ({"process.creping_ratio": 0.5}, {"reel_speed": 10.0}),
        ({"web.basis_weight": "18 g/m^2"}, {"thickness": 38e-6, "density": 0.018 / 38e-6}),
    ],
)
def test_an_override_replaces_the_files_alternative(tmp_path: Path, overrides: dict,
                                                   expected: dict) -> None:
    data = copy.deepcopy(FULL)
    data["process"] = {"yankee_speed": "20 m/s", "reel_speed": "12 m/s"}
    scene = load_scene(write(tmp_path, data), overrides=overrides)
    table = scene.web if "web.basis_weight" in overrides else scene.process
    for key, value in expected.items():
        assert getattr(table, key) == pytest.approx(value), key
    if "web.basis_weight" in overrides:  # and the thickness override of a basis-weight file
        data["web"] = {**FULL["web"], "basis_weight": "18 g/m^2"}
        del data["web"]["thickness"], data["web"]["density"]
        thicker = load_scene(write(tmp_path, data), overrides={
            "web.thickness": "40 um", "web.density": "450 kg/m^3"})
        assert thicker.web.thickness == pytest.approx(40e-6) and thicker.web.basis_weight is None
        with pytest.raises(SceneError, match=r"\[web\] density: missing required key"):
            load_scene(write(tmp_path, data), overrides={"web.thickness": "40 um"})


def test_a_bare_angle_in_degrees_is_told_it_was_read_in_rad(tmp_path: Path) -> None:
    path = write(tmp_path, FULL)
    with pytest.raises(SceneError, match=r'angle = 90: .*in rad: did you mean "90 deg"\?'):
        load_scene(path, overrides={"blade.angle": 90})
    for overrides in ({"blade.angle": 200}, {"blade.angle": "200 deg"},
                      {"web.thickness": -5}, {"numerics.particles": 1}):
        with pytest.raises(SceneError) as info:  # no unit would make these right
            load_scene(path, overrides=overrides)
        assert "did you mean" not in str(info.value)


def test_a_bare_angle_string_is_told_it_was_read_in_rad_too(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match=r'angle = "80": .*in rad: did you mean "80 deg"\?'):
        load_scene(write(tmp_path, FULL), overrides={"blade.angle": "80"})


@pytest.mark.parametrize(("key", "raw", "told"), [
    ("web.thickness", 50, 'this is 50 m; it is usually 1-5000 um: did you mean "50 um"?'),
    ("web.youngs_modulus", 100, 'this is 100 Pa; .* did you mean "100 MPa"?'),
    ("process.yankee_speed", "1200", 'this is 1200 m/s; .* did you mean "1200 m/min"?'),
    ("numerics.duration", 0.5, 'this is 0.5 s; .* did you mean "0.5 us"?'),
    ("layers.bond_stiffness", 0.1, r"this is 0.1 N/m; it is usually 1000-1e\+13 N/m$"),
])
def test_a_bare_number_far_from_its_key_s_range_is_warned_of(tmp_path: Path, key: str,
                                                             raw: object, told: str) -> None:
    with pytest.warns(UserWarning, match=rf"\[{key.split('.')[0]}\] {key.split('.')[1]} = "
                      rf".*a bare number is in .*, so {told}") as caught:
        with contextlib.suppress(SceneError):  # 50 m is too thick for the blade's edge
            load_scene(write(tmp_path, {**FULL, "layers": {}}), overrides={key: raw})
    assert len(caught) == 1


def test_typical_values_and_values_with_a_unit_are_not_warned_of(tmp_path: Path) -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for data in (FULL, MINIMAL):  # SI numbers in their usual ranges
            scene_from_dict(data)
        load_scene(write(tmp_path, FULL), overrides={"numerics.duration": "0.5 s"})  # meant
        scene_from_dict(modified(MINIMAL, "web", "thickness", 50e-6))


def test_parse_override_args() -> None:
    parsed = parse_override_args(
        ["blade.angle=90 deg", 'web.length = "5 mm"', "numerics.particles=301", "x.y=0.3"]
    )
    assert parsed == {
        "blade.angle": "90 deg",
        "web.length": "5 mm",
        "numerics.particles": 301,
        "x.y": 0.3,
    }
    with pytest.raises(SceneError, match="table.key=value"):
        parse_override_args(["blade.angle"])
    # the last of two silently won
    with pytest.raises(SceneError, match=r"--set blade.angle: given twice; give it once"):
        parse_override_args(["blade.angle=80 deg", "blade.angle = 90 deg"])


# --------------------------------------------------------------------------- hash


def test_scene_hash(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, FULL))
    digest = scene_hash(scene)
    assert len(digest) == 16
    int(digest, 16)
    assert scene_hash(load_scene(write(tmp_path, FULL, "copy.toml"))) == digest
    assert scene_hash(scene_from_dict(resolved_dict(scene))) == digest
    changed = load_scene(write(tmp_path, FULL), overrides={"blade.angle": "86 deg"})
    assert scene_hash(changed) != digest
    changed = load_scene(write(tmp_path, FULL), overrides={"numerics.seed": 8})
    assert scene_hash(changed) != digest


def test_one_quantity_in_two_spellings_is_one_scene(tmp_path: Path) -> None:
    path = write(tmp_path, FULL)
    micrometres = load_scene(path, overrides={"web.thickness": "50 um"})
    millimetres = load_scene(path, overrides={"web.thickness": "0.05 mm"})
    assert micrometres.web.thickness != millimetres.web.thickness  # one ulp apart
    assert scene_hash(micrometres) == scene_hash(millimetres)
    thicker = load_scene(path, overrides={"web.thickness": "50.001 um"})
    assert scene_hash(thicker) != scene_hash(micrometres)


SCENES = Path(__file__).resolve().parents[1] / "examples" / "scenes"


def test_a_nested_table_override_merges_as_a_top_level_one_does():
    """{"adhesive.variation": {"phase": ...}} replaced the table (wavelength then missing),
    while {"basis_weight_variation": {...}} merged."""
    scene = load_scene(SCENES / "fig4_14_adhesion.toml",
                       {"adhesive.variation": {"phase": "90 deg"}})
    assert scene.adhesive.variation.phase == pytest.approx(math.pi / 2)
    assert scene.adhesive.variation.wavelength == pytest.approx(200e-6)


@pytest.mark.parametrize("scene, override, words", [
    # read as 90 rad (116.6 deg after wrapping) without a word; -1000 deg was taken
    ("fig4_4_forming_fabric", {"forming_fabric.phase": 90},
     'must be within [-360, 360] deg (got 5156.62 deg); a bare number is in rad: did you mean '
     '"90 deg"?'),
    ("fig4_14_adhesion", {"adhesive.variation.phase": "-1000 deg"},
     "must be within [-360, 360] deg (got -1000 deg)"),
    # a low region of 0.03 g/m2 was taken, then refused for the time step "by the viscosity"
    ("fig4_10_basis_weight", {"basis_weight_variation.ratio": 1000}, "must be in [1, 10]"),
    ("fig4_4_forming_fabric", {"forming_fabric.amplitude": 10},
     '(amplitude given as a bare number: read in m, e.g. "10 um" for 10 um)'),
])
@pytest.mark.filterwarnings("ignore:.*a bare number is in m:UserWarning")  # told before
def test_inhomogeneity_values_out_of_reason_are_refused_by_name(scene, override, words):
    with pytest.raises(SceneError) as refusal:
        load_scene(SCENES / f"{scene}.toml", override)
    assert words in str(refusal.value)
    assert next(iter(override)).split(".")[-1] in str(refusal.value)


def test_a_basis_weight_region_as_long_as_the_web_is_warned_of() -> None:
    with pytest.warns(UserWarning, match=r'length = "8 mm": not shorter than the web .*8 mm.*'
                      "one region"):
        load_scene(SCENES / "fig4_10_basis_weight.toml",
                   {"basis_weight_variation.length": "8 mm"})


def test_scenes_the_library_builds_in_si_are_not_warned_of() -> None:
    import warnings

    from crepe_model.validation import max_force_scene

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        max_force_scene({"yankee_speed": 70.0})  # given as "70 m/s": not "70 m/min"
        scene_from_dict(modified(FULL, "numerics", "duration", 0.5), in_si=True)
    with pytest.warns(UserWarning, match='did you mean "0.5 us"'):
        scene_from_dict(modified(FULL, "numerics", "duration", 0.5))


def test_a_sweep_file_given_as_a_scene_is_named_as_a_sweep_file():
    """`crepe check` or `crepe run` on a sweep file says what it is and which command runs it,
    not that `base` is an unknown top-level key."""
    sweep = Path(__file__).parents[1] / "examples" / "sweeps" / "table5_1_grades.toml"
    with pytest.raises(SceneError) as refused:
        load_scene(sweep)
    message = str(refused.value)
    assert "a sweep file" in message and "crepe sweep" in message
    assert "unknown top-level key" not in message
