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

Quasi-static is shown, not assumed. A pull at speed V carries a rate-dependent excess stress
(the inertia of the opening folds and the web's dashpots, eqs. 2.2 and 2.5), which on the
creped sheets measured is close to linear in V at the speeds that can be afforded. With
``pulling_speed = "auto"`` (the default) the relaxed sheet is therefore pulled at
AUTO_START_SPEED and at half that, and the curve is extrapolated to zero speed, sample by
sample, as 2 s(V/2) - s(V) (:func:`zero_speed_curve`). The speed is halved again until the
extrapolation from one pair changes the stretch and the initial modulus by less than
``quasi_static_tolerance`` (2%) against the pair before; that extrapolated curve is the
result, and the change it showed is reported (``quasi_static_change``). The three pulls every
automatic test needs (2, 1 and 0.5 m/s) run in two threads (:func:`pull_threads`; the time-step
loop releases the GIL), with the same curve as one after another. A given speed is used as it
is, unextrapolated and unchecked.
"""

import copy
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .effects.axial import make_axial_links
from .effects.bending import make_bending_triples
from .effects.plasticity import Plasticity
from .effects.relaxation import BackgroundDamping
from .effects.self_contact import make_self_contact
from .errors import SimulationError, UserInterruptError, warn
from .integrator import Particles
from .scene import Scene
from .simulate import internal_forces, run_system
from .system import ParticleSystem
from .timestep import StepLimit, choose_time_step


@dataclass
class TensileResult:
    """The stress-strain curve of the creped sheet and what it tells."""

    strain: np.ndarray  # engineering strain of the end-to-end distance
    stress: np.ndarray  # nominal stress F / (w h), Pa
    stretch: float  # strain when the stop stress is reached
    initial_modulus: float  # Pa, slope of the first part of the curve
    inflection_strain: float  # minimum of the tangent modulus, after the grip's start-up
    relaxed_position: np.ndarray  # (M, 2) the sheet after relaxation, turned onto x
    stretched_position: np.ndarray  # (M, 2) at the end of the test
    residual_kinetic_fraction: float  # kinetic energy left after relaxation / its peak
    relaxation_time: float  # s of damped relaxation it took
    relaxation_wall_time: float  # s the cut and relaxation took to compute
    wall_time: float  # s, every pull included
    pulling_speed: float  # m/s, of the (slower) pull this curve comes from
    rate_extrapolated: bool  # extrapolated to zero speed from pulling_speed and twice it
    quasi_static_change: float  # largest change of stretch and modulus on halving (nan: given)
    start_stress: float  # Pa, what the relaxed sheet held at its ends carries at zero strain
    zero_load_strain: float  # strain where the stress first reaches zero (0: starts at >= 0)
    stop_stress: float  # Pa, stop_stress_ratio x yield_stress: where the pull stops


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
    if n < 5:
        raise SimulationError(f"tensile test: the web has {n} particles; the test needs at "
                              "least 5 ([numerics] particles)")
    if n - start < 5:
        raise SimulationError(
            f"tensile test: only {n - start} particles of the web debonded during creping; "
            "run creping longer (numerics.duration) or raise the creping ratio"
        )
    return start, n


def warn_of_a_partial_sheet(start: int, particles: int, scene: Scene) -> None:
    """A creping run that reached its duration before the whole web debonded leaves only the
    debonded part to be tested."""
    if start == 0:
        return
    creping = (scene.web.length + scene.blade.initial_gap) / scene.process.yankee_speed
    warn(
        f"{scene.source}: the tensile test pulls only the {particles - start} of {particles} "
        f"particles that debonded by the end of creping ([numerics] duration = "
        f"{scene.numerics.duration:.4g} s); the whole web takes about {creping:.3g} s "
        "((length + initial_gap) / yankee_speed) and more to leave the Yankee",
        RuntimeWarning)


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
        particles, axial, bending, None, None, contact, None, None,
        slice_plasticity(system.plastic, start, stop), system.spacing[start:stop].copy(),
        system.width, system.wave_speed, 0.0,
    )


def pull_force(sheet: ParticleSystem) -> float:
    """The x-force (N) that holds the pulled (last) particle: minus the internal force on it."""
    return float(-internal_forces(sheet)[-1, 0])


def nominal_stress(sheet: ParticleSystem, scene: Scene) -> float:
    """The nominal stress F / (w h) that holds the pulled end (Pa)."""
    return pull_force(sheet) / (scene.web.width * scene.web.thickness)


def turn_onto_x(pos: np.ndarray) -> np.ndarray:
    """The sheet rotated about its first particle so that its ends lie on the x axis."""
    chord = pos[-1] - pos[0]
    angle = np.arctan2(chord[1], chord[0])
    c, s = np.cos(-angle), np.sin(-angle)
    rel = pos - pos[0]
    return pos[0] + rel @ np.array([[c, s], [-s, c]])


FIT_RISE = 0.03
"""The initial modulus is fitted over the samples until the stress has risen by this x sigma_y
(a tenth of the thesis's stop stress, 0.3 sigma_y), whatever stop_stress_ratio the test has:
the curve of a creped sheet has no straight start, so a window that moved with the stop would
move the modulus (1.7 to 11 MPa for stop ratios 0.1 to 3)."""


def initial_fit(strain: np.ndarray, stress: np.ndarray,
                rise: float) -> tuple[float, float, int]:
    """The straight line fitted to the start of the curve, over the samples until the stress
    has risen by ``rise`` (FIT_RISE x sigma_y) above its starting value (at least four):
    (slope, intercept, samples).

    The held relaxation leaves the sheet with a small residual stress at zero strain, hence the
    free intercept. (A fit over a fixed strain window is dominated by the start-up of the
    pull.)"""
    first = stress - stress[0] <= rise
    first[: min(4, stress.size)] = True
    first &= np.cumsum(~first) == 0  # only the leading run of samples
    slope, intercept = np.polyfit(strain[first], stress[first], 1)
    return float(slope), float(intercept), int(first.sum())


def initial_modulus(strain: np.ndarray, stress: np.ndarray, rise: float) -> float:
    """The initial modulus: the slope of :func:`initial_fit`."""
    return initial_fit(strain, stress, rise)[0]


INFLECTION_WINDOW = 1.0 / 16.0
"""Half-width of the window a tangent modulus is fitted over, as a share of the curve's strain
range (and at least 2.5 sample spacings)."""
INFLECTION_SIGMAS = 5.0
"""A minimum of the tangent modulus is the inflection when the modulus falls to it and rises
after it by more than this many standard errors of the fitted slopes, and by more than
INFLECTION_DEPTH of its value."""
INFLECTION_DEPTH = 0.01
"""The least fall and rise of the modulus around the inflection, as a share of its value (a
noise-free curve has no standard error to go by)."""


def windowed_slopes(strain: np.ndarray, stress: np.ndarray,
                    half: float) -> tuple[np.ndarray, np.ndarray]:
    """Tangent modulus at each sample whose window |e - e_i| <= half lies inside the curve: the
    slope of a straight line fitted over the window (nan elsewhere), and its standard error,
    with the noise taken as the rms residual of quadratic fits over the same windows."""
    slope, leverage = np.full(strain.size, np.nan), np.full(strain.size, np.nan)
    squares, freedom = 0.0, 0
    for i, centre in enumerate(strain):
        inside = np.abs(strain - centre) <= half
        if centre - half < strain[0] or centre + half > strain[-1] or inside.sum() < 5:
            continue
        x, y = strain[inside] - centre, stress[inside]
        squares += float(np.sum((y - np.polyval(np.polyfit(x, y, 2), x)) ** 2))
        freedom += x.size - 3
        slope[i] = np.polyfit(x, y, 1)[0]
        leverage[i] = 1.0 / np.sqrt(np.sum((x - x.mean()) ** 2))
    noise = np.sqrt(squares / freedom) if freedom else 0.0
    return slope, leverage * noise


def inflection_strain(strain: np.ndarray, stress: np.ndarray, start: int = 0) -> float:
    """Strain of the inflection as the thesis describes it: "the stiffness first decreases and
    then increases until the paper breaks" (Ch. 6), "a mild inflection point where the strain is
    around 7%, and the slope keeps increasing until the sample breaks" (Fig. 5.4). That is the
    first minimum of the tangent modulus after sample ``start`` which the modulus falls to and
    then rises from by more than INFLECTION_SIGMAS standard errors each (and more than
    INFLECTION_DEPTH of its value); nan if there is none.
    The modulus is fitted over windows of INFLECTION_WINDOW of the strain range, so that sample
    noise (a laboratory curve's, or the dynamics of a pull) makes no minima of its own."""
    strain = np.asarray(strain[start:], dtype=float)
    stress = np.asarray(stress[start:], dtype=float)
    if strain.size < 9:
        return float("nan")
    half = max(INFLECTION_WINDOW * (strain[-1] - strain[0]),
               2.5 * float(np.median(np.diff(strain))))
    slope, error = windowed_slopes(strain, stress, half)
    fitted = np.nonzero(np.isfinite(slope))[0]
    for j in range(1, fitted.size - 1):
        low = fitted[j]
        if not slope[fitted[j - 1]] > slope[low] <= slope[fitted[j + 1]]:
            continue
        # the highest modulus on either side before it comes down below this minimum again
        before, after = fitted[:j], fitted[j + 1:]
        lower = np.nonzero(slope[before] < slope[low])[0]
        before = before[lower[-1] + 1:] if lower.size else before
        lower = np.nonzero(slope[after] < slope[low])[0]
        after = after[: lower[0]] if lower.size else after
        if before.size == 0 or after.size == 0:
            continue
        rises = [slope[side] - slope[low] - max(INFLECTION_SIGMAS * np.hypot(error[side],
                                                                              error[low]),
                                                  INFLECTION_DEPTH * abs(slope[low]))
                 for side in (before[np.argmax(slope[before])], after[np.argmax(slope[after])])]
        if min(rises) > 0.0:
            return float(strain[low])
    return float("nan")


RELAXED = 1e-4  # relaxation ends when the kinetic energy is below this fraction of its peak
MAX_RELAXATIONS = 20  # at most this many relaxation_time chunks


def relax(sheet: ParticleSystem, scene: Scene, chunk: float, dt, limit) -> tuple[float, float]:
    """Damped relaxation of the free sheet, in chunks of ``chunk`` seconds, until its kinetic
    energy is below RELAXED of its peak (at most MAX_RELAXATIONS chunks). The damping rate is
    twice the first free-free bending frequency of the sheet, (4.73/L)^2 sqrt(E h^2/(12 rho)):
    near-critical for the slow curling mode. Returns (residual fraction, time taken)."""
    if chunk <= 0.0:  # not relaxed: nothing to say how far from rest it is
        return float("nan"), 0.0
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


STILL_MOVING = 1e-2
"""A sheet whose kinetic energy after its relaxation is above this fraction of its peak is
still moving (a residual between RELAXED and this, as a Chapter 4 sheet can leave after
MAX_RELAXATIONS chunks, is at rest for the test)."""


def warn_unless_at_rest(residual: float, relaxation: float, dt: float, source: str) -> None:
    """A sheet still moving after its relaxation is pulled with that motion in its curve."""
    if not residual > STILL_MOVING:  # NaN: not relaxed at all (relaxation_time = 0)
        return
    chunk = relaxation / MAX_RELAXATIONS
    short = (f"; it is shorter than the step, {dt:.3g} s, so nothing relaxed" if chunk < dt
             else "")
    warn(
        f"{source}: the creped sheet was not at rest after {relaxation:.3g} s of relaxation (its "
        f"kinetic energy was {residual:.2g} of its peak, above {STILL_MOVING:g}); the test pulls "
        f"it moving. Raise [tensile_test] relaxation_time ({chunk:.3g} s, repeated "
        f"{MAX_RELAXATIONS} times){short}", RuntimeWarning)


PULL_THREADS = "CREPE_MODEL_PULL_THREADS"
"""Environment variable: how many threads the automatic test's first three pulls share
(default: the cores this process may use, at most 2: the slowest pull on one, the other two
on the other, is as fast as it gets; a local sweep gives each worker its share of the
cores)."""


def usable_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on macOS or Windows
        return os.cpu_count() or 1


def pull_threads() -> int:
    """Threads for the first three pulls of the automatic test (PULL_THREADS)."""
    given = os.environ.get(PULL_THREADS, "").strip()
    if given.isdigit() and int(given) > 0:
        return int(given)
    return max(1, min(2, usable_cores()))


def share_pull_threads(workers: int) -> None:
    """In a worker process of a local pool of ``workers``: its share of the cores."""
    os.environ[PULL_THREADS] = str(max(1, usable_cores() // workers))


AUTO_START_SPEED = 2.0
"""m/s: the first pulling speed of ``pulling_speed = "auto"``."""
AUTO_SLOWEST_SPEED = 2.0 / 64
"""m/s: the automatic speed is not halved below this (six halvings from the start)."""


@dataclass
class Curve:
    """A stress-strain curve up to its stop stress, and its two figures."""

    strain: np.ndarray
    stress: np.ndarray  # Pa
    stretch: float  # strain at the stop stress, between the samples around it
    initial_modulus: float  # Pa


def stop_strain(strain: np.ndarray, stress: np.ndarray, stop_stress: float) -> float:
    """The strain at which the stress first reaches ``stop_stress``, between the samples around
    it (the thesis's stretch); the first strain if the curve starts above it, nan if never."""
    above = np.nonzero(stress >= stop_stress)[0]
    if above.size == 0:
        return float("nan")
    k = above[0]
    if k == 0:
        return float(strain[0])
    return float(np.interp(stop_stress, stress[k - 1:k + 1], strain[k - 1:k + 1]))


def zero_load_strain(strain: np.ndarray, stress: np.ndarray) -> float:
    """The strain at which a curve that starts in compression first reaches zero stress
    (:func:`stop_strain` at 0); 0 for one that starts at or above zero."""
    return stop_strain(strain, stress, 0.0) if stress[0] < 0.0 else 0.0


def stretch_from_zero_load(stretch: float, zero_load: float) -> float:
    """The stretch counted from the length at zero load instead of the held length:
    (1 + stretch) / (1 + zero_load_strain) - 1."""
    return (1.0 + stretch) / (1.0 + zero_load) - 1.0


COMPRESSED_START = 0.01
"""A curve starting in compression is warned of when its stretch counted from zero load is
this much strain (one percentage point) below its stretch."""


def warn_of_a_compressed_start(start_stress: float, zero_load: float, stretch: float,
                               source: str) -> None:
    """A sheet that the held relaxation leaves in compression starts its curve below zero:
    its stretch counts from the held length, not from zero load as a laboratory's does
    (warned of when that is COMPRESSED_START or more of strain)."""
    taken_up = stretch - stretch_from_zero_load(stretch, zero_load)
    if start_stress >= 0.0 or taken_up < COMPRESSED_START:
        return
    warn(f"{source}: the tensile curve starts in compression ({start_stress / 1e6:.3g} MPa at "
         f"zero strain, the relaxed sheet held at its ends): the stretch {stretch:.2%} counts "
         f"from the held length; the load reaches zero at {zero_load:.2%} strain "
         f"(zero_load_strain), and counted from there the stretch is "
         f"{stretch_from_zero_load(stretch, zero_load):.2%}", RuntimeWarning)


def stop_curve(strain: np.ndarray, stress: np.ndarray, stop_stress: float,
               fit_rise: float) -> Curve | None:
    """The curve up to the first sample at or above ``stop_stress`` (None if none is, or if it
    starts there), its initial modulus fitted over a rise of ``fit_rise``."""
    above = np.nonzero(stress >= stop_stress)[0]
    if above.size == 0 or above[0] == 0:
        return None
    k = above[0]
    strain, stress = strain[:k + 1].copy(), stress[:k + 1].copy()
    return Curve(strain, stress, stop_strain(strain, stress, stop_stress),
                 initial_modulus(strain, stress, fit_rise))


class Pull:
    """A displacement-controlled pull of the relaxed sheet (ends on the x axis, both held) at
    ``speed``, sampled ``points`` times over the longest test (the sheet pulled straight and
    strained to sigma_y/E2). The sample strains do not depend on the speed, so pulls at two
    speeds can be combined sample by sample. The sheet is changed in place."""

    def __init__(self, sheet: ParticleSystem, scene: Scene, speed: float, stop_stress: float,
                 dt, limit):
        self.sheet, self.scene, self.speed, self.dt, self.limit = sheet, scene, speed, dt, limit
        self.stop_stress = stop_stress
        self.fit_rise = FIT_RISE * scene.web.plasticity.yield_stress
        spec = scene.tensile_test
        self.origin = float(sheet.particles.pos[0, 0])
        self.length0 = float(sheet.particles.pos[-1, 0]) - self.origin
        rest = float(sheet.axial.rest_length.sum())
        longest = (rest - self.length0) + rest * 0.5
        self.interval = longest / speed / spec.points
        self.ramp = max(spec.points // 10, 1)  # the grip accelerates smoothly: no jerk
        self.most = 4 * spec.points
        self.strains, self.stresses, self.wall_time = [0.0], [self.load()], 0.0
        self.stopped = threading.Event()  # set from another thread: stop at the next sample

    def load(self) -> float:
        """The nominal stress F / (w h) that holds the pulled end."""
        return nominal_stress(self.sheet, self.scene)

    def carry_on(self, samples: int) -> None:
        """Pull on until there are ``samples`` samples."""
        particles = self.sheet.particles
        while len(self.strains) < samples:
            if self.stopped.is_set():
                raise UserInterruptError(f"the pull at {self.speed:.3g} m/s was stopped")
            if len(self.strains) > self.most:
                raise SimulationError(
                    f"tensile test: the stop stress {self.stop_stress:.4g} Pa was not reached "
                    f"after a strain of {self.strains[-1]:.3g}"
                )
            particles.vel[-1, 0] = self.speed * min(1.0, len(self.strains) / self.ramp)
            self.wall_time += run_system(self.sheet, self.scene, self.interval, self.dt,
                                         self.limit, self.interval, self.interval).wall_time
            self.strains.append((particles.pos[-1, 0] - self.origin - self.length0)
                                / self.length0)
            self.stresses.append(self.load())

    def curve(self) -> Curve:
        """This pull's own curve, pulled on until it reaches the stop stress."""
        while self.stresses[-1] < self.stop_stress or len(self.strains) < 2:
            self.carry_on(len(self.strains) + 1)
        return stop_curve(np.array(self.strains), np.array(self.stresses), self.stop_stress,
                          self.fit_rise)


def zero_speed_curve(fast: Pull, slow: Pull) -> Curve:
    """The curve extrapolated to zero pulling speed from pulls at V and V/2, sample by sample:
    a stress s(V) = s0 + c V gives s0 = 2 s(V/2) - s(V) (Richardson extrapolation in the
    speed). Both pulls are carried on until the extrapolated stress reaches the stop."""
    samples = max(2, min(len(fast.strains), len(slow.strains)))
    while True:
        fast.carry_on(samples)
        slow.carry_on(samples)
        strain = np.array(slow.strains[:samples])
        fast_stress = np.interp(strain, fast.strains, fast.stresses)
        stress = 2.0 * np.array(slow.stresses[:samples]) - fast_stress
        curve = stop_curve(strain, stress, slow.stop_stress, slow.fit_rise)
        if curve is not None:
            return curve
        samples += 1


def quasi_static_change(previous: Curve, current: Curve) -> float:
    """Largest relative change of the stretch and the initial modulus."""
    return max(abs(current.stretch - previous.stretch) / abs(current.stretch),
               abs(current.initial_modulus - previous.initial_modulus)
               / abs(current.initial_modulus))


def quasi_static_pull(sheet: ParticleSystem, scene: Scene, stop_stress: float, dt, limit,
                      report: Callable[[str], None] | None = None
                      ) -> tuple[Curve, Pull, float, float]:
    """Pull copies of the relaxed sheet at AUTO_START_SPEED and at half that, extrapolate to
    zero speed, and halve on until the extrapolation from a pair changes the stretch and the
    modulus by less than the tolerance against the pair before: (that extrapolated curve, the
    slower pull of its pair, the change, the wall time of the pulls). ``report`` gets a line
    for the first pair and one per halving (each costs twice the one before)."""
    started = time.perf_counter()
    tolerance = scene.tensile_test.quasi_static_tolerance
    def pulled_at(speed: float) -> Pull:
        return Pull(copy.deepcopy(sheet), scene, speed, stop_stress, dt, limit)

    # the three pulls every automatic test needs, each to its own stop, in parallel threads
    # (slowest first); the samples of a pull do not depend on when it runs
    pulls = [pulled_at(AUTO_START_SPEED * 0.5**k) for k in range(3)]
    threads = pull_threads()
    if report is not None:
        report(f"tensile test: pulling the relaxed sheet at "
               f"{', '.join(f'{p.speed:.3g}' for p in pulls)} m/s ({threads} "
               f"thread{'s' if threads > 1 else ''})")
    with ThreadPoolExecutor(threads) as pool:
        try:
            for _ in pool.map(Pull.curve, pulls[::-1]):
                pass
        except KeyboardInterrupt:  # only this thread hears Ctrl-C: stop the pulling ones
            for pull in pulls:
                pull.stopped.set()
            raise
    previous = zero_speed_curve(pulls[0], pulls[1])
    if report is not None:
        report(f"tensile test: extrapolated to zero speed from {pulls[0].speed:.3g} and "
               f"{pulls[1].speed:.3g} m/s: stretch {previous.stretch:.2%}, initial modulus "
               f"{previous.initial_modulus / 1e6:.4g} MPa ({pulls[0].wall_time:.1f} and "
               f"{pulls[1].wall_time:.1f} s); halving the speed until it settles")
    while True:
        current = zero_speed_curve(pulls[-2], pulls[-1])
        change = quasi_static_change(previous, current)
        fast, slow = (f"{p.speed:.3g}" for p in pulls[-2:])
        before = f"{pulls[-3].speed:.3g} and {fast}"
        if report is not None:
            report(f"tensile test: extrapolated to zero speed from {fast} and {slow} m/s: "
                   f"stretch {current.stretch:.2%}, initial modulus "
                   f"{current.initial_modulus / 1e6:.4g} MPa, a change of {change:.2%} against "
                   f"{before} m/s (tolerance {tolerance:.2%}); {pulls[-1].wall_time:.1f} s for "
                   f"the {slow} m/s pull")
        if change < tolerance:
            return current, pulls[-1], change, time.perf_counter() - started
        if 0.5 * pulls[-1].speed < AUTO_SLOWEST_SPEED * (1.0 - 1e-9):
            raise SimulationError(
                f"tensile test: not quasi-static down to {slow} m/s: extrapolated to zero speed "
                f"from {fast} and {slow} m/s, the stretch or the initial modulus still changed "
                f"by {change:.1%} against {before} m/s ([tensile_test] "
                f"quasi_static_tolerance = {tolerance:.3g}, i.e. {tolerance:.2%}); set a "
                "pulling_speed, or a larger "
                "tolerance"
            )
        previous = current
        pulls.append(pulled_at(0.5 * pulls[-1].speed))


@dataclass
class RelaxedSheet:
    """The creped sheet cut out, relaxed, turned onto the x axis and gripped at both ends."""

    sheet: ParticleSystem
    dt: float  # s, the sheet's own automatic step
    limit: StepLimit  # what sets it
    stop_stress: float  # Pa, stop_stress_ratio x sigma_y
    residual_kinetic_fraction: float
    relaxation_time: float  # s
    wall_time: float  # s to compute it


def relaxed_sheet(system: ParticleSystem, scene: Scene) -> RelaxedSheet:
    """Cut the creped sheet out of a creping run and relax it, ready to be pulled."""
    started = time.perf_counter()
    start, stop = creped_range(system)
    warn_of_a_partial_sheet(start, stop, scene)
    sheet = cut_sheet(system, start, stop, scene.blade.friction)
    # a quasi-static test of its own: the automatic step, not the creping one
    dt, limit = choose_time_step(sheet, None)
    residual, relaxation = relax(sheet, scene, scene.tensile_test.relaxation_time, dt, limit)
    warn_unless_at_rest(residual, relaxation, dt, scene.source)
    sheet.particles.pos[:] = turn_onto_x(sheet.particles.pos)
    sheet.particles.vel[:] = 0.0
    sheet.particles.free[[0, -1]] = 0
    stop_stress = scene.tensile_test.stop_stress_ratio * scene.web.plasticity.yield_stress
    return RelaxedSheet(sheet, dt, limit, stop_stress, residual, relaxation,
                        time.perf_counter() - started)


def tensile_test(system: ParticleSystem, scene: Scene,
                 report: Callable[[str], None] | None = None) -> TensileResult:
    """Cut out the creped sheet, relax it, and pull it to stop_stress_ratio x sigma_y (at a
    speed shown to be quasi-static, unless the scene gives one; ``report`` follows the
    halvings)."""
    spec = scene.tensile_test
    ready = relaxed_sheet(system, scene)
    relaxed = ready.sheet.particles.pos.copy()
    held = nominal_stress(ready.sheet, scene)
    if held >= ready.stop_stress:
        raise SimulationError(
            f"tensile test: the relaxed sheet, held at its ends, already carries {held / 1e6:.4g} "
            f"MPa, at or above the stop stress {ready.stop_stress / 1e6:.4g} MPa "
            "(stop_stress_ratio x yield_stress): there is no curve to pull; raise "
            "[tensile_test] stop_stress_ratio")
    if spec.pulling_speed is None:
        curve, last, change, wall = quasi_static_pull(ready.sheet, scene, ready.stop_stress,
                                                      ready.dt, ready.limit, report)
    else:
        last = Pull(ready.sheet, scene, spec.pulling_speed, ready.stop_stress, ready.dt,
                    ready.limit)
        if report is not None:
            steps = last.interval * last.most / ready.dt
            report(f"tensile test: pulling the relaxed sheet at {last.speed:.3g} m/s: at most "
                   f"{steps:.3g} steps of {ready.dt:.3g} s "
                   f"({steps * ready.sheet.particles.mass.size:.3g} particle-steps)")
        curve = last.curve()
        change, wall = float("nan"), last.wall_time
    zero_load = zero_load_strain(curve.strain, curve.stress)
    warn_of_a_compressed_start(float(curve.stress[0]), zero_load, curve.stretch, scene.source)
    return TensileResult(
        strain=curve.strain, stress=curve.stress, stretch=curve.stretch,
        initial_modulus=curve.initial_modulus,
        inflection_strain=inflection_strain(curve.strain, curve.stress, last.ramp),
        relaxed_position=relaxed, stretched_position=last.sheet.particles.pos.copy(),
        residual_kinetic_fraction=ready.residual_kinetic_fraction,
        relaxation_time=ready.relaxation_time, relaxation_wall_time=ready.wall_time,
        wall_time=wall, pulling_speed=last.speed,
        rate_extrapolated=spec.pulling_speed is None, quasi_static_change=change,
        start_stress=float(curve.stress[0]), zero_load_strain=zero_load,
        stop_stress=ready.stop_stress,
    )
