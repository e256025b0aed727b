"""Multi-layer webs, Sec. 3.7: the [layers] table, the stacked system, the inter-layer bond
law (eq. 3.7) and sheet explosion."""

import copy
import re

import numpy as np
import pytest

from crepe_model.effects import ledger
from crepe_model.effects.interlayer import (
    apply_interlayer,
    interlayer_energy,
    make_interlayer_bonds,
)
from crepe_model.errors import SceneError
from crepe_model.results import energy_balance_error, summary
from crepe_model.scene import resolved_dict, scene_from_dict
from crepe_model.simulate import internal_forces, run_scene
from crepe_model.system import build_creping_system, initial_shape, stacked, web_chain

# the Fig. 3.10 web (h 25 um, E1 0.8 GPa, E2 80 MPa, sigma_y 24 MPa, rho 300; 1200 m/min,
# V_out 900 m/min; G 50 N/m; 85 deg) on a 2 mm web of 101 particles per layer
THREE_LAYERS = {
    "web": {"thickness": "25 um", "density": 300, "youngs_modulus": "0.8 GPa", "length": "2 mm",
            "plasticity": {"plastic_modulus": "80 MPa", "yield_stress": "24 MPa"}},
    "adhesive": {"mode_I_energy": "50 N/m", "mode_II_energy": "50 N/m"},
    "blade": {"angle": "85 deg"},
    "process": {"yankee_speed": "1200 m/min", "reel_speed": "900 m/min"},
    "self_contact": {},
    "layers": {},
    "numerics": {"particles": 101, "duration": "40 us"},
}


def layered(**layers):
    data = copy.deepcopy(THREE_LAYERS)
    data["layers"] = layers
    return scene_from_dict(data)


def test_defaults_follow_the_thesis_and_round_trip():
    s = layered()
    k_a = s.web.youngs_modulus * s.web.width * s.web.thickness / s.rest_spacing
    assert s.layers.count == 3
    assert s.layers.bond_stiffness == pytest.approx(0.1 * k_a)
    assert s.layers.bond_critical_separation == pytest.approx(0.25 * 25e-6)
    assert scene_from_dict(resolved_dict(s)) == s


@pytest.mark.parametrize(("layers", "extra", "fragments"), [
    ({"count": 1}, {}, ["[layers] count", ">= 2"]),
    ({"bond_stiffness": "-5 N/m"}, {}, ["[layers] bond_stiffness", "> 0"]),
    ({"bond_critical_separation": "2 s"}, {}, ["[layers] bond_critical_separation", "2 s"]),
    ({}, {"tensile_test": {}}, ["[layers]", "[tensile_test]"]),
])
def test_bad_layers_are_refused(layers, extra, fragments):
    data = copy.deepcopy(THREE_LAYERS)
    data["layers"] = layers
    data.update(extra)
    with pytest.raises(SceneError) as error:
        scene_from_dict(data)
    for fragment in fragments:
        assert fragment in str(error.value)


@pytest.mark.parametrize(("count", "blade", "fragments"), [
    # 85 deg, initial gap 2 a0 = 40 um: the face is 40 um tan(85 deg) = 457 um high above
    # the leading ends, so the 20th layer (475 um up) starts inside the blade
    (20, {}, ["[blade] initial_gap = 40 um", "particle 100 of layer 20", "475 um above",
              "initial_gap >= 41.6 um", "[layers] count"]),
    (20, {"initial_gap": "50 um", "edge_length": "0.4 mm"},
     ["[blade] edge_length = 0.4 mm", "0.475 mm high", "pass over the blade",
      "edge_length >= 0.4779 mm"]),
])
def test_a_stack_through_or_over_the_blade_is_refused(count, blade, fragments):
    data = copy.deepcopy(THREE_LAYERS)
    data["layers"] = {"count": count}
    data["blade"].update(blade)
    with pytest.raises(SceneError) as error:
        build_creping_system(scene_from_dict(data))
    for fragment in fragments:
        assert fragment in str(error.value)
    # the value the message suggests is enough as printed
    key, value = re.search(r"give (\w+) >= ([\d.]+ [um]m)", str(error.value)).groups()
    data["blade"][key] = value
    assert build_creping_system(scene_from_dict(data)).layers == count


def test_layers_are_stacked_h_apart_and_only_the_bottom_one_adheres():
    s = layered()
    system = build_creping_system(s)
    n = s.numerics.particles
    pos = system.particles.pos
    assert pos.shape == (3 * n, 2)
    for k in range(3):
        assert pos[k * n:(k + 1) * n, 1] == pytest.approx(k * 25e-6, abs=1e-8)
    assert system.cohesive.particle.tolist() == list(range(n))
    bonds = system.bonds
    assert bonds.lower.size == 2 * n and (bonds.upper - bonds.lower == n).all()
    assert bonds.rest_normal == pytest.approx(25e-6)
    assert np.abs(bonds.rest_along).max() < 1e-9
    assert system.reel.particles.tolist() == [n - 1, 2 * n - 1, 3 * n - 1]
    assert system.axial.first.size == 3 * (n - 1)  # no link joins one layer to the next
    assert "interlayer_bonds" in system.effects
    system.particles.pos[:, 1] = np.repeat(np.arange(3) * 25e-6, n)
    weight = s.web.youngs_modulus * s.web.thickness * s.web.width * 1e-9
    assert np.abs(internal_forces(system)).max() < weight


