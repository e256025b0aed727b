"""crepe_model: the particle-dynamics creping model of Pan (2019) and its FMI unit."""

__version__ = "0.2.0"
