"""Relaxation and the virtual tensile test of the creped sheet (Secs. 3.4-3.5).

After creping, the debonded sheet (from the leading end back to the first particle still
bonded) is cut out of the system with its full plastic state, released from the blade and
the reel condition with its two ends held where they were, and relaxed with
mass-proportional damping in chunks of ``relaxation_time`` until its kinetic energy has died
away (:func:`relax`). Its end-to-end
line is turned onto the x axis; the first particle is held, the last is pulled along x at
``pulling_speed``, reached over the first tenth of the samples (both ends gripped: no
rotation), with the viscous web and self-contact
still active and no background damping. The load that holds the pulled end gives the
nominal stress F/(w h); the engineering strain is the change of the end-to-end distance over
its relaxed value. The test stops at stop_stress_ratio x sigma_y (0.3 in the thesis).

Quasi-static is shown, not assumed: with ``pulling_speed = "auto"`` (the default) the relaxed
sheet is pulled at AUTO_START_SPEED and at half that speed, and the speed is halved again
until one halving changes the stretch and the initial modulus by less than
``quasi_static_tolerance`` (2%); the slower pull of that pair is the result, and the change it
showed is reported (``quasi_static_change``). A given speed is used as it is, unchecked.
"""

import copy
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .effects.axial import make_axial_links
from .effects.bending import make_bending_triples
from .effects.plasticity import Plasticity
from .effects.relaxation import BackgroundDamping
from .effects.self_contact import make_self_contact
from .errors import SimulationError
from .integrator import Particles
from .scene import Scene
from .simulate import internal_forces, run_system
from .system import ParticleSystem
from .timestep import choose_time_step


@dataclass
class TensileResult:
    """The stress-strain curve of the creped sheet and what it tells."""

    strain: np.ndarray  # engineering strain of the end-to-end distance
    stress: np.ndarray  # nominal stress F / (w h), Pa
    stretch: float  # strain when the stop stress is reached
    initial_modulus: float  # Pa, slope of the first part of the curve
    inflection_strain: float  # strain at the first maximum of the slope (nan if none)
    relaxed_position: np.ndarray  # (M, 2) the sheet after relaxation, turned onto x
    stretched_position: np.ndarray  # (M, 2) at the end of the test
    residual_kinetic_fraction: float  # kinetic energy left after relaxation / its peak
    relaxation_time: float  # s of damped relaxation it took
    wall_time: float  # s, every pull included
    pulling_speed: float  # m/s, of the pull this curve comes from
    quasi_static_change: float  # largest change of stretch and modulus on halving (nan: given)


def creped_range(system: ParticleSystem) -> tuple[int, int]:
    """First and one-past-last particle of the debonded sheet at the leading end."""
    n = system.particles.mass.size
    if system.cohesive is None:
        return 0, n
    broken = np.zeros(n, dtype=bool)
    broken[system.cohesive.particle] = system.cohesive.broken == 1
    start = n
    while start > 0 and broken[start - 1]:
        start -= 1
    if n - start < 5:
        raise SimulationError(
            f"tensile test: only {n - start} particles of the web debonded during creping; "
            "run creping longer (numerics.duration) or raise the creping ratio"
        )
    return start, n


def slice_plasticity(plastic: Plasticity, start: int, stop: int) -> Plasticity:
    """The plastic state of links start..stop-2 and triples centred start+1..stop-2."""
    links = slice(start, stop - 1)
    triples = slice(start, stop - 2)
    fields = {}
    for name, value in plastic._asdict().items():
        part = links if name.startswith("link_") else triples
        # the sublayer arrays are (n, T): the triples along their second axis
        cut = value[:, part] if value.ndim == 2 else value[part]
        fields[name] = np.ascontiguousarray(cut).copy()
    return Plasticity(**fields)


def cut_sheet(system: ParticleSystem, start: int, stop: int, friction: float) -> ParticleSystem:
    """The sheet between particles start and stop as a free system with its history."""
    p = system.particles
    n = stop - start
    ax, bd = system.axial, system.bending
    links = slice(start, stop - 1)
    triples = slice(start, stop - 2)
    axial = make_axial_links(np.arange(n - 1), np.arange(1, n), ax.rest_length[links],
                             ax.stiffness[links], ax.damping[links])
    bending = make_bending_triples(np.arange(n - 2), np.arange(1, n - 1), np.arange(2, n),
                                   bd.moment_stiffness[triples], bd.rotation_damping[triples],
                                   bd.rest_angle[triples])
    contact = None
    if system.self_contact is not None:
        old = system.self_contact
        contact = make_self_contact(old.stiffness, old.critical_distance, friction,
                                    np.zeros(n, dtype=np.int64), np.arange(n), axial.first,
                                    axial.second, old.skin, 16 * n)
    particles = Particles(p.pos[start:stop].copy(), np.zeros((n, 2)), np.zeros((n, 2)),
                          p.mass[start:stop].copy(), np.ones((n, 2), dtype=np.uint8))
    return ParticleSystem(
        particles, axial, bending, None, None, None, contact, None, None,
        slice_plasticity(system.plastic, start, stop), system.spacing[start:stop].copy(),
        system.width, system.wave_speed, 0.0,
    )


