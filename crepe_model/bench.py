"""The project's benchmark, ``crepe bench``: nanoseconds per particle-step of the Fig. 2.10
scene with and without self-contact and of the elasto-plastic creping stage of the Fig. 3.7
scene, and where a step goes: each force effect's kernel timed alone, in a compiled loop, on a
copy of the state the run left (a developed crepe), the rest of the step (particle update with
the blade, reel, records) being what the whole step costs beyond them."""

import copy
import time as wallclock
from dataclasses import dataclass, field, replace
from importlib import resources

import numpy as np

from .effects import ledger
from .effects.axial import apply_axial
from .effects.bending import apply_bending
from .effects.cohesive import apply_cohesive
from .effects.compiled import kernel
from .effects.interlayer import apply_interlayer
from .effects.plasticity import apply_plastic_axial, apply_plastic_bending
from .effects.self_contact import apply_self_contact
from .scene import Scene, load_scene
from .simulate import run_system
from .system import ParticleSystem, build_creping_system
from .timestep import choose_time_step

FIG_3_7 = {"web.thickness": "30 um", "web.density": "500 kg/m^3", "web.youngs_modulus": "1 GPa",
           "web.length": "4 mm", "web.plasticity.plastic_modulus": "100 MPa",
           "web.plasticity.yield_stress": "30 MPa", "web.plasticity.sublayers": 20,
           "adhesive.mode_I_energy": "25 N/m", "adhesive.mode_II_energy": "25 N/m",
           "process.reel_speed": "16 m/s", "numerics.particles": 201}
"""The bench's elasto-plastic case: the creping stage of the Fig. 3.7 scene
(``examples/scenes/fig3_7_creping_ratio.toml``, 20% creping ratio, 80 deg, n = 20 sublayers;
issue 3's 100 ns target) written over the packaged Fig. 2.10 scene."""

AXIAL, BENDING, COHESIVE, INTERLAYER, SELF_CONTACT = range(5)
EFFECT_LABELS = {AXIAL: "axial links", BENDING: "bending", COHESIVE: "cohesive zone",
                 INTERLAYER: "inter-layer bonds", SELF_CONTACT: "self-contact"}
REST = "rest of the step"
"""Label of what a step costs beyond the force effects timed alone."""


@dataclass
class BenchCase:
    """One case: its best run's cost and where a step goes (ns per particle-step)."""

    label: str
    ns_per_particle_step: float
    steps: int
    particles: int
    wall_time: float  # s, the best of the runs
    compile_time: float  # s, the first run's compile or cache load
    effects: dict[str, float] = field(default_factory=dict)


def bench_scenes(duration: str) -> dict[str, Scene]:
    """The three cases, from the packaged Fig. 2.10 scene."""
    overrides = {"numerics.duration": duration}
    with resources.as_file(resources.files("crepe_model") / "data" / "demo.toml") as path:
        scene = load_scene(path, overrides)
        plastic = load_scene(path, FIG_3_7 | overrides)
    return {"with self-contact": scene,
            "without self-contact": replace(scene, self_contact=None),
            "elasto-plastic, n = 20": plastic}


@kernel
def repeat_effect(which, repeats, particles, axial, bending, cohesive, contact, plastic, bonds,
                  acc, dt, time):
    """Apply one force effect ``repeats`` times to the same state (forces accumulate)."""
    pos = particles.pos
    vel = particles.vel
    force = particles.force
    for _ in range(repeats):
        if which == AXIAL:
            if plastic is None:
                apply_axial(axial, pos, vel, force, acc, dt)
            else:
                apply_plastic_axial(axial, plastic, pos, vel, force, acc, dt)
        elif which == BENDING and bending is not None:
            if plastic is None:
                apply_bending(bending, pos, vel, force, acc, dt)
            else:
                apply_plastic_bending(bending, plastic, pos, vel, force, acc, dt)
        elif which == COHESIVE and cohesive is not None:
            apply_cohesive(cohesive, pos, force, acc, time, dt)
        elif which == INTERLAYER and bonds is not None:
            apply_interlayer(bonds, pos, force, acc)
        elif which == SELF_CONTACT and contact is not None:
            apply_self_contact(contact, pos, vel, particles.mass, force, acc, dt)


TIMED = {"axial": AXIAL, "bending": BENDING, "cohesive_zone": COHESIVE,
         "self_contact": SELF_CONTACT, "interlayer_bonds": INTERLAYER}
"""The force effects of :attr:`ParticleSystem.effects` that are timed alone."""


def effect_costs(system: ParticleSystem, dt: float, time: float, step_cost: float,
                 repeats: int = 5000) -> dict[str, float]:
    """ns per particle-step of each force effect of ``system``, timed alone on a copy of its
    state, and the rest of ``step_cost`` (ns per particle-step of the whole step)."""
    n = system.particles.mass.size
    costs = {}
    for which in (TIMED[name] for name in system.effects if name in TIMED):
        state = copy.deepcopy(system)
        acc = np.zeros(ledger.SIZE)
        args = (state.particles, state.axial, state.bending, state.cohesive, state.self_contact,
                state.plastic, state.bonds, acc, dt, time)
        repeat_effect(which, 1, *args)  # compile or load
        started = wallclock.perf_counter()
        repeat_effect(which, repeats, *args)
        label = EFFECT_LABELS[which]
        if system.plastic is not None and which in (AXIAL, BENDING):
            label = f"elasto-plastic {label}"
        costs[label] = (wallclock.perf_counter() - started) / repeats / n * 1e9
    costs[REST] = step_cost - sum(costs.values())
    return costs


def run_case(label: str, scene: Scene, repeat: int) -> BenchCase:
    """The best of ``repeat`` runs of the creping stage, then where its step goes."""
    best = None
    compile_time = None
    for _ in range(repeat):
        system = build_creping_system(scene)
        dt, limit = choose_time_step(system, scene.numerics.time_step)
        numerics = scene.numerics
        result = run_system(system, scene, numerics.duration, dt, limit,
                            numerics.record_interval, numerics.snapshot_interval)
        compile_time = result.compile_time if compile_time is None else compile_time
        if best is None or result.wall_time < best[0].wall_time:
            best = (result, system, dt)
    result, system, dt = best
    cost = 1e9 / result.particle_steps_per_second
    return BenchCase(label, cost, result.steps, result.particles, result.wall_time,
                     compile_time, effect_costs(system, dt, float(result.time[-1]), cost))
