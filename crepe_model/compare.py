"""A virtual tensile test next to a laboratory one (Sec. 5.2, Table 5.1, Fig. 5.4).

The laboratory curve is a CSV file: a header row, then one row per sample. The strain and the
load are the columns so named (the first header holding the word "strain", else
"elongation", the first holding "stress" or "tension", else "load" or "force", as whole
words; without such names, the first column whose unit is a strain, and the first other one
whose unit is a stress or a tension, else the first two columns), each header naming its
unit in brackets or parentheses: ``strain [%]`` (or ``[1]``, ``(mm/mm)``) and either a stress,
``stress [MPa]``, or a tension per width, ``tension [N/m]``, the unit tissue tests report
(ISO 12625). Against a tension the simulated stress F/(w h) is compared as the tension
F/w = stress x h. Other columns are ignored. Rows after the highest load (the break) are left out.

The header is the row above the first row of numbers: rows above it (a tester's specimen
data) are passed over, and a row of units under a row of names, as Zwick's testXpert and
Instron's Bluehill write them (``Load`` over ``(N)``), is read as ``Load [N]``. A force alone
(``[N]``) names no strip width and an elongation in mm no gauge length: the refusal says to
write them as ``[N/50mm]`` and ``[mm/100mm]``.

The file may be what a tensile tester or a spreadsheet exports: UTF-8 (with or without a
byte-order mark), UTF-16 (Excel's "Unicode text") or Windows-1252, separated by commas,
semicolons or tabs; with semicolons or tabs a decimal comma is read as a decimal point
(``0,52;1,3``, a European locale's CSV). The separator is the first of tab, semicolon and
comma found in the header row.

Both curves go through the same definitions (:mod:`crepe_model.tensile`): the initial modulus
over the samples until the load has risen by 0.03 sigma_y (x h for a tension; a tenth of the
thesis's stop load, whatever the run's stop_stress_ratio), and the strain
at which the stop load (stop_stress_ratio x sigma_y, the thesis's stretch) is reached; then
the strain at the highest load (the laboratory's break) and that load, and the strain of the
inflection (Fig. 5.4: the first minimum of the tangent modulus, where the stiffness first
decreases and then increases), by the noise-aware rule of
:func:`crepe_model.tensile.inflection_strain` (the run's own, found after its grip's
start-up). A laboratory curve of more than LAB_BINS
samples is first averaged into LAB_BINS strain bins for its inflection; its initial
modulus, stretch and break (end strain and peak load: the tester's tensile strength) are read
from its own samples unless they scatter by more than NOISE_SHARE of the load rise, then from
finer bins (LAB_BINS bins over the whole curve would widen the fit window past the rise:
:func:`lab_samples`). Each curve's fit window, the strains and samples fitted, is reported
(:class:`FitWindow`).

A simulated curve that starts in compression (the relaxed sheet held at its ends) counts its
stretch from the held length, a laboratory's from zero load: the comparison then adds the
stretch counted from zero load, (1 + stretch)/(1 + zero_load_strain) - 1
(:func:`compressed_start`).

A laboratory stress is F/(w x the caliper the laboratory measured), the simulation's F/(w h)
with the scene's thickness: the two compare only where those are one thickness, so a stress
file is warned of; a tension per width needs no thickness. The laboratory's stretch is read
at its break (``end_strain``), the simulation's at its stop load: :func:`break_stop_ratio`
gives the stop_stress_ratio at the specimens' mean peak load. A specimen that breaks below
the run's stop load has no stretch:
:func:`reachable_stop_ratio` gives the stop_stress_ratio it would reach.

A grade is usually tested on several specimens (ISO 12625-4; the thesis's Fig. 5.4 repeats
each test ten times): given several files, each figure of the simulation is set against the
mean over the specimens, with their sample standard deviation.
"""

import codecs
import csv
import math
import re
import statistics
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .errors import CrepeError, SceneError, warn
from .tensile import (
    FIT_RISE,
    inflection_strain,
    initial_fit,
    initial_modulus,
    stop_strain,
    stretch_from_zero_load,
    zero_load_strain,
)
from .units import DIMENSIONLESS, to_si

