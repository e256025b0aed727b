"""SprayBoom (FMI 2.0 co-simulation, pythonfmu): the adhesive spray boom and the Yankee
coating it builds.

The spray rate is the adhesive add-on per Yankee area (kg/m2, displayed mg/m2). The coating
responds as a first-order lag (``time_constant``: the coating is renewed over many Yankee
revolutions), and its mode-I fracture energy is linear in the add-on::

    G_target = base_adhesion + adhesion_gain * spray_rate
    time_constant * dG/dt = G_target - G

The update is exact for a spray rate held over the step (results depend on a master's step
size only through how often it samples the input). At ``exitInitializationMode`` the coating
starts in steady state at the current spray rate; during initialisation mode the output
already follows the input.
"""

import math
import traceback

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from crepe_model.fmi import Variable, register, start_values

VARIABLES: tuple[Variable, ...] = (
    Variable("spray_rate", "input", "adhesive add-on sprayed per Yankee area", "kg/m2",
             "mg/m2", start=30e-6, minimum=0.0, maximum=500e-6, nominal=30e-6),
    Variable("adhesion_gain", "parameter",
             "fracture energy of the coating per adhesive add-on (dG/d spray rate)", "N.m/kg",
             start=5e5, minimum=0.0, maximum=1e8, nominal=5e5),
    Variable("base_adhesion", "parameter", "fracture energy of the coating without spray",
             "N/m", start=10.0, minimum=0.0, maximum=200.0, nominal=10.0),
    Variable("time_constant", "parameter", "time constant of the coating (first-order lag; "
             "0 = none)", "s", start=10.0, minimum=0.0, maximum=3600.0, nominal=10.0),
    Variable("adhesion_target", "output",
             "steady-state fracture energy at the current spray rate", "N/m", nominal=25.0),
    Variable("adhesion_energy", "output", "mode-I fracture energy G_IC of the coating",
             "N/m", nominal=25.0),
)


def clamped_inputs(values: dict[str, float]) -> tuple[dict[str, float], list[str]]:
    """The inputs clamped to their declared range, and a warning per clamped input; a
    non-finite input raises ValueError (the step is refused)."""
    out, warnings = {}, []
    for v in VARIABLES:
        if v.causality != "input":
            continue
        value = float(values[v.name])
        if not math.isfinite(value):
            raise ValueError(f"input {v.name} = {value!r} {v.unit} is not finite")
        out[v.name] = min(max(value, v.minimum), v.maximum)
        if out[v.name] != value:
            warnings.append(f"input {v.name} = {value:.6g} {v.unit} is outside its range "
                            f"[{v.minimum:.6g}, {v.maximum:.6g}] {v.unit}; clamped")
    return out, warnings


def parameter_problems(values: dict[str, float]) -> list[str]:
    """A message per parameter outside its declared range."""
    return [f"parameter {v.name} = {values[v.name]!r} {v.unit} is outside its range "
            f"[{v.minimum:g}, {v.maximum:g}] {v.unit}" for v in VARIABLES
            if v.causality == "parameter" and not (
                math.isfinite(float(values[v.name]))
                and v.minimum <= float(values[v.name]) <= v.maximum)]


def lag(x: float, target: float, dt: float, tau: float) -> float:
    """First-order lag tau x' = target - x over dt with the target held (exact)."""
    if tau <= 0.0:
        return target
    return target + (x - target) * math.exp(-dt / tau)


class SprayModel:
    """The spray boom's values (every FMI variable, by name); the state is
    ``adhesion_energy``."""

    def __init__(self) -> None:
        self.values: dict[str, float] = start_values(VARIABLES)
        self.settle()

    def target(self) -> tuple[float, list[str]]:
        """Steady-state adhesion at the (clamped) spray rate, and the clamping warnings."""
        inputs, warnings = clamped_inputs(self.values)
        return (float(self.values["base_adhesion"])
                + float(self.values["adhesion_gain"]) * inputs["spray_rate"]), warnings

    def settle(self) -> None:
        """Steady state at the current input (initialisation)."""
        try:
            target, _ = self.target()
        except ValueError:
            return
        self.values.update(adhesion_target=target, adhesion_energy=target)

    def step(self, dt: float) -> list[str]:
        target, warnings = self.target()
        self.values["adhesion_target"] = target
        self.values["adhesion_energy"] = lag(float(self.values["adhesion_energy"]), target, dt,
                                             float(self.values["time_constant"]))
        return warnings

    def state(self) -> dict:
        return {"values": dict(self.values)}

    def restore(self, state: dict) -> None:
        self.values.clear()
        self.values.update(state["values"])


class SprayBoom(Fmi2Slave):
    """Adhesive spray boom: spray rate to coating fracture energy, with a lag."""

    author = "crepe_model developers"
    description = ("Adhesive spray boom: spray rate (adhesive add-on, kg/m2) to the mode-I "
                   "fracture energy of the Yankee coating (N/m) through a gain and a "
                   "first-order lag")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.model = SprayModel()
        self.initializing = True
        self.problem = ""  # a parameter outside its range: every step is refused
        register(self, VARIABLES, self.model.values, on_set=self.changed)

    def changed(self, name: str) -> None:
        if self.initializing:
            self.model.settle()

    def exit_initialization_mode(self):
        self.problem = "; ".join(parameter_problems(self.model.values))
        if self.problem:
            self.log(self.problem + "; every doStep is refused", Fmi2Status.error)
        self.model.settle()
        self.initializing = False

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.problem:
            self.log(self.problem, Fmi2Status.error)
            return False
        try:
            for text in self.model.step(step_size):
                self.log(text, Fmi2Status.warning)
        except Exception:  # a non-finite input or a bug: logged, the step refused
            self.log(f"doStep at t = {current_time:g} s: {traceback.format_exc()}",
                     Fmi2Status.error)
            return False
        return True

    def _get_fmu_state(self):
        return {"model": self.model.state(), "initializing": self.initializing,
                "problem": self.problem}

    def _set_fmu_state(self, state):
        self.model.restore(state["model"])
        self.initializing = state["initializing"]
        self.problem = state["problem"]
