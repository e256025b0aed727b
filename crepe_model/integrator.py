"""The compiled time loop: semi-implicit (symplectic) Euler, eqs. 2.15-2.18.

``advance`` runs a chunk of steps entirely in compiled code. Every effect is a separate
argument; an effect the scene does not enable is passed as ``None`` and numba compiles a
specialisation of the loop without it (the ``is not None`` branches are pruned at compile
time), so a scene pays only for the effects it uses.

Order within a step: the explicit forces of the sum 2.15 at (r^t, v^t) from axial links
(2.1, 2.2) and bending (2.3-2.5), or in their place their elasto-plastic versions
(Sec. 3.2.1), the cohesive zone, inter-layer bonds (3.7), background damping (quasi-static
runs only) and self-contact (2.12-2.14); the reel condition; then one pass over the particles:
v^{t+dt} = v^t + dt f/m (2.16, 2.17), the implicit blade contact (2.11) corrects
v^{t+dt}, r^{t+dt} = r^t + dt v^{t+dt} (2.18).
"""

from collections import namedtuple

import numpy as np

from .effects import ledger
from .effects.axial import apply_axial, axial_energy
from .effects.bending import apply_bending, bending_energy
from .effects.blade import blade_contact, blade_energy
from .effects.cohesive import apply_cohesive, cohesive_energy
from .effects.compiled import kernel, loop_kernel
from .effects.interlayer import apply_interlayer, interlayer_energy
from .effects.plasticity import apply_plastic_axial, apply_plastic_bending, plastic_stored_energy
from .effects.reel import apply_reel
from .effects.relaxation import apply_background_damping
from .effects.self_contact import OVERFLOW, apply_self_contact, self_contact_energy

Particles = namedtuple("Particles", "pos vel force mass free")
Particles.__doc__ = """Positions and velocities (N, 2), force buffer (N, 2), masses (N,), and
free (N, 2) uint8: 0 for a velocity component that is prescribed (clamps, grips, the reel);
the blade acts only on particles free in both directions."""

Clock = namedtuple("Clock", "dt time step fault speed_limit width")
Clock.__doc__ = """dt (s); time (1,), step (1,) counters; fault (2,) [particle, step];
speed limit (m/s) that flags a blow-up; web width w (m) for per-width outputs."""

Recorder = namedtuple(
    "Recorder",
    "record_every snapshot_every time creping_force creping_force_peak delamination_length "
    "energies count snapshot_time snapshot_pos snapshot_bonded snapshot_count interval",
)
Recorder.__doc__ = """Time series every record_every steps (force mean and peak over the interval,
delamination length, energies) and snapshots every snapshot_every steps; interval (3,)
accumulates [force sum, force peak, steps] between records."""

STORED_COLUMNS = (
    "kinetic",
    "axial_strain",
    "bending_strain",
    "cohesive_stored",
    "fracture",
    "wall_stored",
    "self_contact_stored",
    "dissipated_plastic",
    "interlayer_stored",
)
"""Energy columns evaluated from the state at each record (the ledger's are integrated)."""
ENERGY_COLUMNS = STORED_COLUMNS + ledger.NAMES
ENERGY_ROLES = {
    **dict.fromkeys(("kinetic", "axial_strain", "bending_strain", "cohesive_stored",
                     "self_contact_stored", "interlayer_stored"), "stored"),
    **dict.fromkeys(("fracture", "dissipated_plastic", "dissipated_axial",
                     "dissipated_bending", "dissipated_friction", "dissipated_background",
                     "dissipated_interlayer"), "dissipated"),
    **dict.fromkeys(("work_substrate", "work_prescribed", "work_wall_normal"), "work"),
    "work_plastic": "internal",  # the plastic stresses' work, split into stored and dissipated
    # the penalty energy k d^2/2 of the implicit blade contact: its exact work on the web is
    # booked in work_wall_normal, so counting this as stored too would count it twice
    "wall_stored": "internal",
}
"""Role of each column in the energy balance: stored + dissipated - work is conserved."""

RUNNING = 0
BLOWN_UP = 2
NEIGHBOUR_OVERFLOW = 3
LINK_COLLAPSED = 4


RECORDED_SERIES = 4 + len(ENERGY_COLUMNS)
"""Time series of a record row: time, creping force and its peak, delamination, energies."""