K_BOND, H, CRITICAL = 2.0e6, 25e-6, 6.25e-6


def one_bond(pos):
    """Lower-layer particles 0, 1, 2 (the bond sits at 1, its frame from the chord 0 -> 2)
    and particle 3 above 1, at rest in ``pos``."""
    return make_interlayer_bonds(np.array([1]), np.array([3]), np.array([0]), np.array([2]),
                                 pos, K_BOND, CRITICAL)


REST = np.array([[-10e-6, 0.0], [0.0, 0.0], [10e-6, 0.0], [0.0, H]])


def bond_state(bonds, pos):
    force = np.zeros_like(pos)
    acc = np.zeros(ledger.SIZE)
    apply_interlayer(bonds, pos, force, acc)
    return force, interlayer_energy(bonds, pos), acc


@pytest.mark.filterwarnings("ignore:.*so this is 1e\\+15 N/m.*:UserWarning")  # on purpose
def test_a_step_too_long_for_stiff_bonds_names_the_bonds():
    """The refusal named only the limit; a user who set an absurd bond stiffness was told to
    take a smaller step."""
    from crepe_model.errors import SceneError

    data = copy.deepcopy(THREE_LAYERS)
    data["layers"] = {"bond_stiffness": 1e15}
    data["numerics"]["time_step"] = "1 ns"
    with pytest.raises(SceneError, match=r"^<dict>: \[numerics\] time_step = 1e-09 s is "
                       r"above the stability limit .* by the inter-layer bonds \(\[layers\] "
                       r"bond_stiffness\)"):
        run_scene(scene_from_dict(data))


def test_bond_force_is_minus_the_gradient_and_balanced():
    bonds = one_bond(REST)
    rng = np.random.default_rng(1)
    pos = REST + rng.normal(scale=1e-6, size=REST.shape)
    force, energy, _ = bond_state(bonds, pos)
    assert energy > 0.0
    step = 1e-11
    for p in range(4):
        for d in range(2):
            shifted = [pos.copy(), pos.copy()]
            shifted[0][p, d] += step
            shifted[1][p, d] -= step
            slope = (interlayer_energy(bonds, shifted[0]) - interlayer_energy(bonds, shifted[1]))
            assert force[p, d] == pytest.approx(-slope / (2 * step), rel=1e-5, abs=1e-9)
    assert np.abs(force.sum(axis=0)).max() < 1e-12 * np.abs(force).max()
    torque = (pos[:, 0] * force[:, 1] - pos[:, 1] * force[:, 0]).sum()
    assert abs(torque) < 1e-12 * np.abs(force).max() * H


def test_rigid_motion_leaves_the_bond_unloaded():
    # measured in the lower layer's own frame: turning the web up the blade stretches nothing
    bonds = one_bond(REST)
    angle = np.radians(100.0)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    moved = REST @ rotation.T + np.array([1e-3, 2e-3])
    force, energy, _ = bond_state(bonds, moved)
    assert energy < 1e-30 and np.abs(force).max() < 1e-9


def test_shear_and_opening_both_load_the_bond_and_break_it_for_good():
    bonds = one_bond(REST)
    for shift in ((3e-6, 0.0), (0.0, 3e-6), (0.0, -3e-6)):  # shear, opening, closing
        pos = REST.copy()
        pos[3] += shift
        force, energy, _ = bond_state(bonds, pos)
        assert force[3] == pytest.approx(-K_BOND * np.array(shift), rel=1e-9)
        assert energy == pytest.approx(0.5 * K_BOND * np.dot(shift, shift), rel=1e-9)
    assert not bonds.broken[0]
    pos = REST.copy()
    pos[3, 0] += 1.01 * CRITICAL
    force, _, acc = bond_state(bonds, pos)
    assert bonds.broken[0] and not force.any()
    assert acc[ledger.DISSIPATED_INTERLAYER] == pytest.approx(0.5 * K_BOND * (1.01 * CRITICAL) ** 2)
    force, energy, _ = bond_state(bonds, REST)  # back at rest: it does not heal
    assert bonds.broken[0] and not force.any() and energy == 0.0


@pytest.fixture(scope="module")
def strong_and_weak():
    strong = run_scene(layered())
    weak = run_scene(layered(bond_stiffness="2e5 N/m", bond_critical_separation="0.5 um"))
    return strong, weak


def test_multi_layer_creping_closes_its_energy_balance(strong_and_weak):
    for result in strong_and_weak:
        assert np.isfinite(result.final_position).all()
        # bond fracture is booked as it happens: stored + dissipated - work stays constant
        assert energy_balance_error(result.energies) < 0.01


