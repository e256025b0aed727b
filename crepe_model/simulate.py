"""Run a scene: build the system, pick the step, drive the compiled loop, collect results."""

import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import integrator
from .effects import ledger
from .effects.axial import COLLAPSE, apply_axial
from .effects.bending import apply_bending
from .effects.interlayer import broken_fraction
from .effects.plasticity import apply_plastic_axial, apply_plastic_bending, state_arrays
from .effects.self_contact import apply_self_contact, grown
from .energy import BALANCE_SCALE, energy_balance, energy_balance_error, energy_balance_scale
from .errors import InstabilityError, SimulationError, UserInterruptError, warn
from .integrator import (
    ENERGY_COLUMNS,
    Clock,
    advance,
    make_recorder,
    recorder_sizes,
    steps_per,
)
from .memory import check_records_fit, check_system_fits
from .scene import NumericsSpec, Scene
from .system import ParticleSystem, build_creping_system
from .timestep import StepLimit, choose_time_step, stability_limit

CHUNKS = 200  # progress updates per run; each chunk runs thousands of steps in compiled code
FIRST_CHUNK_PARTICLE_STEPS = 20_000_000
"""Most particle-steps of a run's first chunk, before its cost is measured (1-2 s at the
engine's speed): a very long run's 1/CHUNKS would not answer Ctrl-C for minutes. Runs of
fewer than CHUNKS x this many particle-steps (about five minutes) are not affected."""
CHUNK_SECONDS = 0.5
"""Longest wall time of a chunk (s): a long run's chunks are cut down to this, so Ctrl-C and
the progress bar are heard from within about half a second. The records do not depend on it."""


@dataclass
class RunResult:
    """Everything a run produced (SI units)."""

    scene: Scene
    effects: list[str]
    time_step: float
    stability_limit: float
    steps: int
    particles: int
    wall_time: float
    compile_time: float
    time: np.ndarray  # record times (s)
    creping_force: np.ndarray  # blade force per width along the Yankee, interval mean (N/m)
    creping_force_peak: np.ndarray  # its peak within each interval (N/m)
    delamination_length: np.ndarray  # debonded web length (m)
    energies: dict[str, np.ndarray]  # J per column of ENERGY_COLUMNS
    snapshot_time: np.ndarray  # (S,)
    snapshot_position: np.ndarray  # (S, N, 2) m
    snapshot_bonded: np.ndarray  # (S, N) bool
    final_position: np.ndarray  # (N, 2)
    final_velocity: np.ndarray  # (N, 2)
    final_bonded: np.ndarray  # (N,) bool, particle still bonded to the Yankee
    blade_tip: np.ndarray  # (2,)
    blade_direction: np.ndarray  # (2,)
    blade_normal: np.ndarray  # (2,)
    edge_length: float
    max_blade_penetration: float
    max_yankee_penetration: float
    min_self_contact_gap: float  # smallest d/d_c seen (1 if no contact)
    neighbour_rebuilds: int
    time_step_restarts: int = 0  # automatic-step runs restarted at half the step
    interlayer_broken_fraction: float | None = None  # [layers]: share of failed bonds (3.7)
    interlayer_broken_by_interface: list[float] | None = None  # the same, bottom interface first
    final_plastic: dict[str, np.ndarray] | None = None  # [web.plasticity]: state at the end
    tensile: object | None = None  # crepe_model.tensile.TensileResult when [tensile_test]

    @property
    def particle_steps_per_second(self) -> float:
        """Throughput of the compiled loop."""
        return self.steps * self.particles / max(self.wall_time, 1e-12)


def internal_forces(system: ParticleSystem) -> np.ndarray:
    """The web's internal forces (N) on every particle in its present state: axial, bending
    (elastic or plastic) and self-contact (eqs. 2.12-2.14; its friction is capped at what stops
    the sliding within a step, taken here as 1 s, so it is negligible for a sheet at rest).
    A plastic web's stresses (eqs. 3.1-3.6) are brought up to the present positions, one step
    ahead of them after a chunk of steps; a second call gives the same forces, and the
    plastic work of that update is not booked."""
    force = np.zeros_like(system.particles.pos)
    scratch = np.zeros(ledger.SIZE)
    pos, vel = system.particles.pos, system.particles.vel
    if system.plastic is None:
        apply_axial(system.axial, pos, vel, force, scratch, 0.0)
        if system.bending is not None:
            apply_bending(system.bending, pos, vel, force, scratch, 0.0)
    else:
        apply_plastic_axial(system.axial, system.plastic, pos, vel, force, scratch, 0.0)
        if system.bending is not None:
            apply_plastic_bending(system.bending, system.plastic, pos, vel, force, scratch, 0.0)
    if system.self_contact is not None:
        apply_self_contact(system.self_contact, pos, vel, system.particles.mass, force,
                           scratch, 1.0)
    return force


