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


from pythonfmu import Fmi2Slave

from crepe_model.fmi import (
    PlantModel,
    PlantSlave,
    Variable,
    clamped_inputs,
    first_order_lag,
    start_values,
)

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


class SprayModel(PlantModel):
    """The spray boom's values (every FMI variable, by name); the state is
    ``adhesion_energy``."""

    def __init__(self) -> None:
        self.values: dict[str, float] = start_values(VARIABLES)
        self.settle()

    def target(self) -> tuple[float, list[str]]:
        """Steady-state adhesion at the (clamped) spray rate, and the clamping warnings."""
        inputs, warnings = clamped_inputs(VARIABLES, self.values)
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
        self.values["adhesion_energy"] = first_order_lag(
            float(self.values["adhesion_energy"]), target, dt, float(self.values["time_constant"]))
        return warnings


class SprayBoom(PlantSlave, Fmi2Slave):
    """Adhesive spray boom: spray rate to coating fracture energy, with a lag."""

    description = ("Adhesive spray boom: spray rate (adhesive add-on, kg/m2) to the mode-I "
                   "fracture energy of the Yankee coating (N/m) through a gain and a "
                   "first-order lag")

    variables = VARIABLES
    model_class = SprayModel

