"""Inhomogeneous webs, Chapter 4: the forming-fabric pattern (Sec. 4.2), alternating basis
weight (Sec. 4.3) and sinusoidal adhesion (Sec. 4.4, eq. 4.1) as per-particle arrays.

Every profile is a function of s, the rest (arc-length) distance of a particle from the web's
leading end, the first part of the web to reach the blade: s = (N - 1 - i) a0 for particle i.
"""

import numpy as np

from .scene import AdhesionVariationSpec, BasisWeightVariationSpec, FormingFabricSpec


def distance_from_leading_end(particles: int, spacing: float) -> np.ndarray:
    """s of every particle (m); the leading end is the last particle."""
    return spacing * np.arange(particles - 1, -1, -1, dtype=np.float64)


def basis_weight_profile(
    s: np.ndarray, mean: float, variation: BasisWeightVariationSpec
) -> np.ndarray:
    """Alternating regions of length l (Fig. 4.10): BW1 = 2 BW / (1 + r) from the leading end
    (shifted by ``offset``), then BW2 = r BW1; the two average to the mean BW (kg/m^2)."""
    low = 2.0 * mean / (1.0 + variation.ratio)
    region = np.floor((s + variation.offset) / variation.length).astype(np.int64)
    return np.where(region % 2 == 0, low, variation.ratio * low)


def adhesion_profile(
    s: np.ndarray, maximum: float, variation: AdhesionVariationSpec, floor: float
) -> np.ndarray:
    """G(s) = G_max (sin(2 pi s / lambda_a + phase) + 1) / 2, eq. 4.1 (N/m), at least ``floor``:
    the bilinear law needs delta_m = 2 G / sigma_c > delta_c, so the minima of the sinusoid are
    raised to sigma_c delta_c (delta_m = 2 delta_c), a small fraction of G_max."""
    g = 0.5 * maximum * (np.sin(2.0 * np.pi * s / variation.wavelength + variation.phase) + 1.0)
    return np.maximum(g, floor)


def fabric_height(x: np.ndarray | float, fabric: FormingFabricSpec) -> np.ndarray | float:
    """y(x) = A0 (1 - cos(2 pi x / lambda0 + phase)) of the wire mark (Fig. 4.3), x upstream
    of the leading end along the machine direction (m); an array, or one x."""
    return fabric.amplitude * (1.0 - np.cos(2.0 * np.pi * x / fabric.wavelength + fabric.phase))


CHORD_SAMPLES = 64
"""Points at which the chord is sampled over (x0, x0 + a0] to find its first crossing of a0."""

NEWTON_STEPS = 50
"""Most Newton steps of :func:`newton_on_fabric`."""


def newton_on_fabric(x0: float, spacing: float, fabric: FormingFabricSpec) -> float:
    """Newton on |P(x) - P(x0)| = a0 (chord ``spacing``) from x0 + a0: a root, behind x0 on
    steep flanks (dy/dx is bounded by 2 pi A0/l0). It ends after NEWTON_STEPS steps, or on a
    step below 1e-15 a0 (rarely met: that is below the rounding of x far along the web); an
    iterate met before means the steps now cycle through the last ones (each depends on x
    alone), so the one that the remaining steps would end on is returned at once, to the bit
    (numpy's functions on scalars: the same as on the whole curve)."""
    y0 = fabric_height(x0, fabric)
    steepness = fabric.amplitude * 2.0 * np.pi / fabric.wavelength
    x = x0 + spacing
    first_step: dict[float, int] = {}  # iterate -> the step that started from it
    iterates: list[float] = []
    for step_index in range(NEWTON_STEPS):
        seen = first_step.setdefault(x, step_index)
        if seen != step_index:  # x_seen == x_now: x_n repeats with period now - seen
            return iterates[seen + (NEWTON_STEPS - seen) % (step_index - seen)]
        iterates.append(x)
        y = fabric_height(x, fabric)
        slope = steepness * np.sin(2.0 * np.pi * x / fabric.wavelength + fabric.phase)
        length = np.hypot(x - x0, y - y0)
        step = (length - spacing) / (((x - x0) + (y - y0) * slope) / length)
        x -= step
        if abs(step) < 1e-15 * spacing:
            break
    return x


def chord_offsets(spacing: float) -> np.ndarray:
    """x - x0 of the CHORD_SAMPLES points at which :func:`_next_on_fabric` samples the chord."""
    return spacing * np.arange(1, CHORD_SAMPLES + 1) / CHORD_SAMPLES


def _next_on_fabric(x0: float, spacing: float, fabric: FormingFabricSpec,
                    offsets: np.ndarray) -> float:
    """The first x > x0 whose point on the curve is ``spacing`` (a0, chord) from x0's:
    :func:`newton_on_fabric` where it is that one; else (steep flanks) bisection in the
    first of CHORD_SAMPLES brackets of (x0, x0 + a0] (``offsets``, :func:`chord_offsets`)
    where the chord reaches a0 (chord(x0) = 0 < a0 <= chord(x0 + a0))."""
    y0 = fabric_height(x0, fabric)

    def chord(x):
        return np.hypot(x - x0, fabric_height(x, fabric) - y0)

    x = newton_on_fabric(x0, spacing, fabric)
    samples = x0 + offsets
    reached = chord(samples) >= spacing  # chord(x0 + a0) >= a0 but for rounding (flat web)
    crossing = int(np.argmax(reached)) if reached.any() else CHORD_SAMPLES - 1
    low = x0 if crossing == 0 else samples[crossing - 1]
    if low < x <= samples[crossing] and abs(chord(x) - spacing) <= 1e-9 * spacing:
        return x  # (rounding in x - x0 grows along a long web: 1e-12 a0 sent good roots away)
    high = samples[crossing]
    while True:
        mid = 0.5 * (low + high)
        if not low < mid < high:
            return high
        if chord(mid) < spacing:
            low = mid
        else:
            high = mid


def fabric_positions(
    particles: int, spacing: float, fabric: FormingFabricSpec, leading_x: float
) -> np.ndarray:
    """Particles a0 apart (chord length) along the wire-mark curve y(x) = fabric_height(x),
    each the first point upstream of the one before at that chord, x measured upstream from
    the leading end at ``leading_x``; (N, 2) m, leading end last."""
    s_curve = np.zeros(particles)  # the curve parameter (upstream distance along x)
    offsets = chord_offsets(spacing)
    for k in range(1, particles):
        s_curve[k] = _next_on_fabric(s_curve[k - 1], spacing, fabric, offsets)
    pos = np.empty((particles, 2))
    pos[::-1, 0] = leading_x - s_curve
    pos[::-1, 1] = fabric_height(s_curve, fabric)
    return pos


def turning_angles(pos: np.ndarray) -> np.ndarray:
    """Signed turning angle at every interior particle (rad), as the bending kernels measure
    it: the rest angles that make a curved initial shape free of bending moment."""
    d1 = pos[1:-1] - pos[:-2]
    d2 = pos[2:] - pos[1:-1]
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    dot = d1[:, 0] * d2[:, 0] + d1[:, 1] * d2[:, 1]
    return np.arctan2(cross, dot)
