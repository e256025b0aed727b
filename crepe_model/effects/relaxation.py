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
    """Add -gamma m v to the free velocity components; book the dissipation."""
    power = 0.0
    for i in range(mass.size):
        for d in range(2):
            if free[i, d]:
                f = -damping.rate * mass[i] * vel[i, d]
                force[i, d] += f
                power -= f * vel[i, d]
    ledger_acc[ledger.DISSIPATED_BACKGROUND] += power * dt
