"""StretchController (FMI 2.0 co-simulation, pythonfmu): a PI loop trimming the
creping-ratio setpoint to hold a target stretch (stretch rises with creping ratio).

With the error ``e = stretch_target - stretch`` held over a step of length dt (the value the
master sampled at the start of the step)::

    I <- I + integral_gain * e * dt          (exact for a held error)
    u  = creping_ratio_base + proportional_gain * e + I
    creping_ratio_setpoint = clamp(u, ratio_min, ratio_max)

Anti-windup (clamping): where the step's integration would carry the output past a limit in
the direction the error pushes it, the integral moves only as far as puts the output at that
limit (never against the error), so the state at a limit does not depend on the step size;
it is kept within ``[ratio_min - base, ratio_max - base]``. The output is updated at the end
of each step (a sampled controller): it holds over the next step, so the loop through the
creping unit has no algebraic loop. At initialisation the integral is 0 and the output is
the base ratio (clamped).
"""


from pythonfmu import Fmi2Slave

from crepe_model.fmi import PlantModel, PlantSlave, Variable, clamped_inputs, start_values

VARIABLES: tuple[Variable, ...] = (
    Variable("stretch", "input", "measured stretch of the creped sheet", "1", "%",
             start=0.3, minimum=0.0, maximum=5.0, nominal=0.3),
    Variable("stretch_target", "input", "target stretch", "1", "%",
             start=0.3, minimum=0.0, maximum=5.0, nominal=0.3),
    Variable("creping_ratio_base", "input",
             "feed-forward creping ratio (the setpoint with zero trim)", "1", "%",
             start=0.2, minimum=0.0, maximum=0.6, nominal=0.2),
    Variable("proportional_gain", "parameter",
             "creping ratio per unit stretch error (proportional part)", "1",
             start=0.3, minimum=0.0, maximum=100.0, nominal=0.3),
    Variable("integral_gain", "parameter",
             "creping ratio per unit stretch error and second (integral part)", "1/s",
             start=0.1, minimum=0.0, maximum=100.0, nominal=0.1),
    Variable("ratio_min", "parameter", "lowest creping-ratio setpoint", "1", "%",
             start=0.15, minimum=0.0, maximum=0.6, nominal=0.15),
    Variable("ratio_max", "parameter", "highest creping-ratio setpoint", "1", "%",
             start=0.40, minimum=0.0, maximum=0.6, nominal=0.4),
    Variable("creping_ratio_setpoint", "output", "trimmed creping-ratio setpoint", "1", "%",
             nominal=0.2),
    Variable("stretch_error", "output", "stretch_target - stretch (at the last sample)", "1",
             "%", nominal=0.01),
    Variable("integral", "output", "integral part of the trim", "1", "%", nominal=0.01),
)
BY_NAME = {variable.name: variable for variable in VARIABLES}


def pi_step(integral: float, error: float, base: float, dt: float, kp: float, ki: float,
            lo: float, hi: float) -> tuple[float, float]:
    """(integral, output) after dt with the error held; the integral is clamped where the
    output reaches a limit the error pushes it towards."""
    candidate = integral + ki * error * dt
    if error > 0.0:  # up to the integral that puts the output at hi, never down
        integral = min(candidate, max(integral, hi - base - kp * error))
    elif error < 0.0:  # down to the integral that puts the output at lo, never up
        integral = max(candidate, min(integral, lo - base - kp * error))
    integral = min(max(integral, lo - base), hi - base)
    return integral, min(max(base + kp * error + integral, lo), hi)


class ControllerModel(PlantModel):
    """The controller's values (every FMI variable, by name); the state is ``integral``."""

    def __init__(self) -> None:
        self.values: dict[str, float] = start_values(VARIABLES)
        self.settle()

    def settle(self) -> None:
        """Initial outputs: zero integral, the base ratio (clamped)."""
        try:
            x, _ = clamped_inputs(VARIABLES, self.values)
        except ValueError:
            return
        lo, hi = float(self.values["ratio_min"]), float(self.values["ratio_max"])
        self.values.update(integral=0.0, stretch_error=x["stretch_target"] - x["stretch"],
                           creping_ratio_setpoint=min(max(x["creping_ratio_base"], lo), hi))

    def step(self, dt: float) -> list[str]:
        x, warnings = clamped_inputs(VARIABLES, self.values)
        v = self.values
        error = x["stretch_target"] - x["stretch"]
        v["integral"], v["creping_ratio_setpoint"] = pi_step(
            float(v["integral"]), error, x["creping_ratio_base"], dt,
            float(v["proportional_gain"]), float(v["integral_gain"]), float(v["ratio_min"]),
            float(v["ratio_max"]))
        v["stretch_error"] = error
        return warnings


class StretchController(PlantSlave, Fmi2Slave):
    """PI stretch controller trimming the creping-ratio setpoint (anti-windup)."""

    description = ("PI controller with anti-windup trimming the creping-ratio setpoint to "
                   "hold a target stretch of the creped sheet")

    variables = VARIABLES
    model_class = ControllerModel


    def parameter_problems(self) -> list[str]:
        values = self.model.values
        low, high = (BY_NAME[name].shown(values[name]) for name in ("ratio_min", "ratio_max"))
        crossed = ([f"parameter ratio_min = {low} exceeds ratio_max = {high}"]
                   if values["ratio_min"] > values["ratio_max"] else [])
        return crossed + super().parameter_problems()