def bonded_particles(system: ParticleSystem) -> np.ndarray:
    """Which particles are still bonded to the Yankee; in a multi-layer web, a particle of an
    upper layer counts as bonded where the bottom layer below it is."""
    bonded = np.zeros(system.particles.mass.size, dtype=bool)
    if system.cohesive is not None:
        bonded[system.cohesive.particle] = system.cohesive.broken == 0
    if system.layers > 1:
        bonded = np.tile(bonded[: bonded.size // system.layers], system.layers)
    return bonded


def over_the_blade_end(system: ParticleSystem) -> str:
    """If particles have gone round the far end of the blade face, behind it (the blade holds
    the web only along its edge_length): what to change; else empty."""
    blade = system.blade
    if blade is None:
        return ""
    offset = system.particles.pos - blade.tip
    behind = (offset @ blade.direction > blade.edge_length) & (offset @ blade.normal < 0.0)
    count = int(np.count_nonzero(behind))
    if count == 0:
        return ""
    return (f". {count} particle{'s have' if count > 1 else ' has'} gone round the far end of "
            f"the blade face, behind it ([blade] edge_length = {blade.edge_length:.4g} m, "
            "beyond which the blade holds nothing): the folds outgrew the face; give a longer "
            "edge_length (3.5 mm by default)")


def in_layer(system: ParticleSystem, particle: int) -> str:
    """Which layer a particle is in, for a multi-layer web (layer 1 at the bottom); else
    empty."""
    if system.layers < 2:
        return ""
    per_layer = system.particles.mass.size // system.layers
    layer, index = divmod(particle, per_layer)
    return f" (layer {layer + 1} of {system.layers}, its particle {index})"


def blow_up_message(system: ParticleSystem, clock: Clock, dt: float, limit: StepLimit) -> str:
    """Where and why the run went non-finite."""
    particle, step = int(clock.fault[0]), int(clock.fault[1])
    pos = system.particles.pos[particle]
    vel = system.particles.vel[particle]
    return (
        f"numerical blow-up at step {step} (t = {step * dt:.6g} s): particle {particle}"
        f"{in_layer(system, particle)} at "
        f"({pos[0]:.4g}, {pos[1]:.4g}) m reached velocity ({vel[0]:.4g}, {vel[1]:.4g}) m/s, "
        f"beyond {clock.speed_limit:.3g} m/s. time_step = {dt:.4g} s against a stability "
        f"limit of {limit.limit:.4g} s (set {limit.where}); reduce time_step, or check the "
        f"contact stiffnesses and critical distances{over_the_blade_end(system)}"
    )


def collapse_message(system: ParticleSystem, clock: Clock, dt: float) -> str:
    """Which link collapsed, when, and the likely cause."""
    link, step = int(clock.fault[0]), int(clock.fault[1])
    i, j = int(system.axial.first[link]), int(system.axial.second[link])
    length = float(np.hypot(*(system.particles.pos[j] - system.particles.pos[i])))
    rest = float(system.axial.rest_length[link])
    cause = ("the plastic law (plastic_modulus, yield_stress) is too soft for the creping "
             "stress" if system.plastic is not None else "the web is too soft for the load")
    return (
        f"web collapsed at step {step} (t = {step * dt:.6g} s): link {link} between particles "
        f"{i} and {j}{in_layer(system, i)} is {length / rest:.3%} of its rest length "
        f"{rest:.4g} m (it may not be "
        f"shorter than {COLLAPSE:.0%}); {cause}, or the time step is too large"
    )


ENERGY_GUARD = 0.05
"""Largest energy-balance residual, as a fraction of the work done plus the initial stored
energy (:data:`crepe_model.energy.BALANCE_SCALE`), before a run is stopped:
an explicit step that has become unstable somewhere can create energy without any particle
reaching the blow-up speed. Checked at the end of every chunk of compiled steps (at most
CHUNK_SECONDS of wall time and 1/CHUNKS of the run), whatever the record interval."""


def check_energy(state: "RunState", now: np.ndarray) -> None:
    """Stop the run when its energy balance has broken down, saying when (the first record
    past the guard: the state at the check is recorded when it is the first), where (the
    shortest link and its particles) and why. ``now`` is a row of ENERGY_COLUMNS to measure
    the present state into."""
    system, recorder, clock, dt = state.system, state.recorder, state.clock, state.clock.dt
    integrator.measure_energies(now, clock.time[0], *system.recorded_args(), state.acc)
    rows = int(recorder.count[0])
    energies = {name: np.append(recorder.energies[:rows, k], now[k])
                for k, name in enumerate(ENERGY_COLUMNS)}
    if energy_balance_error(energies) <= ENERGY_GUARD:
        return
    if recorder.time[rows - 1] < clock.time[0]:  # kept with the records, for the user
        integrator.record(recorder, clock, *system.recorded_args(), state.acc)
        rows = int(recorder.count[0])
    energies = {name: recorder.energies[:rows, k] for k, name in enumerate(ENERGY_COLUMNS)}
    error = energy_balance_error(energies)
    residual = np.abs(energy_balance(energies)) / energy_balance_scale(energies)
    broken = float(recorder.time[int(np.argmax(~(residual <= ENERGY_GUARD)))])  # or NaN
    limit = state.limit
    pos = system.particles.pos
    first, second = system.axial.first, system.axial.second
    ratios = np.hypot(*(pos[second] - pos[first]).T) / system.axial.rest_length
    shortest = int(np.argmin(ratios))
    ratio = float(ratios[shortest])
    i, j = int(first[shortest]), int(second[shortest])
    lowered = ""
    compressed = stability_limit(system, ratio).limit if ratio < 1.0 else limit.limit
    if compressed < 0.99 * limit.limit:
        lowered = (f"; links that short would bring the limit down to {compressed:.4g} s (the "
                   "bending stiffness grows as (a0/l)^3 and its dashpots as a0/l)")
    raise InstabilityError(
        f"energy balance broken at step {round(broken / dt)} (t = {broken:.6g} s, the first "
        f"record past {ENERGY_GUARD:.0%}; stopped at t = {clock.time[0]:.6g} s): the residual "
        f"reached {error:.0%} of {BALANCE_SCALE}, so the explicit step (time_step = {dt:.4g} s, "
        f"{dt / limit.limit:.0%} of the stability limit {limit.limit:.4g} s of the undeformed "
        f"web) has become unstable somewhere; the shortest link, {shortest} between particles "
        f"{i} and {j}{in_layer(system, i)} (at ({pos[i, 0]:.4g}, {pos[i, 1]:.4g}) m), is at "
        f"{ratio:.0%} of its rest "
        f"length{lowered}. Reduce time_step (time_step = \"auto\" restarts at half the step "
        f"when this happens, up to {AUTO_RESTARTS} times){over_the_blade_end(system)}"
    )


@dataclass
class RunState:
    """A run in progress: the system, its records and clock, and what the loop needs to go
    on. A run stopped with Ctrl-C can be pickled as it is (:mod:`crepe_model.checkpoint`) and
    driven on later to the same records, to the last bit."""

    system: ParticleSystem
    scene: Scene
    recorder: integrator.Recorder
    clock: Clock
    acc: np.ndarray  # the ledger's integrated energy columns
    duration: float  # s
    n_steps: int
    limit: StepLimit
    until_debonded: bool
    chunk: int  # steps per call of the compiled loop
    end_check: int = 1  # steps between the checks for the whole web debonded
    wall_time: float = 0.0  # s spent in the loop so far
    compile_time: float = 0.0
    restarts: int = 0  # automatic-step restarts at half the step before this run

    @property
    def finished(self) -> bool:
        """The duration is reached or, with ``until_debonded``, the whole web has debonded
        (looked at every ``end_check`` steps: a run ends at the same step however its chunks
        were cut, by load on the machine, a stop and resume, or a checkpoint)."""
        step, cohesive = int(self.clock.step[0]), self.system.cohesive
        return step >= self.n_steps or (
            self.until_debonded and step % self.end_check == 0 and cohesive is not None
            and bool(cohesive.broken.all()))

    def steps_to_take(self) -> int:
        """Steps of the next chunk: at most ``chunk``, to the end of the run and, with
        ``until_debonded``, to the next check for the end."""
        step = int(self.clock.step[0])
        todo = min(self.chunk, self.n_steps - step)
        if self.until_debonded:
            todo = min(todo, self.end_check - step % self.end_check)
        return todo


def start_run(
    system: ParticleSystem, scene: Scene, duration: float, dt: float, limit: StepLimit,
    record_interval: float, snapshot_interval: float, until_debonded: bool = False,
    restarts: int = 0,
) -> RunState:
    """Allocate the records (refused if they do not fit), compile the loop for the effects
    present and record the initial state."""
    n_steps = steps_per(duration, dt)
    record_every = steps_per(record_interval, dt)
    snapshot_every = steps_per(snapshot_interval, dt)
    n = system.particles.mass.size
    check_records_fit(n, *recorder_sizes(n_steps, record_every, snapshot_every),
                      integrator.RECORDED_SERIES, duration, record_interval, snapshot_interval)
    recorder = make_recorder(n, n_steps, record_every, snapshot_every)
    clock = Clock(
        dt, np.zeros(1), np.zeros(1, dtype=np.int64), np.zeros(2, dtype=np.int64),
        10.0 * (system.wave_speed + system.substrate_speed), system.width,
    )
    acc = np.zeros(ledger.SIZE)
    started = wallclock.perf_counter()
    advance(0, clock, *system.effect_args(), recorder, acc)
    compile_time = wallclock.perf_counter() - started
    integrator.record(recorder, clock, *system.recorded_args(), acc)
    integrator.snapshot(recorder, clock, system.particles, system.cohesive)
    chunk = first_chunk(n_steps, n)
    return RunState(system, scene, recorder, clock, acc, duration, n_steps, limit,
                    until_debonded, chunk, end_check=chunk, compile_time=compile_time,
                    restarts=restarts)


def warn_of_records_below_the_step(numerics: NumericsSpec, dt: float, source: str) -> None:
    """A record interval shorter than the step records every step: the force records are
    then per-step peaks, not interval means (creping_force_max changes meaning)."""
    if numerics.record_interval < dt * (1.0 - 1e-9):
        warn(f"{source}: [numerics] record_interval = {numerics.record_interval:.4g} s is "
             f"shorter than the time step {dt:.4g} s: every step is recorded, and the force "
             "records are single steps, not interval means")


def first_chunk(n_steps: int, particles: int) -> int:
    """Steps of a run's first chunk: 1/CHUNKS of the run, at most
    FIRST_CHUNK_PARTICLE_STEPS."""
    return max(min(n_steps // CHUNKS, FIRST_CHUNK_PARTICLE_STEPS // max(particles, 1)), 1)


def drive(state: RunState, progress: Callable[[int, int], None] | None = None,
          checkpoint: Callable[[RunState], None] | None = None) -> None:
    """Run the compiled loop until the run is finished (``checkpoint`` gets the state after
    each chunk). A run that fails raises SimulationError with the records up to the failure
    as its ``partial``; one stopped with Ctrl-C (between chunks of compiled steps) raises
    UserInterruptError with the records up to the stop and the ``state`` to go on from."""
    system, clock, recorder, dt = state.system, state.clock, state.recorder, state.clock.dt
    now = np.zeros(len(ENERGY_COLUMNS))  # the energies at the end of a chunk
    started = wallclock.perf_counter()
    try:
        while not state.finished:
            todo = state.steps_to_take()
            begun = wallclock.perf_counter()
            status = advance(todo, clock, *system.effect_args(), recorder, state.acc)
            spent = wallclock.perf_counter() - begun
            if spent > CHUNK_SECONDS:
                state.chunk = max(int(todo * CHUNK_SECONDS / spent), 1)
            if status == integrator.NEIGHBOUR_OVERFLOW:
                system.self_contact = grown(system.self_contact)
                continue
            if status == integrator.BLOWN_UP:
                raise InstabilityError(blow_up_message(system, clock, dt, state.limit))
            if status == integrator.LINK_COLLAPSED:
                raise SimulationError(collapse_message(system, clock, dt))
            check_energy(state, now)
            if progress is not None:
                progress(int(clock.step[0]), state.n_steps)
            if checkpoint is not None:
                checkpoint(state)
        if progress is not None and int(clock.step[0]) < state.n_steps:
            progress(int(clock.step[0]), int(clock.step[0]))  # done early: the web debonded
    except (SimulationError, KeyboardInterrupt) as caught:
        # what was recorded up to the failure or the stop is kept, for the user to look at
        state.wall_time += wallclock.perf_counter() - started
        error = caught
        if not isinstance(caught, SimulationError | UserInterruptError):  # a bare Ctrl-C
            error = UserInterruptError(
                f"interrupted at t = {clock.time[0]:.6g} s of {state.duration:.6g} s "
                f"(step {int(clock.step[0])} of {state.n_steps})")
            error.state = state
        error.partial = collect_result(state)
        raise error from None
    state.wall_time += wallclock.perf_counter() - started


def run_system(
    system: ParticleSystem, scene: Scene, duration: float, dt: float, limit: StepLimit,
    record_interval: float, snapshot_interval: float,
    progress: Callable[[int, int], None] | None = None, until_debonded: bool = False,
) -> RunResult:
    """Advance ``system`` for ``duration`` (or, with ``until_debonded``, until the whole web
    has left the Yankee) and collect the records (:func:`start_run`, :func:`drive`)."""
    state = start_run(system, scene, duration, dt, limit, record_interval, snapshot_interval,
                      until_debonded)
    drive(state, progress)
    return collect_result(state)


def collect_result(state: RunState) -> RunResult:
    """The records of a run (up to its present step) and the system's final state. The
    snapshots, by far the largest records, are views of the recorder's, not copies: a run
    only appends to them, and a copy doubled the memory a long run with many snapshots
    peaks at (memory.record_bytes, which ``crepe check`` and the refusal count, once)."""
    system, recorder, clock = state.system, state.recorder, state.clock
    n = system.particles.mass.size
    rows = int(recorder.count[0])
    shots = int(recorder.snapshot_count[0])
    contact = system.self_contact
    blade = system.blade
    return RunResult(
        scene=state.scene, effects=system.effects, time_step=clock.dt,
        stability_limit=state.limit.limit, steps=int(clock.step[0]), particles=n,
        wall_time=state.wall_time, compile_time=state.compile_time,
        time=recorder.time[:rows].copy(),
        creping_force=recorder.creping_force[:rows].copy(),
        creping_force_peak=recorder.creping_force_peak[:rows].copy(),
        delamination_length=recorder.delamination_length[:rows].copy(),
        energies={name: recorder.energies[:rows, k].copy()
                  for k, name in enumerate(ENERGY_COLUMNS)},
        snapshot_time=recorder.snapshot_time[:shots].copy(),
        snapshot_position=recorder.snapshot_pos[:shots],
        snapshot_bonded=recorder.snapshot_bonded[:shots].view(bool),  # its flags are 0 or 1
        final_position=system.particles.pos.copy(),
        final_velocity=system.particles.vel.copy(),
        final_bonded=bonded_particles(system),
        blade_tip=blade.tip.copy() if blade is not None else np.zeros(2),
        blade_direction=blade.direction.copy() if blade is not None else np.array([0.0, 1.0]),
        blade_normal=blade.normal.copy() if blade is not None else np.array([-1.0, 0.0]),
        edge_length=blade.edge_length if blade is not None else 0.0,
        max_blade_penetration=float(blade.max_penetration[0]) if blade is not None else 0.0,
        max_yankee_penetration=(float(system.cohesive.max_penetration[0])
                                if system.cohesive is not None else 0.0),
        min_self_contact_gap=float(contact.min_gap[0]) if contact is not None else 1.0,
        neighbour_rebuilds=int(contact.counts[2]) if contact is not None else 0,
        interlayer_broken_fraction=(broken_fraction(system.bonds)
                                    if system.bonds is not None else None),
        interlayer_broken_by_interface=(broken_by_interface(system)
                                        if system.bonds is not None else None),
        final_plastic=state_arrays(system.plastic) if system.plastic is not None else None,
        time_step_restarts=state.restarts,
    )


def broken_by_interface(system: ParticleSystem) -> list[float]:
    """Share of failed inter-layer bonds at each interface, from the bottom one (layers 1-2)
    up: which layers separated (Sec. 3.7.3)."""
    per_layer = system.particles.mass.size // system.layers
    interface = system.bonds.lower // per_layer
    return [float(np.mean(system.bonds.broken[interface == k] != 0)) if np.any(interface == k)
            else 0.0 for k in range(system.layers - 1)]


AUTO_RESTARTS = 3
"""How often a ``time_step = "auto"`` run that went unstable is restarted at half the step."""


def restarts_after(error: Exception, step_given: bool) -> bool:
    """Whether a creping run goes on after ``error``: an automatic step that went unstable is
    halved (up to AUTO_RESTARTS times); any other failure, or a given step, ends the run."""
    return not step_given and isinstance(error, InstabilityError)


def creping_stage(scene: Scene, progress: Callable[[int, int], None] | None = None,
                  resume: RunState | None = None,
                  checkpoint: Callable[[RunState], None] | None = None) -> RunState:
    """Run the creping stage of a scene, or drive on a stopped one (``resume``), to its end;
    the state it ends in (``checkpoint``: see :func:`drive`). Creping ends when the whole web
    has debonded (or at the duration): after that the loose tail only flaps, and the final
    profile would be its, not the crepe's.

    The automatic step is SAFETY x the limit of the initial state, but the self-contact
    barrier (2.12) stiffens as e^(d_c/d_s)/d_s^2 when folds are pressed together: a run that
    goes unstable on the automatic step is restarted from the start at half the step (up to
    AUTO_RESTARTS times; ``time_step_restarts`` in the summary). A given step is never
    changed."""
    numerics = scene.numerics
    state = resume
    if state is None:
        check_system_fits(scene)
    restarts = 0 if state is None else state.restarts
    while True:
        if state is None:
            system = build_creping_system(scene)
            dt, limit = choose_time_step(system, numerics.time_step, scene.source,
                                         numerics.duration)
            warn_of_records_below_the_step(numerics, dt, scene.source)
            state = start_run(system, scene, numerics.duration, dt * 0.5**restarts, limit,
                              numerics.record_interval, numerics.snapshot_interval,
                              until_debonded=True,
                              restarts=restarts)
        try:
            drive(state, progress, checkpoint)
            return state
        except InstabilityError as error:
            if (not restarts_after(error, numerics.time_step is not None)
                    or state.restarts == AUTO_RESTARTS):
                raise
            warn(f"{error}; restarting with time_step = {0.5 * state.clock.dt:.4g} s "
                 "(automatic step halved)", RuntimeWarning)
            restarts, state = state.restarts + 1, None


def run_creping(scene: Scene, progress: Callable[[int, int], None] | None = None
                ) -> tuple[ParticleSystem, RunResult]:
    """The creping stage of a scene (:func:`creping_stage`): (the system as creping left it,
    its records)."""
    state = creping_stage(scene, progress)
    return state.system, collect_result(state)


def run_scene(scene: Scene, progress: Callable[[int, int], None] | None = None,
              report: Callable[[str], None] | None = None,
              resume: RunState | None = None,
              checkpoint: Callable[[RunState], None] | None = None) -> RunResult:
    """Run a creping scene as its file describes (:func:`creping_stage`), or go on with one
    stopped with Ctrl-C (``resume``, the ``state`` of its UserInterruptError); with
    [tensile_test] the creped sheet is then tested (``report`` follows the automatic pulling
    speed). A failure or a Ctrl-C in the tensile test keeps the creping run as ``partial``;
    resumed, a run stopped in its tensile test tests the creped sheet again from the start.
    ``checkpoint`` gets the creping state after each chunk, the last one included."""
    state = creping_stage(scene, progress, resume, checkpoint)
    result = collect_result(state)
    if scene.tensile_test is not None:
        from .tensile import tensile_test

        try:
            result.tensile = tensile_test(state.system, scene, report)
        except (SimulationError, KeyboardInterrupt) as caught:
            error = caught
            if isinstance(caught, KeyboardInterrupt):  # a UserInterruptError too
                error = UserInterruptError(
                    f"interrupted during the tensile test: the creping run is complete (t = "
                    f"{result.time[-1]:.6g} s), the tensile test is not")
                error.state = state  # creping finished: a resumed run tests it again
            error.partial = result  # the creped sheet, without its tensile test
            error.creping_complete = True
            raise error from None
    return result