def steps_per(interval: float, dt: float) -> int:
    """Steps of ``dt`` in ``interval``, at least one."""
    return max(int(round(interval / dt)), 1)


def recorder_sizes(n_steps: int, record_every: int, snapshot_every: int) -> tuple[int, int]:
    """Rows and snapshots a run of n_steps records (the first state included)."""
    return n_steps // record_every + 2, n_steps // snapshot_every + 2


def make_recorder(
    n_particles: int, n_steps: int, record_every: int, snapshot_every: int
) -> Recorder:
    """Preallocated recorder for a run of n_steps."""
    n_records, n_snapshots = recorder_sizes(n_steps, record_every, snapshot_every)
    return Recorder(
        int(record_every), int(snapshot_every),
        np.zeros(n_records), np.zeros(n_records), np.zeros(n_records), np.zeros(n_records),
        np.zeros((n_records, len(ENERGY_COLUMNS))), np.zeros(1, dtype=np.int64),
        np.zeros(n_snapshots), np.zeros((n_snapshots, n_particles, 2)),
        np.ones((n_snapshots, n_particles), dtype=np.uint8), np.zeros(1, dtype=np.int64),
        np.zeros(3),
    )


@kernel
def kinetic_energy(particles):
    """Sum m v^2 / 2 (J)."""
    energy = 0.0
    for i in range(particles.mass.size):
        energy += 0.5 * particles.mass[i] * (particles.vel[i, 0] ** 2 + particles.vel[i, 1] ** 2)
    return energy


@kernel
def measure_energies(
    energies, time, particles, axial, bending, cohesive, blade, contact, plastic, bonds, acc,
):
    """Fill ``energies`` (one row of :data:`ENERGY_COLUMNS`, J) from the state at ``time``
    and the ledger's integrated columns ``acc``."""
    energies[:] = 0.0
    pos = particles.pos
    energies[0] = kinetic_energy(particles)
    if plastic is None:
        energies[1] = axial_energy(axial, pos)
        if bending is not None:
            energies[2] = bending_energy(bending, pos)
    else:
        energies[1], energies[2] = plastic_stored_energy(plastic)
        energies[7] = acc[ledger.WORK_PLASTIC] - energies[1] - energies[2]
    if cohesive is not None:
        energies[3], energies[4] = cohesive_energy(cohesive, pos, time)
    if blade is not None:
        energies[5] = blade_energy(blade, pos, particles.free)
    if contact is not None:
        energies[6] = self_contact_energy(contact, pos)
    if bonds is not None:
        energies[8] = interlayer_energy(bonds, pos)
    for k in range(ledger.SIZE):
        energies[len(STORED_COLUMNS) + k] = acc[k]


@kernel
def record(
    recorder, clock, particles, axial, bending, cohesive, blade, contact, plastic, bonds, acc,
):
    """Append one row of time series: interval-mean and peak force, delamination, energies."""
    row = recorder.count[0]
    if row >= recorder.time.size:
        return
    recorder.time[row] = clock.time[0]
    steps = max(recorder.interval[2], 1.0)
    recorder.creping_force[row] = recorder.interval[0] / steps / clock.width
    recorder.creping_force_peak[row] = recorder.interval[1] / clock.width
    recorder.interval[:] = 0.0
    measure_energies(recorder.energies[row], clock.time[0], particles, axial, bending,
                     cohesive, blade, contact, plastic, bonds, acc)
    if cohesive is not None:
        debonded = 0.0
        for k in range(cohesive.particle.size):
            if cohesive.broken[k]:
                debonded += cohesive.area[k]
        recorder.delamination_length[row] = debonded / clock.width
    recorder.count[0] = row + 1


@kernel
def snapshot(recorder, clock, particles, cohesive):
    """Store the web's shape and bonding state."""
    row = recorder.snapshot_count[0]
    if row >= recorder.snapshot_time.size:
        return
    recorder.snapshot_time[row] = clock.time[0]
    recorder.snapshot_pos[row, :, :] = particles.pos
    if cohesive is not None:
        for k in range(cohesive.particle.size):
            if cohesive.broken[k]:
                recorder.snapshot_bonded[row, cohesive.particle[k]] = 0
    recorder.snapshot_count[0] = row + 1


