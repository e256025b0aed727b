"""Figures of a stored run (matplotlib, Agg): web snapshots, traces, spectrum, energy, GIF.

Every function of a run takes a :class:`~crepe_model.results.RunData` (from
:func:`~crepe_model.results.load_run`) or the :class:`~crepe_model.api.Run` that
:func:`crepe_model.run` returns (converted in memory, nothing written:
:func:`~crepe_model.results.as_run_data`) and an output directory, writes its files and returns
their paths. Figures are drawn with the object-oriented API on an Agg canvas (no pyplot
state, no display needed).
"""

from __future__ import annotations

import functools
import math
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from matplotlib.ticker import MaxNLocator

from .compare import STRESS, TENSION, fit_rise, stop_load
from .integrator import ENERGY_ROLES
from .results import (
    ANIMATION,
    FOLDS_WITHOUT_PERIOD,
    RUN_FIGURES,
    RunData,
    as_run_data,
    energy_balance,
    folds_without_period,
    profile_fold_height,
)
from .tensile import initial_fit

if TYPE_CHECKING:
    from .api import Run

Plotter = TypeVar("Plotter", bound=Callable[..., Any])


def takes_run(plot: Plotter) -> Plotter:
    """Let a function of a :class:`RunData` take a ``Run`` as well (its first argument,
    converted in memory by :func:`~crepe_model.results.as_run_data`)."""

    @functools.wraps(plot)
    def wrapper(data: RunData | Run, *args: Any, **kwargs: Any) -> Any:
        return plot(as_run_data(data), *args, **kwargs)

    return wrapper  # type: ignore[return-value]

__all__ = [
    "animate",
    "plot_all",
    "plot_energy",
    "plot_inhomogeneity",
    "plot_snapshots",
    "plot_spectrum",
    "plot_traces",
    "snapshot_indices",
    "zoom_window",
]

MM = 1e3  # m -> mm
US = 1e6  # s -> us
BLADE_THICKNESS = 300e-6  # drawn blade thickness, m
UPSTREAM = 2e-3  # fallback window: this much web upstream of the tip, m
BONDED_COLOUR = "tab:blue"
DEBONDED_COLOUR = "tab:red"
UPPER_LAYER_COLOUR = "0.55"  # upper layers: on the bottom layer, never on the Yankee
FAILED_BOND_COLOUR = "tab:orange"
YANKEE_COLOUR = "0.8"
BLADE_COLOUR = "0.35"
DPI = 120


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path, dpi: int = DPI) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


# --------------------------------------------------------------------------- web geometry


@dataclass(frozen=True)
class Window:
    """Axes limits in m."""

    x0: float
    x1: float
    y0: float
    y1: float

    @property
    def aspect(self) -> float:
        """Height / width."""
        return (self.y1 - self.y0) / max(self.x1 - self.x0, 1e-300)


def _blade(data: RunData) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    blade = data.blade
    tip = np.asarray(blade.get("tip", (0.0, 0.0)), dtype=float)
    u = np.asarray(blade.get("direction", (0.0, 1.0)), dtype=float)
    n = np.asarray(blade.get("normal", (-1.0, 0.0)), dtype=float)
    return tip, u, n, float(blade.get("edge_length", 3.5e-3))


@takes_run
def blade_polygon(data: RunData | Run, thickness: float = BLADE_THICKNESS) -> np.ndarray:
    """Corners (4, 2) of the drawn blade: the face from the tip along ``direction`` for
    ``edge_length``, the body ``thickness`` deep on the side opposite to ``normal``."""
    tip, u, n, length = _blade(data)
    length = length if length > 0 else 3.5e-3
    back = -thickness * n
    return np.array([tip, tip + length * u, tip + length * u + back, tip + back])


def snapshot_indices(count: int, panels: int = 6) -> np.ndarray:
    """Up to ``panels`` snapshot indices evenly spaced over ``count`` snapshots."""
    if count <= 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.rint(np.linspace(0, count - 1, min(panels, count))).astype(int))


