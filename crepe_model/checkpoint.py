"""Checkpoints: the state of a run stopped with Ctrl-C or SIGTERM, to resume it from there.

A checkpoint is two pickles in one file: a small header (the format, the package's source
hash and the scene's hash), then the :class:`~crepe_model.simulate.RunState` (the particle
system with every effect's state, the records so far, the clock and the energy ledger), so that
which scene a checkpoint is of can be read without loading its state
(:func:`checkpoint_scene_hash`). It is resumed only by the same code for the same scene, so the
resumed run gives the records an uninterrupted run gives, to the last bit. Like any pickle, load
only checkpoints you made yourself.
"""

import pickle
import time
from pathlib import Path

from .errors import CrepeError

CHECKPOINT = "checkpoint.pkl"
STOPPED_DIR = "interrupted"  # where a stopped run's records and checkpoint go, in its DIR
FORMAT = 2  # 1 was one pickle of the header and the state together


def find_checkpoint(out_dir: Path) -> Path:
    """The newer of a run's two checkpoints: ``DIR/interrupted/checkpoint.pkl`` (a stop) and
    ``DIR/checkpoint.pkl`` (``--checkpoint-every``); refused where there is neither."""
    found = [path for path in (Path(out_dir) / STOPPED_DIR / CHECKPOINT,
                               Path(out_dir) / CHECKPOINT) if path.is_file()]
    if not found:
        raise CrepeError(f"{out_dir}: no checkpoint here (a 'crepe run' stopped with Ctrl-C or "
                         f"SIGTERM leaves one in {STOPPED_DIR}/, and --checkpoint-every one "
                         "beside run.h5)")
    return max(found, key=lambda path: path.stat().st_mtime_ns)


def save_checkpoint(state, path: Path) -> Path:
    """Write ``state`` (a RunState) to ``path`` atomically; return the path."""
    from .effects.compiled import source_tree_hash
    from .results import atomic_path
    from .scene import scene_hash

    header = {"format": FORMAT, "code": source_tree_hash(every_module=True),
              "scene_hash": scene_hash(state.scene)}
    pickled = (pickle.dumps(header, protocol=pickle.HIGHEST_PROTOCOL)
               + pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))
    with atomic_path(Path(path), len(pickled)) as tmp:
        tmp.write_bytes(pickled)
    return Path(path)


UNREADABLE = (pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError,
              IndexError, TypeError)
"""What unpickling a file that is not a checkpoint (or a truncated one) raises."""


def checkpoint_scene_hash(path: Path) -> str | None:
    """The hash of the scene the checkpoint ``path`` is of, read from its header alone; None
    where the file cannot be read as a checkpoint."""
    try:
        with Path(path).open("rb") as file:
            header = pickle.load(file)
    except (OSError, *UNREADABLE):
        return None
    digest = header.get("scene_hash") if isinstance(header, dict) else None
    return digest if isinstance(digest, str) else None


def load_checkpoint(path: Path, scene):
    """The RunState in ``path`` for ``scene``, refused with a clear message if it is missing,
    is not a checkpoint, or was made by other code or for another scene."""
    from .effects.compiled import source_tree_hash
    from .scene import scene_hash

    path = Path(path)
    if not path.is_file():
        raise CrepeError(f"{path}: no checkpoint here (a 'crepe run' stopped with Ctrl-C or "
                         "SIGTERM leaves one in its DIR/interrupted)")
    with path.open("rb") as file:
        try:
            header = pickle.load(file)
        except UNREADABLE as error:
            raise CrepeError(f"{path}: not a crepe_model checkpoint ({error})") from None
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise CrepeError(f"{path}: not a crepe_model checkpoint of format {FORMAT}")
        code = source_tree_hash(every_module=True)
        if header["code"] != code:
            raise CrepeError(f"{path}: made by other code (source hash {header['code']}, this "
                             f"is {code}); it cannot be resumed: run the scene again")
        wanted = scene_hash(scene)
        if header["scene_hash"] != wanted:
            raise CrepeError(f"{path}: made for another scene (hash {header['scene_hash']}, "
                             f"this scene with its --set overrides is {wanted}); resume it with "
                             "the scene and overrides it was started with")
        try:
            return pickle.load(file)
        except UNREADABLE as error:
            raise CrepeError(f"{path}: a damaged crepe_model checkpoint ({error}); run the "
                             "scene again") from None


class PeriodicCheckpoint:
    """Save a running run's state every ``every`` seconds of wall time, and when its creping
    stage has finished, so that a run killed outright (SIGKILL, a crash, a lost node) loses
    at most that much: call it with the state after each chunk (``drive``'s ``checkpoint``)."""

    def __init__(self, path: Path, every: float):
        self.path, self.every = Path(path), every
        self.last = time.perf_counter()

    def __call__(self, state) -> None:
        now = time.perf_counter()
        if now - self.last >= self.every or state.finished:
            save_checkpoint(state, self.path)
            self.last = time.perf_counter()
