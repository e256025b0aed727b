"""One module per physical effect of the creping model (thesis Ch. 2).

Each module defines a ``namedtuple`` holding that effect's parameter and state arrays, a
numba kernel ``apply_*`` that adds its forces, an ``*_energy`` function for the energy
balance and, where it limits the explicit time step, a ``*_stiffness_rows`` helper.
The integrator (:mod:`crepe_model.integrator`) receives ``None`` for effects a scene does
not enable; numba then compiles a loop without them.
"""
