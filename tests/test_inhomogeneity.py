"""Inhomogeneous webs, Chapter 4: [forming_fabric], [basis_weight_variation] and
[adhesive.variation] scene tables, the per-particle arrays they set, and their physics."""

import copy
import re
from pathlib import Path

import numpy as np
import pytest

from crepe_model import inhomogeneity
from crepe_model import system as system_module
from crepe_model.analysis import first_stage_maximum
from crepe_model.check import check_scene
from crepe_model.errors import SceneError
from crepe_model.inhomogeneity import fabric_height, fabric_positions, newton_on_fabric
from crepe_model.results import energy_balance_error
from crepe_model.scene import load_scene, resolved_dict, scene_from_dict, scene_hash
from crepe_model.simulate import internal_forces, run_scene
from crepe_model.system import (
    build_creping_system,
    initial_shape,
    particle_properties,
    web_chain,
)

# the Chapter 4 web (BW 15 g/m2: h 35 um, rho 428 kg/m3; E1 500 MPa, E2 50 MPa, sigma_y
# 10 MPa; G 50 N/m; 1200 m/min) on a short 4 mm web with a free leading end
CHAPTER4 = {
    "web": {"basis_weight": "15 g/m^2", "youngs_modulus": "500 MPa", "length": "4 mm",
            "plasticity": {"plastic_modulus": "50 MPa", "yield_stress": "10 MPa"}},
    "adhesive": {"mode_I_energy": "50 N/m", "mode_II_energy": "50 N/m"},
    "blade": {"angle": "85 deg"},
    "process": {"yankee_speed": "1200 m/min"},
    "numerics": {"particles": 201, "duration": "40 us", "record_interval": "0.1 us"},
}

FABRIC_SCENE = Path(__file__).parents[1] / "examples" / "scenes" / "fig4_4_forming_fabric.toml"


def scene(**tables):
    data = copy.deepcopy(CHAPTER4)
    for name, table in tables.items():
        if name == "adhesion":
            data["adhesive"]["variation"] = table
        else:
            data[name] = table
    return scene_from_dict(data)


# --------------------------------------------------------------------------- scene tables


def test_tables_resolve_round_trip_and_leave_uniform_hashes_alone():
    s = scene(forming_fabric={"amplitude": "10 um", "wavelength": "200 um", "phase": "90 deg"},
              basis_weight_variation={"ratio": 1.5, "length": "2 mm"},
              adhesion={"wavelength": "0.2 mm"})
    assert s.forming_fabric.amplitude == pytest.approx(10e-6)
    assert s.forming_fabric.phase == pytest.approx(np.pi / 2)
    assert s.basis_weight_variation.length == pytest.approx(2e-3)
    assert s.adhesive.variation.wavelength == pytest.approx(2e-4)
    assert scene_from_dict(resolved_dict(s)) == s
    uniform = scene()
    assert "forming_fabric" not in resolved_dict(uniform)
    assert scene_hash(uniform) != scene_hash(s)


@pytest.mark.parametrize(("tables", "fragments"), [
    ({"basis_weight_variation": {"ratio": 0.5, "length": "2 mm"}},
     ["[basis_weight_variation] ratio", "0.5", "must be in [1, 10]"]),
    ({"basis_weight_variation": {"ratio": 1.5}}, ["[basis_weight_variation] length", "missing"]),
    ({"forming_fabric": {"amplitude": "-1 um", "wavelength": "200 um"}},
     ["[forming_fabric] amplitude", ">= 0"]),
    ({"forming_fabric": {"amplitude": "10 um", "wavelength": "200 kg"}},
     ["[forming_fabric] wavelength", "200 kg"]),
    ({"adhesion": {"wavelength": 0}}, ["[adhesive.variation] wavelength", "> 0"]),
    ({"adhesion": {"wavelength": "1 mm", "period": 2}}, ["period", "unknown key"]),
    # a0 = 20 um here: 4 spacings a period for the sinusoids, 2 for a basis-weight region
    ({"forming_fabric": {"amplitude": "10 um", "wavelength": "60 um"}},
     ["[forming_fabric] wavelength = \"60 um\"", "shorter than 4 particle spacings",
      "a0 = 20 um", "at least 80 um", "particles >= 268"]),
    ({"adhesion": {"wavelength": "50 um"}},
     ["[adhesive.variation] wavelength", "at least 80 um", "particles >= 321"]),
    ({"basis_weight_variation": {"ratio": 1.5, "length": "30 um"}},
     ["[basis_weight_variation] length", "2 particle spacings", "at least 40 um"]),
])
def test_bad_tables_are_refused_with_the_key(tables, fragments):
    with pytest.raises(SceneError) as error:
        scene(**tables)
    for fragment in fragments:
        assert fragment in str(error.value)


