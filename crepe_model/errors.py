"""Exception types for user-facing errors of crepe_model.

Every :class:`CrepeError` is a problem with the user's input or run, not a bug: the CLI prints
``error: <message>`` and exits with status 2, without a traceback. A stop by the user
(:class:`UserInterruptError`) is a KeyboardInterrupt, not an Exception, as Python's
convention has it: ``except Exception`` does not swallow a Ctrl-C.
"""

import sys
import warnings
from pathlib import Path
from typing import TypeVar

PACKAGE_DIR = str(Path(__file__).resolve().parent)
"""The package's folder: a warning points at the first line outside it."""


class CrepeError(Exception):
    """Base class for user errors (bad input, failed run)."""


class SceneError(CrepeError):
    """Invalid scene file: syntax, unknown keys, wrong units, non-physical values."""


class SimulationError(CrepeError):
    """The simulation failed numerically (blow-up, broken energy balance, collapsed link; a
    given time step above the stability limit is a SceneError, refused before the first
    step). ``partial`` is
    the ``RunResult`` of what was computed up to the failure, where there was a run;
    ``creping_complete`` says the failure came after the creping stage had finished (in the
    tensile test), so that its records are sound."""

    partial = None
    creping_complete = False


class InstabilityError(SimulationError):
    """The explicit step went unstable (non-finite state or broken energy balance)."""


class UserInterruptError(KeyboardInterrupt):
    """The user stopped the work (Ctrl-C, SIGINT): a KeyboardInterrupt that says what was
    stopped and what is kept. ``partial`` holds what a run had computed (a sweep's: its
    ``SweepOutcome``), and ``state`` the ``RunState`` to go on from (a checkpoint); a sweep's
    finished points are stored. The CLI exits with status 130."""

    partial = None
    state = None
    creping_complete = False


Stop = TypeVar("Stop", SimulationError, UserInterruptError)


def retold(error: Stop, message: str) -> Stop:
    """``error`` again with a new ``message``, of its type and with what it carries
    (``partial``, ``state``, ``creping_complete``)."""
    again = type(error)(message)
    again.__dict__.update(vars(error))
    return again


def warn(message: str, category: type[Warning] = UserWarning) -> None:
    """``warnings.warn`` pointing at the caller of the library (a script's or a notebook
    cell's line), not at the library's own line that noticed it."""
    frame, level = sys._getframe(1), 2
    while frame.f_back is not None and frame.f_code.co_filename.startswith(PACKAGE_DIR):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)  # ``level`` names ``frame``