@takes_run
def zoom_window(data: RunData | Run, indices: np.ndarray | None = None) -> Window:
    """Fixed window around the blade tip holding the debonded web of the given snapshots
    (all by default); without debonded particles, the ``UPSTREAM`` m upstream of the tip.
    The window never reaches further than ``edge_length + UPSTREAM`` from the tip."""
    tip, _, _, length = _blade(data)
    reach = max(length, 0.0) + UPSTREAM
    pos = np.asarray(data.snapshot_position)
    bonded = np.asarray(data.snapshot_bonded, dtype=bool)
    if indices is None:
        indices = np.arange(pos.shape[0])
    if pos.size and len(indices):
        free = pos[indices][~bonded[indices]]
        free = free[np.all(np.isfinite(free), axis=1)]
        free = np.clip(free, tip - reach, tip + reach)
    else:
        free = np.zeros((0, 2))
    thickness = float(data.scene.get("web", {}).get("thickness", 50e-6))
    if free.shape[0]:
        x0, y0 = np.minimum(free.min(axis=0), tip)
        x1, y1 = np.maximum(free.max(axis=0), tip)
        x1 = max(x1, tip[0] + BLADE_THICKNESS)
    else:
        x0, x1 = tip[0] - UPSTREAM, tip[0] + BLADE_THICKNESS
        y0, y1 = min(tip[1], 0.0), max(tip[1], 0.0) + 0.25 * UPSTREAM
    margin = max(0.08 * max(x1 - x0, y1 - y0), 4.0 * thickness, 50e-6)
    y0 = min(y0, 0.0)
    return Window(x0 - margin, x1 + margin, y0 - max(margin, 2.0 * thickness), y1 + margin)


def chains_apart(pos: np.ndarray, layers: int) -> np.ndarray:
    """Positions with a NaN row between the layers, so one line draws each layer apart."""
    if layers <= 1:
        return pos
    gap = np.full((1, 2), np.nan)
    parts = np.split(pos, layers)
    return np.concatenate([p for part in parts for p in (part, gap)][:-1])


@takes_run
def layer_count(data: RunData | Run) -> int:
    """The layers of a run's web (1 without [layers])."""
    return int(data.scene.get("layers", {}).get("count", 1))


@dataclass(frozen=True)
class FailedBonds:
    """The inter-layer bonds of a multi-layer run (Sec. 3.7): their lower and upper particles,
    and which have failed by each snapshot (S, bonds)."""

    lower: np.ndarray
    upper: np.ndarray
    failed: np.ndarray


@takes_run
def failed_bonds(data: RunData | Run) -> FailedBonds | None:
    """Which inter-layer bonds have failed by each snapshot, by the run's own bond law
    (eq. 3.7, :func:`~crepe_model.effects.interlayer.apply_interlayer`) on the snapshots'
    positions, from the bonds at rest; a bond once failed stays failed. None with one layer.
    (A bond that opened past its critical separation between two snapshots and closed again
    is missed.)"""
    layers = layer_count(data)
    if layers <= 1:
        return None
    from .effects.interlayer import apply_interlayer
    from .effects.ledger import SIZE
    from .scene import scene_from_dict
    from .system import initial_shape, interlayer_bonds, stacked, web_chain

    scene = scene_from_dict(data.scene, in_si=True)
    bottom, _ = initial_shape(scene, web_chain(scene))
    bonds = interlayer_bonds(scene, stacked(bottom, scene.web.thickness, layers),
                             bottom.shape[0], layers)
    positions = np.asarray(data.snapshot_position, dtype=float)
    scratch_force, scratch_ledger = np.zeros(positions.shape[1:]), np.zeros(SIZE)
    failed = np.zeros((positions.shape[0], bonds.lower.size), dtype=bool)
    for index, pos in enumerate(positions):
        apply_interlayer(bonds, np.ascontiguousarray(pos), scratch_force, scratch_ledger)
        failed[index] = bonds.broken.astype(bool)
    return FailedBonds(bonds.lower, bonds.upper, failed)


