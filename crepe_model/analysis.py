"""Analysis of a run: creping force statistics, the crepe profile and its spectrum (Sec. 2.3.4),
and the analytical maximum creping force, eqs. 2.20, 2.22 and 2.23."""

from dataclasses import asdict, dataclass

import numpy as np

from .simulate import RunResult

ALPHA_THESIS = 0.7  # coupling coefficient of eq. 2.23 found in the thesis for mu = 20 Pa s


def adhesion_force(youngs_modulus: float, thickness: float, mode_II_energy: float) -> float:
    """Quasi-static maximum creping force F_m = sqrt(2 E h G_IIC), eq. 2.20 (N/m)."""
    return float(np.sqrt(2.0 * youngs_modulus * thickness * mode_II_energy))


def inertia_force(thickness: float, density: float, youngs_modulus: float, speed: float) -> float:
    """Upper bound of the inertial creping force F_m = h V_in sqrt(rho E), eq. 2.22 (N/m)."""
    return float(thickness * speed * np.sqrt(density * youngs_modulus))


def maximum_creping_force(
    youngs_modulus: float, thickness: float, mode_II_energy: float, density: float,
    speed: float, alpha: float = ALPHA_THESIS,
) -> float:
    """F_m = sqrt(2 E h G_IIC) + alpha h V_in sqrt(rho E), eq. 2.23 (N/m)."""
    return adhesion_force(youngs_modulus, thickness, mode_II_energy) + alpha * inertia_force(
        thickness, density, youngs_modulus, speed
    )


def fitted_alpha(
    force: float, youngs_modulus: float, thickness: float, mode_II_energy: float,
    density: float, speed: float,
) -> float:
    """The alpha of eq. 2.23 that reproduces a measured maximum force."""
    return (force - adhesion_force(youngs_modulus, thickness, mode_II_energy)) / inertia_force(
        thickness, density, youngs_modulus, speed
    )


@dataclass
class CrepeAnalysis:
    """Scalar results and the crepe profile of a run (SI units)."""

    profile_s: np.ndarray  # coordinate along the blade face (m)
    profile_z: np.ndarray  # crepe height above the blade face (m)
    wavenumber: np.ndarray  # 1/m
    spectrum: np.ndarray  # single-sided amplitude spectrum (m)
    wavelength: float  # dominant crepe wavelength (m), nan if none
    amplitude: float  # amplitude of the dominant component (m), nan if none
    creping_force_mean: float  # mean over the run after first contact (N/m)
    creping_force_max: float  # largest record-interval mean (N/m)
    first_stage_force_max: float  # maximum before the first buckling drop (N/m)
    delamination_length_max: float  # m
    first_contact_time: float  # s, nan if the web never reached the blade

    def scalars(self) -> dict[str, float]:
        """The scalar fields."""
        return {k: v for k, v in asdict(self).items() if not isinstance(v, np.ndarray)}


