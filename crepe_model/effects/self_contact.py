"""Self-contact of the web, eqs. 2.12-2.14, with Coulomb friction and a Verlet neighbour list.

Scenario 1 (eq. 2.12, 2.13): a particle C closer than d_c to the interior of a segment AB is
pushed along the normal with |f| = k_s (exp(d_c/d) - e); A and B take the reactions
-(l2/(l1+l2)) f and -(l1/(l1+l2)) f, so force and moment vanish. Scenario 2 (eq. 2.14): a
particle D closer than d_c to a joint B whose adjacent segments it does not face is pushed
away from B, and B takes -f. Both forces derive from the potential
U(d) = k_s int_d^dc (exp(dc/s) - e) ds. Friction |f_t| <= mu |f_n| acts on the relative
sliding velocity; it can stop but not reverse it within a step.

Candidates are kept in Verlet lists (pairs closer than d_c + skin), rebuilt from a cell grid
when some particle has moved more than skin/2 since the last build: O(N) per step.
"""

from collections import namedtuple

import numpy as np

from . import ledger
from .compiled import inline_kernel, kernel

SelfContact = namedtuple(
    "SelfContact",
    "stiffness critical_distance friction skin chain chain_index previous following "
    "segment_first segment_second pair_particle pair_segment vertex_first vertex_second "
    "counts reference min_gap",
)
SelfContact.__doc__ = """k_s (N), d_c (m), mu, skin (m); chain id / index / neighbours per particle;
segments (the axial links); candidate lists and counts [pairs, vertex pairs, rebuilds,
overflow]; positions at the last build; smallest d/d_c seen."""

N_PAIRS = 0
N_VERTEX = 1
N_REBUILDS = 2
OVERFLOW = 3


def make_self_contact(
    stiffness: float, critical_distance: float, friction: float, chain: np.ndarray,
    chain_index: np.ndarray, segment_first: np.ndarray, segment_second: np.ndarray,
    skin: float, capacity: int,
) -> SelfContact:
    """Self-contact effect; ``capacity`` candidate slots per list (grown on overflow)."""
    n = chain.size
    previous = np.full(n, -1, dtype=np.int64)
    following = np.full(n, -1, dtype=np.int64)
    following[segment_first] = segment_second
    previous[segment_second] = segment_first
    return SelfContact(
        float(stiffness), float(critical_distance), float(friction), float(skin),
        np.ascontiguousarray(chain, dtype=np.int64),
        np.ascontiguousarray(chain_index, dtype=np.int64),
        previous, following,
        np.ascontiguousarray(segment_first, dtype=np.int64),
        np.ascontiguousarray(segment_second, dtype=np.int64),
        np.zeros(capacity, dtype=np.int64), np.zeros(capacity, dtype=np.int64),
        np.zeros(capacity, dtype=np.int64), np.zeros(capacity, dtype=np.int64),
        np.zeros(4, dtype=np.int64), np.full((n, 2), np.inf), np.ones(1),
    )


def grown(contact: SelfContact) -> SelfContact:
    """A copy with twice the candidate capacity (after an overflow)."""
    capacity = 2 * contact.pair_particle.size
    counts = contact.counts.copy()
    counts[OVERFLOW] = 0
    return contact._replace(
        pair_particle=np.zeros(capacity, dtype=np.int64),
        pair_segment=np.zeros(capacity, dtype=np.int64),
        vertex_first=np.zeros(capacity, dtype=np.int64),
        vertex_second=np.zeros(capacity, dtype=np.int64),
        counts=counts, reference=np.full_like(contact.reference, np.inf),
    )


@kernel
def barrier_force(stiffness, critical, distance):
    """|f_s0| of eqs. 2.12 and 2.14 (N)."""
    return stiffness * (np.exp(critical / distance) - np.e)


@kernel
def barrier_energy(stiffness, critical, distance):
    """U(d) = k_s int_d^dc (exp(dc/s) - e) ds by composite Simpson (J)."""
    intervals = 64
    width = (critical - distance) / intervals
    total = 0.0
    for m in range(intervals + 1):
        s = distance + m * width
        weight = 1.0 if m == 0 or m == intervals else (4.0 if m % 2 == 1 else 2.0)
        total += weight * (np.exp(critical / s) - np.e)
    return stiffness * total * width / 3.0


@inline_kernel
def excluded_from_segment(contact, particle, first, second):
    """C is a chain neighbour of segment AB (no contact with its own or the adjacent joints)."""
    if contact.chain[particle] != contact.chain[first]:
        return False
    index = contact.chain_index[particle]
    return contact.chain_index[first] - 1 <= index <= contact.chain_index[second] + 1