class WebArtist:
    """The drawing of one snapshot panel: Yankee band, blade, web line and particles; with
    [layers] the upper layers apart from the bottom one (only it adheres to the Yankee) and
    the failed inter-layer bonds (``bonds``, :func:`failed_bonds`) marked between them."""

    def __init__(self, ax: Axes, data: RunData, window: Window, legend: bool = False,
                 bonds: FailedBonds | None = None) -> None:
        self.ax = ax
        self.data = data
        self.bonds = bonds
        self.layers = layer_count(data)
        ax.axhspan(window.y0 * MM, 0.0, color=YANKEE_COLOUR, zorder=0)
        ax.axhline(0.0, color="0.5", lw=0.6, zorder=0.5)
        ax.text(window.x0 * MM, window.y0 * MM, "  Yankee", ha="left", va="bottom",
                fontsize=7, color="0.3", zorder=1)
        ax.add_patch(Polygon(blade_polygon(data) * MM, closed=True, facecolor=BLADE_COLOUR,
                             edgecolor="k", lw=0.6, zorder=2))
        (self.line,) = ax.plot([], [], color="0.3", lw=0.6, zorder=3)
        self.bonded = ax.scatter([], [], s=5, color=BONDED_COLOUR, zorder=4, label="bonded",
                                 linewidths=0)
        self.free = ax.scatter([], [], s=5, color=DEBONDED_COLOUR, zorder=5, label="debonded",
                               linewidths=0)
        layered = self.layers > 1
        self.upper = ax.scatter([], [], s=5, color=UPPER_LAYER_COLOUR, zorder=4, linewidths=0,
                                label="upper layers (not on the Yankee)" if layered else None)
        self.failed = ax.scatter([], [], s=14, marker="x", color=FAILED_BOND_COLOUR, zorder=6,
                                 linewidths=0.9,
                                 label="failed inter-layer bond" if layered else None)
        ax.set_xlim(window.x0 * MM, window.x1 * MM)
        ax.set_ylim(window.y0 * MM, window.y1 * MM)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        if legend:
            ax.legend(loc="upper left", fontsize=7, markerscale=2, frameon=True)

    def show(self, index: int) -> None:
        """Draw snapshot ``index``."""
        pos = np.asarray(self.data.snapshot_position[index]) * MM
        bottom = pos.shape[0] // self.layers  # only the bottom layer adheres to the Yankee
        bonded = np.asarray(self.data.snapshot_bonded[index], dtype=bool)[:bottom]
        line = chains_apart(pos, self.layers)
        self.line.set_data(line[:, 0], line[:, 1])
        self.bonded.set_offsets(pos[:bottom][bonded].reshape(-1, 2))
        self.free.set_offsets(pos[:bottom][~bonded].reshape(-1, 2))
        self.upper.set_offsets(pos[bottom:].reshape(-1, 2))
        title = f"t = {self.data.snapshot_time[index] * US:.2f} us"
        if self.bonds is not None:
            failed = self.bonds.failed[index]
            ends = pos[self.bonds.lower[failed]] + pos[self.bonds.upper[failed]]
            self.failed.set_offsets(0.5 * ends.reshape(-1, 2))
            title += f", {failed.mean():.0%} of the inter-layer bonds failed"
        self.ax.set_title(title, fontsize=9)

    @property
    def moving(self) -> tuple:
        """The artists a new snapshot redraws."""
        return (self.line, self.bonded, self.free, self.upper, self.failed, self.ax.title)


def _message(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)
    ax.set_xticks([])
    ax.set_yticks([])


# --------------------------------------------------------------------------- figures


@takes_run
def plot_snapshots(data: RunData | Run, out_dir: Path, panels: int = 6) -> list[Path]:
    """Web shape at evenly spaced snapshot times near the blade tip -> ``snapshots.png``."""
    path = Path(out_dir) / "snapshots.png"
    indices = snapshot_indices(len(data.snapshot_time), panels)
    if indices.size == 0:
        fig = _figure(6, 3)
        _message(fig.add_subplot(), "no snapshots recorded")
        return [_save(fig, path)]
    window = zoom_window(data)
    bonds = failed_bonds(data)
    cols = 1 if window.aspect < 0.35 else 2 if window.aspect < 1.2 else 3
    rows = math.ceil(indices.size / cols)
    width = 5.5 * cols if cols == 1 else 4.0 * cols
    panel_h = min(max((width / cols) * window.aspect, 1.2), 5.0) + 0.8
    fig = _figure(width, rows * panel_h)
    for k, index in enumerate(indices):
        ax = fig.add_subplot(rows, cols, k + 1)
        WebArtist(ax, data, window, legend=k == 0, bonds=bonds).show(int(index))
    fig.tight_layout()
    return [_save(fig, path)]


@takes_run
def plot_traces(data: RunData | Run, out_dir: Path) -> list[Path]:
    """Creping force (N/m) and delamination length (mm) vs time (us) -> ``traces.png``."""
    fig = _figure(6.5, 5.0)
    top, bottom = fig.subplots(2, 1, sharex=True)
    t = np.asarray(data.time) * US
    peak = data.observables.get("creping_force_peak")
    if peak is not None and peak.size == t.size:
        top.plot(t, peak, color="0.7", lw=0.6, label="interval peak")
    force = data.observables.get("creping_force", np.zeros_like(t))
    top.plot(t, force, color="tab:blue", lw=1.0, label="interval mean")
    top.set_ylabel("creping force (N/m)")
    top.legend(fontsize=8)
    length = data.observables.get("delamination_length", np.zeros_like(t))
    bottom.plot(t, np.asarray(length) * MM, color="tab:red", lw=1.0)
    bottom.set_ylabel("delamination length (mm)")
    bottom.set_xlabel("time (us)")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return [_save(fig, Path(out_dir) / "traces.png")]


def _finite(value: object) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan
    return number if math.isfinite(number) else math.nan


