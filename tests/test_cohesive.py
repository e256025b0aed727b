"""The cohesive zone (eqs. 2.6-2.10): bilinear law, irreversible damage, G per unit area."""

import numpy as np
import pytest

from crepe_model.effects import ledger
from crepe_model.effects.cohesive import apply_cohesive, cohesive_energy, make_cohesive_links

AREA = 1e-5  # w a0, m2
STRENGTH = 1e6
CRITICAL = 5e-7


def single_link(g1=100.0, g2=100.0):
    return make_cohesive_links(np.array([0]), np.zeros((1, 2)), AREA, STRENGTH, CRITICAL,
                               g1, g2, 0.0)


def traction(links, sep_t, sep_n):
    pos = np.array([[sep_t, sep_n]])
    force = np.zeros((1, 2))
    apply_cohesive(links, pos, force, np.zeros(ledger.SIZE), 0.0, 1e-9)
    return force[0] / AREA


def drive(links, path):
    """Work done on the link along a path of (sep_t, sep_n), trapezoidal."""
    work = 0.0
    previous, f_prev = path[0], -traction(links, *path[0])
    for point in path[1:]:
        f = -traction(links, *point)
        work += 0.5 * np.dot(f + f_prev, np.subtract(point, previous))
        previous, f_prev = point, f
    return work


def test_bilinear_law_in_shear():
    links = single_link()
    assert traction(links, 0.5 * CRITICAL, 0.0)[0] == pytest.approx(-0.5 * STRENGTH)
    assert traction(links, CRITICAL, 0.0)[0] == pytest.approx(-STRENGTH)
    delta_m = 2 * 100.0 / STRENGTH
    mid = 0.5 * (CRITICAL + delta_m)
    assert traction(links, mid, 0.0)[0] == pytest.approx(-0.5 * STRENGTH, rel=1e-9)


def test_damage_is_irreversible_and_unloads_along_the_secant():
    links = single_link()
    peak = 50e-6
    loaded = traction(links, peak, 0.0)[0]
    back = traction(links, 0.5 * peak, 0.0)[0]
    assert back == pytest.approx(0.5 * loaded)  # secant to the origin, not the virgin slope
    assert traction(links, peak, 0.0)[0] == pytest.approx(loaded)


@pytest.mark.parametrize("mode", ["I", "II"])
def test_full_separation_dissipates_g_per_unit_area(mode):
    g = 80.0 if mode == "I" else 120.0
    links = single_link(g1=80.0, g2=120.0)
    delta_m = 2 * g / STRENGTH
    seps = np.linspace(0.0, 1.05 * delta_m, 20001)
    path = [(s, 0.0) if mode == "II" else (0.0, s) for s in seps]
    work = drive(links, path)
    assert links.broken[0] == 1
    assert work == pytest.approx(g, rel=1e-3)  # per unit area
    stored, fractured = cohesive_energy(links, np.array([list(path[-1])]), 0.0)
    assert stored == 0.0
    assert fractured == pytest.approx(g * AREA, rel=1e-9)
    # a failed link never heals
    assert np.all(traction(links, 0.0, 0.5 * CRITICAL) == 0.0)


def test_mixed_mode_criterion():
    links = single_link(g1=100.0, g2=100.0)
    delta_m = 2 * 100.0 / STRENGTH
    frac = 0.6  # G_I/G_IC = G_II/G_IIC = 0.6 each: the sum exceeds 1 (eq. 2.7)
    s = CRITICAL + frac * (delta_m - CRITICAL)
    traction(links, s, 0.0)
    assert links.broken[0] == 0
    traction(links, s, s)
    assert links.broken[0] == 1


def test_compression_is_carried_reversibly():
    links = single_link()
    assert traction(links, 0.0, -0.1 * CRITICAL)[1] == pytest.approx(0.1 * STRENGTH)
    assert links.peak_n[0] == 0.0


def test_the_deepest_penetration_into_the_yankee_is_kept():
    """The summary's max_yankee_penetration read a Yankee wall that no scene builds (always
    0); the web goes into the Yankee through the adhesive layer in compression."""
    links = single_link()
    traction(links, 0.0, -0.3 * CRITICAL)
    traction(links, 0.0, -0.1 * CRITICAL)
    traction(links, 0.0, 0.5 * CRITICAL)
    assert links.max_penetration[0] == pytest.approx(0.3 * CRITICAL)


def test_a_link_failing_with_one_mode_unloaded_books_the_work_done_on_it():
    """Shear past the peak traction, back half way along the secant, then open until the
    mixed-mode criterion fails the link: the fracture energy booked is the work done on it,
    not the shear's loaded area (the energy given back on unloading was the web's again)."""
    links = single_link(g1=100.0, g2=100.0)
    delta_m = 2 * 100.0 / STRENGTH
    peak_t = CRITICAL + 0.6 * (delta_m - CRITICAL)
    shear = [(s, 0.0) for s in np.linspace(0.0, peak_t, 4001)]
    back = [(s, 0.0) for s in np.linspace(peak_t, 0.5 * peak_t, 4001)]
    opening = [(0.5 * peak_t, s) for s in np.linspace(0.0, delta_m, 40001)]
    path = shear + back[1:] + opening[1:]
    work = drive(links, path)
    assert links.broken[0] == 1 and links.broken_at_t[0] == pytest.approx(0.5 * peak_t)
    stored, fractured = cohesive_energy(links, np.array([list(path[-1])]), 0.0)
    assert stored == 0.0
    assert fractured == pytest.approx(work * AREA, rel=1e-3)