def test_the_suggested_length_is_enough_as_printed():
    # 400 particles over 6 mm: 4 a0 = 60.150... um, suggested as 60.16 um
    data = copy.deepcopy(CHAPTER4)
    data["web"]["length"] = "6 mm"
    data["numerics"]["particles"] = 400
    data["forming_fabric"] = {"amplitude": "2 um", "wavelength": "60 um"}
    with pytest.raises(SceneError, match=r"give at least 60.16 um") as error:
        scene_from_dict(data)
    suggested = re.search(r"give at least ([\d.]+ um)", str(error.value)).group(1)
    data["forming_fabric"]["wavelength"] = suggested
    assert scene_from_dict(data).forming_fabric.wavelength == pytest.approx(60.16e-6)


def test_the_shortest_resolved_length_scales_are_accepted():
    s = scene(forming_fabric={"amplitude": "5 um", "wavelength": "80 um"},
              basis_weight_variation={"ratio": 1.5, "length": "40 um"},
              adhesion={"wavelength": "80 um"})
    assert s.forming_fabric.wavelength == pytest.approx(80e-6)


def test_a_wire_mark_tighter_than_the_web_can_bend_is_refused():
    """Crests of radius lambda0^2/(4 pi^2 A0) below h/2 = 17.5 um blew the run up at its
    first step (the chain folded through itself), with a message about the time step."""
    tight = {"amplitude": "30 um", "wavelength": "80 um"}  # radius 5.4 um
    with pytest.raises(SceneError) as error:
        scene(forming_fabric=tight)
    message = str(error.value)
    for fragment in ('[forming_fabric] amplitude = "30 um"', "radius", "= 5.404 um",
                     "half the web's thickness (17.5 um)", "amplitude <= 9.26 um",
                     "wavelength >= 144 um"):
        assert fragment in message
    for suggestion in ({"amplitude": "9.26 um"}, {"wavelength": "144 um"}):  # enough as printed
        run = run_scene(scene(forming_fabric=tight | suggestion,
                              numerics=CHAPTER4["numerics"] | {"duration": "3 us"}))
        assert np.isfinite(run.final_position).all()


def test_a_wire_mark_reaching_into_the_blade_is_refused():
    # crest at the leading end: 2 A0 = 500 um up, behind the 85 deg face from 457 um
    fabric = {"amplitude": "250 um", "wavelength": "2 mm", "phase": "180 deg"}
    with pytest.raises(SceneError, match=r"initial_gap = 40 um: .*particle 200, 500 um above"):
        build_creping_system(scene(forming_fabric=fabric))
    fabric["amplitude"] = "200 um"
    assert build_creping_system(scene(forming_fabric=fabric)).particles.pos[-1, 1] > 399e-6


def test_basis_weight_variation_needs_a_basis_weight():
    data = copy.deepcopy(CHAPTER4)
    data["web"] = {"thickness": "35 um", "density": 428, "youngs_modulus": "500 MPa",
                   "length": "4 mm"}
    data["basis_weight_variation"] = {"ratio": 1.5, "length": "2 mm"}
    with pytest.raises(SceneError, match=r"\[basis_weight_variation\].*basis_weight"):
        scene_from_dict(data)


# --------------------------------------------------------------------------- the arrays


def test_forming_fabric_shape_is_equally_spaced_and_free_of_moment():
    s = scene(forming_fabric={"amplitude": "10 um", "wavelength": "200 um"})
    rest, _ = initial_shape(s, web_chain(s))
    chords = np.hypot(*np.diff(rest, axis=0).T)
    assert chords == pytest.approx(s.rest_spacing, rel=1e-9)
    assert rest[:, 1].min() >= -1e-15 and rest[:, 1].max() == pytest.approx(20e-6, rel=1e-3)
    system = build_creping_system(s)
    system.particles.pos[:] = rest
    # the plastic web in its wire-mark shape: axial and sublayer bending forces vanish
    weight = s.web.youngs_modulus * s.web.thickness * s.web.width * 1e-9
    assert np.abs(internal_forces(system)).max() < weight