def test_weak_bonds_explode_the_sheet(strong_and_weak):
    # Fig. 3.11: low bonding stiffness (here also a short critical separation) -> explosive
    # bulk, a quarter or more of the inter-layer bonds failed; the thesis's bonds hold.
    # Measured: 17% of the bonds failed with the defaults (below the 25% of explosion), 100%
    # with the weak bonds
    strong, weak = strong_and_weak
    assert strong.interlayer_broken_fraction < weak.interlayer_broken_fraction
    assert summary(weak, None)["explosive_bulk"] is True
    assert summary(strong, None)["explosive_bulk"] is False


def test_the_failed_bonds_are_told_per_interface(strong_and_weak):
    for result in strong_and_weak:
        shares = result.interlayer_broken_by_interface
        layers = result.scene.layer_count
        assert len(shares) == layers - 1
        # the interfaces hold the same number of bonds: their mean is the whole share
        assert np.mean(shares) == pytest.approx(result.interlayer_broken_fraction, rel=1e-12)
        assert summary(result, None)["interlayer_broken_by_interface"] == shares
    assert max(strong_and_weak[0].interlayer_broken_by_interface) < 1.0


def test_the_saved_run_keeps_the_share_of_failed_bonds(strong_and_weak, tmp_path):
    from crepe_model.results import load_run, save_run

    weak = strong_and_weak[1]
    data = load_run(save_run(weak, None, tmp_path))
    assert data.run["interlayer_broken_fraction"] == weak.interlayer_broken_fraction
    assert list(data.run["interlayer_broken_by_interface"]) == \
        weak.interlayer_broken_by_interface
    assert "interlayer_bonds" in repr(data) and len(repr(data)) < 400  # not the arrays


def test_snapshots_draw_each_layer_apart():
    from crepe_model.plots import chains_apart

    pos = np.arange(18.0).reshape(9, 2)
    line = chains_apart(pos, 3)
    assert line.shape == (11, 2)
    assert np.isnan(line[[3, 7]]).all()
    assert np.array_equal(line[~np.isnan(line[:, 0])], pos)
    assert chains_apart(pos, 1) is pos


def test_layers_combine_with_the_chapter_4_tables():
    data = copy.deepcopy(THREE_LAYERS)
    data["web"] = {"basis_weight": "15 g/m^2", "youngs_modulus": "0.8 GPa", "length": "2 mm",
                   "plasticity": {"plastic_modulus": "80 MPa", "yield_stress": "24 MPa"}}
    data["forming_fabric"] = {"amplitude": "10 um", "wavelength": "200 um"}
    data["basis_weight_variation"] = {"ratio": 1.5, "length": "0.5 mm"}
    data["adhesive"]["variation"] = {"wavelength": "300 um"}
    data["numerics"] = {"particles": 101, "duration": "30 us"}
    s = scene_from_dict(data)
    system = build_creping_system(s)
    bottom, _ = initial_shape(s, web_chain(s))
    system.particles.pos[:] = stacked(bottom, s.web.thickness, 3)
    weight = s.web.youngs_modulus * s.web.thickness * s.web.width * 1e-9
    assert np.abs(internal_forces(system)).max() < weight  # every layer at rest
    result = run_scene(s)
    assert result.time_step_restarts == 0
    assert energy_balance_error(result.energies) < 0.01


def test_snapshots_draw_only_the_bottom_layer_on_the_yankee_and_the_failed_bonds(
        strong_and_weak, tmp_path):
    # every layer was coloured "bonded" at t = 0, and the failed bonds were not drawn
    from matplotlib.figure import Figure

    from crepe_model import plots
    from crepe_model.results import load_run, save_run

    strong = strong_and_weak[0]
    data = load_run(save_run(strong, None, tmp_path))
    n = strong.particles // 3
    bonds = plots.failed_bonds(data)
    assert not bonds.failed[0].any()
    assert bonds.failed[-1].mean() == pytest.approx(strong.interlayer_broken_fraction)
    ax = Figure().add_subplot()
    artist = plots.WebArtist(ax, data, plots.zoom_window(data), legend=True, bonds=bonds)
    artist.show(0)
    assert len(artist.bonded.get_offsets()) == n and len(artist.free.get_offsets()) == 0
    assert len(artist.upper.get_offsets()) == 2 * n
    last = len(data.snapshot_time) - 1
    artist.show(last)
    marked = artist.failed.get_offsets()
    assert len(marked) == bonds.failed[last].sum() > 0
    between = 0.5 * (data.snapshot_position[last][bonds.lower] +
                     data.snapshot_position[last][bonds.upper])[bonds.failed[last]] * 1e3
    assert np.allclose(marked, between)
    assert "of the inter-layer bonds failed" in ax.get_title()
    legend = [text.get_text() for text in ax.get_legend().get_texts()]
    assert "failed inter-layer bond" in legend and "upper layers (not on the Yankee)" in legend
    assert plots.plot_snapshots(data, tmp_path)[0].stat().st_size > 0


def test_a_failure_names_the_layer_of_its_particle():
    from crepe_model.simulate import in_layer
    from crepe_model.system import build_creping_system

    system = build_creping_system(layered())
    per_layer = system.particles.mass.size // 3
    assert in_layer(system, per_layer + 5) == " (layer 2 of 3, its particle 5)"
    assert in_layer(system, 0) == " (layer 1 of 3, its particle 0)"