@inline_kernel
def excluded_pair(contact, first, second):
    """Two particles within two places of each other on one chain."""
    return (
        contact.chain[first] == contact.chain[second]
        and abs(contact.chain_index[first] - contact.chain_index[second]) <= 2
    )


@kernel
def segment_parameter(pos, particle, first, second):
    """(s, distance) of a particle's projection onto segment first->second."""
    abx = pos[second, 0] - pos[first, 0]
    aby = pos[second, 1] - pos[first, 1]
    acx = pos[particle, 0] - pos[first, 0]
    acy = pos[particle, 1] - pos[first, 1]
    s = (acx * abx + acy * aby) / (abx * abx + aby * aby)
    sc = min(max(s, 0.0), 1.0)
    dx = acx - sc * abx
    dy = acy - sc * aby
    return s, np.sqrt(dx * dx + dy * dy)


@inline_kernel
def faces_segment_of(contact, pos, particle, joint):
    """True if the particle projects into the interior of a segment adjacent to the joint."""
    for other in (contact.previous[joint], contact.following[joint]):
        if other >= 0:
            s, _ = segment_parameter(pos, particle, joint, other)
            if 0.0 < s < 1.0:
                return True
    return False


@kernel
def needs_rebuild(contact, pos):
    """Some particle moved more than skin/2 since the last build."""
    limit = 0.25 * contact.skin * contact.skin
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - contact.reference[i, 0]
        dy = pos[i, 1] - contact.reference[i, 1]
        if dx * dx + dy * dy > limit:
            return True
    return False


@inline_kernel
def gather_neighbours(sorted_keys, order, centre, columns, out):
    """Particles in the 3 x 3 cells around ``centre`` into ``out``; returns their count.

    The three cells of a grid row have consecutive keys: one key range per row."""
    count = 0
    for row in (-columns, 0, columns):
        start = np.searchsorted(sorted_keys, centre + row - 1)
        stop = np.searchsorted(sorted_keys, centre + row + 1, side="right")
        for m in range(start, stop):
            out[count] = order[m]
            count += 1
    return count


@kernel
def rebuild(contact, pos):
    """Refill the candidate lists from a cell grid (cell >= half the longest segment + cutoff)."""
    n = pos.shape[0]
    cutoff = contact.critical_distance + contact.skin
    longest = 0.0
    for k in range(contact.segment_first.size):
        a = contact.segment_first[k]
        b = contact.segment_second[k]
        longest = max(longest, np.hypot(pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1]))
    cell = 0.5 * longest + cutoff
    xmin = pos[:, 0].min()
    ymin = pos[:, 1].min()
    columns = int((pos[:, 0].max() - xmin) / cell) + 3
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        row = int((pos[i, 1] - ymin) / cell) + 1
        keys[i] = row * columns + int((pos[i, 0] - xmin) / cell) + 1
    order = np.argsort(keys)
    sorted_keys = keys[order]
    capacity = contact.pair_particle.size
    n_pairs = 0
    n_vertex = 0
    overflow = 0
    nearby = np.empty(n, dtype=np.int64)
    for k in range(contact.segment_first.size):
        a = contact.segment_first[k]
        b = contact.segment_second[k]
        mx = 0.5 * (pos[a, 0] + pos[b, 0])
        my = 0.5 * (pos[a, 1] + pos[b, 1])
        centre = (int((my - ymin) / cell) + 1) * columns + int((mx - xmin) / cell) + 1
        for q in range(gather_neighbours(sorted_keys, order, centre, columns, nearby)):
            c = nearby[q]
            if excluded_from_segment(contact, c, a, b):
                continue
            if segment_parameter(pos, c, a, b)[1] < cutoff:
                if n_pairs < capacity:
                    contact.pair_particle[n_pairs] = c
                    contact.pair_segment[n_pairs] = k
                    n_pairs += 1
                else:
                    overflow = 1
    for i in range(n):
        for q in range(gather_neighbours(sorted_keys, order, keys[i], columns, nearby)):
            j = nearby[q]
            if j <= i or excluded_pair(contact, i, j):
                continue
            if np.hypot(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]) < cutoff:
                if n_vertex < capacity:
                    contact.vertex_first[n_vertex] = i
                    contact.vertex_second[n_vertex] = j
                    n_vertex += 1
                else:
                    overflow = 1
    contact.counts[N_PAIRS] = n_pairs
    contact.counts[N_VERTEX] = n_vertex
    contact.counts[N_REBUILDS] += 1
    contact.counts[OVERFLOW] = overflow
    contact.reference[:, :] = pos


