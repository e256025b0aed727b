"""Mixed-mode bilinear cohesive zone between web particles and the Yankee, eqs. 2.6-2.10.

Each bonded particle i has a substrate node that starts where the particle starts and moves
with the Yankee at V_in. The separation (delta_t, delta_n) = r_i - node_i drives a bilinear
traction in each mode (Fig. 2.4): linear up to the strength sigma_c at delta_c, linear
softening to zero at delta_m = 2 G_c / sigma_c (eq. 2.6). Damage is irreversible: each mode
remembers its largest separation and unloads along the secant to the origin. The link
fails for good when G_I/G_IC + G_II/G_IIC >= 1 (eqs. 2.7-2.9, evaluated on the largest
separations). Forces are traction x w a0 (eq. 2.10). The Yankee contact of the web is the
adhesive layer in compression: bonded or debonded, a particle below the Yankee surface is
pushed back with the layer's initial stiffness sigma_c/delta_c, reversibly. (A rigid wall
under a tension-only adhesive lets a compressed bonded film ratchet itself off the Yankee,
and a debonded particle handed from the soft layer to a stiff wall is kicked out.)
"""

from collections import namedtuple

import numpy as np

from . import ledger
from .compiled import kernel

CohesiveLinks = namedtuple(
    "CohesiveLinks",
    "particle node_start area strength critical_separation "
    "max_separation_n max_separation_t mode_I_energy mode_II_energy "
    "peak_n peak_t broken broken_at_n broken_at_t substrate_velocity max_penetration",
)
CohesiveLinks.__doc__ = """Per bonded particle: node start (m), area w a0 (m2), sigma_c (Pa),
delta_c (m), delta_m per mode (m), G_IC, G_IIC (N/m); state: largest separations reached (m),
broken flag, separations at failure; substrate_velocity: length-1 array, V_in (m/s);
max_penetration: length-1 array, the deepest a particle has gone below the Yankee surface
(m)."""


def make_cohesive_links(
    particle: np.ndarray, node_start: np.ndarray, area: np.ndarray, strength: np.ndarray,
    critical_separation: np.ndarray, mode_I_energy: np.ndarray, mode_II_energy: np.ndarray,
    substrate_velocity: float, broken: np.ndarray | None = None,
) -> CohesiveLinks:
    """Pack the cohesive arrays; delta_m = 2 G / sigma_c per mode (eq. 2.6)."""
    n = len(particle)
    f64 = lambda a: np.ascontiguousarray(np.broadcast_to(a, (n,)), dtype=np.float64)  # noqa: E731
    strength = f64(strength)
    g1 = f64(mode_I_energy)
    g2 = f64(mode_II_energy)
    return CohesiveLinks(
        particle=np.ascontiguousarray(particle, dtype=np.int64),
        node_start=np.ascontiguousarray(node_start, dtype=np.float64).reshape(n, 2),
        area=f64(area),
        strength=strength,
        critical_separation=f64(critical_separation),
        max_separation_n=2.0 * g1 / strength,
        max_separation_t=2.0 * g2 / strength,
        mode_I_energy=g1,
        mode_II_energy=g2,
        peak_n=np.zeros(n),
        peak_t=np.zeros(n),
        broken=np.zeros(n, dtype=np.uint8) if broken is None else broken.astype(np.uint8),
        broken_at_n=np.zeros(n),
        broken_at_t=np.zeros(n),
        substrate_velocity=np.array([substrate_velocity], dtype=np.float64),
        max_penetration=np.zeros(1),
    )


@kernel
def envelope_traction(peak, strength, critical, maximum):
    """Bilinear envelope sigma(delta) at the largest separation reached (Fig. 2.4)."""
    if peak <= critical:
        return strength * peak / critical
    if peak >= maximum:
        return 0.0
    return strength * (maximum - peak) / (maximum - critical)


@kernel
def released_fraction(peak, critical, maximum):
    """G/G_c of eqs. 2.8-2.9 at the largest separation reached."""
    if peak <= critical:
        return 0.0
    if peak >= maximum:
        return 1.0
    return (peak - critical) / (maximum - critical)


@kernel
def mode_traction(separation, peak, strength, critical, maximum):
    """Traction at the current separation (>= 0) with secant unloading below the peak."""
    if peak <= critical:
        return strength * separation / critical
    return envelope_traction(peak, strength, critical, maximum) * separation / peak


