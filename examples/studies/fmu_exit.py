"""How often a Python host of the CrepingUnit FMU aborts at exit (pythonfmu 0.6.9's finalizer
reads freed memory; README, "Exit of a Python host"):

    python build_fmu.py
    python examples/studies/fmu_exit.py dist/CrepingUnit.fmu --runs 6

Each run is a fresh Python process that instantiates the FMU with fmpy's FMU2Slave (table
mode), takes two steps, has one discarded (a NaN input) and asks the FMU's status after it
(fmi2GetBooleanStatus, fmi2GetRealStatus), takes one more step and then exits in
one of three ways: leaving the instance unfreed, after terminate() and freeInstance(), or
with os._exit(0) after flushing its output. The table gives the exit statuses of each way
(134: aborted, "corrupted double-linked list"). A host that aborts or ends with os._exit(0)
cannot remove the folder it extracted the FMU to, so the study gives each one a temporary
folder and removes it.
"""

import argparse
import collections
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from crepe_model.cli import Parser, run_command
from crepe_model.errors import CrepeError

WAYS = ("unfreed", "freed", "os._exit")


def host(fmu: Path, way: str, unzipdir: Path) -> None:
    """One host process: the FMU extracted to ``unzipdir`` (the caller's to remove), steps, a
    discarded step, a step, and the exit ``way``."""
    from ctypes import byref

    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Real

    fmi2Terminated, fmi2LastSuccessfulTime = 3, 2  # fmi2StatusKind  # noqa: N806

    description = read_model_description(str(fmu))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid,
                      unzipDirectory=extract(str(fmu), unzipdir=str(unzipdir)),
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName="exit")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 1.0)
    slave.doStep(1.0, 1.0)
    speed = slave.getReal([refs["yankee_speed"]])
    slave.setReal([refs["yankee_speed"]], [math.nan])
    try:
        slave.doStep(2.0, 1.0)
    except FMICallException:  # discarded, as it should be; asked why, as FMI 2.0 lets a master
        terminated, last = fmi2Boolean(), fmi2Real()
        slave.fmi2GetBooleanStatus(slave.component, fmi2Terminated, byref(terminated))
        slave.fmi2GetRealStatus(slave.component, fmi2LastSuccessfulTime, byref(last))
    slave.setReal([refs["yankee_speed"]], speed)
    slave.doStep(2.0, 1.0)
    print(f"creping force {slave.getReal([refs['creping_force']])[0]:.1f} N/m", flush=True)
    if way == "freed":
        slave.terminate()
        slave.freeInstance()
    elif way == "os._exit":
        os._exit(0)


def exit_statuses(fmu: Path, runs: int) -> dict[str, collections.Counter]:
    """The exit statuses of ``runs`` host processes for each way of exiting."""
    statuses = {}
    for way in WAYS:
        statuses[way] = collections.Counter(host_status(fmu, way) for _ in range(runs))
    return statuses


def host_status(fmu: Path, way: str) -> int:
    """The exit status of one host process exiting ``way``; the folder it extracted the FMU
    to is removed however it ended."""
    with tempfile.TemporaryDirectory(prefix="fmu_exit_") as unzipdir:
        return subprocess.run([sys.executable, __file__, str(fmu), "--host", way,
                               "--unzip-dir", unzipdir], capture_output=True,
                              text=True).returncode


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("fmu", type=Path, help="the CrepingUnit FMU (python build_fmu.py writes "
                                          "dist/CrepingUnit.fmu)")
    p.add_argument("--runs", type=int, default=6, help="host processes for each way of exiting "
                                                       "(default 6)")
    p.add_argument("--host", choices=WAYS, help="be one host process that exits this way (the "
                                                "study starts these itself)")
    p.add_argument("--unzip-dir", type=Path, help="with --host: the folder to extract the FMU "
                                                  "to (the study makes and removes it)")
    return p


def main() -> None:
    args = parser().parse_args()
    if not args.fmu.is_file():
        raise CrepeError(f"{args.fmu}: no such FMU; build it with 'python build_fmu.py'")
    if args.runs < 1:
        raise CrepeError(f"--runs {args.runs}: give at least 1")
    if args.host:
        if args.unzip_dir is None:
            raise CrepeError("--host: give --unzip-dir, the folder to extract the FMU to")
        host(args.fmu, args.host, args.unzip_dir)
        return
    print("exit way | runs | exit statuses (134: aborted)")
    for way, counts in exit_statuses(args.fmu, args.runs).items():
        shown = ", ".join(f"{status} x {count}" for status, count in sorted(counts.items()))
        print(f"{way} | {sum(counts.values())} | {shown}")


if __name__ == "__main__":
    sys.exit(run_command(main))
