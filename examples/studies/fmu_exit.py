"""How often a Python host of the CrepingUnit FMU aborts at exit (pythonfmu 0.6.9's finalizer
reads freed memory; README, "Exit of a Python host"):

    python build_fmu.py
    python examples/studies/fmu_exit.py dist/CrepingUnit.fmu --runs 6

Each run is a fresh Python process that instantiates the FMU with fmpy's FMU2Slave (table
mode), takes two steps, has one discarded (a NaN input) and asks the FMU's status after it
(fmi2GetBooleanStatus, fmi2GetRealStatus), takes one more step and then exits in
one of three ways: leaving the instance unfreed, after terminate() and freeInstance(), or
with os._exit(0) after flushing its output. The table gives the exit statuses of each way
(134: aborted, "corrupted double-linked list").
"""

import argparse
import collections
import math
import os
import subprocess
import sys
from pathlib import Path

from crepe_model.cli import Parser, run_command
from crepe_model.errors import CrepeError

WAYS = ("unfreed", "freed", "os._exit")


def host(fmu: Path, way: str) -> None:
    """One host process: steps, a discarded step, a step, and the exit ``way``."""
    from ctypes import byref

    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Real

    fmi2Terminated, fmi2LastSuccessfulTime = 3, 2  # fmi2StatusKind  # noqa: N806

    description = read_model_description(str(fmu))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu)),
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
        done = [subprocess.run([sys.executable, __file__, str(fmu), "--host", way],
                               capture_output=True, text=True).returncode for _ in range(runs)]
        statuses[way] = collections.Counter(done)
    return statuses


def parser() -> argparse.ArgumentParser:
    """The command line."""
    p = Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("fmu", type=Path, help="the CrepingUnit FMU (python build_fmu.py writes "
                                          "dist/CrepingUnit.fmu)")
    p.add_argument("--runs", type=int, default=6, help="host processes for each way of exiting "
                                                       "(default 6)")
    p.add_argument("--host", choices=WAYS, help="be one host process that exits this way (the "
                                                "study starts these itself)")
    return p


def main() -> None:
    args = parser().parse_args()
    if not args.fmu.is_file():
        raise CrepeError(f"{args.fmu}: no such FMU; build it with 'python build_fmu.py'")
    if args.runs < 1:
        raise CrepeError(f"--runs {args.runs}: give at least 1")
    if args.host:
        host(args.fmu, args.host)
        return
    print("exit way | runs | exit statuses (134: aborted)")
    for way, counts in exit_statuses(args.fmu, args.runs).items():
        shown = ", ".join(f"{status} x {count}" for status, count in sorted(counts.items()))
        print(f"{way} | {sum(counts.values())} | {shown}")


if __name__ == "__main__":
    sys.exit(run_command(main))
