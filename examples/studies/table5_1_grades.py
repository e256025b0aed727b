"""The four commercial grades of the thesis's Table 5.1 against the model, simulated by their
basis weights alone (the grades' machine settings are not given):

    crepe sweep examples/sweeps/table5_1_grades.toml -o runs/table5_1 --workers 2
    python examples/studies/table5_1_grades.py runs/table5_1

prints, per grade, the laboratory's mean +- standard deviation over its ten specimens and the
simulated value of the stretch, the initial modulus and the crepe wavelength, then how well
the model ranks the grades (Spearman's rank correlation over the four), and writes the table
to runs/table5_1/grades.md. docs/validation.md has the numbers.
"""

import argparse
import math
import sys
from pathlib import Path

from crepe_model.cli import Parser, run_command
from crepe_model.errors import CrepeError
from crepe_model.sweep import cell_number, read_points
from crepe_model.units import to_si

LABORATORY = {  # Table 5.1: (mean, standard deviation) over ten specimens; basis weight g/m^2
    "grade 1": {"basis_weight": 14.3, "stretch": (18.32, 2.02), "initial_modulus": (15.81, 1.33),
                "wavelength": (249.0, 45.0)},
    "grade 2": {"basis_weight": 20.1, "stretch": (23.89, 0.88), "initial_modulus": (6.13, 0.27),
                "wavelength": (306.0, 65.0)},
    "grade 3": {"basis_weight": 16.9, "stretch": (21.14, 1.13), "initial_modulus": (10.92, 0.47),
                "wavelength": (248.0, 48.0)},
    "grade 4": {"basis_weight": 17.9, "stretch": (22.72, 0.81), "initial_modulus": (4.32, 0.14),
                "wavelength": (325.0, 61.0)},
}
SHOWN = {"stretch": (100.0, "%"), "initial_modulus": (1e-6, "MPa"), "wavelength": (1e6, "um")}
"""Summary key: (factor from SI to the table's unit, unit)."""
GRADES_SWEEP = "examples/sweeps/table5_1_grades.toml"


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


def check_columns(path: Path, columns: list[str]) -> None:
    """Refuse a points.csv that does not vary the basis weight or lacks a SHOWN output."""
    key = "web.basis_weight"
    if key not in columns:
        varied = ", ".join(column for column in columns if "." in column) or "no scene key"
        raise CrepeError(f"{path}: the sweep does not vary {key} (it varies {varied}); run "
                         f"{GRADES_SWEEP} into it")
    missing = [column for column in SHOWN if column not in columns]
    if missing:
        raise CrepeError(f"{path}: no column {missing[0]} (no tensile test); run "
                         f"{GRADES_SWEEP} into it")


def simulated(sweep_dir: Path) -> dict[float, dict[str, float]]:
    """The sweep's SHOWN outputs (SI) by basis weight (g/m^2), one for each grade."""
    path = sweep_dir / "points.csv"
    rows = read_points(sweep_dir)
    check_columns(path, list(rows[0]))
    key = "web.basis_weight"
    points = {round(to_si(row[key], "[mass]/[length]**2", key, str(path)) * 1e3, 3):
              {column: cell_number(row, column, path) for column in SHOWN} for row in rows}
    missing = [g for g, lab in LABORATORY.items() if lab["basis_weight"] not in points]
    if missing:
        raise CrepeError(f"{path} has no point for {', '.join(missing)} (basis weights "
                         f"{', '.join(str(LABORATORY[g]['basis_weight']) for g in missing)} "
                         f"g/m^2); run {GRADES_SWEEP} into it")
    return points


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep_dir", type=Path,
                   help=f"the output folder of {GRADES_SWEEP} (with points.csv)")
    return p


def main() -> None:
    args = parser().parse_args()
    points = simulated(args.sweep_dir)
    grades = sorted(LABORATORY, key=lambda g: LABORATORY[g]["basis_weight"])
    header = "| grade | BW (g/m^2) | " + " | ".join(
        f"{key} lab ({unit}) | {key} model" for key, (_, unit) in SHOWN.items()) + " |"
    lines = [header, "|---|---|" + "---|---|" * len(SHOWN)]
    series = {key: ([], []) for key in SHOWN}
    for grade in grades:
        lab = LABORATORY[grade]
        row = points[lab["basis_weight"]]
        cells = [grade, f"{lab['basis_weight']:g}"]
        for key, (factor, _) in SHOWN.items():
            mean, std = lab[key]
            model = row[key] * factor
            series[key][0].append(mean)
            series[key][1].append(model)
            cells += [f"{mean:.4g} +- {std:.3g}", f"{model:.4g}"]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("| rank correlation over the grades (Spearman) | " + " | ".join(SHOWN) + " |")
    lines.append("|---|" + "---|" * len(SHOWN))
    lines.append("| model against laboratory | " + " | ".join(
        f"{spearman(*series[key]):+.2f}" for key in SHOWN) + " |")
    basis = [LABORATORY[g]["basis_weight"] for g in grades]
    for who, index in (("laboratory", 0), ("model", 1)):
        lines.append(f"| basis weight against {who} | " + " | ".join(
            f"{spearman(basis, series[key][index]):+.2f}" for key in SHOWN) + " |")
    text = "\n".join(lines) + "\n"
    (args.sweep_dir / "grades.md").write_text(text)
    print(text, end="")


if __name__ == "__main__":
    sys.exit(run_command(main))
