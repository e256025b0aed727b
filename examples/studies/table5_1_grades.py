"""The four commercial grades of the thesis's Table 5.1 against the model, simulated by their
basis weights alone (the grades' machine settings are not given), each figure read as the
laboratory reads it:

    crepe sweep examples/sweeps/table5_1_grades.toml -o runs/table5_1 --workers 2
    python examples/studies/table5_1_grades.py runs/table5_1

- stretch: the laboratory's is the strain at break; the model has no fracture, so each grade's
  tensile test stops at that grade's own breaking load (its Table 5.1 strength:
  stop_stress_ratio = strength / (sigma_y h), tied to the basis weight in the sweep) and the
  model's stretch is its strain there. Points stopped at another load are refused.
- initial stiffness: a modulus in MPa is the tension over a thickness, the laboratory's caliper
  (50-79 um) and the model's h (BW + 20 um), so the two are compared as tension stiffnesses
  in N/m: modulus x caliper for the laboratory, modulus x h for the model. The moduli in MPa,
  each over its own thickness, are shown too.
- wavelength: the crepe wavelength, as before.

Prints, per grade, the laboratory's mean +- standard deviation over its ten specimens and the
model's value with its distance from the mean in the laboratory's standard deviations, then
how well the model ranks the grades (Spearman's rank correlation over the four), and writes
the table to runs/table5_1/grades.md. docs/validation.md has the numbers.
"""

import argparse
import math
import sys
from pathlib import Path

from crepe_model.cli import Parser, run_command
from crepe_model.compare import TENSION, as_load
from crepe_model.errors import CrepeError
from crepe_model.scene import resolved_dict
from crepe_model.sweep import cell_number, load_sweep, read_points
from crepe_model.tensile import stretch_from_zero_load
from crepe_model.units import to_si

LABORATORY = {  # Table 5.1: (mean, standard deviation) over ten specimens; BW g/m^2, caliper um
    "grade 1": {"basis_weight": 14.3, "caliper": 50.0, "stretch": (18.32, 2.02),
                "strength": (97.95, 7.05), "initial_modulus": (15.81, 1.33),
                "wavelength": (249.0, 45.0)},
    "grade 2": {"basis_weight": 20.1, "caliper": 79.0, "stretch": (23.89, 0.88),
                "strength": (107.14, 9.11), "initial_modulus": (6.13, 0.27),
                "wavelength": (306.0, 65.0)},
    "grade 3": {"basis_weight": 16.9, "caliper": 58.0, "stretch": (21.14, 1.13),
                "strength": (111.76, 11.56), "initial_modulus": (10.92, 0.47),
                "wavelength": (248.0, 48.0)},
    "grade 4": {"basis_weight": 17.9, "caliper": 76.0, "stretch": (22.72, 0.81),
                "strength": (85.4, 6.07), "initial_modulus": (4.32, 0.14),
                "wavelength": (325.0, 61.0)},
}
COMPARED = {"stretch": "stretch (%)", "tension_stiffness": "initial tension stiffness (N/m)",
            "wavelength": "wavelength (um)"}
"""The figures set against the laboratory's, as :func:`model_figures` and :func:`lab_figures`
give them, with their units."""
READ = ("stretch", "zero_load_strain", "initial_modulus", "wavelength", "tensile_stop_tension",
        "tensile_stop_stress")
"""The points.csv outputs the study reads (SI)."""
GRADES_SWEEP = "examples/sweeps/table5_1_grades.toml"
SWEEP_FILE = Path(__file__).parents[1] / "sweeps" / "table5_1_grades.toml"
STOP_TOLERANCE = 1e-4
"""How far (relative) a point's stop load may be from its grade's strength: the rounding of
the stop_stress_ratio written in the sweep file."""


