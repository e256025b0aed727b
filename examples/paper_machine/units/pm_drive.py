"""YankeeReelDrive (FMI 2.0 co-simulation, pythonfmu): the Yankee and reel drives.

Yankee: the speed setpoint passes a ramp-rate limiter (``ramp_rate``), whose output (the
speed reference) drives a first-order lag (``yankee_time_constant``, the closed speed loop
of the drive). Reel: draw control, the reel speed is commanded as ``(1 - ratio)`` times the
Yankee speed; the achieved ratio follows the creping-ratio setpoint with a first-order lag
(``draw_time_constant``). Outputs: ``yankee_speed``, ``reel_speed`` and the creping ratio
``(V_yankee - V_reel) / V_yankee``.

Every update is exact for inputs held over the step: the reference is piecewise linear in
time (a ramp at the limit until it meets the setpoint, then constant), and the lag's
response to a linear input is known in closed form. One step of 1 s or ten of 0.1 s give
the same state (to rounding) for held inputs; results depend on a master's step size only
through how often it samples the inputs.

At ``exitInitializationMode`` the drive starts in steady state at its inputs; during
initialisation mode its outputs already follow the inputs (a master propagating initial
values sees a consistent system).
"""

import math

from pythonfmu import Fmi2Slave

from crepe_model.fmi import (
    PlantModel,
    PlantSlave,
    Variable,
    clamped_inputs,
    first_order_lag,
    start_values,
)

MIN_PER_S = 60.0

VARIABLES: tuple[Variable, ...] = (
    Variable("yankee_speed_setpoint", "input", "Yankee speed setpoint", "m/s", "m/min",
             start=1200 / MIN_PER_S, minimum=0.0, maximum=3000 / MIN_PER_S, nominal=20.0),
    Variable("creping_ratio_setpoint", "input",
             "creping ratio setpoint (draw of the reel relative to the Yankee)", "1", "%",
             start=0.2, minimum=0.0, maximum=0.6, nominal=0.2),
    Variable("ramp_rate", "parameter", "largest rate of change of the Yankee speed reference",
             "m/s2", "m/min/s", start=20 / MIN_PER_S, minimum=1e-4, maximum=10.0,
             nominal=0.3),
    Variable("yankee_time_constant", "parameter",
             "time constant of the Yankee speed loop (first-order lag; 0 = none)", "s",
             start=2.0, minimum=0.0, maximum=600.0, nominal=2.0),
    Variable("draw_time_constant", "parameter",
             "time constant of the reel draw control (first-order lag; 0 = none)", "s",
             start=1.0, minimum=0.0, maximum=600.0, nominal=1.0),
    Variable("yankee_speed_reference", "output",
             "ramp-limited Yankee speed reference (input of the speed loop)", "m/s", "m/min",
             nominal=20.0),
    Variable("yankee_speed", "output", "Yankee surface speed V_yankee", "m/s", "m/min",
             nominal=20.0),
    Variable("reel_speed", "output", "reel speed V_reel", "m/s", "m/min", nominal=16.0),
    Variable("creping_ratio", "output", "creping ratio (V_yankee - V_reel)/V_yankee", "1",
             "%", nominal=0.2),
)


def lag_of_ramp(x: float, start: float, slope: float, dt: float, tau: float) -> float:
    """First-order lag over dt driven by the linear input start + slope*s (exact):
    x(s) = u(s) - slope*tau + (x0 - start + slope*tau) exp(-s/tau)."""
    if tau <= 0.0:
        return start + slope * dt
    return start + slope * dt - slope * tau + (x - start + slope * tau) * math.exp(-dt / tau)


def drive_step(reference: float, speed: float, ratio: float, speed_setpoint: float,
               ratio_setpoint: float, dt: float, ramp_rate: float, tau_yankee: float,
               tau_draw: float) -> tuple[float, float, float]:
    """(reference, speed, ratio) after dt with the setpoints held (exact)."""
    gap = speed_setpoint - reference
    reach = abs(gap) / ramp_rate  # time the reference needs to meet the setpoint
    slope = math.copysign(ramp_rate, gap)
    if reach >= dt:  # at the rate limit for the whole step
        speed = lag_of_ramp(speed, reference, slope, dt, tau_yankee)
        reference = speed_setpoint if reach == dt else reference + slope * dt
    else:  # ramps for `reach`, then holds at the setpoint
        if reach > 0.0:
            speed = lag_of_ramp(speed, reference, slope, reach, tau_yankee)
        reference = speed_setpoint
        speed = first_order_lag(speed, reference, dt - reach, tau_yankee)
    return reference, speed, first_order_lag(ratio, ratio_setpoint, dt, tau_draw)


class DriveModel(PlantModel):
    """The drive's values (every FMI variable, by name) and its state."""

    def __init__(self) -> None:
        self.values: dict[str, float] = start_values(VARIABLES)
        self.ratio = 0.0  # achieved draw ratio (state of the draw lag)
        self.settle()

    def publish(self, reference: float, speed: float) -> None:
        reel = speed * (1.0 - self.ratio)
        self.values.update(yankee_speed_reference=reference, yankee_speed=speed,
                           reel_speed=reel,
                           creping_ratio=(speed - reel) / speed if speed > 0 else self.ratio)

    def settle(self) -> None:
        """Steady state at the current inputs (initialisation)."""
        try:
            inputs, _ = clamped_inputs(VARIABLES, self.values)
        except ValueError:
            return  # keep the previous outputs until the input is finite
        self.ratio = inputs["creping_ratio_setpoint"]
        speed = inputs["yankee_speed_setpoint"]
        self.publish(speed, speed)

    def step(self, dt: float) -> list[str]:
        inputs, warnings = clamped_inputs(VARIABLES, self.values)
        v = self.values
        reference, speed, self.ratio = drive_step(
            v["yankee_speed_reference"], v["yankee_speed"], self.ratio,
            inputs["yankee_speed_setpoint"], inputs["creping_ratio_setpoint"], dt,
            float(v["ramp_rate"]), float(v["yankee_time_constant"]),
            float(v["draw_time_constant"]))
        self.publish(reference, speed)
        return warnings

    def state(self) -> dict:
        return {**super().state(), "ratio": self.ratio}

    def restore(self, state: dict) -> None:
        super().restore(state)
        self.ratio = state["ratio"]


class YankeeReelDrive(PlantSlave, Fmi2Slave):
    """Yankee and reel drives: ramp-limited, lagged Yankee speed; reel in draw control."""

    description = ("Yankee and reel drives: Yankee speed setpoint through a ramp-rate limit "
                   "and a first-order lag; reel speed in draw control from the creping-ratio "
                   "setpoint (first-order lag); creping ratio (V_yankee - V_reel)/V_yankee")

    variables = VARIABLES
    model_class = DriveModel

