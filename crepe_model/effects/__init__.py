"""One module per physical effect of the creping model (thesis Ch. 2).

Each effect module defines a ``namedtuple`` holding that effect's parameter and state arrays
and a numba kernel that applies the effect (``apply_*``; the blade's ``blade_contact``, called
in the particle update). Effects that store energy have an ``*_energy`` kernel for the
energy balance (the reel and the background damping store none: the work of the prescribed
reel velocity and the damping's dissipation go to :mod:`~crepe_model.effects.ledger`), and
those that limit the explicit time step a ``*_stiffness_rows`` helper. ``compiled`` holds
the kernel decorators, ``ledger`` the slots of the integrated energy ledger and ``angles``
a shared angle helper.
The integrator (:mod:`crepe_model.integrator`) receives ``None`` for effects a scene does
not enable; numba then compiles a loop without them.
"""