def pull_force(sheet: ParticleSystem) -> float:
    """The x-force (N) that holds the pulled (last) particle: minus the internal force on it."""
    return float(-internal_forces(sheet)[-1, 0])


def turn_onto_x(pos: np.ndarray) -> np.ndarray:
    """The sheet rotated about its first particle so that its ends lie on the x axis."""
    chord = pos[-1] - pos[0]
    angle = np.arctan2(chord[1], chord[0])
    c, s = np.cos(-angle), np.sin(-angle)
    rel = pos - pos[0]
    return pos[0] + rel @ np.array([[c, s], [-s, c]])


def initial_modulus(strain: np.ndarray, stress: np.ndarray, stop_stress: float) -> float:
    """Slope of a straight line fitted to the start of the curve: the samples until the stress
    has risen by 10% of the stop stress above its starting value (at least four).

    The held relaxation leaves the sheet with a small residual stress at zero strain, hence the
    free intercept. (A fit over a fixed strain window is dominated by the start-up of the
    pull.)"""
    first = stress - stress[0] <= 0.1 * stop_stress
    first[: min(4, stress.size)] = True
    first &= np.cumsum(~first) == 0  # only the leading run of samples
    return float(np.polyfit(strain[first], stress[first], 1)[0])


def inflection_strain(strain: np.ndarray, stress: np.ndarray) -> float:
    """Strain of the first interior maximum of the (smoothed) tangent modulus, or nan."""
    if strain.size < 9:
        return float("nan")
    kernel = np.ones(5) / 5.0
    slope = np.convolve(np.gradient(stress, strain), kernel, mode="same")
    inner = slope[2:-2]
    peaks = np.nonzero((inner[1:-1] > inner[:-2]) & (inner[1:-1] >= inner[2:]))[0]
    return float(strain[2:-2][peaks[0] + 1]) if peaks.size else float("nan")


RELAXED = 1e-4  # relaxation ends when the kinetic energy is below this fraction of its peak
MAX_RELAXATIONS = 20  # at most this many relaxation_time chunks


def relax(sheet: ParticleSystem, scene: Scene, chunk: float, dt, limit) -> tuple[float, float]:
    """Damped relaxation of the free sheet, in chunks of ``chunk`` seconds, until its kinetic
    energy is below RELAXED of its peak (at most MAX_RELAXATIONS chunks). The damping rate is
    twice the first free-free bending frequency of the sheet, (4.73/L)^2 sqrt(E h^2/(12 rho)):
    near-critical for the slow curling mode. Returns (residual fraction, time taken)."""
    if chunk <= 0.0:
        return 0.0, 0.0
    web = scene.web
    length = float(np.hypot(*(sheet.particles.pos[-1] - sheet.particles.pos[0])))
    length = max(length, float(sheet.axial.rest_length.sum()) / 4.0)
    omega = (4.73 / length) ** 2 * np.sqrt(web.youngs_modulus * web.thickness**2
                                            / (12.0 * web.density))
    sheet.background = BackgroundDamping(2.0 * omega)
    # the ends stay where creping left them (the sheet is held, as between blade and reel):
    # a free sheet would coil up under its residual plastic curvature
    sheet.particles.free[[0, -1]] = 0
    sheet.particles.vel[[0, -1]] = 0.0
    peak, kinetic, elapsed = 0.0, 0.0, 0.0
    for _ in range(MAX_RELAXATIONS):
        energies = run_system(sheet, scene, chunk, dt, limit, chunk / 50, chunk).energies
        peak = max(peak, float(energies["kinetic"].max()))
        kinetic = float(energies["kinetic"][-1])
        elapsed += chunk
        if kinetic <= RELAXED * peak:
            break
    sheet.background = None
    sheet.particles.free[[0, -1]] = 1
    return kinetic / max(peak, 1e-300), elapsed


AUTO_START_SPEED = 2.0
"""m/s: the first pulling speed of ``pulling_speed = "auto"``."""
AUTO_SLOWEST_SPEED = 2.0 / 64
"""m/s: the automatic speed is not halved below this (six halvings from the start)."""


@dataclass
class Pull:
    """One displacement-controlled pull of the relaxed sheet."""

    speed: float  # m/s
    strain: np.ndarray
    stress: np.ndarray  # Pa
    stretch: float
    initial_modulus: float  # Pa
    stretched_position: np.ndarray
    wall_time: float  # s


