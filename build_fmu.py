"""Build the FMUs: ``python build_fmu.py [--dest dist] [--only NAME ...] [--table FILE]``.

Writes ``dist/CrepingUnit.fmu`` and the paper-machine example's plant units. Each FMU is
built with pythonfmu from its slave script, carries the ``crepe_model`` package and a
``requirements.txt`` in its resources (the CrepingUnit also ``origin.json``: the code it was
built from, recorded in its FMU states), and gets a complete modelDescription.xml written from
the slave's variable list (:func:`crepe_model.fmi.model_description`). The CrepingUnit carries
the packaged response table, or ``--table FILE`` (made by ``crepe unit table``, e.g. for
another material or an operating window); its material parameters start at the values that
table was made for.
"""

import argparse
import importlib.util
import json
import os
import re
import shutil
import sys
import tempfile
import tomllib
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent


def not_a_checkout(root: Path) -> str | None:
    """Why ``root`` is not a crepe_model source checkout to build from (None: it is)."""
    missing = [name for name in ("pyproject.toml", "crepe_model/__init__.py")
               if not (root / name).is_file()]
    if not missing:
        return None
    return (f"{root}: no {' and no '.join(missing)}; build_fmu.py builds the FMUs from a source "
            "checkout of crepe_model: run the one in the checkout")


if __name__ == "__main__" and (refused := not_a_checkout(ROOT)):
    print(f"error: {refused}", file=sys.stderr)
    sys.exit(2)
sys.path.insert(0, str(ROOT))

from crepe_model.cli import Parser  # noqa: E402
from crepe_model.fmi import model_description  # noqa: E402
from crepe_model.response_table import (  # noqa: E402
    TABLE_FILE,
    check_table,
    load_table,
    provenance,
    table_path,
)

FMU_REQUIREMENTS = ("numpy", "numba", "pint", "h5py")
"""What the CrepingUnit imports at run time (versions as in pyproject.toml)."""


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: its slave script, the module holding its VARIABLES, and its experiment."""

    name: str
    script: Path
    variables: str  # "module:ATTRIBUTE"
    default_experiment: dict[str, float]


FMUS = (
    FmuSpec("CrepingUnit", ROOT / "fmu_src" / "crepingunit_slave.py",
            "crepe_model.unit:VARIABLES",
            {"startTime": 0.0, "stopTime": 10.0, "stepSize": 0.1}),
    *(FmuSpec(name, ROOT / "examples" / "paper_machine" / "units" / f"{module}.py",
              f"{module}:VARIABLES", {"startTime": 0.0, "stopTime": 600.0, "stepSize": 0.1})
      for name, module in (("YankeeReelDrive", "pm_drive"), ("SprayBoom", "pm_spray"),
                           ("StretchController", "pm_controller"))),
)


def requirements() -> str:
    """requirements.txt of the FMU: FMU_REQUIREMENTS with pyproject.toml's specifiers."""
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    wanted = [d for d in deps if re.split(r"[<>=!~\[ ]", d, maxsplit=1)[0] in FMU_REQUIREMENTS]
    return "\n".join(wanted) + "\n"


def load_variables(spec: FmuSpec):
    module_name, attribute = spec.variables.split(":")
    if module_name.startswith("crepe_model"):
        module = importlib.import_module(module_name)
    else:
        loader = importlib.util.spec_from_file_location(module_name, spec.script)
        module = importlib.util.module_from_spec(loader)
        loader.loader.exec_module(module)
    return list(getattr(module, attribute))


def shipped_variables(spec: FmuSpec, material: dict[str, float]):
    """The FMU's variables; the CrepingUnit's material parameters start at ``material``, the
    material of the table it carries."""
    variables = load_variables(spec)
    if spec.name != "CrepingUnit":
        return variables
    return [replace(v, start=material[v.name]) if v.name in material else v for v in variables]


