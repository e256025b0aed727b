"""Mass-proportional background damping f = -gamma m v, for quasi-static runs (dynamic
relaxation of Appendix A and Sec. 3.4). It is not part of the creping model of Ch. 2: only
the validation cases and the relaxation stage switch it on."""

from collections import namedtuple

from . import ledger
from .compiled import kernel

BackgroundDamping = namedtuple("BackgroundDamping", "rate")
BackgroundDamping.__doc__ = """gamma (1/s): each free particle feels -gamma m v."""


@kernel
def apply_background_damping(damping, vel, mass, free, force, ledger_acc, dt):
    """Add -gamma m v to the free particles; book the dissipation."""
    power = 0.0
    for i in range(mass.size):
        if free[i]:
            fx = -damping.rate * mass[i] * vel[i, 0]
            fy = -damping.rate * mass[i] * vel[i, 1]
            force[i, 0] += fx
            force[i, 1] += fy
            power -= fx * vel[i, 0] + fy * vel[i, 1]
    ledger_acc[ledger.DISSIPATED_BACKGROUND] += power * dt