@takes_run
def plot_spectrum(data: RunData | Run, out_dir: Path) -> list[Path]:
    """Crepe profile z(s) and its amplitude spectrum -> ``spectrum.png``.

    The spectrum is drawn against the wavenumber 1/lambda (crepes per mm); the dominant
    wavelength of the analysis is marked at 1/lambda.
    """
    a = data.analysis
    s = np.asarray(a.get("profile_s", np.zeros(0)), dtype=float)
    z = np.asarray(a.get("profile_z", np.zeros(0)), dtype=float)
    k = np.asarray(a.get("wavenumber", np.zeros(0)), dtype=float)
    amp = np.asarray(a.get("spectrum", np.zeros(0)), dtype=float)
    wavelength = _finite(a.get("wavelength"))
    amplitude = _finite(a.get("amplitude"))
    fig = _figure(6.5, 5.0)
    top, bottom = fig.subplots(2, 1)
    ok_profile = s.size > 1 and s.size == z.size and np.isfinite(z).any()
    if ok_profile:
        top.plot(s * MM, z * MM, color="tab:blue", lw=1.0)
        top.set_xlabel("s along the blade face (mm)")
        top.set_ylabel("crepe height z (mm)")
        if not math.isnan(amplitude):
            top.set_title(f"amplitude = {amplitude * MM:.3g} mm", fontsize=9)
        top.grid(alpha=0.3)
    else:
        _message(top, "no crepe formed")
    ok_spectrum = k.size > 1 and k.size == amp.size and np.isfinite(amp).any()
    if ok_spectrum:
        bottom.plot(k / MM, amp * MM, color="tab:blue", lw=1.0)
        if not math.isnan(wavelength) and wavelength > 0:
            bottom.axvline(1.0 / (wavelength * MM), color="tab:red", ls="--", lw=1.0,
                           label=f"dominant wavelength {wavelength * MM:.3g} mm")
            bottom.legend(fontsize=8)
        else:
            bottom.set_title(no_wavelength_title(data), fontsize=8)
        bottom.set_xlabel("wavenumber 1/wavelength (crepes per mm)")
        bottom.set_ylabel("amplitude (mm)")
        bottom.grid(alpha=0.3)
    else:
        _message(bottom, "no crepe formed" if not ok_profile else "no spectrum")
    fig.tight_layout()
    return [_save(fig, Path(out_dir) / "spectrum.png")]


def no_wavelength_title(data: RunData) -> str:
    """Why the spectrum has no dominant wavelength: no crepe formed, or folds tall enough for
    a crepe that are further apart than a period the profile can tell."""
    height = profile_fold_height(data.analysis)
    thickness = float(data.scene.get("web", {}).get("thickness", math.nan))
    if not folds_without_period(None, height, thickness):
        return "no crepe formed: no dominant wavelength within the profile"
    return textwrap.fill(f"no wavelength: folds {height * MM:.2g} mm tall "
                         f"({height / thickness:.2g} h): {FOLDS_WITHOUT_PERIOD}", 100)


ROLE_STYLES = {"stored": "-", "dissipated": "--", "work": ":", "internal": "-."}


@takes_run
def plot_energy(data: RunData | Run, out_dir: Path) -> list[Path]:
    """Energy ledger terms vs time and the balance residual -> ``energy.png``."""
    fig = _figure(9.0, 6.0)
    top, bottom = fig.subplots(2, 1, sharex=True)
    t = np.asarray(data.time) * US
    terms = tuple(ENERGY_ROLES)
    colours = colormaps["tab20"].colors  # a colour of its own for each term
    for name, values in data.energies.items():
        values = np.asarray(values)
        if values.size != t.size or not np.any(values):
            continue
        colour = colours[terms.index(name) % len(colours)] if name in terms else "k"
        top.plot(t, values, ls=ROLE_STYLES.get(ENERGY_ROLES.get(name), "-."), color=colour,
                 lw=1.0, label=name)
    top.set_ylabel("energy (J)")
    top.set_title("stored (solid), dissipated (dashed), work (dotted); internal, not in the "
                  "balance (dash-dot)", fontsize=9)
    if top.lines:  # beside the curves, not over them
        top.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    residual = energy_balance(data.energies)
    if residual.size == t.size and t.size:
        bottom.plot(t, residual, color="k", lw=1.0)
    bottom.axhline(0.0, color="0.6", lw=0.6)
    bottom.set_ylabel("balance residual (J)")
    bottom.set_xlabel("time (us)")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return [_save(fig, Path(out_dir) / "energy.png")]


ANIMATION_FRAMES = 80
"""Frames of ``crepe.gif`` at most: a run with more snapshots shows that many of them, evenly
spaced (:func:`animation_note` says so)."""