def pull(sheet: ParticleSystem, scene: Scene, speed: float, stop_stress: float, dt,
         limit) -> Pull:
    """Pull the relaxed sheet (ends on the x axis, both held) at ``speed`` until the nominal
    stress reaches ``stop_stress``; the sheet is changed in place."""
    spec = scene.tensile_test
    relaxed = sheet.particles.pos.copy()
    length0 = relaxed[-1, 0] - relaxed[0, 0]
    section = scene.web.width * scene.web.thickness
    # the longest test: the sheet pulled straight (its rest length) and strained to sigma_y/E2
    rest = float(sheet.axial.rest_length.sum())
    longest = (rest - length0) + rest * 0.5
    interval = longest / speed / spec.points
    strains, stresses, wall = [0.0], [pull_force(sheet) / section], 0.0
    ramp = max(spec.points // 10, 1)  # the grip accelerates smoothly: no start-up jerk
    while stresses[-1] < stop_stress:
        sheet.particles.vel[-1, 0] = speed * min(1.0, len(strains) / ramp)
        if len(strains) > 4 * spec.points:
            raise SimulationError(
                f"tensile test: the stop stress {stop_stress:.4g} Pa was not reached after a "
                f"strain of {strains[-1]:.3g}"
            )
        wall += run_system(sheet, scene, interval, dt, limit, interval, interval).wall_time
        strains.append((sheet.particles.pos[-1, 0] - relaxed[0, 0] - length0) / length0)
        stresses.append(pull_force(sheet) / section)
    strain, stress = np.array(strains), np.array(stresses)
    # the strain at which the stop stress is reached, between the last two samples
    stretch = float(np.interp(stop_stress, stress[-2:], strain[-2:]))
    return Pull(speed, strain, stress, stretch, initial_modulus(strain, stress, stop_stress),
                sheet.particles.pos.copy(), wall)


def quasi_static_change(fast: Pull, slow: Pull) -> float:
    """Largest relative change of the stretch and the initial modulus from ``fast`` to
    ``slow``."""
    return max(abs(slow.stretch - fast.stretch) / abs(slow.stretch),
               abs(slow.initial_modulus - fast.initial_modulus) / abs(slow.initial_modulus))


def quasi_static_pull(sheet: ParticleSystem, scene: Scene, stop_stress: float, dt, limit,
                      report: Callable[[str], None] | None = None) -> tuple[Pull, float, float]:
    """Halve the pulling speed from AUTO_START_SPEED until a halving changes the stretch and
    the modulus by less than the tolerance: (the slower pull, that change, wall time of all
    the pulls). Each pull starts from a copy of the relaxed sheet; ``report`` gets a line per
    halving (each one costs twice the one before)."""
    tolerance = scene.tensile_test.quasi_static_tolerance
    fast = pull(copy.deepcopy(sheet), scene, AUTO_START_SPEED, stop_stress, dt, limit)
    wall = fast.wall_time
    while True:
        slow = pull(copy.deepcopy(sheet), scene, 0.5 * fast.speed, stop_stress, dt, limit)
        wall += slow.wall_time
        change = quasi_static_change(fast, slow)
        if report is not None:
            report(f"tensile test: {fast.speed:.3g} -> {slow.speed:.3g} m/s changes the stretch "
                   f"or the initial modulus by {change:.2%} (tolerance {tolerance:.3g}); "
                   f"{slow.wall_time:.1f} s for the slower pull")
        if change < tolerance:
            return slow, change, wall
        if 0.5 * slow.speed < AUTO_SLOWEST_SPEED * (1.0 - 1e-9):
            raise SimulationError(
                f"tensile test: not quasi-static down to {slow.speed:.3g} m/s: halving the "
                f"pulling speed from {fast.speed:.3g} m/s still changed the stretch or the "
                f"initial modulus by {change:.1%} ([tensile_test] quasi_static_tolerance = "
                f"{tolerance:.3g}); set a pulling_speed, or a larger tolerance"
            )
        fast = slow


def tensile_test(system: ParticleSystem, scene: Scene,
                 report: Callable[[str], None] | None = None) -> TensileResult:
    """Cut out the creped sheet, relax it, and pull it to stop_stress_ratio x sigma_y (at a
    speed shown to be quasi-static, unless the scene gives one; ``report`` follows the
    halvings)."""
    spec = scene.tensile_test
    start, stop = creped_range(system)
    sheet = cut_sheet(system, start, stop, scene.blade.friction)
    # a quasi-static test of its own: the automatic step, not the creping one
    dt, limit = choose_time_step(sheet, None)
    residual, relaxation = relax(sheet, scene, spec.relaxation_time, dt, limit)
    sheet.particles.pos[:] = turn_onto_x(sheet.particles.pos)
    sheet.particles.vel[:] = 0.0
    relaxed = sheet.particles.pos.copy()
    sheet.particles.free[[0, -1]] = 0
    stop_stress = spec.stop_stress_ratio * scene.web.plasticity.yield_stress
    if spec.pulling_speed is None:
        result, change, wall = quasi_static_pull(sheet, scene, stop_stress, dt, limit, report)
    else:
        result = pull(sheet, scene, spec.pulling_speed, stop_stress, dt, limit)
        change, wall = float("nan"), result.wall_time
    return TensileResult(
        strain=result.strain, stress=result.stress, stretch=result.stretch,
        initial_modulus=result.initial_modulus,
        inflection_strain=inflection_strain(result.strain, result.stress),
        relaxed_position=relaxed, stretched_position=result.stretched_position,
        residual_kinetic_fraction=residual, relaxation_time=relaxation, wall_time=wall,
        pulling_speed=result.speed, quasi_static_change=change,
    )