@kernel
def apply_cohesive(links, pos, force, ledger_acc, time, dt):
    """Add cohesive forces (2.10), update damage and failure (2.7); book the substrate work."""
    speed = links.substrate_velocity[0]
    shift = speed * time
    work_rate = 0.0
    for k in range(links.particle.size):
        i = links.particle[k]
        sep_n = pos[i, 1] - links.node_start[k, 1]
        strength = links.strength[k]
        critical = links.critical_separation[k]
        if sep_n < 0.0:
            # the adhesive layer squeezed between web and Yankee: bonded or not, reversible
            force[i, 1] -= strength * sep_n / critical * links.area[k]
            if -sep_n > links.max_penetration[0]:
                links.max_penetration[0] = -sep_n
        if links.broken[k]:
            continue
        sep_t = pos[i, 0] - (links.node_start[k, 0] + shift)
        opening = sep_n if sep_n > 0.0 else 0.0
        sliding = abs(sep_t)
        if opening > links.peak_n[k]:
            links.peak_n[k] = opening
        if sliding > links.peak_t[k]:
            links.peak_t[k] = sliding
        damage = released_fraction(
            links.peak_n[k], critical, links.max_separation_n[k]
        ) + released_fraction(links.peak_t[k], critical, links.max_separation_t[k])
        if damage >= 1.0:
            links.broken[k] = 1
            links.broken_at_n[k] = opening
            links.broken_at_t[k] = sliding
            continue
        sigma = mode_traction(
            opening, links.peak_n[k], strength, critical, links.max_separation_n[k]
        )
        tau = mode_traction(sliding, links.peak_t[k], strength, critical, links.max_separation_t[k])
        fx = -tau * links.area[k] * (1.0 if sep_t > 0.0 else -1.0)
        force[i, 0] += fx
        force[i, 1] -= sigma * links.area[k]
        work_rate += fx * speed
    ledger_acc[ledger.WORK_SUBSTRATE] += work_rate * dt


@kernel
def loaded_area(peak, strength, critical, maximum):
    """Area under the envelope from 0 to peak (J/m2): the work done on a mode."""
    if peak <= critical:
        return 0.5 * strength * peak * peak / critical
    end = peak if peak < maximum else maximum
    return 0.5 * strength * critical + 0.5 * (
        strength + envelope_traction(end, strength, critical, maximum)
    ) * (end - critical)


@kernel
def work_on_mode(separation, peak, strength, critical, maximum):
    """Work done on a mode at ``separation`` after its largest ``peak`` (J/m2): the loaded
    area less what secant unloading from the peak gave back (Fig. 2.4). At failure all of it
    is fracture energy: the part still stored is lost with the link."""
    return (loaded_area(peak, strength, critical, maximum)
            - 0.5 * envelope_traction(peak, strength, critical, maximum) * peak
            + 0.5 * mode_traction(separation, peak, strength, critical, maximum) * separation)


@kernel
def cohesive_energy(links, pos, time):
    """(stored elastic energy, fracture energy dissipated) of the cohesive layer (J)."""
    shift = links.substrate_velocity[0] * time
    stored = 0.0
    fractured = 0.0
    for k in range(links.particle.size):
        strength = links.strength[k]
        critical = links.critical_separation[k]
        mn = links.max_separation_n[k]
        mt = links.max_separation_t[k]
        area = links.area[k]
        i = links.particle[k]
        closing = min(pos[i, 1] - links.node_start[k, 1], 0.0)
        stored += 0.5 * area * strength / critical * closing * closing
        if links.broken[k]:
            fractured += area * (
                work_on_mode(links.broken_at_n[k], links.peak_n[k], strength, critical, mn)
                + work_on_mode(links.broken_at_t[k], links.peak_t[k], strength, critical, mt)
            )
            continue
        sep_t = abs(pos[i, 0] - (links.node_start[k, 0] + shift))
        sep_n = max(pos[i, 1] - links.node_start[k, 1], 0.0)
        for sep, peak, maximum in ((sep_n, links.peak_n[k], mn), (sep_t, links.peak_t[k], mt)):
            traction = mode_traction(sep, peak, strength, critical, maximum)
            stored += 0.5 * area * traction * sep
            if peak > critical:
                # loaded area minus the recoverable secant triangle at the peak
                fractured += area * (
                    loaded_area(peak, strength, critical, maximum)
                    - 0.5 * envelope_traction(peak, strength, critical, maximum) * peak
                )
    return stored, fractured


def cohesive_stiffness_rows(links: CohesiveLinks, n: int) -> np.ndarray:
    """Initial stiffness sigma_c w a0 / delta_c per particle (N/m), both directions."""
    rows = np.zeros(n)
    np.add.at(rows, links.particle, links.strength * links.area / links.critical_separation)
    return rows
