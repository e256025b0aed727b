"""crepe_model: the particle-dynamics creping model of Pan (2019) and its FMI unit.

From Python::

    import crepe_model

    outcome = crepe_model.run("examples/scenes/fig2_10_periodic_folding.toml",
                              {"blade.angle": "90 deg"}, output_dir="runs/fig2_10_90deg")
    outcome.summary["wavelength"]      # m (SI throughout)
    outcome.result.creping_force       # N/m, the time series
    crepe_model.load_run("runs/fig2_10_90deg")   # read a saved run back
    crepe_model.study("examples/sweeps/table2_1_elastic.toml", workers=2).impact
"""

from importlib import import_module

__version__ = "0.2.0"

_EXPORTS = {  # public name -> the module that defines it (imported when first used)
    "run": "api",
    "Run": "api",
    "study": "api",
    "Study": "api",
    "compare_to_lab": "api",
    "load_scene": "scene",
    "scene_from_dict": "scene",
    "load_run": "results",
    "CrepeError": "errors",
    "SceneError": "errors",
    "SimulationError": "errors",
    "UserInterruptError": "errors",
}
__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    """The public names, imported on first use: ``import crepe_model`` stays light."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'crepe_model' has no attribute {name!r}")
    return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)


def __dir__() -> list[str]:
    """The module's names with the public ones not imported yet (``dir``, completion)."""
    return sorted({*globals(), *__all__})