def test_a_steep_wire_mark_is_followed_forward_without_folding_back():
    # 0.7 mm over 1 mm with a0 = 100 um: Newton from x0 + a0 lands on a root behind x0 on
    # the flanks, which folded the chain onto itself (a blow-up at step 0)
    s = load_scene(FABRIC_SCENE, {"numerics.particles": 81, "forming_fabric.amplitude": "0.7 mm",
                                  "forming_fabric.wavelength": "1 mm"})
    pos = fabric_positions(81, s.rest_spacing, s.forming_fabric, -s.blade.initial_gap)
    assert np.all(np.diff(pos[::-1, 0]) < 0)  # the curve parameter grows upstream
    assert np.hypot(*np.diff(pos, axis=0).T) == pytest.approx(s.rest_spacing, rel=1e-9)
    assert np.hypot(*(pos[2:] - pos[:-2]).T).min() > 0.1 * s.rest_spacing
    check = check_scene(s, calibration_steps=10)
    assert check.failure is None and check.calibration_steps == 10


def plain_newton_positions(particles: int, spacing: float, fabric) -> np.ndarray:
    """The curve parameter of the code before the steep-flank fix: Newton from x0 + a0."""
    s_curve = np.zeros(particles)
    for k in range(1, particles):
        s_curve[k] = newton_on_fabric(s_curve[k - 1], spacing, fabric)
    return s_curve


def test_an_ordinary_wire_mark_keeps_its_positions_to_the_bit():
    """The fix for steep flanks must not move the particles of ordinary scenes (a first
    version moved 9943 of 20001 by up to 4.6e-16 m: the response to them is compiled)."""
    s = load_scene(FABRIC_SCENE, {"numerics.particles": 20001})
    pos = fabric_positions(20001, s.rest_spacing, s.forming_fabric, -s.blade.initial_gap)
    expected = plain_newton_positions(20001, s.rest_spacing, s.forming_fabric)
    np.testing.assert_array_equal(pos[::-1, 0], -s.blade.initial_gap - expected)


def fifty_step_newton(x0: float, spacing: float, fabric) -> float:
    """Newton as the chord walk first had it: every one of its 50 steps, on 1-element arrays."""
    def height(x):
        return fabric_height(np.array([x]), fabric)[0]
    y0, x = height(x0), x0 + spacing
    for _ in range(50):
        y = height(x)
        slope = (fabric.amplitude * 2.0 * np.pi / fabric.wavelength
                 * np.sin(2.0 * np.pi * x / fabric.wavelength + fabric.phase))
        length = np.hypot(x - x0, y - y0)
        step = (length - spacing) / (((x - x0) + (y - y0) * slope) / length)
        x -= step
        if abs(step) < 1e-15 * spacing:
            break
    return x


@pytest.mark.parametrize(("overrides", "most_calls"), [
    ({"numerics.particles": 2001}, 15),
    ({"numerics.particles": 301, "forming_fabric.amplitude": "1 mm",  # bisects 113 steps
      "forming_fabric.wavelength": "1 mm", "forming_fabric.phase": "10 deg",
      "web.length": "30 mm"}, 35),
])
def test_the_chord_walk_is_quick_and_keeps_every_newton_step_to_the_bit(
        overrides, most_calls, monkeypatch):
    """Newton stops once its iterates cycle (rounding) and returns the one that its 50 steps
    end on: a particle of Fig. 4.4 took 52 fabric_height calls (16 s for 20001), one of the
    steep mark 49; now 7 and 25."""
    s = load_scene(FABRIC_SCENE, overrides)
    n, fabric = s.numerics.particles, s.forming_fabric
    calls = []
    monkeypatch.setattr(inhomogeneity, "fabric_height",
                        lambda x, f: calls.append(1) or fabric_height(x, f))
    upstream = -fabric_positions(n, s.rest_spacing, fabric, 0.0)[:0:-1, 0]  # x0 of each step
    monkeypatch.undo()
    assert len(calls) / (n - 1) < most_calls
    newton = [newton_on_fabric(x0, s.rest_spacing, fabric) for x0 in upstream]
    np.testing.assert_array_equal(
        newton, [fifty_step_newton(x0, s.rest_spacing, fabric) for x0 in upstream])