STRESS = "[mass]/[length]/[time]**2"
TENSION = "[mass]/[time]**2"
FORCE = "[mass]*[length]/[time]**2"
LENGTH = "[length]"
UNIT_ROW_DIMENSIONS = (DIMENSIONLESS, STRESS, TENSION, FORCE, LENGTH, "[time]",
                       "[length]/[time]", "[mass]*[length]**2/[time]**2")
"""What the cells of a tester's row of units may be: strain, loads, extension, time, speed,
energy."""
LAB_BINS = 100
"""Strain bins the laboratory curve is averaged into before its inflection is found (and the
fewest a noisy one is averaged into for its other figures, :func:`lab_samples`)."""
FIT_SAMPLES = 4
"""The fewest samples :func:`crepe_model.tensile.initial_fit` fits (it takes four even where
fewer lie within the load rise)."""
NOISE_SHARE = 0.05
"""A laboratory curve whose samples scatter by at most this share of the fit's load rise is
read on its own samples; a noisier one on strain-bin means (:func:`lab_samples`)."""
PERCENT = 0.01
FRACTION_HINT = 0.01
"""A strain column in % that breaks below this strain (1 %) probably holds fractions:
creped tissue stretches 10-40 % before it breaks."""

_HEADER = re.compile(r"^\s*(.*?)\s*[\[(]\s*(.*?)\s*[\])]\s*$")


@dataclass
class Curve:
    """A tensile curve: strain (1) and load, in Pa (stress) or N/m (tension per width)."""

    strain: np.ndarray
    load: np.ndarray
    dimension: str  # STRESS or TENSION


@dataclass
class CurveFigures:
    """What a tensile curve tells, by the definitions of :mod:`crepe_model.tensile`."""

    initial_modulus: float  # Pa, or N/m for a tension
    stretch: float  # strain at the stop load (nan if the curve never reaches it)
    end_strain: float  # the curve's last strain (the lab's break; the simulation's stop)
    peak_load: float  # highest load (Pa or N/m; the simulation's is its stop load)
    inflection_strain: float  # nan if the curve has none


@dataclass
class FitWindow:
    """The samples a curve's initial modulus is fitted over
    (:func:`crepe_model.tensile.initial_fit`: from the first until the load has risen by the
    fit rise, at least FIT_SAMPLES)."""

    strain_from: float  # the first sample's strain
    strain_to: float  # the last fitted sample's strain
    samples: int  # how many were fitted
    averaged: bool  # they are strain-bin means, not the file's own samples


def column_unit(path: Path, header: str, dimensions: tuple[str, ...]) -> tuple[float, str]:
    """(factor to SI, dimension) of a header cell ``name [unit]`` whose unit has one of
    ``dimensions``."""
    match = _HEADER.match(header)
    if match is None:
        raise CrepeError(f"{path}: column {header!r}: name its unit in brackets, e.g. "
                         "'strain [%]' or 'stress [MPa]'")
    unit = match.group(2)
    unit = "1" if unit in ("", "-") else unit  # "[-]": dimensionless, as lab software writes
    problems = []
    for dimension in dimensions:
        try:
            return to_si(f"1 {unit}", dimension, f"column {header!r}", str(path)), dimension
        except SceneError as error:
            problems.append(str(error))
    name = match.group(1)
    if has_dimension(unit, LENGTH) and DIMENSIONLESS in dimensions:
        raise CrepeError(f"{problems[0]}: an elongation in {unit} is a strain only over the "
                         f"gauge length; name it in the unit, e.g. '{name} [{unit}/100mm]' for "
                         "a 100 mm span (ISO 12625-4)")
    if has_dimension(unit, FORCE):
        raise CrepeError(f"{path}: column {header!r}: {unit!r} is a force, not a stress (e.g. "
                         "MPa) nor a tension per width (e.g. N/m): name the strip width in "
                         f"the unit, e.g. '{name} [{unit}/50mm]' for a 50 mm strip (ISO "
                         f"12625-4), '{name} [{unit}/25.4mm]' for a 1 inch one")
    raise CrepeError(problems[0] if len(dimensions) == 1 else (
        f"{path}: column {header!r}: the unit {unit!r} is neither a stress (e.g. MPa) nor a "
        "tension per width (e.g. N/m)"))


