"""The CrepingUnit FMU (FMI 2.0 co-simulation): a thin pythonfmu adapter over
:class:`crepe_model.unit.CrepingUnit`, which holds the model, the variables and their
checks; live evaluations run in a worker process (:mod:`crepe_model.unit_worker`). Every
call is guarded: a Python exception is logged with its traceback and turned
into fmi2Discard (doStep) or a refused state, never into fmi2Fatal; calls FMI 2.0 does not
allow are refused as :class:`crepe_model.fmi.GuardedSlave` says. Before initialisation (after
fmi2Instantiate or fmi2Reset) and in Initialization Mode the outputs are computed when read,
at the values set so far. Its FMU states record what made them (GUID, code, response
table): a state of another build is refused."""

import json
import traceback
from functools import partial
from pathlib import Path
from urllib.parse import unquote, urlparse
from xml.etree import ElementTree

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

import crepe_model.response_table  # noqa: F401 (imported now: see resources_folder)
from crepe_model.fmi import GuardedSlave, moment, register
from crepe_model.unit import ORIGIN_FILE, VARIABLES, UnitInputError, unit_origin
from crepe_model.unit import CrepingUnit as UnitModel
from crepe_model.unit_worker import WORKER

LEVELS = {"warning": Fmi2Status.warning, "discard": Fmi2Status.discard,
          "error": Fmi2Status.error}


def resources_folder(resources: str | None) -> Path:
    """This instance's resources folder. Files are read from here, not from where the
    crepe_model package was first imported in the process: another FMU instance may have
    imported it from an extraction folder its importer has deleted since."""
    if not resources:
        return Path(crepe_model.response_table.__file__).resolve().parents[1]
    if resources.startswith("file:"):
        resources = unquote(urlparse(resources).path)
    return Path(resources)


def fmu_guid(resources: Path) -> str | None:
    """The GUID of the FMU extracted around ``resources`` (its modelDescription.xml), or
    None where there is none (the builder's instance)."""
    try:
        return ElementTree.parse(resources.parent / "modelDescription.xml").getroot().get("guid")
    except (OSError, ElementTree.ParseError):
        return None


def fmu_origin(resources: Path, table_file: str) -> dict:
    """What produces this FMU's states: GUID, code and response table
    (:func:`crepe_model.unit.unit_origin`)."""
    try:
        code = json.loads((resources / ORIGIN_FILE).read_text())
    except (OSError, ValueError):  # not an FMU's resources (or damaged): hashed here
        code = None
    return unit_origin(table_file, code, fmu_guid(resources))


class CrepingUnit(GuardedSlave, Fmi2Slave):
    """Creping force, crepe wavelength and stretch from process setpoints."""

    author = "crepe_model developers"
    description = ("Quasi-steady creping response (Pan 2019 particle model): creping force, "
                   "crepe wavelength and amplitude, stretch and initial modulus of the creped "
                   "sheet, from Yankee speed, creping ratio, blade angle, adhesion and basis "
                   "weight")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        resources = resources_folder(self.resources)
        table_file = str(resources / "crepe_model" / "data" / "response_table.json")
        self.unit = UnitModel(  # live runs in a worker process
            evaluator=partial(WORKER.evaluate, package_root=str(resources)),
            table_file=table_file, origin=partial(fmu_origin, resources, table_file))
        self.outputs_stale = True
        register(self, VARIABLES, self.unit.values, on_set=self.changed)

    def report(self, messages) -> None:
        for level, text in messages:
            self.log(text, LEVELS[level])

    def failed(self, where: str) -> None:
        self.log(f"{where}: {traceback.format_exc()}", Fmi2Status.error)

    def changed(self, name: str) -> None:
        self.outputs_stale = True

    def initialise_unit(self, where: str) -> list:
        """The unit's parameters checked and its outputs computed at the values set so far;
        its messages."""
        start = self.start_time or 0.0
        try:
            return self.unit.initialize(start)
        except UnitInputError as exc:
            if self.unit.problem:
                return [("error", f"{exc}; every doStep is refused until reset")]
            return [("error", f"{exc}; at initialisation (t = {moment(start)} s): no outputs, "
                              "model_status 4, until a step with possible inputs")]
        except Exception:
            self.failed(where)
            self.unit.refuse("the unit failed to initialise (see the logged traceback)")
            return []

    def settled(self) -> None:
        """Before initialisation and in Initialization Mode the outputs (InitialUnknowns)
        follow the inputs and parameters set so far (after fmi2Reset as after
        fmi2Instantiate); the messages wait for exitInitializationMode."""
        if self.mode in ("instantiated", "initialization") and self.outputs_stale:
            self.outputs_stale = False
            self.initialise_unit("a getter before exitInitializationMode")

    def get_real(self, vrs):
        self.settled()
        return super().get_real(vrs)

    def get_integer(self, vrs):
        self.settled()
        return super().get_integer(vrs)

    def exit_initialization_mode(self):
        self.report(self.initialise_unit("exitInitializationMode"))
        self.enter_step_mode()

    def take_step(self, current_time: float, step_size: float) -> bool:
        """The unit's step (:meth:`crepe_model.fmi.GuardedSlave.do_step` refuses, warns and
        catches around it): discarded while the unit is refused or for impossible inputs;
        a failed live run discards the step with its messages."""
        if self.unit.problem:
            self.log(f"{self.unit.problem}; reset the instance", Fmi2Status.discard)
            return False
        try:
            ok, messages = self.unit.step(current_time, step_size)
        except UnitInputError as exc:
            self.log(f"{exc}; step at t = {moment(current_time)} s refused", Fmi2Status.discard)
            return False
        if not ok:  # a failed live run: the step is discarded, so are its messages
            messages = [("discard" if level == "error" else level, text)
                        for level, text in messages]
        self.report(messages)
        return ok

    def _get_fmu_state(self):
        return {"unit": self.unit.snapshot(), "clock": self.clock}

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        """fmi2SerializeFMUstate: the state as JSON, its delay line as packed columns (a
        state read back by fmi2DeSerializeFMUstate is JSON-ready already)."""
        if isinstance(state, dict) and isinstance(state.get("unit"), dict):
            state = {**state, "unit": UnitModel.json_ready(state["unit"])}
        return json.dumps(state).encode()

    def restore_state(self, state):
        unit, clock = state["unit"], state["clock"]
        self.unit.restore(unit)
        self.clock = clock