def animation_note(snapshots: int, max_frames: int = ANIMATION_FRAMES) -> str | None:
    """The line saying that ``crepe.gif`` shows only some of a run's ``snapshots``; None when
    it shows them all."""
    frames = snapshot_indices(snapshots, max(int(max_frames), 1)).size
    if frames >= snapshots:
        return None
    return (f"{ANIMATION} shows {frames} of the {snapshots} snapshots, evenly spaced (about one "
            f"in {snapshots / frames:.3g}); run.h5 holds them all")


@takes_run
def animate(data: RunData | Run, out_dir: Path, max_frames: int = ANIMATION_FRAMES,
            fps: int = 10) -> list[Path]:
    """GIF of the web near the blade over the snapshots (fixed axes) -> ``crepe.gif``, at
    most ``max_frames`` of them, evenly spaced. The axes, the Yankee and the blade are drawn
    once; each frame redraws only the web and the time over them (blitting)."""
    path = Path(out_dir) / ANIMATION
    path.parent.mkdir(parents=True, exist_ok=True)
    indices = snapshot_indices(len(data.snapshot_time), max(int(max_frames), 1))
    window = zoom_window(data)
    width = 6.0
    height = min(max(width * window.aspect, 2.0), 6.0) + 0.9
    fig = _figure(width, height)
    fig.set_dpi(90)
    ax = fig.add_subplot()
    canvas = fig.canvas
    if indices.size == 0:
        _message(ax, "no snapshots recorded")
        canvas.draw()
        frames = [np.asarray(canvas.buffer_rgba())[..., :3].copy()]
    else:
        artist = WebArtist(ax, data, window, legend=True,  # its web empty until shown
                           bonds=failed_bonds(data))
        ax.set_title("t = 0.00 us", fontsize=9)  # the layout keeps room for the time
        fig.tight_layout()
        ax.title.set_visible(False)
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
        ax.title.set_visible(True)
        frames = []
        for index in indices:
            artist.show(int(index))
            canvas.restore_region(background)
            for item in artist.moving:
                ax.draw_artist(item)
            frames.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    images = paletted(frames)
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps),
                   loop=0)
    return [path]


def packed_rgb(rgb: np.ndarray) -> np.ndarray:
    """RGB (..., 3) uint8 as one 24-bit integer per pixel."""
    rgb = rgb.astype(np.uint32)
    return (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]


def unpacked_rgb(packed: np.ndarray) -> np.ndarray:
    """The inverse of :func:`packed_rgb`: (..., 3) int32 channels."""
    return np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255],
                    axis=-1).astype(np.int32)