def has_dimension(unit: str, dimension: str) -> bool:
    """Whether ``unit`` is a unit of ``dimension``."""
    try:
        to_si(f"1 {unit}", dimension, "unit")
    except SceneError:
        return False
    return True


def is_unit_cell(cell: str) -> bool:
    """Whether a cell of a tester's row of units is one: ``%``, ``(N)``, ``[mm]``, ``-``."""
    unit = cell.strip()
    if len(unit) > 1 and unit[0] + unit[-1] in ("()", "[]"):
        unit = unit[1:-1].strip()
    return unit in ("", "-", "1") or any(has_dimension(unit, dimension)
                                         for dimension in UNIT_ROW_DIMENSIONS)


DECIMAL_COMMA = re.compile(r"\s*[+-]?\d*,\d+\s*")


def decimal_comma_hint(rows: list[list[str]], decimal_comma: bool) -> str:
    """Why a comma-separated file with decimal commas (quoted, ``"0,52","1,3"``) has no
    numbers: the words to add to its refusal (empty if it has none)."""
    if decimal_comma or not any(DECIMAL_COMMA.fullmatch(cell) for row in rows for cell in row):
        return ""
    return (" (its numbers have decimal commas, read only in a file separated by semicolons "
            "or tabs: save it with ';' as the separator)")


def is_number_row(row: list[str], decimal_comma: bool) -> bool:
    """Whether a row holds at least two numbers (a row of the curve)."""
    numbers = 0
    for cell in row:
        try:
            lab_number(cell, decimal_comma)
        except ValueError:
            continue
        numbers += 1
    return numbers >= 2


def header_and_rows(path: Path, rows: list[list[str]],
                    decimal_comma: bool) -> tuple[list[str], list[list[str]]]:
    """(the header, the rows of numbers after it): the header is the row above the first row
    of numbers, with a row of units under a row of names joined to it as ``name [unit]``
    (module docstring); the rows above it are passed over."""
    first = next((k for k, row in enumerate(rows) if is_number_row(row, decimal_comma)),
                 len(rows))
    if first == 0 or first == len(rows):
        raise CrepeError(f"{path}: expected a header row 'strain [unit], stress [unit]' and "
                         f"rows of numbers{decimal_comma_hint(rows, decimal_comma)}")
    header, data = rows[first - 1], rows[first:]
    named = any((match := _HEADER.match(cell)) and match.group(1) for cell in header)
    units = [cell for cell in header if cell.strip()]
    if (not named and first >= 2 and len(rows[first - 2]) >= len(header) and len(units) >= 2
            and all(is_unit_cell(cell) for cell in units)):
        header = [f"{name.strip()} [{unit.strip().strip('()[]').strip()}]" if unit.strip()
                  else name for name, unit in zip(rows[first - 2], header, strict=False)]
    return header, data


