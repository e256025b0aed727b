"""Exception types for user-facing errors of crepe_model.

Every :class:`CrepeError` is a problem with the user's input or run, not a bug: the CLI prints
``error: <message>`` and exits with status 2, without a traceback.
"""


class CrepeError(Exception):
    """Base class for user errors (bad input, failed run)."""


class SceneError(CrepeError):
    """Invalid scene file: syntax, unknown keys, wrong units, non-physical values."""


class SimulationError(CrepeError):
    """The simulation failed numerically (blow-up, unstable time step, ...). ``partial`` is
    the ``RunResult`` of what was computed up to the failure, where there was a run;
    ``creping_complete`` says the failure came after the creping stage had finished (in the
    tensile test), so that its records are sound."""

    partial = None
    creping_complete = False


class InstabilityError(SimulationError):
    """The explicit step went unstable (non-finite state or broken energy balance)."""


class UserInterruptError(SimulationError):
    """The user stopped the work (Ctrl-C, SIGINT). ``partial`` holds what a run had computed,
    and ``state`` the ``RunState`` to go on from (a checkpoint); a sweep's finished points are
    stored. The CLI exits with status 130."""

    state = None