def paletted(frames: list[np.ndarray]):
    """GIF frames from RGB arrays, on one palette: the 256 commonest colours of every eighth
    frame, exactly (the background stays pure white); a colour outside it takes the nearest."""
    from PIL import Image

    sample = np.stack(frames[:: max(len(frames) // 8, 1)])
    colours, counts = np.unique(packed_rgb(sample), return_counts=True)
    palette = unpacked_rgb(colours[np.argsort(counts)[::-1][:256]])
    entries = palette.astype(np.uint8).ravel().tolist()
    images = []
    for frame in frames:
        present, inverse = np.unique(packed_rgb(frame), return_inverse=True)
        distance = ((unpacked_rgb(present)[:, None, :] - palette[None, :, :]) ** 2).sum(axis=2)
        index = distance.argmin(axis=1).astype(np.uint8)[inverse].reshape(frame.shape[:2])
        image = Image.fromarray(index, mode="P")
        image.putpalette(entries)
        images.append(image)
    return images


INHOMOGENEITY = (  # scene table, stored property, its label, factor to the shown unit
    ("basis_weight_variation", "basis_weight", "basis weight (g/m2)", 1e3),
    ("adhesive.variation", "mode_I_energy", "G_IC (N/m)", 1.0),
    ("forming_fabric", "rest_position", "height on the forming fabric (um)", 1e6),
)


def _has_table(scene: dict, table: str) -> bool:
    """Whether the resolved scene dict holds ``table`` ("adhesive.variation": nested)."""
    head, _, nested = table.partition(".")
    content = scene.get(head)
    return isinstance(content, dict) and (not nested or isinstance(content.get(nested), dict))


def colour_limits(values: np.ndarray) -> tuple[float, float]:
    """The colour range of ``values``; one value (a variation of amplitude 0) is shown as
    the middle of +-5% of it, not on a bar of zero span."""
    low, high = float(np.min(values)), float(np.max(values))
    if high - low > 1e-9 * max(abs(low), abs(high)):
        return low, high
    half = 0.05 * abs(high) or 1.0
    return high - half, high + half


@takes_run
def plot_inhomogeneity(data: RunData | Run, out_dir: Path) -> list[Path]:
    """Where the crepe formed against what the scene varies along the web (Chapter 4): the
    final web on the blade in face coordinates (s along the face from the tip, z into the
    pocket, as the profile of Sec. 2.3.4), each particle of the bottom layer coloured by its
    basis weight (Sec. 4.3), G_IC (eq. 4.1) or height on the forming fabric (Sec. 4.2) ->
    ``inhomogeneity.png``. Nothing for a homogeneous web or a run file without them."""
    shown = [(name, label, scale) for table, name, label, scale in INHOMOGENEITY
             if _has_table(data.scene, table) and name in data.properties]
    if not shown:
        return []
    layers = data.scene.get("layers", {}).get("count", 1)
    n = data.final_position.shape[0] // layers
    tip, along, normal, _ = _blade(data)
    rel = np.asarray(data.final_position[:n]) - tip
    s, z = rel @ along, rel @ normal
    keep = ~np.asarray(data.final_bonded[:n], dtype=bool) & (s >= 0.0)
    fig = _figure(7.5, 2.3 * len(shown) + 0.4)
    rows = [fig.add_subplot(len(shown), 1, row + 1) for row in range(len(shown))]
    rows[-1].set_xlabel("s, along the blade face from the tip (mm)")
    for ax, (name, label, scale) in zip(rows, shown, strict=True):
        values = np.asarray(data.properties[name])[:n]
        values = values[:, 1] if values.ndim == 2 else values
        if not keep.any():
            _message(ax, "no debonded web on the blade")
            continue
        ax.plot(np.where(keep, s, np.nan) * MM, np.where(keep, z, np.nan) * MM, color="0.7",
                lw=0.5, zorder=1)
        shown_values = values[keep] * scale
        low, high = colour_limits(shown_values)
        points = ax.scatter(s[keep] * MM, z[keep] * MM, c=shown_values, s=6, cmap="viridis",
                            vmin=low, vmax=high, linewidths=0, zorder=2)
        fig.colorbar(points, ax=ax, label=label + (" (uniform)" if low < shown_values.min()
                                                   else ""), pad=0.01)
        ax.axhline(0.0, color=BLADE_COLOUR, lw=1.5, zorder=0)
        ax.set_ylabel("z (mm)")
        ax.set_title(f"final crepe on the blade face (z exaggerated), coloured by {label}",
                     fontsize=9)
    fig.tight_layout()
    return [_save(fig, Path(out_dir) / "inhomogeneity.png")]


@takes_run
def plot_all(data: RunData | Run, out_dir: Path) -> list[Path]:
    """All figures and the animation; returns the written paths. A figure of
    :data:`RUN_FIGURES` this run does not draw (tensile.png of a run without a tensile test)
    is removed, not left from a run saved there before."""
    out_dir = Path(out_dir)
    paths: list[Path] = []
    for make in (plot_snapshots, plot_traces, plot_spectrum, plot_energy, plot_tensile,
                 plot_inhomogeneity, animate):
        paths.extend(make(data, out_dir))
    for name in RUN_FIGURES:
        if out_dir / name not in paths:
            (out_dir / name).unlink(missing_ok=True)
    return paths


@takes_run
def plot_tensile(data: RunData | Run, out_dir: Path) -> list[Path]:
    """The virtual tensile test: stress-strain curve (Figs. 3.6-3.8) and the sheet before and
    after it (Fig. 3.5d). Nothing when the run had no [tensile_test]."""
    test = data.tensile
    if not test:
        return []
    strain = np.asarray(test["strain"])
    stress = np.asarray(test["stress"])
    fig = _figure(6.0, 7.0)
    top = fig.add_subplot(2, 1, 1)
    top.plot(strain * 100.0, stress / 1e6, "-", color="tab:blue", lw=1.2)
    # the line the initial modulus was fitted as, over the samples it was fitted to
    _, intercept, count = initial_fit(strain, stress, fit_rise(data.scene, STRESS))
    fitted = strain[:count]
    top.plot(fitted * 100.0, (intercept + test["initial_modulus"] * fitted) / 1e6, "k--",
             lw=0.9, label=f"initial modulus {test['initial_modulus'] / 1e6:.3g} MPa (fit)")
    if np.isfinite(test["inflection_strain"]):
        top.axvline(test["inflection_strain"] * 100.0, color="0.6", ls=":", lw=0.8,
                    label="inflection (first minimum of the tangent modulus)")
    stop = stop_load(data.scene, STRESS)
    top.axvline(test["stretch"] * 100.0, color="tab:red", lw=0.8,
                label=f"stretch {test['stretch'] * 100:.3g}% at the stop load {stop / 1e6:.3g} "
                f"MPa ({stop_load(data.scene, TENSION):.3g} N/m)")
    # from 0, or from the residual compression the held relaxation left at zero strain
    top.set_ylim(min(0.0, 1.1 * stress.min() / 1e6), 1.1 * stress.max() / 1e6)
    top.axhline(0.0, color="0.6", lw=0.6)
    top.set_xlabel("strain (%)")
    top.set_ylabel("stress (MPa)")
    top.legend(fontsize=8)
    top.grid(alpha=0.3)
    bottom = fig.add_subplot(2, 1, 2)
    before = np.asarray(test["relaxed_position"]) * MM
    after = np.asarray(test["stretched_position"]) * MM
    lift = 1.5 * max(np.ptp(before[:, 1]), np.ptp(after[:, 1]), 0.05)
    bottom.plot(before[:, 0], before[:, 1] - before[:, 1].min() + lift, lw=0.8,
                label="relaxed creped sheet")
    bottom.plot(after[:, 0], after[:, 1] - after[:, 1].min(), lw=0.8, label="after the test")
    bottom.set_aspect("equal")
    bottom.set_xlabel("x (mm)")
    bottom.set_ylabel("y (mm), offset")
    bottom.legend(fontsize=8, loc="upper right")
    return [_save(fig, Path(out_dir) / "tensile.png")]


def plot_cantilever(details: dict, reference_stiffness: float, path: Path) -> Path:
    """Load against tip deflection (Fig. B.2) with the elastic line P = 3 E I delta / L^3 and
    the elasto-plastic beam past first yield."""
    deflection = np.asarray(details["deflection"])
    load = np.asarray(details["load"])
    fig = _figure(5.0, 3.8)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(deflection * MM, load, "o-", ms=3, lw=1.0, label="particle model")
    ax.plot(deflection * MM, reference_stiffness * deflection, "k--", lw=0.8,
            label="elastic beam, P = 3EI\u03b4/L\u00b3")
    ax.plot(deflection * MM, np.asarray(details["elastoplastic_load"]), "k-", lw=0.8,
            label="elasto-plastic beam (bilinear section, small deflections)")
    ax.axvline(details["yield_deflection"] * MM, color="0.6", lw=0.6, ls=":",
               label="first yield at the root")
    ax.set_xlabel("tip deflection \u03b4 (mm)")
    ax.set_ylabel("end load P (N per m width)")
    ax.set_ylim(0.0, 1.1 * max(load.max(), 1e-12))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, Path(path))


def plot_comparison(comparison: dict, path: Path) -> Path:
    """The simulated and the laboratory tensile curves (Fig. 5.4; every specimen), with the
    stretch at the stop load and the initial modulus (the laboratory's mean)."""
    stress = comparison["load"] == "stress"
    scale, unit = (1e-6, "MPa") if stress else (1.0, "N/m")
    fig = _figure(6.0, 4.2)
    ax = fig.add_subplot(1, 1, 1)
    figures = comparison["figures"]
    labs = comparison["laboratory"]
    curves = [("simulation", "tab:blue", comparison["simulated"], 1.4)]
    curves += [("laboratory", "tab:orange", lab, 0.9) for lab in labs]
    mean = f", mean of {len(labs)} specimens" if len(labs) > 1 else ""
    for k, (label, colour, curve, width) in enumerate(curves):
        ax.plot(curve.strain * 100.0, curve.load * scale, "-", color=colour, lw=width,
                alpha=1.0 if k < 2 else 0.6,
                label=None if k > 1 else f"{label}: initial modulus "
                f"{figures['initial_modulus'][label] * scale:.3g} {unit}"
                f"{mean if label == 'laboratory' else ''}")
    for label, colour in (("simulation", "tab:blue"), ("laboratory", "tab:orange")):
        stretch = figures["stretch"][label]
        if math.isfinite(stretch):
            ax.axvline(stretch * 100.0, color=colour, lw=0.7, ls=":")
    ax.axhline(comparison["stop_load"] * scale, color="0.5", lw=0.7, ls="--",
               label="stop load: each curve's stretch is read where it crosses it")
    end = comparison["simulated"]
    ax.plot(end.strain[-1] * 100.0, end.load[-1] * scale, "o", color="tab:blue", ms=4,
            label="simulation's end: its stop load, not a break\n(so its peak load and end "
            "strain are not compared)")
    ax.set_xlabel("strain (%)")
    ax.set_ylabel(f"{'stress' if stress else 'tension'} ({unit})")
    ax.set_xlim(left=0.0)
    lowest = min(float(np.min(curve.load)) for _, _, curve, _ in curves) * scale
    ax.set_ylim(bottom=min(0.0, 1.1 * lowest))  # a held sheet starts in compression
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, Path(path))


def plot_impact(impacts: dict[str, dict[str, float]], path: Path) -> Path:
    """Grouped bars of the impact factors (Tables 2.1 and 3.1)."""
    keys = list(impacts)
    outputs = sorted({o for row in impacts.values() for o in row})
    fig = _figure(6.5, 3.8)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / max(len(outputs), 1)
    for k, output in enumerate(outputs):
        heights = [100.0 * impacts[key].get(output, np.nan) for key in keys]
        ax.bar(np.arange(len(keys)) + k * width, heights, width, label=output)
        for x, height in zip(np.arange(len(keys)) + k * width, heights, strict=True):
            if np.isnan(height):  # no pair of points for it: not an impact of 0
                ax.text(x, 0.0, "n/a", rotation=90, fontsize=6, ha="center", va="bottom",
                        color="0.4")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xticks(np.arange(len(keys)) + 0.4 - width / 2)
    ax.set_xticklabels(keys, fontsize=8)
    ax.set_ylabel("impact factor (%)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, Path(path))


TREND_UNITS = {"wavelength": (1e3, "mm"), "amplitude": (1e6, "um"),
               "creping_force_mean": (1.0, "N/m"), "stretch": (100.0, "%"),
               "initial_modulus": (1e-6, "MPa")}
"""Sweep outputs: factor from SI to the plotted unit, and the unit."""


TREND_AXIS_UNITS = {"rad": (np.degrees(1.0), "deg"), "Pa": (1e-6, "MPa"), "m": (1e3, "mm"),
                    "m/s": (60.0, "m/min"), "kg/m^2": (1e3, "g/m^2"), "s": (1e6, "us")}
"""Varied keys' SI units: factor to the unit the trends are drawn in, and that unit."""


def key_unit(key: str) -> str:
    """The SI unit of a dotted scene key ("" for a plain number)."""
    from .scene import SCHEMA
    from .units import si_unit

    table, _, name = key.rpartition(".")
    field = SCHEMA[table].fields[name] if table in SCHEMA else None
    if field is None or field.dimension in ("integer", ""):
        return "-"
    return si_unit(field.dimension) or "-"


def plot_trends(series: dict[str, dict[str, list[tuple[str, list[float], list[float]]]]],
                path: Path, missing: dict[str, int] | None = None, points: int = 0) -> Path:
    """Each output against each varied key, a line per combination of the other keys (the
    sweep's trends, as Figs. 2.12-2.13 and 3.7-3.8 draw them); x in SI units (angles in
    degrees). ``missing``: per output, how many of the ``points`` have no value (not drawn),
    said at the foot of the figure."""
    keys = list(series)
    outputs = [o for o in TREND_UNITS if any(o in series[k] for k in keys)]
    fig = _figure(3.2 * max(len(keys), 1), 2.4 * max(len(outputs), 1))
    for column, key in enumerate(keys):
        # one colour per combination of the other keys down the column, and one legend
        labels = list(dict.fromkeys(label for lines in series[key].values()
                                    for label, _, _ in lines))
        colours = {label: f"C{i % 10}" for i, label in enumerate(labels)}
        x_factor, x_unit = TREND_AXIS_UNITS.get(key_unit(key), (1.0, key_unit(key)))
        for row, output in enumerate(outputs):
            factor, unit = TREND_UNITS[output]
            ax = fig.add_subplot(len(outputs), len(keys), row * len(keys) + column + 1)
            for label, x, y in series[key].get(output, []):
                ax.plot([x_factor * v for v in x], [factor * v for v in y], "o-", ms=3, lw=1,
                        color=colours[label])
            if row == len(outputs) - 1:
                ax.set_xlabel(f"{key} ({x_unit})", fontsize=7)
            if column == 0:
                ax.set_ylabel(f"{output} ({unit})", fontsize=7)
            ax.ticklabel_format(axis="x", useOffset=False, style="plain")
            ax.xaxis.set_major_locator(MaxNLocator(4))  # plain labels of small values are long
            ax.tick_params(labelsize=6)
            ax.grid(alpha=0.3)
            if row == 0 and len(labels) > 1:
                ax.legend([Line2D([], [], color=colours[label], marker="o", ms=3, lw=1)
                           for label in labels], labels, fontsize=5)
    gaps = [f"{output} {count}" for output, count in (missing or {}).items() if count]
    fig.tight_layout(rect=(0.0, 0.04 if gaps else 0.0, 1.0, 1.0))
    if gaps:
        fig.text(0.5, 0.005, textwrap.fill(f"of {points} points, without a value (not drawn): "
                                           + ", ".join(gaps), 120),
                 ha="center", va="bottom", fontsize=6)
    return _save(fig, Path(path))
