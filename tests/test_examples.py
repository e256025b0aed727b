"""Every example scene loads."""

from pathlib import Path

import pytest

from crepe_model.scene import load_scene

SCENES = sorted((Path(__file__).parents[1] / "examples" / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_example_scene_loads(path):
    scene = load_scene(path)
    assert scene.numerics.particles >= 3


SWEEPS = sorted((Path(__file__).parents[1] / "examples" / "sweeps").glob("*.toml"))


@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_example_sweep_loads(path):
    from crepe_model.sweep import load_sweep

    assert len(load_sweep(path).points()) >= 2