def ranks(values: list[float]) -> list[float]:
    """1-based ranks (ties share their mean rank)."""
    order = sorted(range(len(values)), key=values.__getitem__)
    rank = [0.0] * len(values)
    k = 0
    while k < len(order):
        j = k
        while j + 1 < len(order) and values[order[j + 1]] == values[order[k]]:
            j += 1
        for i in order[k:j + 1]:
            rank[i] = 0.5 * (k + j) + 1.0
        k = j + 1
    return rank


def spearman(a: list[float], b: list[float]) -> float:
    """Spearman's rank correlation (nan if either has a NaN or no spread)."""
    if any(math.isnan(v) for v in a + b):
        return math.nan
    ra, rb = ranks(a), ranks(b)
    mean = 0.5 * (len(a) + 1)
    cov = sum((x - mean) * (y - mean) for x, y in zip(ra, rb, strict=True))
    spread = math.sqrt(sum((x - mean) ** 2 for x in ra) * sum((y - mean) ** 2 for y in rb))
    return cov / spread if spread > 0 else math.nan


def grade_stop_ratios(sweep_file: Path = SWEEP_FILE) -> dict[str, float]:
    """Each grade's stop_stress_ratio on the sweep's base scene at the grade's basis weight:
    its Table 5.1 strength over sigma_y h (the stop load is stop_stress_ratio x sigma_y, x h
    as a tension, Sec. 3.5)."""
    sweep = load_sweep(sweep_file)
    ratios = {}
    for grade, lab in LABORATORY.items():
        scene = resolved_dict(sweep.scene({"web.basis_weight": f"{lab['basis_weight']} g/m^2"}))
        per_ratio = as_load(scene["web"]["plasticity"]["yield_stress"], scene, TENSION)
        ratios[grade] = lab["strength"][0] / per_ratio
    return ratios


def check_columns(path: Path, columns: list[str]) -> None:
    """Refuse a points.csv that does not vary the basis weight or lacks an output READ."""
    key = "web.basis_weight"
    if key not in columns:
        varied = ", ".join(column for column in columns if "." in column) or "no scene key"
        raise CrepeError(f"{path}: the sweep does not vary {key} (it varies {varied}); run "
                         f"{GRADES_SWEEP} into it")
    missing = [column for column in READ if column not in columns]
    if missing:
        raise CrepeError(f"{path}: no column {missing[0]} (no tensile test, or one by an older "
                         f"crepe_model); run {GRADES_SWEEP} into it")


def check_stop_loads(path: Path, points: dict[float, dict[str, float]]) -> None:
    """Refuse points whose tensile test did not stop at their grade's breaking load: their
    stretch is not read where the laboratory reads its stretch."""
    for grade, lab in LABORATORY.items():
        stop, strength = points[lab["basis_weight"]]["tensile_stop_tension"], lab["strength"][0]
        if not abs(stop - strength) <= STOP_TOLERANCE * strength:
            ratio = grade_stop_ratios()[grade]
            raise CrepeError(
                f"{path}: {grade} ({lab['basis_weight']:g} g/m^2) was pulled to {stop:.5g} N/m, "
                f"not to its breaking load {strength:g} N/m (Table 5.1), so its stretch is not "
                f"read where the laboratory's is; run {GRADES_SWEEP} into it (it stops each "
                f"grade there: stop_stress_ratio = {ratio:.6g} for {grade})")


def simulated(sweep_dir: Path) -> dict[float, dict[str, float]]:
    """The sweep's outputs READ (SI) by basis weight (g/m^2), one for each grade, each
    stopped at its grade's strength."""
    path = sweep_dir / "points.csv"
    rows = read_points(sweep_dir)
    check_columns(path, list(rows[0]))
    key = "web.basis_weight"
    points = {round(to_si(row[key], "[mass]/[length]**2", key, str(path)) * 1e3, 3):
              {column: cell_number(row, column, path) for column in READ} for row in rows}
    missing = [g for g, lab in LABORATORY.items() if lab["basis_weight"] not in points]
    if missing:
        raise CrepeError(f"{path} has no point for {', '.join(missing)} (basis weights "
                         f"{', '.join(str(LABORATORY[g]['basis_weight']) for g in missing)} "
                         f"g/m^2); run {GRADES_SWEEP} into it")
    check_stop_loads(path, points)
    return points


