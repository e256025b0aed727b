"""The energy balance of a run: stored + dissipated - external work stays constant.

The ledger's columns and their roles are :data:`crepe_model.integrator.ENERGY_ROLES` (the
README's "Energy ledger" table): ``internal`` columns (``work_plastic``, ``wall_stored``) are
already counted in others and stay out of the balance.
"""

import math
from collections.abc import Mapping

import numpy as np

from .integrator import ENERGY_ROLES

_TINY = 1e-300

STORED_TERMS = tuple(k for k, role in ENERGY_ROLES.items() if role == "stored")
"""Energy columns held by the system at an instant (J)."""

DISSIPATED_TERMS = tuple(k for k, role in ENERGY_ROLES.items() if role == "dissipated")
"""Energy columns lost irreversibly, accumulated over the run (J)."""

WORK_TERMS = tuple(k for k, role in ENERGY_ROLES.items() if role == "work")
"""Work done on the web by the outside, accumulated over the run (J)."""

def _column(energies: Mapping[str, np.ndarray], name: str, size: int) -> np.ndarray:
    values = energies.get(name)
    return np.zeros(size) if values is None else np.asarray(values, dtype=float)


def _size(energies: Mapping[str, np.ndarray]) -> int:
    return max((np.asarray(v).size for v in energies.values()), default=0)


def energy_balance(energies: Mapping[str, np.ndarray]) -> np.ndarray:
    """Residual of the energy ledger at every record (J); zero for a perfect integration.

    ``residual(t) = [E(t) - E(0)] - [W(t) - W(0)]`` with ``E`` the sum of the stored terms
    (:data:`STORED_TERMS`) and the accumulated losses (:data:`DISSIPATED_TERMS`), ``W`` the sum
    of the external work terms (:data:`WORK_TERMS`; normally 0 at t = 0). Missing columns
    count as zero.
    """
    n = _size(energies)
    if n == 0:
        return np.zeros(0)
    held = sum(_column(energies, name, n) for name in STORED_TERMS + DISSIPATED_TERMS)
    work = sum(_column(energies, name, n) for name in WORK_TERMS)
    return (held - held[0]) - (work - work[0])


def energy_balance_scale(energies: Mapping[str, np.ndarray]) -> float:
    """Energy scale of a run (J): ``max_t sum_k |W_k(t) - W_k(0)| + |E_stored(0)|``.

    That is the largest total input work (each work term counted by magnitude) plus the initial
    stored energy, floored at a tiny positive number.
    """
    n = _size(energies)
    if n == 0:
        return _TINY
    work = sum(np.abs(_column(energies, k, n) - _column(energies, k, n)[0]) for k in WORK_TERMS)
    stored0 = sum(_column(energies, name, n)[0] for name in STORED_TERMS)
    return max(float(np.max(work)) + abs(float(stored0)), _TINY)


BALANCE_SCALE = "the work done plus the initial stored energy (its kinetic energy included)"
"""What the energy-balance error is a fraction of (:func:`energy_balance_scale`), in words."""


def energy_balance_error(energies: Mapping[str, np.ndarray]) -> float:
    """Relative energy-balance error: ``max_t |residual(t)| / scale``.

    ``residual`` is :func:`energy_balance`; ``scale`` is :func:`energy_balance_scale`, the
    largest total input work plus the initial stored energy, the kinetic energy of the web
    moving with the Yankee included (:data:`BALANCE_SCALE`): not the work done alone. NaN for
    an empty ledger.
    """
    residual = energy_balance(energies)
    if residual.size == 0:
        return math.nan
    return float(np.max(np.abs(residual))) / energy_balance_scale(energies)