def staged_package(stage: Path, table: Path) -> Path:
    """A clean copy of crepe_model (no caches), carrying ``table`` as its response table, to
    ship in the FMU's resources."""
    target = stage / "crepe_model"
    shutil.copytree(ROOT / "crepe_model", target,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    shutil.copyfile(table, target / "data" / TABLE_FILE)
    return target


def staged_origin(stage: Path) -> Path:
    """``origin.json`` for the CrepingUnit's resources: the crepe_model version and code hash
    (:func:`crepe_model.unit.code_identity`) its FMU states record."""
    from crepe_model.unit import ORIGIN_FILE, code_identity

    path = stage / ORIGIN_FILE
    path.write_text(json.dumps(code_identity()))
    return path


def rewrite_description(fmu: Path, variables, description: str,
                        default_experiment: dict[str, float]) -> None:
    """Replace modelDescription.xml inside ``fmu`` (the binary never reads it)."""
    with zipfile.ZipFile(fmu) as source:
        entries = {info: source.read(info) for info in source.infolist()}
    generated = next(data for info, data in entries.items()
                     if info.filename == "modelDescription.xml").decode()
    text = model_description(generated, variables, description, default_experiment)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as target:
        for info, data in entries.items():
            if info.filename == "modelDescription.xml":
                target.writestr("modelDescription.xml", text)
            else:
                target.writestr(info, data)


def build(spec: FmuSpec, dest: Path, table: Path | None = None) -> Path:
    """Build one FMU into ``dest`` (the CrepingUnit with ``table``, by default the packaged
    response table); returns its path."""
    from pythonfmu import Fmi2Slave
    from pythonfmu.builder import FmuBuilder

    with tempfile.TemporaryDirectory(prefix="crepe_fmu_") as tmp:
        stage = Path(tmp)
        (stage / "requirements.txt").write_text(requirements())
        table = Path(table or table_path())
        files = [staged_package(stage, table), stage / "requirements.txt"]
        if spec.name == "CrepingUnit":
            files.append(staged_origin(stage))
        built = FmuBuilder.build_FMU(spec.script, dest=stage / "out", project_files=files,
                                     needsExecutionTool=False, canGetAndSetFMUstate=True,
                                     canSerializeFMUstate=True)
        slave = sys.modules[spec.script.stem]
        model_class = next(c for c in vars(slave).values() if isinstance(c, type)
                           and issubclass(c, Fmi2Slave) and c.__name__ == spec.name)
        shipped = load_table(table)
        description = model_class.description
        if spec.name == "CrepingUnit":
            description += f"; table mode interpolates a {provenance(shipped)}"
        rewrite_description(Path(built), shipped_variables(spec, shipped.material), description,
                            spec.default_experiment)
        dest.mkdir(parents=True, exist_ok=True)
        return Path(shutil.copy2(built, dest / f"{spec.name}.fmu"))


CROSS_CHECK_OPTIONS = {"StartTime": 0.0, "StopTime": 10.0, "StepSize": 0.1, "RelTol": 1e-4}
CROSS_CHECK_INPUTS = (
    # time (s), yankee_speed (m/s), creping_ratio, creping_angle (deg), adhesion (N/m), BW (kg/m2)
    (0.0, 20.0, 0.20, 80.0, 25.0, 0.020),
    (2.0, 20.0, 0.20, 80.0, 25.0, 0.020),
    (4.0, 26.7, 0.25, 80.0, 40.0, 0.018),  # ramps
    (6.0, 26.7, 0.25, 88.0, 40.0, 0.018),
    (8.0, 55.0, 0.25, 88.0, 40.0, 0.018),  # above 3000 m/min from 7.65 s: clamped
    (10.0, 55.0, 0.25, 88.0, 40.0, 0.018),
)


def cross_check_folder(root: Path) -> Path:
    from crepe_model import __version__

    return root / "fmus" / "2.0" / "cs" / "linux64" / "crepe_model" / __version__ / "CrepingUnit"


def write_cross_check(fmu: Path, root: Path) -> Path:
    """The fmi-cross-check files of the CrepingUnit (table mode): the FMU, its input signals,
    the reference result simulated with fmpy, the options and a README."""
    import numpy as np
    from fmpy.util import write_csv

    folder = cross_check_folder(root)
    folder.mkdir(parents=True, exist_ok=True)
    names = ("yankee_speed", "creping_ratio", "creping_angle", "adhesion_energy",
             "basis_weight")
    rows = [(t, v, c, np.radians(a), g, bw) for t, v, c, a, g, bw in CROSS_CHECK_INPUTS]
    signals = np.array(rows, dtype=[("time", float)] + [(n, float) for n in names])
    write_csv(folder / "CrepingUnit_in.csv", signals)
    (folder / "CrepingUnit_ref.opt").write_text(
        "".join(f"{k},{v!r}\n" for k, v in CROSS_CHECK_OPTIONS.items()))
    shutil.copy2(fmu, folder / "CrepingUnit.fmu")
    result = simulate_cross_check(folder)
    write_csv(folder / "CrepingUnit_ref.csv", result)
    (folder / "README.md").write_text(CROSS_CHECK_README)
    return folder


def simulate_cross_check(folder: Path):
    """Simulate the folder's FMU with its input file and options, as the cross-check does."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv, read_ref_opt_file

    options = read_ref_opt_file(folder / "CrepingUnit_ref.opt")
    return simulate_fmu(folder / "CrepingUnit.fmu", start_time=options["StartTime"],
                        stop_time=options["StopTime"], step_size=options["StepSize"],
                        output_interval=options["StepSize"],
                        input=read_csv(folder / "CrepingUnit_in.csv"))


CROSS_CHECK_README = """# CrepingUnit cross-check (FMI 2.0 co-simulation, linux64)

Written by `python build_fmu.py --cross-check examples/cross-check` (crepe_model). The FMU runs in
table mode (`fidelity = 0`, the default): its outputs interpolate the response table
shipped inside it. `CrepingUnit_in.csv` ramps and steps the five inputs. From t = 6 s the
Yankee speed ramps from 26.7 to 55 m/s, reached at t = 8 s (fmpy interpolates the input
linearly); past 50 m/s, from t = 7.65 s, it is above the valid range and is clamped
(`model_status` 2 from the output at t = 7.8 s on).
`CrepingUnit_ref.csv` is the fmpy result with the options of `CrepingUnit_ref.opt`.
Simulated with: fmpy `simulate_fmu(fmu, start_time, stop_time, step_size, output_interval =
step_size, input = CrepingUnit_in.csv)`; the FMU needs a Python host whose environment has
the packages of its `resources/requirements.txt` (numpy, numba, pint, h5py; see the
crepe_model README, "Target environment").
"""


def argument_problem(args: argparse.Namespace) -> str | None:
    """What is wrong with the arguments, before anything is built (None: nothing)."""
    names = [spec.name for spec in FMUS]
    if args.only == []:
        return f"--only: name at least one FMU ({', '.join(names)})"
    unknown = [name for name in args.only or [] if name not in names]
    if unknown:
        return f"--only {unknown[0]}: no such FMU; choose from {', '.join(names)}"
    for option, given in (("--table", args.table), ("--cross-check", args.cross_check)):
        if given and args.only and "CrepingUnit" not in args.only:
            return f"{option} {given}: is for the CrepingUnit, which --only leaves out"
    if args.table:
        try:
            check_table(args.table)
        except ValueError as exc:
            return f"--table {exc}"
    for option, folder in (("--dest", args.dest), ("--cross-check", args.cross_check)):
        problem = folder and unwritable(Path(folder))
        if problem:
            return f"{option} {folder}: cannot write there ({problem})"
    return None


def unwritable(folder: Path) -> str | None:
    """Why ``folder`` cannot be made or written to (None: it can), creating nothing."""
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if not existing.is_dir():
        return f"{existing} is not a folder"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"{existing}: permission denied"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", default=str(ROOT / "dist"), help="output folder (dist/)")
    parser.add_argument("--only", nargs="*", action="extend", metavar="NAME",
                        help="build only these FMUs (by model name; may be repeated)")
    parser.add_argument("--cross-check", metavar="DIR",
                        help="also write the CrepingUnit's fmi-cross-check files under DIR")
    parser.add_argument("--table", metavar="FILE",
                        help="the CrepingUnit's response table (default: the packaged one), "
                             "e.g. one `crepe unit table --set ...` made for another material")
    args = parser.parse_args(argv)
    problem = argument_problem(args)
    if problem:
        parser.error(problem)  # one line on stderr, exit status 2
    for spec in FMUS:
        if args.only and spec.name not in args.only:
            continue
        path = build(spec, Path(args.dest), args.table)
        print(path)
        if args.cross_check and spec.name == "CrepingUnit":
            print(write_cross_check(path, Path(args.cross_check)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