def test_particle_properties_reuse_the_wire_mark_the_system_was_built_with(monkeypatch):
    s = load_scene(FABRIC_SCENE, {"numerics.particles": 201})
    walks = []
    monkeypatch.setattr(system_module, "fabric_positions",
                        lambda *args: walks.append(args) or fabric_positions(*args))
    system_module.wire_mark_shape.cache_clear()
    built = build_creping_system(s)
    rest = built.cohesive.node_start.copy()
    built.particles.pos[:] = 0.0  # the run moves the particles, and may change these arrays
    built.cohesive.node_start[:] = 0.0
    properties = particle_properties(s)
    assert len(walks) == 1
    np.testing.assert_array_equal(properties["rest_position"], rest)
    assert rest[:, 1].max() == pytest.approx(20e-6, rel=1e-3)  # the wire mark, not flat


def test_zero_amplitude_fabric_is_the_flat_web():
    flat = run_scene(scene(numerics={**CHAPTER4["numerics"], "duration": "10 us"}))
    fabric = run_scene(scene(forming_fabric={"amplitude": 0.0, "wavelength": "200 um"},
                             numerics={**CHAPTER4["numerics"], "duration": "10 us"}))
    assert np.allclose(fabric.final_position, flat.final_position, rtol=0, atol=1e-12)
    assert np.allclose(fabric.creping_force, flat.creping_force, rtol=1e-9, atol=1e-9)


def test_basis_weight_regions_follow_the_empirical_relation():
    # Sec. 4.3.1: 12 and 18 g/m2 regions -> 32 um / 375 kg/m3 and 38 um / 474 kg/m3
    s = scene(basis_weight_variation={"ratio": 1.5, "length": "1 mm"})
    props = web_chain(s)
    lead = props.thickness[::-1]  # from the leading end
    per_region = round(1e-3 / s.rest_spacing)
    assert lead[:per_region] == pytest.approx(32e-6)
    assert lead[per_region + 1:2 * per_region] == pytest.approx(38e-6)
    assert props.density[::-1][:per_region] == pytest.approx(375.0)
    assert props.density[::-1][per_region + 1:2 * per_region] == pytest.approx(473.68, rel=1e-4)
    mass = build_creping_system(s).particles.mass
    bw = props.density * props.thickness
    assert mass == pytest.approx(bw * s.rest_spacing * s.web.width)
    assert bw.mean() == pytest.approx(15e-3, rel=0.01)


def test_adhesion_follows_eq_4_1_with_a_floor():
    s = scene(adhesion={"wavelength": "200 um"})
    cohesive = build_creping_system(s).cohesive
    distance = s.rest_spacing * np.arange(200, -1, -1)
    expected = 25.0 * (np.sin(2 * np.pi * distance / 200e-6) + 1.0)
    floor = s.adhesive.strength * s.adhesive.critical_separation
    for energy in (cohesive.mode_I_energy, cohesive.mode_II_energy):
        assert energy == pytest.approx(np.maximum(expected, floor))
    assert (cohesive.max_separation_t >= 2 * s.adhesive.critical_separation * (1 - 1e-12)).all()


# --------------------------------------------------------------------------- physics


def first_stage_window(result):
    """The plateau of a uniform run: from reaching 99% of the first-stage maximum to the first
    fall below 95% of it (the onset of buckling)."""
    force = result.creping_force
    plateau = first_stage_maximum(force, result.delamination_length)
    start = int(np.argmax(force >= 0.99 * plateau))
    after = np.nonzero(force[start:] < 0.95 * plateau)[0]
    return slice(start, start + int(after[0]))


def test_non_uniform_adhesion_makes_the_first_stage_force_oscillate():
    # Fig. 4.15: with uniform adhesion the force stays at its maximum while the delamination
    # runs (Fig. 2.7); with lambda_a = 200 um it keeps oscillating. Measured coefficient of
    # variation over the uniform run's plateau: 0.6% uniform, 9.6% with the variation.
    uniform = run_scene(scene())
    varied = run_scene(scene(adhesion={"wavelength": "200 um"}))
    window = first_stage_window(uniform)
    cv = lambda f: f[window].std() / f[window].mean()  # noqa: E731
    assert cv(uniform.creping_force) < 0.02
    assert cv(varied.creping_force) > 0.05
    assert energy_balance_error(varied.energies) < 0.01


def test_inhomogeneous_creping_runs_close_their_energy_balance():
    s = scene(forming_fabric={"amplitude": "10 um", "wavelength": "200 um"},
              basis_weight_variation={"ratio": 1.5, "length": "1 mm"},
              process={"yankee_speed": "1200 m/min", "reel_speed": "900 m/min"},
              self_contact={})
    result = run_scene(s)
    assert np.isfinite(result.final_position).all()
    assert energy_balance_error(result.energies) < 0.01
    assert result.max_blade_penetration < 1e-3 * s.web.thickness


