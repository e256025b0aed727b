"""Packaging: the declared dependencies, licence and sdist contents, the kernel cache's folder,
``--version``, ``python -m crepe_model`` and the package's public names."""

import fnmatch
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from conftest import crepe

import crepe_model

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())

CACHE_LOCATOR_NUMBA = (0, 62)
"""The first numba with ``numba.core.caching.InTreeCacheLocator`` (effects/compiled.py)."""

KERNEL_SCRIPT = """\
import sys
from crepe_model.cli import run_command

def load_a_kernel():
    from crepe_model.effects.bending import turning_angle
    from crepe_model.effects.compiled import cache_root

    print(turning_angle(0.0, 0.0, 1.0, 0.0, 1.0, 1.0), cache_root())

sys.exit(run_command(load_a_kernel))
"""


def floor(requirement: str) -> tuple[int, ...]:
    """The version after ``>=`` in a requirement, as a tuple of integers."""
    return tuple(int(part) for part in re.search(r">=\s*([\d.]+)", requirement)[1].split("."))


def without_cache_variables() -> dict[str, str]:
    return {k: v for k, v in os.environ.items()
            if k not in ("CREPE_MODEL_CACHE_DIR", "XDG_CACHE_HOME")}


def test_numba_floor_has_the_cache_locator_and_the_fmu_requires_the_same():
    sys.path.insert(0, str(ROOT))
    import build_fmu

    numba = next(d for d in PYPROJECT["project"]["dependencies"] if d.startswith("numba"))
    assert floor(numba) >= CACHE_LOCATOR_NUMBA
    shipped = build_fmu.requirements().splitlines()
    assert [line for line in shipped if line.startswith("numba")] == [numba]


@pytest.mark.parametrize("kind", ["missing", "a file"])
def test_an_unusable_cache_dir_variable_is_one_error_line(tmp_path, kind):
    given = Path("/proc/nonexistent") if kind == "missing" else tmp_path / "file"
    if kind == "a file":
        given.write_text("")
    done = crepe("validate", "max-force",
                 env={**without_cache_variables(), "CREPE_MODEL_CACHE_DIR": str(given)})
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(f"error: CREPE_MODEL_CACHE_DIR={given}: cannot keep the "
                                  "compiled kernels there (")
    assert len(done.stderr.splitlines()) == 1, done.stderr


def test_an_unwritable_default_cache_falls_back_to_the_temporary_directory(tmp_path):
    (tmp_path / "not_a_folder").write_text("")
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    env = {**without_cache_variables(), "XDG_CACHE_HOME": str(tmp_path / "not_a_folder"),
           "TMPDIR": str(temporary)}
    done = subprocess.run([sys.executable, "-c", KERNEL_SCRIPT], capture_output=True,
                          text=True, env=env, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    value, root = done.stdout.split()
    assert float(value) == pytest.approx(1.5707963267948966)
    assert Path(root).is_relative_to(temporary)
    assert list(Path(root).glob("effects/bending.turning_angle-*.nbi"))  # the kernel cached
    warnings = done.stderr.splitlines()
    assert len(warnings) == 1 and warnings[0].startswith("warning: compiled kernels kept in ")
    assert "CREPE_MODEL_CACHE_DIR" in warnings[0] and "not_a_folder" in warnings[0]


@pytest.mark.skipif(not hasattr(os, "getuid"), reason="POSIX owners")
def test_a_temporary_cache_folder_of_another_user_is_refused(tmp_path):
    from crepe_model.effects.compiled import unusable

    if os.getuid() != 0:
        pytest.skip("giving a folder to another user takes root")
    os.chown(tmp_path, os.getuid() + 1, -1)
    assert unusable(tmp_path, private=True) == f"{tmp_path} belongs to another user"
    assert unusable(tmp_path) is None


def test_the_licence_is_an_spdx_expression_with_its_file():
    assert PYPROJECT["project"]["license"] == "MIT"
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    setuptools = next(r for r in PYPROJECT["build-system"]["requires"]
                      if r.startswith("setuptools"))
    assert floor(setuptools) >= (77,)  # the first setuptools taking license-files


def test_build_fmu_outside_a_checkout_says_it_needs_one(tmp_path):
    shutil.copy(ROOT / "build_fmu.py", tmp_path)
    done = subprocess.run([sys.executable, str(tmp_path / "build_fmu.py")],
                          capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert done.stderr == (f"error: {tmp_path}: no pyproject.toml and no crepe_model/__init__.py;"
                           " build_fmu.py builds the FMUs from a source checkout of crepe_model:"
                           " run the one in the checkout\n")


def test_the_sdist_manifest_covers_every_tracked_file():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    included, grafted, excluded = set(), [], []
    for line in (ROOT / "MANIFEST.in").read_text().splitlines():
        command, *names = line.split("#")[0].split() or [""]
        {"include": included.update, "graft": grafted.extend,
         "global-exclude": excluded.extend}.get(command, lambda _: None)(names)
    wanted = [f for f in tracked if not f.startswith("crepe_model/")
              and f not in (".gitignore", "pyproject.toml")]  # the package: setuptools' own
    missing = [f for f in wanted if f not in included
               and not any(f.startswith(f"{folder}/") for folder in grafted)]
    dropped = [f for f in wanted if any(fnmatch.fnmatch(Path(f).name, p) for p in excluded)]
    assert missing == [] and dropped == []
    assert {"tests", "examples", "docs", "fmu_src"} <= set(grafted)


def test_version_names_the_code_hash_of_summaries_without_loading_kernels():
    from crepe_model.effects.compiled import source_tree_hash
    from crepe_model.results import code_hash

    done = crepe("--version", env={**os.environ, "CREPE_MODEL_CACHE_DIR": "/proc/nonexistent"})
    assert done.returncode == 0, done.stderr
    assert f" (compiled code {source_tree_hash()}), code_hash {code_hash()}, " in done.stdout


def test_python_m_crepe_model_is_the_crepe_command():
    done = subprocess.run([sys.executable, "-m", "crepe_model", "--version"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout == crepe("--version").stdout


def test_dir_lists_the_public_names():
    assert set(crepe_model.__all__) <= set(dir(crepe_model))
