"""Does a run fit in memory? Checked before anything is allocated, so that a scene asking for
far more than the machine has (a stray zero in ``particles``, snapshots every step of a long
run) is refused with the keys to change, not killed by the operating system."""

import os

from .errors import SceneError
from .scene import Scene

PARTICLE_BYTES = 1600
"""Bytes of system state per particle, an upper estimate: 907 measured for the elastic web with
self-contact, 1540 per particle for the three-layer web with its bonds."""
SUBLAYER_BYTES = 32
"""Bytes of plastic state per particle and sublayer (4 doubles; 1571 measured in all with 20
sublayers)."""
MEMORY_SHARE = 0.8
"""A run may take at most this share of the memory available when it starts."""


def available_memory() -> float:
    """Bytes of memory available to a new allocation (MemAvailable of /proc/meminfo; else the
    free physical pages; inf where the system tells neither: then nothing is refused)."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # not on macOS or Windows
        return float("inf")


def fits(needed: float, available: float) -> bool:
    """Whether ``needed`` bytes are within MEMORY_SHARE of ``available``."""
    return needed <= MEMORY_SHARE * available


def refuse_unless_it_fits(needed: float, what: str) -> None:
    """A SceneError if ``needed`` bytes exceed MEMORY_SHARE of the available memory."""
    free = available_memory()
    if not fits(needed, free):
        raise SceneError(f"{what} need {needed / 2**30:.3g} GiB of memory, more than the "
                         f"{MEMORY_SHARE * free / 2**30:.3g} GiB a run may take here "
                         f"({MEMORY_SHARE:.0%} of the {free / 2**30:.3g} GiB available)")


def system_bytes(scene: Scene) -> float:
    """An upper estimate of the particle system's memory (bytes)."""
    sublayers = scene.web.plasticity.sublayers if scene.web.plasticity is not None else 0
    return scene.particle_count * (PARTICLE_BYTES + SUBLAYER_BYTES * sublayers)


def record_bytes(particles: int, records: int, snapshots: int, columns: int) -> float:
    """The records of a run (integrator.make_recorder): ``records`` rows of ``columns`` time
    series and ``snapshots`` snapshots of the positions and bonded flags of every particle."""
    return 8.0 * records * columns + snapshots * (8.0 + 17.0 * particles)


def check_system_fits(scene: Scene) -> None:
    """The particle system of a creping scene, before it is built."""
    layered = f" x {scene.layer_count} layers" if scene.layer_count > 1 else ""
    refuse_unless_it_fits(system_bytes(scene),
                          f"[numerics] particles = {scene.numerics.particles}{layered}: "
                          "the particle system would")


def check_records_fit(particles: int, records: int, snapshots: int, columns: int,
                      duration: float, record_interval: float, snapshot_interval: float) -> None:
    """The records of a run, before they are allocated (:func:`record_bytes`)."""
    refuse_unless_it_fits(
        record_bytes(particles, records, snapshots, columns),
        f"the records of a {duration:.4g} s run ({snapshots} snapshots of {particles} "
        f"particles, one every {snapshot_interval:.4g} s, and {records} rows, one every "
        f"{record_interval:.4g} s; [numerics] snapshot_interval, record_interval and "
        "duration set them)")
