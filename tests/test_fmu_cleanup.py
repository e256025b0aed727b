"""Extracted FMU folders are removed by whoever extracts them: the test hosts, `crepe unit
bench` (crepe_model.unit_bench) and the exit study. They piled up in the temporary
directory (1183 folders, 1.7 GB), one per low-level host, bench run and study run."""

import importlib.util
import sys
import tempfile
from pathlib import Path

import pytest

from crepe_model import unit_bench

sys.path.insert(0, str(Path(__file__).parent))
from fmu_hosts import LowLevel  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> str:
    sys.path.insert(0, str(ROOT))
    import build_fmu

    spec = next(s for s in build_fmu.FMUS if s.name == "CrepingUnit")
    return str(build_fmu.build(spec, tmp_path_factory.mktemp("dist")))


@pytest.fixture
def temporary_dir(tmp_path, monkeypatch) -> Path:
    """The temporary directory of this process and of the processes it starts."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setenv("TMPDIR", str(folder))
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def test_a_low_level_host_removes_the_folder_it_extracted(fmu, temporary_dir):
    host = LowLevel(fmu)
    assert Path(host.unzipdir).parent == temporary_dir
    host.fmu.doStep(0.0, 0.1)
    host.free()
    assert list(temporary_dir.iterdir()) == []


def test_a_low_level_host_leaves_a_given_folder_alone(fmu, temporary_dir, tmp_path):
    from fmpy import extract

    folder = extract(fmu, unzipdir=str(tmp_path / "given"))
    host = LowLevel(fmu, unzipdir=folder)
    host.free()
    assert (tmp_path / "given" / "modelDescription.xml").is_file()
    assert list(temporary_dir.iterdir()) == []


def test_unit_bench_removes_its_extraction_when_a_measurement_fails(fmu, temporary_dir,
                                                                     monkeypatch):
    def failing(path: str, unzipdir: str, cycles: int = 0) -> float:
        assert (Path(unzipdir) / "modelDescription.xml").is_file()
        raise RuntimeError("the measurement failed")

    monkeypatch.setattr(unit_bench, "startup", lambda path, cache_dir=None: {
        "first": 1.0, "evaluation": 0.5, "workers": 1})
    monkeypatch.setattr(unit_bench, "table_cycles", failing)
    with pytest.raises(RuntimeError, match="the measurement failed"):
        unit_bench.bench(fmu)
    assert list(temporary_dir.iterdir()) == []


def test_unit_bench_startup_host_leaves_no_folder(fmu, temporary_dir):
    """The start-up host (a fresh process, fidelity 1) extracted the FMU with fmpy's
    extract() and never removed it."""
    measured = unit_bench.startup(fmu)
    assert measured["workers"] == 1
    assert list(temporary_dir.iterdir()) == []


def test_the_exit_study_removes_every_host_folder(fmu, temporary_dir):
    """Its hosts end unfreed, freed or with os._exit(0): none can remove its own folder."""
    spec = importlib.util.spec_from_file_location(
        "fmu_exit", ROOT / "examples" / "studies" / "fmu_exit.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    statuses = study.exit_statuses(Path(fmu), runs=1)
    assert set(statuses) == set(study.WAYS)
    assert all(sum(counts.values()) == 1 for counts in statuses.values())
    assert list(temporary_dir.iterdir()) == []
