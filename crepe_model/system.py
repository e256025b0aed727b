"""Assemble the particle system of a scene: particles, and one object per enabled effect.

The web is a chain of N particles a0 = L0/(N-1) apart, each of mass m = rho h a0 w
(Sec. 2.2.1), lying on the Yankee (y = 0) with its leading end ``initial_gap`` upstream of
the blade tip (x = 0) and moving at V_in. Property arrays are per particle and per link:
[basis_weight_variation], [forming_fabric] and [adhesive.variation] set them (Chapter 4,
:mod:`crepe_model.inhomogeneity`), and [layers] stacks several such chains joined by the
bonds of eq. 3.7 (Sec. 3.7).
"""

import functools
from dataclasses import dataclass

import numpy as np

from .effects.axial import AxialLinks, make_axial_links
from .effects.bending import BendingTriples, make_bending_triples
from .effects.blade import Blade, blade_geometry, make_blade
from .effects.cohesive import CohesiveLinks, make_cohesive_links
from .effects.interlayer import InterlayerBonds, make_interlayer_bonds
from .effects.plasticity import Plasticity, make_plasticity
from .effects.reel import Reel, make_reel
from .effects.relaxation import BackgroundDamping
from .effects.self_contact import SelfContact, make_self_contact
from .errors import SceneError, warn
from .inhomogeneity import (
    adhesion_profile,
    basis_weight_profile,
    distance_from_leading_end,
    fabric_positions,
    turning_angles,
)
from .integrator import Particles
from .scene import FormingFabricSpec, Scene, sheet_from_basis_weight
from .units import rounded_up

IMPERFECTION = 1e-4  # largest initial lift of a particle off the Yankee, in thicknesses

LinkArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""Links as :func:`~crepe_model.effects.axial.make_axial_links` takes them: first and second
particle, rest length a0 (m), stiffness k_a (N/m) and damping c_a (N s/m), one per link."""
TripleArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""Bending triples as :func:`~crepe_model.effects.bending.make_bending_triples` takes them:
left, centre and right particle, k_b/a0 (N m), c_a h^2/(12 a0) (N s) and the rest turning
angle (rad), one entry per triple."""


@dataclass
class ParticleSystem:
    """Particles plus the enabled effects (``None`` where a scene does not enable one)."""

    particles: Particles
    axial: AxialLinks
    bending: BendingTriples | None
    cohesive: CohesiveLinks | None
    blade: Blade | None
    self_contact: SelfContact | None
    reel: Reel | None
    background: BackgroundDamping | None
    plastic: Plasticity | None
    spacing: np.ndarray  # rest spacing a0 around each particle (m)
    width: float  # web width w (m)
    wave_speed: float  # largest sqrt(E/rho) (m/s)
    substrate_speed: float  # V_in (m/s)
    bonds: InterlayerBonds | None = None  # [layers]: inter-layer bonds (3.7)
    layers: int = 1  # chains of equal length, layer k holding particles k N .. (k + 1) N - 1

    @property
    def effects(self) -> list[str]:
        """Names of the enabled effects, in a fixed listing order that is not the order they
        act in (plasticity replaces the axial and bending forces; the step's order is that of
        :func:`crepe_model.integrator.advance`)."""
        present = {
            "axial": self.axial, "bending": self.bending, "cohesive_zone": self.cohesive,
            "self_contact": self.self_contact,
            "blade_contact": self.blade, "creping_ratio": self.reel,
            "background_damping": self.background, "plasticity": self.plastic,
            "interlayer_bonds": self.bonds,
        }
        return [name for name, effect in present.items() if effect is not None]

    def effect_args(self) -> tuple[
        Particles, AxialLinks, BendingTriples | None, CohesiveLinks | None, Blade | None,
        SelfContact | None, Reel | None, BackgroundDamping | None, Plasticity | None,
        InterlayerBonds | None,
    ]:
        """Positional effect arguments of :func:`crepe_model.integrator.advance`."""
        return (
            self.particles, self.axial, self.bending, self.cohesive, self.blade,
            self.self_contact, self.reel, self.background, self.plastic, self.bonds,
        )

    def recorded_args(self) -> tuple[
        Particles, AxialLinks, BendingTriples | None, CohesiveLinks | None, Blade | None,
        SelfContact | None, Plasticity | None, InterlayerBonds | None,
    ]:
        """Positional effect arguments of :func:`crepe_model.integrator.record` and
        :func:`crepe_model.integrator.measure_energies` (after the recorder or row)."""
        return (
            self.particles, self.axial, self.bending, self.cohesive, self.blade,
            self.self_contact, self.plastic, self.bonds,
        )


