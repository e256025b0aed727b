"""Each force on its own: zero net force and moment; force = -grad(energy) where one exists."""

import numpy as np
import pytest

from crepe_model.effects import ledger
from crepe_model.effects.angles import fast_atan2
from crepe_model.effects.axial import apply_axial, axial_energy, make_axial_links
from crepe_model.effects.bending import apply_bending, bending_energy, make_bending_triples
from crepe_model.effects.self_contact import (
    apply_self_contact,
    make_self_contact,
    self_contact_energy,
)

RNG = np.random.default_rng(7)


def wavy_chain(n: int = 9, spacing: float = 1e-5) -> np.ndarray:
    """A bent, unevenly strained chain."""
    x = np.cumsum(spacing * (1.0 + 0.05 * RNG.standard_normal(n)))
    y = 2e-6 * np.sin(np.linspace(0.0, 4.0, n)) + 1e-7 * RNG.standard_normal(n)
    return np.column_stack([x, y])


def chain_links(n: int, spacing: float = 1e-5):
    first = np.arange(n - 1)
    return make_axial_links(first, first + 1, np.full(n - 1, spacing), np.full(n - 1, 3e8),
                            np.full(n - 1, 60.0))


def chain_triples(n: int):
    centre = np.arange(1, n - 1)
    return make_bending_triples(centre - 1, centre, centre + 1, np.full(n - 2, 0.1),
                                np.full(n - 2, 2e-3), 0.01 * RNG.standard_normal(n - 2))


def numerical_gradient(energy, pos: np.ndarray, step: float = 1e-11) -> np.ndarray:
    grad = np.zeros_like(pos)
    for i in range(pos.shape[0]):
        for d in range(2):
            plus, minus = pos.copy(), pos.copy()
            plus[i, d] += step
            minus[i, d] -= step
            grad[i, d] = (energy(plus) - energy(minus)) / (2 * step)
    return grad


def elastic_force(apply, effect, pos):
    force = np.zeros_like(pos)
    apply(effect, pos, np.zeros_like(pos), force, np.zeros(ledger.SIZE), 1e-9)
    return force


def net_moment(pos, force):
    return float(np.sum(pos[:, 0] * force[:, 1] - pos[:, 1] * force[:, 0]))


@pytest.mark.parametrize("kind", ["axial", "bending"])
def test_elastic_force_is_minus_gradient(kind):
    n = 9
    pos = wavy_chain(n)
    if kind == "axial":
        effect, apply, energy = chain_links(n), apply_axial, axial_energy
    else:
        effect, apply, energy = chain_triples(n), apply_bending, bending_energy
    force = elastic_force(apply, effect, pos)
    expected = -numerical_gradient(lambda p: energy(effect, p), pos)
    scale = np.abs(expected).max()
    assert np.abs(force - expected).max() < 1e-5 * scale
    assert np.abs(force.sum(axis=0)).max() < 1e-9 * scale
    assert abs(net_moment(pos, force)) < 1e-9 * scale * 1e-4


@pytest.mark.parametrize("kind", ["axial", "bending"])
def test_viscous_forces_sum_to_zero_and_dissipate(kind):
    n = 9
    pos = wavy_chain(n)
    vel = RNG.standard_normal((n, 2))
    force = np.zeros_like(pos)
    acc = np.zeros(ledger.SIZE)
    if kind == "axial":
        effect = chain_links(n)._replace(stiffness=np.zeros(n - 1))
        apply_axial(effect, pos, vel, force, acc, 1e-9)
        booked = acc[ledger.DISSIPATED_AXIAL]
    else:
        effect = chain_triples(n)._replace(moment_stiffness=np.zeros(n - 2))
        apply_bending(effect, pos, vel, force, acc, 1e-9)
        booked = acc[ledger.DISSIPATED_BENDING]
    assert np.abs(force.sum(axis=0)).max() < 1e-9 * np.abs(force).max()
    power = -np.sum(force * vel)
    assert power > 0.0
    assert booked == pytest.approx(power * 1e-9, rel=1e-9)


def test_self_contact_force_is_minus_gradient_and_balanced():
    # particle 4 of a second chain hovers over segment 1-2 of the first, inside d_c
    pos = np.array([[0.0, 0.0], [1e-5, 0.0], [2e-5, 0.0], [3e-5, 0.0], [1.4e-5, 6e-7]])
    chain = np.array([0, 0, 0, 0, 1])
    first = np.array([0, 1, 2])
    contact = make_self_contact(1e3, 1e-6, 0.0, chain, np.array([0, 1, 2, 3, 0]), first,
                                first + 1, skin=2e-6, capacity=16)

    def energy(p):
        apply_self_contact(contact, p, np.zeros_like(p), np.ones(5), np.zeros_like(p),
                           np.zeros(ledger.SIZE), 1e-9)
        return self_contact_energy(contact, p)

    force = np.zeros_like(pos)
    apply_self_contact(contact, pos, np.zeros_like(pos), np.ones(5), force,
                       np.zeros(ledger.SIZE), 1e-9)
    expected = -numerical_gradient(energy, pos, step=1e-10)
    assert force[4, 1] > 0.0  # pushed away from the segment
    assert np.abs(force - expected).max() < 1e-4 * np.abs(expected).max()
    assert np.abs(force.sum(axis=0)).max() < 1e-9 * np.abs(force).max()
    assert abs(net_moment(pos, force)) < 1e-9 * np.abs(force).max() * 1e-5


def test_fast_atan2_matches_numpy():
    y, x = RNG.standard_normal((2, 100000)) * np.exp(RNG.uniform(-20, 20, (2, 100000)))
    special = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0], [1e-300, 1.0]])
    y = np.concatenate([y, special[:, 0]])
    x = np.concatenate([x, special[:, 1]])
    ours = np.array([fast_atan2(a, b) for a, b in zip(y, x, strict=True)])
    assert np.abs(ours - np.arctan2(y, x)).max() < 4 * np.finfo(float).eps * np.pi