def lab_text(path: Path) -> str:
    """The text of a laboratory file, in the encodings the module docstring names."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CrepeError(f"{path}: laboratory curve not found") from None
    if data.startswith(b"PK\x03\x04"):
        raise CrepeError(f"{path}: this is a zip archive (an Excel workbook?); save the sheet "
                         "as CSV")
    if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        return data.decode("utf-16")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("cp1252", errors="replace")


def lab_rows(path: Path) -> tuple[list[list[str]], bool]:
    """(the non-empty rows of a laboratory file, whether its numbers use a decimal comma)."""
    lines = [line for line in lab_text(path).splitlines() if line.strip()]
    header = lines[0] if lines else ""
    delimiter = next((d for d in ("\t", ";") if d in header), ",")
    rows = [row for row in csv.reader(lines, delimiter=delimiter)
            if any(cell.strip() for cell in row)]
    return rows, delimiter != ","


def lab_number(cell: str, decimal_comma: bool) -> float:
    """One number of a laboratory file (ValueError if it is not one)."""
    return float(cell.replace(",", ".") if decimal_comma else cell)


STRAIN_NAMES = (("strain",), ("elongation",))
LOAD_NAMES = (("stress", "tension"), ("load", "force"))
"""The words that name the strain and the load columns, in order of preference."""


def column_index(header: list[str], names: tuple[tuple[str, ...], ...], fallback: int) -> int:
    """The first column whose name holds one of the words of the first group of ``names``
    that any column holds, as a whole word ("Extension [mm]" is not a tension); ``fallback``
    if none does."""
    # "TensileStrain" and "tensile_strain" hold the word strain; "Extension" no tension
    titles = [re.sub(r"(?<=[a-z])(?=[A-Z])", " ", cell.split("[")[0].split("(")[0]).lower()
              for cell in header]
    for words in names:
        pattern = re.compile(rf"(?<![a-z])({'|'.join(words)})(?![a-z])")
        for index, title in enumerate(titles):
            if pattern.search(title):
                return index
    return fallback


def column_by_unit(header: list[str], dimensions: tuple[str, ...], taken: int | None,
                   fallback: int) -> int:
    """The first column but ``taken`` whose unit in brackets has one of ``dimensions``
    ("Zugkraft [N/m]", "Tensile [N/m]": named by no word of LOAD_NAMES); ``fallback`` if none
    has."""
    for index, cell in enumerate(header):
        match = _HEADER.match(cell)
        unit = "1" if match and match.group(2) in ("", "-") else match and match.group(2)
        if index != taken and unit and any(has_dimension(unit, d) for d in dimensions):
            return index
    return fallback


def read_lab_curve(path: str | Path) -> Curve:
    """The laboratory curve of a CSV file (module docstring), in SI, up to its highest load."""
    path = Path(path)
    if path.is_dir():
        raise CrepeError(f"{path}: is a directory; give the laboratory's CSV files")
    rows, decimal_comma = lab_rows(path)
    header, data_rows = header_and_rows(path, rows, decimal_comma)
    if len(header) < 2:
        raise CrepeError(f"{path}: expected a header row 'strain [unit], stress [unit]' and "
                         "rows of numbers")
    strain_column = column_index(header, STRAIN_NAMES,
                                 column_by_unit(header, (DIMENSIONLESS,), None, 0))
    columns = (strain_column, column_index(header, LOAD_NAMES,
                                           column_by_unit(header, (STRESS, TENSION),
                                                          strain_column, 1)))
    strain_factor, _ = column_unit(path, header[columns[0]], (DIMENSIONLESS,))
    load_factor, dimension = column_unit(path, header[columns[1]], (STRESS, TENSION))
    values = []
    for number, row in enumerate(data_rows, start=len(rows) - len(data_rows) + 1):
        cells = [row[c] if c < len(row) else "" for c in columns]
        try:
            strain, load = (lab_number(cell, decimal_comma) for cell in cells)
        except ValueError:
            raise CrepeError(f"{path}: row {number}: {cells!r} is not two numbers"
                             f"{decimal_comma_hint(rows, decimal_comma)}") from None
        if not (math.isfinite(strain) and math.isfinite(load)):
            raise CrepeError(f"{path}: row {number}: {cells!r} is not finite")
        values.append((strain * strain_factor, load * load_factor))
    data = np.array(values)
    if data.shape[0] < 9:
        raise CrepeError(f"{path}: {data.shape[0]} samples; a curve needs at least 9")
    peak = int(np.argmax(data[:, 1]))
    data = data[: peak + 1]
    if data[-1, 1] <= 0.0:
        raise CrepeError(f"{path}: the load ({header[columns[1]]}) never rises above zero; "
                         "a tensile curve pulls")
    if np.any(np.diff(data[:, 0]) < 0.0):
        raise CrepeError(f"{path}: the strain must not decrease up to the highest load")
    if math.isclose(strain_factor, PERCENT) and data[-1, 0] < FRACTION_HINT:
        warn(f"{path}: column {header[columns[0]]!r} reaches only "
             f"{100 * data[-1, 0]:.3g} % at the highest load; if it holds fractions "
             f"({data[-1, 0] * 100:.3g} meaning {data[-1, 0] * 1e4:.3g} %), name its unit [1]")
    return Curve(data[:, 0], data[:, 1], dimension)


def binned(curve: Curve, bins: int = LAB_BINS) -> Curve:
    """The curve averaged into ``bins`` equal strain bins (empty bins dropped); as it is if
    it has no more samples than that."""
    if curve.strain.size <= bins:
        return curve
    edges = np.linspace(curve.strain[0], curve.strain[-1], bins + 1)
    index = np.clip(np.searchsorted(edges, curve.strain, side="right") - 1, 0, bins - 1)
    count = np.bincount(index, minlength=bins)
    keep = count > 0
    strain = np.bincount(index, curve.strain, bins)[keep] / count[keep]
    load = np.bincount(index, curve.load, bins)[keep] / count[keep]
    return Curve(strain, load, curve.dimension)


def simulated_curve(tensile: dict, scene: dict, dimension: str) -> Curve:
    """The virtual test of a saved run as a stress, or as a tension F/w = stress x h."""
    if not tensile and "tensile_test" in scene:
        raise CrepeError("the run has no tensile curve: it stopped before its tensile test "
                         "ended (a failed or interrupted run); compare a finished run")
    if not tensile:
        raise CrepeError("the run has no tensile test: add [tensile_test] to its scene")
    strain = np.asarray(tensile["strain"], dtype=float)
    stress = np.asarray(tensile["stress"], dtype=float)
    return Curve(strain, as_load(stress, scene, dimension), dimension)


def as_load(stress, scene: dict, dimension: str):
    """A stress of the simulation (Pa, or an array of them) as a load of the curve: itself,
    or x h for a tension."""
    return stress if dimension == STRESS else stress * float(scene["web"]["thickness"])


def stop_load(scene: dict, dimension: str) -> float:
    """The simulation's stop load: stop_stress_ratio x sigma_y (x h for a tension)."""
    return as_load(scene["tensile_test"]["stop_stress_ratio"]
                   * scene["web"]["plasticity"]["yield_stress"], scene, dimension)