def self_crossings(position: np.ndarray) -> int:
    """Number of pairs of non-adjacent segments of a chain that cross: 0 unless the web has
    passed through itself (a failure of the self-contact barrier)."""
    a = position[:-1, None, :]
    b = position[1:, None, :]
    c = position[None, :-1, :]
    d = position[None, 1:, :]

    def side(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (
            q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

    crossing = (side(a, b, c) * side(a, b, d) < 0.0) & (side(c, d, a) * side(c, d, b) < 0.0)
    n = position.shape[0] - 1
    index = np.arange(n)
    far = np.abs(index[:, None] - index[None, :]) > 1
    return int(np.count_nonzero(np.triu(crossing & far)))


def first_stage_maximum(
    force: np.ndarray, delamination: np.ndarray, drop: float = 0.9
) -> float:
    """Largest force of the first stage (Fig. 2.7): up to the first fall below ``drop`` x the
    running maximum once delamination has begun, i.e. the onset of buckling. (The impact
    ringing before any bond fails is part of the first stage; the collisions of the
    buckling web with the blade afterwards can spike above the plateau and are not.)"""
    running = np.maximum.accumulate(force)
    fallen = np.nonzero((delamination > 0.0) & (force < drop * running))[0]
    end = fallen[0] if fallen.size else force.size
    return float(running[end - 1]) if end > 0 else 0.0


def crepe_profile(
    position: np.ndarray, bonded: np.ndarray, tip: np.ndarray, direction: np.ndarray,
    normal: np.ndarray, spacing: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Upper envelope z(s) of the debonded web above the blade face, sampled every a0.

    s runs along the face from the tip, z is the distance from the face into the pocket;
    where folds overlap the envelope keeps the outermost layer."""
    rel = position[~bonded] - tip
    s = rel @ direction
    z = rel @ normal
    keep = (s >= 0.0) & (z >= 0.0)
    s, z = s[keep], z[keep]
    if s.size < 4:
        return np.zeros(0), np.zeros(0)
    edges = np.arange(s.min(), s.max() + spacing, spacing)
    index = np.clip(np.digitize(s, edges) - 1, 0, edges.size - 1)
    envelope = np.full(edges.size, np.nan)
    np.fmax.at(envelope, index, z)
    filled = ~np.isnan(envelope)
    centres = edges + 0.5 * spacing
    return centres, np.interp(centres, centres[filled], envelope[filled])


PADDING = 16  # zero-padding factor of the FFT: the peak is located between the raw bins


def dominant_wave(s: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Amplitude spectrum of z(s) and its dominant (wavelength, amplitude), by FFT.

    The profile holds only a few folds, so the raw FFT bins (L, L/2, L/3, ...) are too coarse
    for a wavelength: the detrended profile is zero-padded PADDING times and the peak,
    searched among wavelengths of at most 2/3 of the profile length (1.5 periods), is refined
    by a parabola through its three samples. Amplitude: 2 |Z(k)| / n, n the profile samples."""
    if s.size < 8:
        return np.zeros(0), np.zeros(0), float("nan"), float("nan")
    step = s[1] - s[0]
    detrended = z - np.polyval(np.polyfit(s, z, 1), s)
    size = PADDING * s.size
    spectrum = 2.0 * np.abs(np.fft.rfft(detrended, size)) / s.size
    wavenumber = np.fft.rfftfreq(size, step)
    allowed = np.nonzero(wavenumber >= 1.5 / (s.size * step))[0]
    peak = allowed[int(np.argmax(spectrum[allowed]))]
    if peak == allowed[0] and spectrum[peak - 1] > spectrum[peak]:
        # still rising towards longer waves: no crepe wavelength within the profile
        return wavenumber, spectrum, float("nan"), float("nan")
    if 0 < peak < spectrum.size - 1:
        left, centre, right = spectrum[peak - 1 : peak + 2]
        curvature = left - 2.0 * centre + right
        shift = 0.5 * (left - right) / curvature if curvature < 0.0 else 0.0
        shift = min(max(shift, -0.5), 0.5)
        k = wavenumber[peak] + shift * (wavenumber[1] - wavenumber[0])
        amplitude = centre - 0.25 * (left - right) * shift
    else:
        k, amplitude = wavenumber[peak], spectrum[peak]
    return wavenumber, spectrum, float(1.0 / k), float(amplitude)


def fold_height(s: np.ndarray, z: np.ndarray) -> float:
    """Half the peak-to-valley height of the detrended profile z(s) (m), as
    :func:`dominant_wave` detrends it: how tall the folds are, whether or not a period fits
    in the profile (nan for a profile too short for a spectrum)."""
    if s.size < 8:
        return float("nan")
    detrended = z - np.polyval(np.polyfit(s, z, 1), s)
    return float(0.5 * np.ptp(detrended))


def analyse(result: RunResult) -> CrepeAnalysis:
    """Force statistics, delamination, crepe profile and spectrum of a run."""
    force = result.creping_force
    touched = np.nonzero(force > 0.0)[0]
    first = touched[0] if touched.size else None
    s, z = crepe_profile(
        result.final_position, result.final_bonded, result.blade_tip, result.blade_direction,
        result.blade_normal, result.scene.rest_spacing,
    )
    wavenumber, spectrum, wavelength, amplitude = dominant_wave(s, z)
    return CrepeAnalysis(
        profile_s=s, profile_z=z, wavenumber=wavenumber, spectrum=spectrum,
        wavelength=wavelength, amplitude=amplitude,
        creping_force_mean=float(force[first:].mean()) if first is not None else 0.0,
        creping_force_max=float(force.max()) if force.size else 0.0,
        first_stage_force_max=first_stage_maximum(force, result.delamination_length),
        delamination_length_max=float(result.delamination_length.max(initial=0.0)),
        first_contact_time=float(result.time[first]) if first is not None else float("nan"),
    )