@kernel
def integrate_particles(particles, blade, recorder, acc, dt, speed_limit):
    """Eqs. 2.16-2.18 per particle: v += dt f/m, the blade contact (2.11) on v, r += dt v; the force
    buffer is cleared for the next step. Prescribed velocity components are kept and book
    the work of their constraint force -f. Returns the index of a blown-up particle or -1."""
    pos = particles.pos
    vel = particles.vel
    force = particles.force
    limit2 = speed_limit * speed_limit
    prescribed_power = 0.0
    blade_work = 0.0
    friction_loss = 0.0
    push = 0.0
    blade_depth = 0.0
    for i in range(pos.shape[0]):
        if particles.free[i, 0] and particles.free[i, 1]:
            vel[i, 0] += dt * force[i, 0] / particles.mass[i]
            vel[i, 1] += dt * force[i, 1] / particles.mass[i]
            if not (vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] < limit2):
                return i
            if blade is not None:
                fx, work, lost, depth = blade_contact(blade, i, pos, vel, particles.mass, dt)
                push -= fx
                blade_work += work
                friction_loss += lost
                blade_depth = max(blade_depth, depth)
        else:
            for d in range(2):
                if particles.free[i, d]:
                    vel[i, d] += dt * force[i, d] / particles.mass[i]
                else:
                    prescribed_power -= force[i, d] * vel[i, d]
        pos[i, 0] += dt * vel[i, 0]
        pos[i, 1] += dt * vel[i, 1]
        force[i, 0] = 0.0
        force[i, 1] = 0.0
    acc[ledger.WORK_PRESCRIBED] += prescribed_power * dt
    acc[ledger.WORK_WALL_NORMAL] += blade_work
    acc[ledger.DISSIPATED_FRICTION] += friction_loss
    if blade is not None and blade_depth > blade.max_penetration[0]:
        blade.max_penetration[0] = blade_depth
    recorder.interval[0] += push
    if push > recorder.interval[1]:
        recorder.interval[1] = push
    return -1


@loop_kernel
def advance(
    n_steps, clock, particles, axial, bending, cohesive, blade, contact, reel, background,
    plastic, bonds, recorder, acc,
):
    """Run up to n_steps steps; returns RUNNING, BLOWN_UP, NEIGHBOUR_OVERFLOW or
    LINK_COLLAPSED (clock.fault then holds the particle or link and the step)."""
    dt = clock.dt
    pos = particles.pos
    vel = particles.vel
    force = particles.force
    for _ in range(n_steps):
        time = clock.time[0]
        if plastic is None:
            collapsed = apply_axial(axial, pos, vel, force, acc, dt)
            if bending is not None:
                apply_bending(bending, pos, vel, force, acc, dt)
        else:
            collapsed = apply_plastic_axial(axial, plastic, pos, vel, force, acc, dt)
            if bending is not None:
                apply_plastic_bending(bending, plastic, pos, vel, force, acc, dt)
        if collapsed >= 0:
            clock.fault[0] = collapsed
            clock.fault[1] = clock.step[0]
            return LINK_COLLAPSED
        if cohesive is not None:
            apply_cohesive(cohesive, pos, force, acc, time, dt)
        if bonds is not None:
            apply_interlayer(bonds, pos, force, acc)
        if background is not None:
            apply_background_damping(
                background, vel, particles.mass, particles.free, force, acc, dt
            )
        if contact is not None:
            apply_self_contact(contact, pos, vel, particles.mass, force, acc, dt)
            if contact.counts[OVERFLOW]:
                force[:, :] = 0.0  # the step is redone with larger lists
                return NEIGHBOUR_OVERFLOW
        if reel is not None and cohesive is not None:
            apply_reel(reel, cohesive, vel, particles.free)
        blown = integrate_particles(particles, blade, recorder, acc, dt, clock.speed_limit)
        if blown >= 0:
            clock.fault[0] = blown
            clock.fault[1] = clock.step[0]
            return BLOWN_UP
        recorder.interval[2] += 1.0
        clock.step[0] += 1
        clock.time[0] = clock.step[0] * dt
        if clock.step[0] % recorder.record_every == 0:
            record(recorder, clock, particles, axial, bending, cohesive, blade, contact, plastic,
                   bonds, acc)
        if clock.step[0] % recorder.snapshot_every == 0:
            snapshot(recorder, clock, particles, cohesive)
    return RUNNING