@dataclass(frozen=True)
class ChainProperties:
    """Per-particle web properties of one chain (arrays of length N)."""

    thickness: np.ndarray
    density: np.ndarray
    youngs_modulus: np.ndarray
    viscosity: np.ndarray
    spacing: float
    width: float


def chain_elements(props: ChainProperties, offset: int = 0, rest_angle: np.ndarray | None = None
                   ) -> tuple[LinkArrays, TripleArrays]:
    """Links (2.1, 2.2) and bending triples (2.3-2.5) of one chain; link values are averages.
    The triples' rest turning angles are 0 (flat) unless given."""
    n = props.thickness.size
    a0 = props.spacing
    w = props.width
    first = np.arange(n - 1) + offset
    mid = lambda a: 0.5 * (a[:-1] + a[1:])  # noqa: E731
    h = mid(props.thickness)
    links = (
        first, first + 1, np.full(n - 1, a0), mid(props.youngs_modulus) * w * h / a0,
        mid(props.viscosity) * w * h / a0,
    )
    centre = np.arange(1, n - 1) + offset
    hc = props.thickness[1:-1]
    triples = (
        centre - 1, centre, centre + 1,
        props.youngs_modulus[1:-1] * w * hc**3 / (12.0 * a0),
        props.viscosity[1:-1] * w * hc**3 / (12.0 * a0**2),
        np.zeros(n - 2) if rest_angle is None else rest_angle,
    )
    return links, triples


def web_chain(scene: Scene) -> ChainProperties:
    """The web of a scene: homogeneous, or with the alternating basis weight of
    [basis_weight_variation] (Sec. 4.3; thickness and density per region from its BW)."""
    web = scene.web
    n = scene.numerics.particles
    full = lambda value: np.full(n, float(value))  # noqa: E731
    thickness, density = full(web.thickness), full(web.density)
    if scene.basis_weight_variation is not None:
        s = distance_from_leading_end(n, scene.rest_spacing)
        thickness, density = sheet_from_basis_weight(
            basis_weight_profile(s, web.basis_weight, scene.basis_weight_variation))
    return ChainProperties(
        thickness, density, full(web.youngs_modulus), full(web.viscosity),
        scene.rest_spacing, web.width,
    )


def initial_shape(scene: Scene, props: ChainProperties) -> tuple[np.ndarray, np.ndarray]:
    """Rest positions on the Yankee (N, 2), leading end ``initial_gap`` upstream of the blade
    tip, and the bending rest angles: flat, or the wire mark of [forming_fabric] (Sec. 4.2)."""
    n = props.thickness.size
    a0 = props.spacing
    if scene.forming_fabric is None:
        pos = np.zeros((n, 2))
        pos[:, 0] = -scene.blade.initial_gap - a0 * np.arange(n - 1, -1, -1)
        return pos, np.zeros(n - 2)
    pos, angles = wire_mark_shape(n, a0, scene.forming_fabric, -scene.blade.initial_gap)
    return pos.copy(), angles.copy()


