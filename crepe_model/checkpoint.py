"""Checkpoints: the state of a run stopped with Ctrl-C or SIGTERM, to resume it from there.

A checkpoint is a pickle of the :class:`~crepe_model.simulate.RunState` (the particle system
with every effect's state, the records so far, the clock and the energy ledger), tagged with
the scene's hash and the package's source hash. It is resumed only by the same code for the
same scene, so the resumed run gives the records an uninterrupted run gives, to the last bit.
Like any pickle, load only checkpoints you made yourself.
"""

import pickle
from pathlib import Path

from .effects.compiled import source_tree_hash
from .errors import CrepeError
from .results import atomic_path
from .scene import Scene, scene_hash

CHECKPOINT = "checkpoint.pkl"
FORMAT = 1


def save_checkpoint(state, path: Path) -> Path:
    """Write ``state`` (a RunState) to ``path`` atomically; return the path."""
    record = {"format": FORMAT, "code": source_tree_hash(every_module=True),
              "scene_hash": scene_hash(state.scene), "state": state}
    with atomic_path(Path(path)) as tmp:
        tmp.write_bytes(pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL))
    return Path(path)


def load_checkpoint(path: Path, scene: Scene):
    """The RunState in ``path``, refused with a clear message if it is missing, is not a
    checkpoint, or was made by other code or for another scene."""
    path = Path(path)
    if not path.is_file():
        raise CrepeError(f"{path}: no checkpoint here (a 'crepe run' stopped with Ctrl-C or "
                         "SIGTERM leaves one in its DIR/interrupted)")
    try:
        record = pickle.loads(path.read_bytes())
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError) as error:
        raise CrepeError(f"{path}: not a crepe_model checkpoint ({error})") from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise CrepeError(f"{path}: not a crepe_model checkpoint of format {FORMAT}")
    code = source_tree_hash(every_module=True)
    if record["code"] != code:
        raise CrepeError(f"{path}: made by other code (source hash {record['code']}, this is "
                         f"{code}); it cannot be resumed: run the scene again")
    wanted = scene_hash(scene)
    if record["scene_hash"] != wanted:
        raise CrepeError(f"{path}: made for another scene (hash {record['scene_hash']}, this "
                         f"scene with its --set overrides is {wanted}); resume it with the "
                         "scene and overrides it was started with")
    return record["state"]