def fit_rise(scene: dict, dimension: str) -> float:
    """The load rise the initial modulus is fitted over: FIT_RISE x sigma_y (x h for a
    tension), the simulation's, for both curves."""
    return as_load(FIT_RISE * scene["web"]["plasticity"]["yield_stress"], scene, dimension)


def figures(curve: Curve, stop: float, rise: float,
            inflection: float | None = None) -> CurveFigures:
    """The definitions of :mod:`crepe_model.tensile` applied to a curve (``inflection``: one
    already found, as a run's own)."""
    return CurveFigures(
        initial_modulus=initial_modulus(curve.strain, curve.load, rise),
        stretch=stop_strain(curve.strain, curve.load, stop),
        end_strain=float(curve.strain[-1]),
        peak_load=float(curve.load.max()),
        inflection_strain=(inflection_strain(curve.strain, curve.load) if inflection is None
                           else float(inflection)),
    )


def fit_window(curve: Curve, rise: float, averaged: bool = False) -> FitWindow:
    """The samples of ``curve`` its initial modulus is fitted over
    (:func:`crepe_model.tensile.initial_fit`: a leading run of them)."""
    samples = initial_fit(curve.strain, curve.load, rise)[2]
    return FitWindow(float(curve.strain[0]), float(curve.strain[samples - 1]), samples,
                     averaged)


def load_noise(load: np.ndarray) -> float:
    """The scatter of a curve's samples about a smooth curve: the robust standard deviation
    (median absolute deviation / 0.6745) of the second differences over sqrt(6), which a
    smooth curve leaves next to nothing."""
    second = np.diff(load, 2)
    if second.size == 0:
        return 0.0
    return float(np.median(np.abs(second - np.median(second))) / 0.6745 / math.sqrt(6.0))