@functools.lru_cache(maxsize=2)
def wire_mark_shape(particles: int, spacing: float, fabric: FormingFabricSpec,
                    leading_x: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`fabric_positions` and their :func:`turning_angles` (read-only), kept for the
    last two shapes: a run builds its system, then saves the :func:`particle_properties` of
    the same scene, and the chord walk of a long web is not free (about 0.1 ms a particle)."""
    pos = fabric_positions(particles, spacing, fabric, leading_x)
    angles = turning_angles(pos)
    pos.flags.writeable = angles.flags.writeable = False
    return pos, angles


def adhesion_energies(scene: Scene, n: int) -> tuple[np.ndarray, np.ndarray]:
    """G_IC and G_IIC per particle: uniform, or eq. 4.1 with [adhesive.variation]."""
    adhesive = scene.adhesive
    if adhesive.variation is None:
        return np.full(n, adhesive.mode_I_energy), np.full(n, adhesive.mode_II_energy)
    s = distance_from_leading_end(n, scene.rest_spacing)
    floor = adhesive.strength * adhesive.critical_separation
    return tuple(adhesion_profile(s, g, adhesive.variation, floor)
                 for g in (adhesive.mode_I_energy, adhesive.mode_II_energy))


PROPERTY_UNITS = {
    "thickness": "m", "density": "kg m-3", "basis_weight": "kg m-2",
    "mode_I_energy": "N m-1", "mode_II_energy": "N m-1", "rest_position": "m",
}
"""The per-particle properties :func:`particle_properties` gives, with their SI units."""


def particle_properties(scene: Scene) -> dict[str, np.ndarray]:
    """What each particle of every layer is made of, as the run builds it (SI): thickness h,
    density rho and basis weight rho h (per [basis_weight_variation] region, Sec. 4.3),
    G_IC and G_IIC of its bond to the Yankee (eq. 4.1; 0 above the bottom layer, which alone
    adheres) and its rest position (N, 2) on the Yankee (the wire mark of Sec. 4.2)."""
    props = web_chain(scene)
    n, layers = props.thickness.size, scene.layer_count
    bottom, _ = initial_shape(scene, props)
    above = np.zeros((layers - 1) * n)
    mode_i, mode_ii = adhesion_energies(scene, n)
    return {
        "thickness": np.tile(props.thickness, layers),
        "density": np.tile(props.density, layers),
        "basis_weight": np.tile(props.density * props.thickness, layers),
        "mode_I_energy": np.concatenate([mode_i, above]),
        "mode_II_energy": np.concatenate([mode_ii, above]),
        "rest_position": stacked(bottom, scene.web.thickness, layers),
    }


def web_plasticity(scene: Scene, props: ChainProperties, layers: int = 1) -> Plasticity | None:
    """The plastic state of the web's links and triples (every layer alike), or None for an
    elastic web."""
    spec = scene.web.plasticity
    if spec is None:
        return None
    mid = lambda a: 0.5 * (a[:-1] + a[1:])  # noqa: E731
    tile = lambda a: np.tile(a, layers)  # noqa: E731
    e1 = props.youngs_modulus
    ratio = spec.plastic_modulus / scene.web.youngs_modulus
    return make_plasticity(
        tile(mid(e1)), tile(ratio * mid(e1)), np.full(layers * (e1.size - 1), spec.yield_stress),
        tile(mid(props.thickness)), tile(e1[1:-1]), tile(ratio * e1[1:-1]),
        np.full(layers * (e1.size - 2), spec.yield_stress), tile(props.thickness[1:-1]),
        props.spacing, props.width, spec.sublayers,
    )


def stacked(rest: np.ndarray, spacing: float, layers: int) -> np.ndarray:
    """The layers' rest positions (layers N, 2): layer k is the bottom one raised by k h (one
    spacing for the whole web, so every layer keeps the bottom one's rest lengths and angles
    where the basis weight varies)."""
    return np.concatenate([rest + (0.0, k * spacing) for k in range(layers)])


def layer_elements(props: ChainProperties, rest_angle: np.ndarray, layers: int
                   ) -> tuple[LinkArrays, TripleArrays]:
    """Links and triples of every layer, each a chain of its own."""
    chains = [chain_elements(props, k * props.thickness.size, rest_angle) for k in range(layers)]
    join = lambda parts: tuple(map(np.concatenate, zip(*parts, strict=True)))  # noqa: E731
    return join([c[0] for c in chains]), join([c[1] for c in chains])


def interlayer_bonds(scene: Scene, rest: np.ndarray, n: int, layers: int
                     ) -> InterlayerBonds | None:
    """Eq. 3.7 bonds between each particle and the one above it in the next layer, measured
    in the lower layer's local frame (None without [layers])."""
    if scene.layers is None:
        return None
    lower = np.arange((layers - 1) * n)
    upper = lower + n
    index = lower % n  # place along the layer; the chord r_{i+1} - r_{i-1} gives the normal
    before = lower - (index > 0)
    after = lower + (index < n - 1)
    return make_interlayer_bonds(
        lower, upper, before, after, rest,
        scene.layers.bond_stiffness, scene.layers.bond_critical_separation,
    )


def check_clear_of_blade(scene: Scene, rest: np.ndarray, n: int) -> None:
    """Refuse a web placed through or over the blade: a stack of [layers], or a
    [forming_fabric] wire mark, tall enough to reach behind the face of a blade that leans over
    the pocket (delta < 90 deg) would start inside it, and one above the blade's edge would
    never meet it."""
    blade = scene.blade
    top = float(rest[:, 1].max())
    if top >= blade.edge_length * np.sin(blade.angle):
        raise SceneError(
            f"{scene.source}: [blade] edge_length = {blade.edge_length * 1e3:.4g} mm: the web, "
            f"{top * 1e3:.4g} mm high as it starts, would pass over the blade; give "
            f"edge_length >= {rounded_up(top / np.sin(blade.angle) + 1e-6, 1e-7) * 1e3:g} mm, or a "
            f"lower web ([layers] count, [forming_fabric] amplitude)"
        )
    direction, normal = blade_geometry(blade.angle)
    depth = -(rest @ normal)  # behind the face through the tip (x = 0) when > 0
    along = rest @ direction
    inside = (depth > 0.0) & (along <= blade.edge_length)
    if not inside.any():
        return
    i = int(np.argmax(np.where(inside, depth, -np.inf)))
    gap = blade.initial_gap
    needed = gap + float(depth[i]) / np.sin(blade.angle)
    where = f"particle {i % n} of layer {i // n + 1}" if scene.layers else f"particle {i}"
    raise SceneError(
        f"{scene.source}: [blade] initial_gap = {gap * 1e6:.4g} um: the web starts inside the "
        f"blade: {where}, {rest[i, 1] * 1e6:.4g} um above the Yankee, is behind the face of "
        f"the {np.degrees(blade.angle):.4g} deg blade; give initial_gap >= "
        f"{rounded_up(needed, 1e-7) * 1e6:g} um, or a lower web ([layers] count, [forming_fabric] "
        f"amplitude)"
    )