@inline_kernel
def push_apart(contact, vel, mass, force, c, a, b, s, nx, ny, distance, dt):
    """Barrier force and friction between particle c and the point (1-s) a + s b.

    Returns the power dissipated by friction (W)."""
    f_n = barrier_force(contact.stiffness, contact.critical_distance, distance)
    wa = 1.0 - s
    wb = s
    tx = -ny
    ty = nx
    v_t = (
        (vel[c, 0] - wa * vel[a, 0] - wb * vel[b, 0]) * tx
        + (vel[c, 1] - wa * vel[a, 1] - wb * vel[b, 1]) * ty
    )
    point_mass = 1.0 / (wa * wa / mass[a] + wb * wb / mass[b])
    reduced = mass[c] * point_mass / (mass[c] + point_mass)
    f_t = min(contact.friction * f_n, 0.5 * reduced * abs(v_t) / dt)
    if v_t > 0.0:
        f_t = -f_t
    fx = f_n * nx + f_t * tx
    fy = f_n * ny + f_t * ty
    force[c, 0] += fx
    force[c, 1] += fy
    force[a, 0] -= wa * fx
    force[a, 1] -= wa * fy
    force[b, 0] -= wb * fx
    force[b, 1] -= wb * fy
    gap = distance / contact.critical_distance
    if gap < contact.min_gap[0]:
        contact.min_gap[0] = gap
    return -f_t * v_t


@kernel
def apply_self_contact(contact, pos, vel, mass, force, ledger_acc, dt):
    """Add self-contact and friction forces of both scenarios; rebuild the lists when due."""
    if needs_rebuild(contact, pos):
        rebuild(contact, pos)
    dc = contact.critical_distance
    dissipated = 0.0
    for p in range(contact.counts[N_PAIRS]):
        c = contact.pair_particle[p]
        k = contact.pair_segment[p]
        a = contact.segment_first[k]
        b = contact.segment_second[k]
        s, distance = segment_parameter(pos, c, a, b)
        if distance >= dc or s <= 0.0 or s >= 1.0:
            continue
        px = pos[a, 0] + s * (pos[b, 0] - pos[a, 0])
        py = pos[a, 1] + s * (pos[b, 1] - pos[a, 1])
        nx = (pos[c, 0] - px) / distance
        ny = (pos[c, 1] - py) / distance
        dissipated += push_apart(contact, vel, mass, force, c, a, b, s, nx, ny, distance, dt)
    for p in range(contact.counts[N_VERTEX]):
        d = contact.vertex_first[p]
        b = contact.vertex_second[p]
        dx = pos[d, 0] - pos[b, 0]
        dy = pos[d, 1] - pos[b, 1]
        distance = np.sqrt(dx * dx + dy * dy)
        if distance >= dc:
            continue
        if faces_segment_of(contact, pos, d, b) or faces_segment_of(contact, pos, b, d):
            continue
        dissipated += push_apart(
            contact, vel, mass, force, d, b, b, 1.0, dx / distance, dy / distance,
            distance, dt,
        )
    ledger_acc[ledger.DISSIPATED_FRICTION] += dissipated * dt


@kernel
def self_contact_energy(contact, pos):
    """Barrier energy of the active contacts (J); lists as last built."""
    dc = contact.critical_distance
    energy = 0.0
    for p in range(contact.counts[N_PAIRS]):
        c = contact.pair_particle[p]
        k = contact.pair_segment[p]
        s, distance = segment_parameter(pos, c, contact.segment_first[k], contact.segment_second[k])
        if distance < dc and 0.0 < s < 1.0:
            energy += barrier_energy(contact.stiffness, dc, distance)
    for p in range(contact.counts[N_VERTEX]):
        d = contact.vertex_first[p]
        b = contact.vertex_second[p]
        distance = np.hypot(pos[d, 0] - pos[b, 0], pos[d, 1] - pos[b, 1])
        if distance < dc and not (
            faces_segment_of(contact, pos, d, b) or faces_segment_of(contact, pos, b, d)
        ):
            energy += barrier_energy(contact.stiffness, dc, distance)
    return energy


def self_contact_stiffness_rows(contact: SelfContact, n: int) -> np.ndarray:
    """Barrier stiffness at d = d_c, k_s e / d_c, for two contacts per particle (N/m)."""
    return np.full(n, 2.0 * contact.stiffness * np.e / contact.critical_distance)
