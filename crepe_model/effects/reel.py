"""The creping-ratio condition (Sec. 2.3.4): once the leading particle of the web is debonded
from the Yankee, it is drawn along the blade face at the reel speed V_out = (1 - r) V_in
(with every layer's leading particle, for a multi-layer web)."""

from collections import namedtuple

import numpy as np

from .compiled import kernel

Reel = namedtuple("Reel", "particles bond velocity active")
Reel.__doc__ = """Leading particle indices (one per layer), the cohesive link whose failure
switches the condition on, prescribed velocity V_out u (2,), and a length-1 flag set then."""


def make_reel(particles: int | np.ndarray, bond: int, speed: float, direction: np.ndarray
              ) -> Reel:
    """Reel condition on ``particles`` once cohesive link ``bond`` has failed."""
    return Reel(np.atleast_1d(np.asarray(particles, dtype=np.int64)), int(bond),
                speed * np.asarray(direction, dtype=np.float64), np.zeros(1, dtype=np.uint8))


@kernel
def apply_reel(reel, cohesive, vel, free):
    """Switch the condition on when the leading particle's bond has failed (before the
    particle update of the step: from then on its velocity is prescribed)."""
    if reel.active[0] or not cohesive.broken[reel.bond]:
        return
    reel.active[0] = 1
    for i in reel.particles:
        free[i, 0] = 0
        free[i, 1] = 0
        vel[i, 0] = reel.velocity[0]
        vel[i, 1] = reel.velocity[1]