def warn_about_the_duration(scene: Scene) -> None:
    """Warn when the run ends before the web's leading end reaches the blade tip (nothing is
    creped). A run does not go on after the web has left the Yankee: it ends when the whole
    web has debonded (:func:`crepe_model.simulate.creping_stage`)."""
    gap, speed = scene.blade.initial_gap, scene.process.yankee_speed
    duration = scene.numerics.duration
    us = lambda seconds: f"{seconds * 1e6:.4g} us"  # noqa: E731
    run = f"[numerics] duration = {us(duration)}"
    if gap >= speed * duration:
        warn(
            f"{scene.source}: [blade] initial_gap = {gap * 1e6:.4g} um: the web reaches the "
            f"blade only at t = initial_gap / yankee_speed = {us(gap / speed)}, not before the "
            f"end of the run ({run}), so nothing is creped; give initial_gap < "
            f"{speed * duration * 1e6:.4g} um or a longer duration")


def build_creping_system(scene: Scene) -> ParticleSystem:
    """The creping scene of Secs. 2.2-2.3: web on the Yankee, blade, optional effects; with
    [layers], several bonded layers of which only the bottom one adheres (Sec. 3.7.1)."""
    props = web_chain(scene)
    n = props.thickness.size
    layers = scene.layer_count
    total = layers * n
    a0 = props.spacing
    w = props.width
    v_in = scene.process.yankee_speed
    bottom, rest_angle = initial_shape(scene, props)
    rest = stacked(bottom, scene.web.thickness, layers)
    check_clear_of_blade(scene, rest, n)
    warn_about_the_duration(scene)
    # a real web is never perfectly flat: a seeded lift of up to IMPERFECTION h lets the
    # debonded web buckle out of plane (a perfectly flat chain on the Yankee never would)
    rng = np.random.default_rng(scene.numerics.seed)
    pos = rest.copy()
    pos[:, 1] += IMPERFECTION * np.tile(props.thickness, layers) * rng.random(total)
    vel = np.zeros((total, 2))
    vel[:, 0] = v_in
    mass = np.tile(props.density * props.thickness * a0 * w, layers)
    particles = Particles(pos, vel, np.zeros((total, 2)), mass,
                          np.ones((total, 2), dtype=np.uint8))
    links, triples = layer_elements(props, rest_angle, layers)
    axial = make_axial_links(*links)
    bending = make_bending_triples(*triples)
    adhesive = scene.adhesive
    cohesive = make_cohesive_links(
        np.arange(n), bottom, w * a0, adhesive.strength, adhesive.critical_separation,
        *adhesion_energies(scene, n), v_in,
    )
    blade = make_blade(
        (0.0, 0.0), scene.blade.angle, scene.blade.edge_length,
        scene.blade.contact_stiffness, scene.blade.friction,
    )
    contact = None
    if scene.self_contact is not None:
        contact = make_self_contact(
            scene.self_contact.stiffness, scene.self_contact.critical_distance,
            scene.blade.friction, np.repeat(np.arange(layers), n), np.tile(np.arange(n), layers),
            axial.first, axial.second,
            skin=a0 + 2.0 * scene.self_contact.critical_distance, capacity=16 * total,
        )
    reel = None
    if scene.process.reel_speed is not None:
        leading = np.arange(layers) * n + n - 1
        reel = make_reel(leading, n - 1, scene.process.reel_speed, blade.direction)
    return ParticleSystem(
        particles, axial, bending, cohesive, blade,
        contact, reel, None, web_plasticity(scene, props, layers), np.full(total, a0), w,
        float(np.sqrt(props.youngs_modulus / props.density).max()), v_in,
        interlayer_bonds(scene, rest, n, layers), layers,
    )