def model_figures(point: dict[str, float]) -> dict[str, float]:
    """A point's COMPARED figures in their units, with its thickness h (um) and initial
    modulus (MPa): the stretch counted from zero load, as a laboratory counts it, and the
    tension stiffness modulus x h (h = the stop tension over the stop stress)."""
    thickness = point["tensile_stop_tension"] / point["tensile_stop_stress"]
    stretch = stretch_from_zero_load(point["stretch"], point["zero_load_strain"])
    return {"stretch": 100.0 * stretch,
            "tension_stiffness": point["initial_modulus"] * thickness,
            "wavelength": 1e6 * point["wavelength"], "thickness": 1e6 * thickness,
            "initial_modulus": 1e-6 * point["initial_modulus"]}


def lab_figures(lab: dict) -> dict[str, tuple[float, float]]:
    """A grade's COMPARED figures as (mean, standard deviation) in their units: the tension
    stiffness is the initial modulus (MPa) x the caliper (um), in N/m."""
    mean, std = lab["initial_modulus"]
    return {"stretch": lab["stretch"], "wavelength": lab["wavelength"],
            "tension_stiffness": (mean * lab["caliper"], std * lab["caliper"])}


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep_dir", type=Path,
                   help=f"the output folder of {GRADES_SWEEP} (with points.csv)")
    return p


def table(points: dict[float, dict[str, float]]) -> str:
    """The grades' table and the rank correlations, as Markdown."""
    grades = sorted(LABORATORY, key=lambda g: LABORATORY[g]["basis_weight"])
    lines = ["| grade | BW (g/m^2) | breaking load = model's stop load (N/m) | stretch at break, "
             "lab (%) | stretch at that load, model | initial tension stiffness, lab (N/m, "
             "modulus x caliper) | model (modulus x h) | wavelength, lab (um) | model | "
             "initial modulus, lab (MPa, over its caliper in um) | model (MPa, over h in um) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    series = {key: ([], []) for key in COMPARED}
    for grade in grades:
        lab = LABORATORY[grade]
        model, measured = model_figures(points[lab["basis_weight"]]), lab_figures(lab)
        cells = [grade, f"{lab['basis_weight']:g}", "{:g} +- {:g}".format(*lab["strength"])]
        for key in COMPARED:
            mean, std = measured[key]
            series[key][0].append(mean)
            series[key][1].append(model[key])
            distance = round((model[key] - mean) / std, 1) + 0.0  # no "-0.0"
            cells += [f"{mean:.4g} +- {std:.3g}", f"{model[key]:.4g} ({distance:+.1f} sd)"]
        mean, std = lab["initial_modulus"]
        cells += [f"{mean:.4g} +- {std:.3g} (over {lab['caliper']:g})",
                  f"{model['initial_modulus']:.4g} (over {model['thickness']:.3g})"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "sd: the model's distance from the laboratory's mean in the laboratory's "
              "standard deviations over its ten specimens.", ""]
    lines.append("| Spearman rank correlation over the four grades | "
                 + " | ".join(COMPARED.values()) + " |")
    lines.append("|---|" + "---|" * len(COMPARED))
    lines.append("| model against laboratory | " + " | ".join(
        f"{spearman(*series[key]):+.2f}" for key in COMPARED) + " |")
    basis = [LABORATORY[g]["basis_weight"] for g in grades]
    for who, index in (("laboratory", 0), ("model", 1)):
        lines.append(f"| basis weight against {who} | " + " | ".join(
            f"{spearman(basis, series[key][index]):+.2f}" for key in COMPARED) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    args = parser().parse_args()
    text = table(simulated(args.sweep_dir))
    (args.sweep_dir / "grades.md").write_text(text)
    print(text, end="")


if __name__ == "__main__":
    sys.exit(run_command(main))