# --------------------------------------------------------------------------- on disk


def all_three(**numerics):
    data = copy.deepcopy(CHAPTER4)
    data["forming_fabric"] = {"amplitude": "10 um", "wavelength": "200 um"}
    data["basis_weight_variation"] = {"ratio": 1.5, "length": "1 mm"}
    data["adhesive"]["variation"] = {"wavelength": "200 um"}
    data["numerics"].update(numerics)
    return scene_from_dict(data)


def test_the_particle_properties_are_those_the_run_is_built_from():
    from crepe_model.system import IMPERFECTION, particle_properties

    s = all_three()
    props = particle_properties(s)
    system = build_creping_system(s)
    a0, w = s.rest_spacing, s.web.width
    assert system.particles.mass == pytest.approx(props["basis_weight"] * a0 * w, rel=1e-12)
    assert props["basis_weight"] == pytest.approx(props["density"] * props["thickness"])
    assert sorted(set(np.round(props["basis_weight"] * 1e3, 9))) == [12.0, 18.0]  # g/m2
    assert props["mode_I_energy"] == pytest.approx(system.cohesive.mode_I_energy, rel=1e-12)
    assert props["mode_II_energy"] == pytest.approx(system.cohesive.mode_II_energy, rel=1e-12)
    lift = system.particles.pos - props["rest_position"]
    assert np.abs(lift[:, 0]).max() == 0.0
    assert (lift[:, 1] >= 0.0).all() and (lift[:, 1] <= IMPERFECTION * props["thickness"]).all()
    assert np.ptp(props["rest_position"][:, 1]) == pytest.approx(20e-6, rel=0.05)  # 2 A0


def test_layers_repeat_the_web_and_only_the_bottom_one_adheres():
    from crepe_model.system import particle_properties

    data = copy.deepcopy(CHAPTER4)
    data["layers"] = {"count": 3}
    props = particle_properties(scene_from_dict(data))
    n = 201
    assert props["thickness"].shape == (3 * n,)
    assert (props["mode_I_energy"][:n] == 50.0).all() and (props["mode_I_energy"][n:] == 0).all()
    heights = props["rest_position"][::n, 1]
    assert np.diff(heights) == pytest.approx(35e-6, rel=1e-6)  # stacked one h apart


def test_a_run_file_keeps_the_particle_properties_and_plots_them(tmp_path):
    import h5py

    from crepe_model.analysis import analyse
    from crepe_model.plots import plot_all
    from crepe_model.results import load_run, save_run
    from crepe_model.system import PROPERTY_UNITS, particle_properties

    s = all_three(duration="20 us")
    result = run_scene(s)
    save_run(result, analyse(result), tmp_path)
    with h5py.File(tmp_path / "run.h5") as f:  # H5MD: time-independent, in the particle group
        assert f["particles/web/basis_weight"].attrs["unit"] == "kg m-2"
    data = load_run(tmp_path)
    expected = particle_properties(s)
    assert set(data.properties) == set(PROPERTY_UNITS)
    for name, value in expected.items():
        np.testing.assert_array_equal(data.properties[name], value)
    written = [p.name for p in plot_all(data, tmp_path)]
    assert "inhomogeneity.png" in written
    assert (tmp_path / "inhomogeneity.png").stat().st_size > 0


def test_a_homogeneous_web_has_no_inhomogeneity_figure(tmp_path):
    from crepe_model.plots import plot_inhomogeneity
    from crepe_model.results import RunData

    data = RunData(np.zeros(0), np.zeros((0, 3, 2)), np.zeros((0, 3), bool), np.zeros(0), {},
                   {}, {}, {"web": {}}, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(3, bool),
                   {}, properties={"basis_weight": np.ones(3)})
    assert plot_inhomogeneity(data, tmp_path) == []
    assert not (tmp_path / "inhomogeneity.png").exists()


def test_a_variation_of_amplitude_zero_is_coloured_on_a_range_around_its_value():
    from crepe_model.plots import colour_limits

    assert colour_limits(np.array([18.0, 20.0, 19.0])) == (18.0, 20.0)
    assert colour_limits(np.full(5, 20.0)) == pytest.approx((19.0, 21.0))
    assert colour_limits(np.zeros(4)) == (-1.0, 1.0)