def lab_samples(lab: Curve, rise: float) -> tuple[Curve, bool]:
    """(the samples a laboratory curve's initial modulus, stretch and break are read from,
    whether they are strain-bin means). Its own samples when their scatter is at most
    NOISE_SHARE of the load rise: LAB_BINS bins over the whole curve are wider than the rise
    on a tester's curve (400 samples to a 24 % break: the four bins fitted reach 0.81 % strain
    where the rise ends at 0.60 %, and the modulus came out 3 % low), and their last mean is
    below the tester's tensile strength, its highest sample. A noisier curve would cross the
    rise (and the stop load) on the noise of single samples: it is averaged into bins of as
    many samples as bring their scatter to NOISE_SHARE of the rise (at least two; no fewer
    than LAB_BINS bins)."""
    noise = load_noise(lab.load)
    if noise <= NOISE_SHARE * rise:
        return lab, False
    per_bin = max(2, math.ceil((noise / (NOISE_SHARE * rise)) ** 2))
    fine = binned(lab, max(LAB_BINS, lab.strain.size // per_bin))
    return fine, fine is not lab


def read_specimens(paths: Sequence[str | Path]) -> list[Curve]:
    """The laboratory curves of one grade's specimens, all in one kind of load, each file
    once."""
    seen = [Path(path).resolve() for path in paths]
    for path, resolved in zip(paths, seen, strict=True):
        if seen.count(resolved) > 1:
            raise CrepeError(f"{path}: given more than once; each file is one specimen")
    curves = [read_lab_curve(path) for path in paths]
    for path, curve in zip(paths, curves, strict=True):
        if curve.dimension != curves[0].dimension:
            kinds = {STRESS: "a stress", TENSION: "a tension per width"}
            raise CrepeError(f"{path}: its load is {kinds[curve.dimension]}, that of "
                             f"{paths[0]} {kinds[curves[0].dimension]}: give every specimen "
                             "in one kind of load")
    return curves


STOPPED_NOT_BROKEN = ("the simulation stops at its stop load (stop_stress_ratio x "
                      "yield_stress), the laboratory's specimen at its break: not the same "
                      "point of the curve")
NOT_COMPARABLE = {"end_strain": STOPPED_NOT_BROKEN, "peak_load": STOPPED_NOT_BROKEN}
"""The figures set side by side without a relative difference, and why."""


def figure_row(simulation: float, values: list[float], reason: str | None = None) -> dict:
    """One figure of the simulation against the specimens' mean, with their sample standard
    deviation, how many specimens have the figure and the relative difference (nan, with
    the ``reason``, for a figure the two curves do not share)."""
    finite = [v for v in values if math.isfinite(v)]
    mean = statistics.fmean(finite) if finite else math.nan
    spread = statistics.stdev(finite) if len(finite) > 1 else math.nan
    comparable = reason is None and math.isfinite(simulation) and math.isfinite(mean)
    difference = (simulation - mean) / mean if comparable and mean != 0 else math.nan
    return {"simulation": simulation, "laboratory": mean, "laboratory_std": spread,
            "specimens": len(finite), "laboratory_values": values,
            "relative_difference": difference, "reason": reason}


def specimen_paths(lab_paths: str | Path | Sequence[str | Path]) -> list[str | Path]:
    """The laboratory files as a list, at least one (a CrepeError if none is given)."""
    paths = [lab_paths] if isinstance(lab_paths, str | Path) else list(lab_paths)
    if not paths:
        raise CrepeError(f"lab = {lab_paths!r}: expected at least one laboratory CSV file "
                         "(one per specimen), e.g. ['lab1.csv', 'lab2.csv']")
    return paths


def compressed_start(simulated: Curve, stretch: float) -> dict | None:
    """Where the simulated curve starts in compression (the relaxed sheet held at its ends):
    its load at zero strain, the strain at which the load reaches zero, and the stretch
    counted from there, :func:`~crepe_model.tensile.stretch_from_zero_load`, as a
    laboratory's specimen counts it; None for a curve that starts at or above zero."""
    if simulated.load[0] >= 0.0:
        return None
    zero = zero_load_strain(simulated.strain, simulated.load)
    return {"start_load": float(simulated.load[0]), "zero_load_strain": zero,
            "stretch_from_zero_load": stretch_from_zero_load(stretch, zero)}


def reachable_stop_ratio(lab_figures: list[CurveFigures], scene: dict,
                         dimension: str) -> float | None:
    """The largest stop_stress_ratio whose stop load every specimen reaches before its
    break: the lowest specimen peak load over sigma_y (x h for a tension); None when every
    specimen reaches the run's stop load."""
    if all(math.isfinite(found.stretch) for found in lab_figures):
        return None
    per_ratio = as_load(scene["web"]["plasticity"]["yield_stress"], scene, dimension)
    return min(found.peak_load for found in lab_figures) / per_ratio


def warn_of_a_stress_file(path: str | Path, scene: dict) -> None:
    """A laboratory stress is divided by the caliper the laboratory measured, the simulation's
    by the scene's thickness: warned of, with the tension per width that needs neither."""
    thickness = float(scene["web"]["thickness"])
    warn(f"{path}: the load is a stress; the simulation's is F/(w h) with the scene's "
         f"web.thickness = {thickness * 1e6:.4g} um, the laboratory's F/w over the caliper it "
         "measured, which holds the crepe folds (the thesis's Table 5.1 grades: 50-79 um): "
         "the modulus and the stress compare only if the laboratory divided by that "
         "thickness; a tension per width, 'tension [N/m]', needs no thickness")


def break_stop_ratio(lab_figures: list[CurveFigures], scene: dict, dimension: str) -> float:
    """The stop_stress_ratio whose stop load is the specimens' mean peak load (their
    tensile strength) over sigma_y (x h for a tension): a run stopped there has its stretch
    where the laboratory reads its stretch at break (the thesis stops at 0.3, Sec. 3.5)."""
    per_ratio = as_load(scene["web"]["plasticity"]["yield_stress"], scene, dimension)
    return statistics.fmean(found.peak_load for found in lab_figures) / per_ratio


def compare(tensile: dict, scene: dict, lab_paths: str | Path | Sequence[str | Path]) -> dict:
    """Simulated and laboratory curves and their figures: each figure of the simulation
    against the mean over the laboratory's specimens (one CSV file each; the thesis's
    Fig. 5.4 repeats each test ten times), with their spread and the relative difference
    (none for :data:`NOT_COMPARABLE`: the simulation stops at its stop load)."""
    paths = specimen_paths(lab_paths)
    labs = read_specimens(paths)
    dimension = labs[0].dimension
    simulated = simulated_curve(tensile, scene, dimension)
    if dimension == STRESS:
        warn_of_a_stress_file(paths[0], scene)
    stop, rise = stop_load(scene, dimension), fit_rise(scene, dimension)
    sim_figures = figures(simulated, stop, rise, tensile.get("inflection_strain", math.nan))
    lab_figures, lab_windows = [], []
    for lab in labs:
        samples, averaged = lab_samples(lab, rise)
        coarse = binned(lab)
        lab_figures.append(figures(samples, stop, rise,
                                   inflection_strain(coarse.strain, coarse.load)))
        lab_windows.append(fit_window(samples, rise, averaged))
    rows = {name: figure_row(getattr(sim_figures, name),
                             [getattr(found, name) for found in lab_figures],
                             NOT_COMPARABLE.get(name))
            for name in CurveFigures.__dataclass_fields__}
    compressed = compressed_start(simulated, sim_figures.stretch)
    if compressed is not None:  # the stretch from zero load, against the specimens' own
        rows["stretch_from_zero_load"] = figure_row(
            compressed["stretch_from_zero_load"], [found.stretch for found in lab_figures])
    return {"load": "stress" if dimension == STRESS else "tension", "stop_load": stop,
            "figures": rows, "simulated": simulated, "laboratory": labs,
            "specimens": [str(path) for path in paths], "compressed_start": compressed,
            "reachable_stop_ratio": reachable_stop_ratio(lab_figures, scene, dimension),
            "break_stop_ratio": break_stop_ratio(lab_figures, scene, dimension),
            "fit_rise": rise,
            "fit_windows": {"simulation": fit_window(simulated, rise),
                            "laboratory": lab_windows}}


def _finite_or_none(value):
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value if not isinstance(value, float) or math.isfinite(value) else None


def as_json(result: dict) -> dict:
    """The figures of :func:`compare` for a JSON file (null where a figure does not exist)."""
    figures = {name: {k: _finite_or_none(v) for k, v in row.items()}
               for name, row in result["figures"].items()}
    return {"load": result["load"], "stop_load": result["stop_load"],
            "specimens": result["specimens"], "figures": figures,
            "compressed_start": result["compressed_start"],
            "reachable_stop_ratio": result["reachable_stop_ratio"],
            "break_stop_ratio": result["break_stop_ratio"],
            "fit_rise": result["fit_rise"],
            "fit_windows": {"simulation": asdict(result["fit_windows"]["simulation"]),
                            "laboratory": [asdict(window) for window
                                           in result["fit_windows"]["laboratory"]]}}


def ratio_below(ratio: float, digits: int = 4) -> str:
    """A stop_stress_ratio to type: ``ratio`` rounded down to ``digits`` significant digits
    (one step down where it has no more), so that the stop load it gives stays below the load
    it came from: 0.3896 rounded to 0.39, or typed as it is, would stop at or above a
    specimen's peak, and find it no stretch."""
    if not (math.isfinite(ratio) and ratio > 0.0):
        return f"{ratio:.{digits}g}"
    scale = 10.0 ** (digits - 1 - math.floor(math.log10(ratio)))
    return f"{math.floor(ratio * scale * (1.0 - 1e-12)) / scale:.{digits}g}"


def ratio_basis(result: dict) -> str:
    """What a stop_stress_ratio multiplies for this comparison's load: yield_stress, or
    yield_stress x thickness for a tension per width."""
    return "yield_stress" + ("" if result["load"] == "stress" else " x thickness")


def notes(result: dict, scale: float, unit: str) -> list[str]:
    """``crepe compare``'s notes (``scale`` x load is in ``unit``): a simulated curve that
    starts in compression; the stop ratio the specimens reach where some break below the stop
    load; the load rise each curve's initial modulus is fitted over and the strains and
    samples that took; and the stop_stress_ratio at the specimens' mean break."""
    per_ratio = ratio_basis(result)
    found = []
    compressed = result["compressed_start"]
    if compressed is not None:
        found.append(
            f"note: the simulated curve starts in compression "
            f"({compressed['start_load'] * scale:.4g} {unit} at zero strain, the relaxed sheet "
            f"held at its ends) and reaches zero load at {compressed['zero_load_strain']:.2%} "
            "strain; its stretch counts from the held length, the laboratory's from zero load: "
            "stretch_from_zero_load = (1 + stretch) / (1 + zero-load strain) - 1 sets the two "
            "on one footing")
    reachable = result["reachable_stop_ratio"]
    if reachable is not None:
        found.append(
            "hint: a laboratory specimen breaks below the stop load, so it has no stretch; "
            f"rerun with [tensile_test] stop_stress_ratio at most {ratio_below(reachable)} (the "
            f"lowest specimen peak load / ({per_ratio}))")
    windows = result["fit_windows"]
    described = [("simulation", windows["simulation"])] + [
        (f"specimen {Path(path).name}", window)
        for path, window in zip(result["specimens"], windows["laboratory"], strict=True)]
    return [*found,
            f"initial modulus: the least-squares slope from the first sample until the load "
            f"has risen by {result['fit_rise'] * scale:.4g} {unit} ({FIT_RISE} x {per_ratio}), "
            f"over at least {FIT_SAMPLES} samples; fitted over:",
            *(f"  {name}: strain {100 * w.strain_from:.3g} to {100 * w.strain_to:.3g} %, "
              f"{w.samples} {'strain-bin means' if w.averaged else 'samples'}"
              for name, w in described),
            f"break: the specimens' mean peak load is stop_stress_ratio "
            f"{result['break_stop_ratio']:.4g} x {per_ratio}; rerun with --set "
            f"tensile_test.stop_stress_ratio={ratio_below(result['break_stop_ratio'])}: the "
            "simulation's stretch there is the counterpart of the laboratory's end_strain, "
            "its stretch at break"]
