"""Parametric studies (Tables 2.1 and 3.1): the Cartesian product of scene overrides, run in
local processes or on a Dask cluster, resumable, with the thesis's impact factors.

A sweep file (TOML) names a base scene and the values to vary::

    base = "fig3_7_creping_ratio.toml"   # relative to the sweep file, or absolute
    [vary]
    "blade.angle" = ["80 deg", "90 deg"]
    "process.creping_ratio" = [0.2, 0.3]

A ``[tie.KEY]`` table makes other scene keys move with the varied key ``KEY``: each tied list
has one value per value of ``KEY``, taken at the same position (the thesis's E2 = 0.1 E1, or
G_IC = G_IIC)::

    [vary]
    "web.youngs_modulus" = ["100 MPa", "1 GPa"]
    [tie."web.youngs_modulus"]
    "web.plasticity.plastic_modulus" = ["10 MPa", "100 MPa"]

Tied keys add no points; their impact is reported under the key they follow.

``design = "one_at_a_time"`` runs each varied key over its values with every other key at the
base scene's value (2 points per key for min/max pairs, instead of 2^keys): the thesis's own
way, by its worked example (E alone moving lambda 0.512 -> 1.1 mm), and a cheap screening
before a full product. ``design = "product"`` (the default) is the Cartesian product.

Each point's summary is stored as ``points/<scene hash>.json``, written atomically; a
restarted sweep loads finished points instead of running them again (not one whose summary
is of another scene or was made by other code: another crepe_model version, or a modified
source). The base scene is read once: the workers
run that content, whatever happens to the file meanwhile. The impact factor of a
parameter on an output is (relative change of the output) / (relative change of the
parameter) from its minimum to its maximum (Table 2.1), averaged over the combinations of the
other parameters (one pair per key in the one-at-a-time design).
"""

import csv
import dataclasses
import itertools
import json
import math
import os
import signal
import statistics
import time
import uuid
from collections.abc import Callable
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path

from .errors import CrepeError, SceneError, UserInterruptError, warn
from .results import code_hash, writable_directory, write_atomically
from .scene import (
    HASHED_DIGITS,
    SCHEMA,
    Scene,
    load_scene,
    plain,
    read_toml,
    resolved_dict,
    scene_from_dict,
    scene_hash,
)

DESIGNS = ("product", "one_at_a_time")
"""How the points are laid out: the Cartesian product, or one key at a time from the base."""

OUTPUTS = ("wavelength", "amplitude", "creping_force_mean", "stretch", "initial_modulus")
"""Summary keys whose impact factors are tabulated (those the runs give:
:func:`produced_outputs`)."""

NO_WORKER_WAIT = 60.0
"""Seconds a Dask cluster may be without the workers it had before a sweep on it stops
(keeping its points); a cluster no worker has joined yet is waited for, with a warning."""

CONNECT_WAIT = 30.0
"""Seconds to wait for a Dask scheduler to answer."""

WORKER_DIED = ("its worker process died (killed from outside, or out of memory), and again "
               "when it was run once more")
"""The failure of a point lost with its worker twice."""


@dataclass(frozen=True)
class Sweep:
    """A resolved sweep: the base scene file and its contents (read once: every point,
    hashed or run on a worker, is this content with its overrides), the values of each varied
    key, the keys tied to a varied key (one value per value of that key) and the design
    (DESIGNS)."""

    base: Path
    vary: dict[str, list]
    source: Path
    base_data: dict
    tie: dict[str, dict[str, list]] = field(default_factory=dict)
    design: str = "product"

    def scene(self, overrides: dict | None = None) -> Scene:
        """The base scene, as read when the sweep was made, with ``overrides``."""
        return scene_from_dict(self.base_data, str(self.base), overrides)

    def points(self) -> list[dict]:
        """The points as scene overrides, with the tied keys: every combination of the varied
        values (product), or each key's values alone (one_at_a_time)."""
        keys = list(self.vary)
        if self.design == "one_at_a_time":
            return [self.setting(key, i) for key in keys for i in range(len(self.vary[key]))]
        points = []
        for indices in itertools.product(*(range(len(self.vary[k])) for k in keys)):
            point = {}
            for key, i in zip(keys, indices, strict=True):
                point |= self.setting(key, i)
            points.append(point)
        return points

    def setting(self, key: str, i: int) -> dict:
        """The overrides of value i of a varied key: the key and the keys tied to it."""
        return {key: self.vary[key][i]} | {
            tied: values[i] for tied, values in self.tie.get(key, {}).items()}

    def override_keys(self) -> list[str]:
        """Every scene key a point may override, varied and tied, in the file's order."""
        return list(dict.fromkeys(k for key in self.vary for k in self.setting(key, 0)))

    def label(self, key: str) -> str:
        """A varied key as the impact table names it, with the keys tied to it."""
        tied = list(self.tie.get(key, {}))
        return f"{key} (with {', '.join(tied)})" if tied else key


def load_sweep(path: str | Path, design: str | None = None) -> Sweep:
    """Read and check a sweep file; every point's scene is validated before anything runs.
    ``design``, if given, replaces the file's."""
    path = Path(path)
    data = read_toml(path, "sweep file")
    unknown = sorted(set(data) - {"base", "vary", "tie", "design"})
    if "base" not in data and set(data) & set(SCHEMA):
        raise CrepeError(f"{path}: a scene file, not a sweep file (it has {sorted(data)}); a "
                         'sweep file names its base scene, base = "scene.toml", and lists '
                         'values under [vary], e.g. "blade.angle" = ["80 deg", "90 deg"]')
    if unknown:
        raise CrepeError(f"{path}: unknown key(s) {unknown}; a sweep has base, [vary], "
                         "optionally [tie.KEY] tables and design")
    if not isinstance(data.get("base"), str):
        raise CrepeError(f'{path}: base = "scene.toml" (a path) is required')
    base = Path(data["base"])
    return make_sweep(base if base.is_absolute() else path.parent / base, data.get("vary"),
                      data.get("tie", {}), design or data.get("design", "product"), path)


def read_base(base: Path, source: Path) -> dict:
    """The base scene file's tables, read once; a refusal names ``base`` (and the sweep
    file ``source`` it is given in)."""
    try:
        return read_toml(base, "scene file")
    except CrepeError as error:
        where = f"{source}: base = {str(base)!r}: " if source != base else ""
        raise SceneError(f"{where}{error}") from None


def make_sweep(base: str | Path, vary: object, tie: object = None, design: str = "product",
               source: str | Path | None = None) -> Sweep:
    """A checked sweep over the scene file ``base`` (a sweep file's contents, or a script's
    arguments; ``source`` names it in messages); every point's scene is validated before
    anything runs."""
    base = Path(base)
    source = Path(source) if source is not None else base
    if design not in DESIGNS:
        raise CrepeError(f"{source}: design = {design!r} (in the file or --design): expected "
                         f"one of {', '.join(repr(d) for d in DESIGNS)}")
    vary, tie = plain(vary), plain(tie or {})  # numpy's arrays and numbers as Python's
    if not isinstance(vary, dict) or not vary:
        raise CrepeError(f"{source}: [vary] must map dotted scene keys to lists of values")
    vary = normalised_keys(source, "[vary]", vary)
    for key, values in vary.items():
        check_vary_list(source, key, values)
    tie = check_ties(source, vary, tie)
    sweep = Sweep(base, vary, source, read_base(base, source), tie, design)
    for key, values in vary.items():  # a bad key or value is refused here, before any run
        value_of_hash: dict[str, object] = {}
        for i in range(len(values)):
            digest = scene_hash(check_setting(sweep, key, i))
            if digest in value_of_hash:
                raise CrepeError(f'{source}: [vary] "{key}": the values '
                                 f"{value_of_hash[digest]!r} and {values[i]!r} are the same "
                                 f"scene (SI values to {HASHED_DIGITS} significant digits); "
                                 "give each value once")
            value_of_hash[digest] = values[i]
    for point in sweep.points():
        checked_scene(sweep, point, f"[vary] point {json.dumps(point)}")
    return sweep


def normalised_keys(source: Path, table: str, entries: dict) -> dict:
    """A [vary] or [tie] table with its keys' parts stripped of spaces ("blade.angle " is
    "blade.angle"); a key given twice that way, or not a scene key or table, is refused."""
    tables = [name for name in SCHEMA if "." not in name]
    normal: dict = {}
    for key, value in entries.items():
        if not isinstance(key, str):
            raise CrepeError(f'{source}: {table} key {key!r}: expected a dotted scene key '
                             'such as "blade.angle"')
        name = ".".join(part.strip() for part in key.split("."))
        if name in normal:
            raise CrepeError(f'{source}: {table} "{name}" is given twice (as {key!r} too); '
                             "give each key once")
        if "." not in name and name not in SCHEMA and not isinstance(value, dict):
            raise CrepeError(f'{source}: {table} "{name}": not a scene key; a key is '
                             f'"table.key", e.g. "blade.angle", or a table ({", ".join(tables)})'
                             " switched off and on with [false, true]")
        normal[name] = value
    return normal


def check_vary_list(source: Path, key: str, values: object) -> None:
    """A [vary] entry: a non-empty list of values, none listed twice (a quoted dotted key;
    unquoted, TOML reads it as a table)."""
    if isinstance(values, dict):
        dotted, node = [key], values
        while isinstance(node, dict) and node:  # web.plasticity.plastic_modulus: two tables
            dotted.append(next(iter(node)))
            node = node[dotted[-1]]
        name = ".".join(dotted)
        raise CrepeError(f'{source}: [vary] {name} = ...: quote a dotted key, "{name}" = '
                         f'[...] (unquoted, TOML reads it as a table [vary.{key}])')
    if not isinstance(values, list) or not values:
        raise CrepeError(f'{source}: [vary] "{key}" = {values!r}: expected a non-empty list')
    seen: set[str] = set()
    for value in values:
        if json.dumps(value) in seen:
            raise CrepeError(f'{source}: [vary] "{key}": the value {value!r} is listed twice; '
                             "give each value once")
        seen.add(json.dumps(value))


def check_setting(sweep: Sweep, key: str, i: int) -> Scene:
    """The scene of value i of a varied key with its tied values on the base scene; a refusal
    names the [tie."KEY"] values when the varied value alone is fine, else the [vary] entry."""
    value = sweep.vary[key][i]
    named = f'[vary] "{key}" = {value!r}'
    try:
        return sweep.scene(sweep.setting(key, i))
    except CrepeError:
        if key in sweep.tie:
            checked_scene(sweep, {key: value}, named)  # raises if the varied value is at fault
            tied = ", ".join(f'"{k}" = {v[i]!r}' for k, v in sweep.tie[key].items())
            named = f'[tie."{key}"] {tied} (with "{key}" = {value!r})'
        checked_scene(sweep, sweep.setting(key, i), named)
        raise  # checked_scene raises the refusal, named; this is not reached


def checked_scene(sweep: Sweep, overrides: dict, named: str) -> None:
    """Load the base scene with ``overrides``; a refusal names the sweep file and the
    [vary] entry (``named``) it comes from."""
    try:
        sweep.scene(overrides)
    except CrepeError as error:  # SceneError stays SceneError
        where = f"{sweep.source}: " if sweep.source != sweep.base else ""
        raise type(error)(f"{where}{named}: {error}") from None


def check_ties(path: Path, vary: dict[str, list], tie) -> dict[str, dict[str, list]]:
    """[tie.KEY] tables: KEY is varied, each tied key appears once, one value per KEY value."""
    if not isinstance(tie, dict):
        raise CrepeError(f'{path}: tie must be tables [tie."varied.key"]')
    tie = normalised_keys(path, "[tie]", tie)
    seen: set[str] = set()
    for leader, tied in tie.items():
        if leader not in vary:
            raise CrepeError(f'{path}: [tie."{leader}"]: "{leader}" is not a key of [vary]')
        if not isinstance(tied, dict) or not tied:
            raise CrepeError(f'{path}: [tie."{leader}"] must map dotted scene keys to lists')
        tie[leader] = tied = normalised_keys(path, f'[tie."{leader}"]', tied)
        for key, values in tied.items():
            if key in vary or key in seen:
                raise CrepeError(f'{path}: [tie."{leader}"] "{key}" is already varied or tied')
            seen.add(key)
            if not isinstance(values, list) or len(values) != len(vary[leader]):
                raise CrepeError(
                    f'{path}: [tie."{leader}"] "{key}" = {values!r}: expected a list of '
                    f'{len(vary[leader])} values, one per value of "{leader}"')
    return tie


def run_point(base: str, overrides: dict) -> dict:
    """Run one point of the scene file ``base`` (creping, and the tensile test if the scene
    has one); its summary."""
    return summary_of_scene(load_scene(base, overrides), overrides)


def run_planned_point(sweep: Sweep, overrides: dict, planned_hash: str,
                      planned_code: str) -> dict:
    """Run one point of a sweep, on the base contents the sweep read (not the file, which
    may have changed since), refusing a worker whose code is not the sweep's (``code_hash``)
    and a scene whose hash is not the one it is stored under."""
    from . import __version__

    if code_hash() != planned_code:
        raise CrepeError(f"{sweep.base} (point {json.dumps(overrides)}): this worker runs "
                         f"crepe_model {__version__} with code {code_hash()}, not the sweep's "
                         f"code {planned_code} (another version, or a modified source); "
                         "install the sweep's crepe_model on every worker")
    scene = sweep.scene(overrides)
    resolved_hash = scene_hash(scene)
    if resolved_hash != planned_hash:
        raise CrepeError(f"{sweep.base} (point {json.dumps(overrides)}): this worker resolves "
                         f"it to scene {resolved_hash}, not the planned {planned_hash} (another "
                         "crepe_model version?); install the sweep's version on every worker")
    return summary_of_scene(scene, overrides)


def summary_of_scene(scene: Scene, overrides: dict) -> dict:
    """Run a point's scene (:func:`crepe_model.api.run`); its summary. Its warnings name the
    point, not just the base."""
    from .api import run

    named = dataclasses.replace(scene, source=f"{scene.source} (point {json.dumps(overrides)})")
    return run(named, progress=False).summary


@dataclass
class SweepOutcome:
    """Every finished point's overrides and summary, how many were computed or cached, and
    the points that failed (overrides, message): they are not stored, so a rerun retries them."""

    rows: list[dict]
    computed: int
    cached: int
    failed: list[tuple[dict, str]] = field(default_factory=list)

    @property
    def total(self) -> int:
        """Distinct scenes in the sweep (two points may resolve to one scene)."""
        return self.computed + self.cached + len(self.failed)


def start_worker(workers: int, host_pid: int) -> None:
    """A local worker process: its share of the cores for the tensile pulls; Ctrl-C is the
    parent's to handle (it stops the workers), so a worker does not print a traceback, and
    SIGTERM ends a worker at once (the CLI's own handler is not inherited); it dies with the
    sweep's process ``host_pid``."""
    from .children import die_with_parent
    from .tensile import share_pull_threads

    die_with_parent(host_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    share_pull_threads(workers)


def stop_local_workers(pool) -> None:
    """Cancel what is queued and terminate the running workers at once (their points are not
    stored: the parent stores a point only when it is finished)."""
    running = list((getattr(pool, "_processes", None) or {}).values())  # gone after shutdown
    pool.shutdown(wait=False, cancel_futures=True)
    for process in running:
        process.terminate()


@contextmanager
def worker_pool(workers: int, scheduler: str | None):
    """(submit(fn, *args) -> future, as_completed) on local processes or a Dask cluster.
    Leaving it on Ctrl-C cancels the queued points; local workers are terminated, while a
    Dask worker finishes a point it has started (Dask does not interrupt a running task) and
    its result is dropped. On Dask, as_completed raises ClusterLostError rather than wait
    forever (:func:`dask_completed`)."""
    if scheduler is not None:
        from dask.distributed import Client

        check_scheduler_address(scheduler)
        try:
            client = Client(scheduler, timeout=f"{CONNECT_WAIT}s")
        except (ValueError, OSError) as exc:  # a malformed address, or nothing listening
            raise unreachable(scheduler, exc) from None
        submitted = []

        def submit(fn, *args):
            submitted.append(client.submit(fn, *args, pure=False))
            return submitted[-1]

        try:
            yield submit, lambda futures: dask_completed(client, scheduler, futures)
        except KeyboardInterrupt:
            client.cancel(submitted)
            raise
        finally:
            close_quietly(client)
        return
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(max_workers=workers, initializer=start_worker,
                               initargs=(workers, os.getpid()))
    try:
        yield pool.submit, lambda futures: local_completed(pool, futures)
    except KeyboardInterrupt:
        stop_local_workers(pool)
        raise
    finally:
        pool.shutdown()


BROKEN_POOL_GRACE = 10.0
"""Seconds a local pool broken by a worker's death may leave a point unsettled before the
point is counted as lost with it."""


def local_completed(pool, futures):
    """A local pool's futures as they finish, as concurrent.futures.as_completed; a future
    that a pool broken by a killed worker never settles (a race in CPython 3.11's
    ProcessPoolExecutor: the sweep waited forever) is settled as lost after
    BROKEN_POOL_GRACE seconds."""
    from concurrent.futures import FIRST_COMPLETED, InvalidStateError, wait
    from concurrent.futures.process import BrokenProcessPool

    pending, broken_since = set(futures), None
    while pending:
        done, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
        yield from done
        if done or not getattr(pool, "_broken", False):
            continue
        broken_since = broken_since or time.monotonic()
        if time.monotonic() - broken_since > BROKEN_POOL_GRACE:
            for future in pending:
                with suppress(InvalidStateError):  # settled meanwhile
                    future.set_exception(BrokenProcessPool(
                        "the local worker pool broke (a worker process died) and never "
                        "settled this point"))


class ClusterLostError(CrepeError):
    """The Dask cluster stopped serving a sweep: its scheduler is gone, or it has no worker."""


def unreachable(scheduler: str, reason: object) -> CrepeError:
    """The refusal of a scheduler address nothing Dask answers at."""
    return CrepeError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({reason});"
                      " give the address a running 'dask scheduler' prints, e.g. "
                      "tcp://127.0.0.1:8786")


def check_scheduler_given(scheduler: str | None) -> None:
    """Refuse an empty scheduler address, or one that is not a string (None runs in local
    processes)."""
    if scheduler is not None and not isinstance(scheduler, str):
        raise CrepeError(f"scheduler = {scheduler!r}: expected the address a 'dask scheduler' "
                         "prints, e.g. 'tcp://127.0.0.1:8786' (a cluster object's is its "
                         ".scheduler_address)")
    if scheduler is not None and not scheduler.strip():
        raise CrepeError(f"--scheduler {scheduler!r}: an empty address; give the address a "
                         "running 'dask scheduler' prints, e.g. tcp://127.0.0.1:8786, or leave "
                         "--scheduler out to run in local processes")


def check_scheduler_address(scheduler: str) -> None:
    """Refuse an empty address, and one where no Dask scheduler answers within CONNECT_WAIT
    seconds (a Dask client waits forever on a server that is not Dask's). The probe connects
    as a client would, with the dask config's security (tls://), in a thread of its own that
    Ctrl-C does not wait for."""
    import asyncio
    import threading

    from distributed.comm import connect
    from distributed.security import Security

    check_scheduler_given(scheduler)

    async def identity() -> object:
        comm = await connect(scheduler, timeout=CONNECT_WAIT,
                             **Security().get_connection_args("client"))
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    answer: dict[str, object] = {}

    def probe() -> None:  # a loop of its own, even under a running one
        try:
            answer["reply"] = asyncio.run(asyncio.wait_for(identity(), CONNECT_WAIT))
        except BaseException as exc:  # handed to the caller
            answer["error"] = exc

    thread = threading.Thread(target=probe, name="dask scheduler probe", daemon=True)
    thread.start()
    thread.join()
    error = answer.get("error")
    if isinstance(error, TimeoutError):
        raise unreachable(scheduler, f"no Dask answer within {CONNECT_WAIT:g} s")
    if error is not None:  # a malformed address, nothing listening, not Dask
        raise unreachable(scheduler, error)
    reply = answer.get("reply")
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise unreachable(scheduler, "the server there is not a Dask scheduler")


def close_quietly(client) -> None:
    """Close a Dask client without its log: after a lost scheduler, the reconnection it
    cancels logs a traceback, where the sweep's own message says what happened."""
    import logging

    logger = logging.getLogger("distributed.client")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        client.close()
    finally:
        logger.setLevel(level)


def scheduler_lost(scheduler: str) -> ClusterLostError:
    """The error of a sweep whose Dask scheduler has gone."""
    return ClusterLostError(f"--scheduler {scheduler}: the connection to the Dask scheduler "
                            "was lost")


def connection_lost(error: Exception) -> bool:
    """Whether a Dask point's error is the loss of the scheduler (while its result was
    fetched, or its future cancelled by Dask), not the point's own."""
    return type(error).__name__ in ("CommClosedError", "FutureCancelledError")


def dask_completed(client, scheduler: str, futures):
    """Dask's futures as they finish; ClusterLostError when the scheduler is gone (Dask cancels
    the futures) or the cluster has had no worker for NO_WORKER_WAIT seconds (Dask waits for
    one forever)."""
    pending = list(futures)
    checked = with_worker = time.monotonic()
    seen = warned = False
    while pending:
        finished = [future for future in pending if future.done()]
        for future in finished:
            if future.cancelled():
                raise scheduler_lost(scheduler)
            pending.remove(future)
            yield future
        if time.monotonic() - checked >= 1.0:  # a call to the scheduler: once a second
            checked = time.monotonic()
            if client.scheduler_info(n_workers=1).get("workers"):
                seen, with_worker = True, checked
            elif checked - with_worker > NO_WORKER_WAIT and seen:
                raise ClusterLostError(
                    f"--scheduler {scheduler}: the Dask cluster has had no worker for "
                    f"{NO_WORKER_WAIT:g} s; start one (dask worker {scheduler}) and run the "
                    "same command again")
            elif checked - with_worker > NO_WORKER_WAIT and not warned:
                warned = True  # a batch or adaptive cluster's workers may still be queued
                warn(f"--scheduler {scheduler}: no worker has joined the Dask cluster "
                     f"in {NO_WORKER_WAIT:g} s; the sweep waits for one (start one: "
                     f"dask worker {scheduler}; Ctrl-C stops the sweep, keeping its "
                     "stored points)")
        if not finished:
            time.sleep(0.05)


def planned_points(sweep: Sweep, points_dir: Path) -> tuple[list[tuple[str, dict]], dict]:
    """(the distinct scenes still to run, as (scene hash, overrides); the stored results by
    scene hash, with this sweep's overrides). A stored point of another scene (misfiled) or
    made by other code (another crepe_model version, a modified source) is computed again, and
    the counts of those said; a damaged one is warned about (:func:`stored_record`)."""
    todo, done = [], {}
    stale: dict[str, int] = {}
    for point in sweep.points():
        key = scene_hash(sweep.scene(point))
        record = stored_record(points_dir / f"{key}.json", point_record_problem)
        problem = stale_problem(record, key) if record is not None else None
        if problem and all(key != k for k, _ in todo):  # a file counted once
            stale[problem] = stale.get(problem, 0) + 1
        elif record is not None:
            done[key] = record | {"overrides": point}
            continue
        if all(key != k for k, _ in todo):  # two points may resolve to one scene
            todo.append((key, point))
    for problem, count in stale.items():
        warn(f"{points_dir}: {count} stored point(s) {problem}: computing them again")
    return todo, done


def stale_problem(record: dict, key: str) -> str | None:
    """Why a stored point cannot stand for the scene ``key`` (its file name), or None."""
    from . import __version__

    summary = record["summary"]
    if summary.get("scene_hash") != key:
        return ("hold another scene's results (their summary's scene_hash is not their file "
                "name)")
    if summary.get("version") != __version__:
        return f"were made by another crepe_model version (this is {__version__})"
    if summary.get("code_hash") != code_hash():
        return ("were made by other crepe_model code (their summary's code_hash is not "
                f"{code_hash()}: a modified source, or stored before code_hash was recorded)")
    return None


def point_record_problem(record: object) -> str | None:
    """What a stored sweep point's record lacks (its overrides and summary), or None."""
    if (isinstance(record, dict) and isinstance(record.get("overrides"), dict)
            and isinstance(record.get("summary"), dict)):
        return None
    return "without its overrides and summary"


def stored_record(path: Path, problem_of: Callable[[object], str | None]) -> dict | None:
    """A run's record stored at ``path`` by :func:`run_through_store`, or None if there is
    none; a damaged one (not whole JSON, or what ``problem_of`` finds wrong in it: the parts
    its caller needs missing) is warned about, and None: it is computed again."""
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        problem = f"unreadable ({error})"
    else:
        problem = problem_of(record)
        if problem is None:
            return record
    warn(f"{path}: a damaged stored point, {problem}: computing it again")
    return None


def run_sweep(sweep: Sweep, out_dir: Path, workers: int = 1, scheduler: str | None = None,
              progress: Callable[[int, int], None] | None = None) -> SweepOutcome:
    """Run every point not stored yet; store each as it finishes (the output directory is
    checked to be writable first: no point is computed for nothing). Points lost with a
    worker process that died are run once more, then counted as failed
    (:func:`run_through_store`). A Dask cluster that stops serving the sweep
    (ClusterLostError) is a CrepeError, after the tables of the stored points are written."""
    check_scheduler_given(scheduler)
    points_dir = writable_directory(Path(out_dir) / "points")
    planned, done = planned_points(sweep, points_dir)
    point_of = dict(planned)
    failed: list[tuple[str, str]] = []  # (scene hash, message)
    cached = len(done)
    total = cached + len(planned)

    def outcome() -> SweepOutcome:
        return SweepOutcome(rows_of_stored_points(sweep, done), len(done) - cached, cached,
                            [(point_of[key], message) for key, message in failed])

    if progress is not None:
        progress(cached, total)
    try:
        run_through_store(
            run_planned_point, {key: (sweep, point, key, code_hash()) for key, point in planned},
            points_dir, done, failed, lambda key, summary: {"overrides": point_of[key],
                                                            "summary": summary},
            workers, scheduler, progress, ("sweep", "point(s)"))
    except ClusterLostError as error:
        raise CrepeError(f"{error}; {kept_points(sweep, outcome(), total, out_dir)}") from None
    except KeyboardInterrupt:
        error = UserInterruptError(
            f"sweep interrupted: {len(done)} of {total} points are stored in {points_dir}; "
            "the same command resumes without computing them again")
        error.partial = outcome()
        raise error from None
    return outcome()


def kept_points(sweep: Sweep, outcome: SweepOutcome, total: int, out_dir: Path) -> str:
    """Write the tables of the stored points of a sweep that cannot go on; what is kept."""
    written = write_tables(sweep, outcome, Path(out_dir)) if outcome.rows else []
    tables = (f", their tables in {out_dir} ({', '.join(p.name for p in written)})"
              if written else "")
    return (f"{outcome.computed + outcome.cached} of {total} points are stored in "
            f"{Path(out_dir) / 'points'}{tables}; the same command resumes without computing "
            "them again")


@dataclass(frozen=True)
class PointEstimate:
    """One distinct scene of a sweep in a dry run: its hash, its overrides, whether it is
    stored, and for one to run the creping time of one core a calibration run gives (as
    ``crepe check``), or why there is none (``problem``: refused, or its calibration run
    failed)."""

    key: str
    overrides: dict
    stored: bool
    creping_wall_time: float | None = None
    problem: str | None = None

    def line(self) -> str:
        """The point as ``crepe sweep --dry-run`` lists it."""
        where = f"{self.key}  {json.dumps(self.overrides)}"
        if self.stored:
            return f"stored  {where}"
        if self.problem is not None:
            return f"to run  {where}  {self.problem}"
        return f"to run  {where}  creping about {self.creping_wall_time:.3g} s"


@dataclass(frozen=True)
class SweepEstimate:
    """What a sweep would run (:func:`estimate`): its distinct scenes, those to run first (in
    the sweep's order), then those stored; and whether its scenes have tensile tests (not
    estimated)."""

    points: list[PointEstimate]
    tensile_test: bool

    @property
    def to_run(self) -> list[PointEstimate]:
        return [p for p in self.points if not p.stored]

    @property
    def stored(self) -> list[PointEstimate]:
        return [p for p in self.points if p.stored]

    @property
    def creping_wall_time(self) -> float:
        """s of one core: the creping of the points to run that could be estimated."""
        return sum(p.creping_wall_time for p in self.to_run if p.creping_wall_time is not None)

    @property
    def not_estimated(self) -> int:
        """Points to run without an estimate: refused, or their calibration run failed."""
        return sum(p.creping_wall_time is None for p in self.to_run)

    def totals(self) -> list[str]:
        """The two lines ``crepe sweep --dry-run`` ends with."""
        unknown = (f" ({self.not_estimated} not estimated: refused, or their calibration run "
                   "failed)" if self.not_estimated else "")
        tensile = "; the tensile tests are not estimated" if self.tensile_test else ""
        return [f"creping of the points to run: about {self.creping_wall_time:.3g} s of one "
                f"core{unknown}{tensile}",
                f"points: total {len(self.points)}, to compute {len(self.to_run)}, cached "
                f"{len(self.stored)}"]

    def __repr__(self) -> str:
        return "\n".join([*(p.line() for p in self.points), *self.totals()])


def estimate(sweep: Sweep, out_dir: str | Path,
             report: Callable[[PointEstimate], None] | None = None) -> SweepEstimate:
    """What a sweep would run in ``out_dir``: each distinct scene, stored there or to run,
    and the creping time of those to run from a calibration run of each
    (:func:`crepe_model.check.check_scene`); nothing is written. ``report`` gets each point
    as it is estimated (those to run, then those stored). Ctrl-C raises UserInterruptError
    naming the point whose calibration it stopped."""
    from .check import calibration_failure, check_scene

    todo, done = planned_points(sweep, Path(out_dir) / "points")
    points: list[PointEstimate] = []

    def add(point: PointEstimate) -> None:
        points.append(point)
        if report is not None:
            report(point)

    number, key = 0, ""
    try:
        for number, (key, overrides) in enumerate(todo, 1):  # noqa: B007 (named when stopped)
            try:
                check = check_scene(sweep.scene(overrides))
            except CrepeError as error:  # this point cannot run; the others are still listed
                add(PointEstimate(key, overrides, False, problem=f"refused: {error}"))
                continue
            if check.refusal is not None:
                add(PointEstimate(key, overrides, False, problem=f"refused: {check.refusal}"))
            elif check.failure is not None:
                add(PointEstimate(key, overrides, False, problem="calibration run failed: "
                                  f"{calibration_failure(check)}"))
            else:
                add(PointEstimate(key, overrides, False, check.creping_wall_time))
    except KeyboardInterrupt as error:  # a UserInterruptError from the run, or Ctrl-C
        how = f": {error}" if isinstance(error, UserInterruptError) else "; nothing was written"
        raise UserInterruptError(f"dry run stopped at point {number} of {len(todo)} to run "
                                 f"({key}){how}") from None
    for key, record in done.items():
        add(PointEstimate(key, record["overrides"], True))
    return SweepEstimate(points, sweep.scene().tensile_test is not None)


def run_through_store(run: Callable[..., object], todo: dict[str, tuple], store: Path,
                      done: dict[str, dict], failed: list[tuple[str, str]],
                      record: Callable[[str, object], dict], workers: int = 1,
                      scheduler: str | None = None,
                      progress: Callable[[int, int], None] | None = None,
                      what: tuple[str, str] = ("sweep", "point(s)")) -> None:
    """The resumable runner of the sweeps and the response-table studies: ``run(*todo[key])``
    for every key, in ``workers`` local processes or on the Dask cluster at ``scheduler``.
    Each result, as ``record(key, result)``, is written atomically to ``store/<key>.json`` (the
    caller's key: a sweep's scene hash, a table node's name; :func:`stored_record` reads it
    back) and put in ``done`` as it finishes, then ``progress(len(done), len(done) + keys to
    run)`` is called. Keys lost with a worker process that died are run once more. The keys
    that fail go to ``failed`` with the message: ``run``'s CrepeError, or WORKER_DIED for one
    lost twice (not stored: the next call runs them again). Ctrl-C and ClusterLostError go to
    the caller, ``done`` and ``failed`` holding what is stored and what failed so far;
    ``what`` is (the study, its runs) as the warning of a lost worker names them."""
    total = len(done) + len(todo)

    def stored(key: str, result: object) -> None:
        finished = record(key, result)
        write_atomically(store / f"{key}.json", json.dumps(finished, indent=1))
        done[key] = finished
        if progress is not None:
            progress(len(done), total)

    lost = compute_in_pool(run, todo, workers, scheduler, stored, failed)
    if lost:
        study, things = what
        warn(f"a {study} worker process died: running its {len(lost)} lost {things} once more")
        lost = compute_in_pool(run, {key: todo[key] for key in lost}, workers, scheduler,
                               stored, failed)
    failed += [(key, WORKER_DIED) for key in lost]


def compute_in_pool(run: Callable[..., object], todo: dict[str, tuple], workers: int,
                    scheduler: str | None, stored: Callable[[str, object], None],
                    failed: list[tuple[str, str]]) -> list[str]:
    """Run ``run(*todo[key])`` for every key in one pool: ``stored`` gets each finished one,
    ``failed`` each one refused (key, message); return the keys lost with a worker that
    died."""
    lost: list[str] = []
    if not todo:
        return lost
    with worker_pool(workers, scheduler) as (submit, completed):
        futures = {submit(run, *args): key for key, args in todo.items()}
        for future in completed(futures):
            key = futures[future]
            try:
                result = future.result()
            except CrepeError as error:
                failed.append((key, str(error)))
            except Exception as error:
                if scheduler is not None and connection_lost(error):
                    raise scheduler_lost(scheduler) from None
                if not worker_died(error):
                    raise
                lost.append(key)
            else:
                stored(key, result)
    return lost


def worker_died(error: Exception) -> bool:
    """Whether a point's error is the death of the process running it (a local pool broken,
    a Dask worker killed), not the point's own."""
    from concurrent.futures.process import BrokenProcessPool

    return isinstance(error, BrokenProcessPool) or type(error).__name__ == "KilledWorker"


def rows_of_stored_points(sweep: Sweep, done: dict) -> list[dict]:
    """The points-table rows of the stored points, in the sweep's order."""
    rows = []
    for point in sweep.points():
        key = scene_hash(sweep.scene(point))
        if key in done:
            rows.append({"point": key, **point, **done[key]["summary"]})
    return rows


def row_overrides(sweep: Sweep, row: dict) -> dict:
    """The scene overrides of a points-table row (its varied and tied keys)."""
    return {k: row[k] for k in sweep.override_keys() if k in row}


def parameter_value(sweep: Sweep, point: dict, key: str) -> float:
    """The SI value of a varied key at a point, read from the resolved scene (NaN where it is
    not a number, such as time_step = "auto")."""
    node = resolved_dict(sweep.scene(point))
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    number = isinstance(node, int | float) and not isinstance(node, bool)
    return float(node) if number else math.nan


def trend_value(sweep: Sweep, point: dict, key: str) -> float:
    """A varied key's value on a trend's x axis: its SI value, or 0/1 for a table switched
    off and on (``"self_contact" = [false, true]``)."""
    if key not in SCHEMA:
        return parameter_value(sweep, point, key)
    node = resolved_dict(sweep.scene(point))
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return 0.0 if node is None else 1.0


def varied_range(sweep: Sweep, key: str) -> tuple[float, float]:
    """The SI minimum and maximum of a varied key's own values (not the base scene's: it
    may lie outside them); NaN if one is not a number."""
    values = [parameter_value(sweep, sweep.setting(key, i), key)
              for i in range(len(sweep.vary[key]))]
    if not all(math.isfinite(v) for v in values):
        return math.nan, math.nan
    return min(values), max(values)


def zero_minimum_keys(sweep: Sweep) -> list[str]:
    """The varied keys whose minimum is 0: their relative change is undefined, so they have
    no impact factor."""
    return [key for key in sweep.vary if varied_range(sweep, key)[0] == 0.0
            and varied_range(sweep, key)[1] != 0.0]


def impact_pairs(sweep: Sweep, rows: list[dict]) -> dict[str, dict[str, list[float]]]:
    """Per varied key and output, the impact of every pair of points that differ only in
    that key: d(output)/output over d(param)/param, min to max of the key's values (Table
    2.1). Keys with a minimum of 0 (:func:`zero_minimum_keys`) have none."""
    table: dict[str, dict[str, list[float]]] = {}
    for key in sweep.vary:
        low, high = varied_range(sweep, key)
        if not (math.isfinite(low) and math.isfinite(high)) or high == low or low == 0.0:
            continue
        others = [k for k in sweep.vary if k != key]
        groups: dict[tuple, dict[str, dict]] = {}
        for row in rows:
            value = parameter_value(sweep, row_overrides(sweep, row), key)
            # a key a point leaves at the base scene's value counts as one more value
            group = groups.setdefault(tuple(json.dumps(row.get(k)) for k in others), {})
            if value == low:
                group["low"] = row
            elif value == high:
                group["high"] = row
        table[key] = {}
        for output in OUTPUTS:
            ratios = []
            for group in groups.values():
                a = group.get("low", {}).get(output)
                b = group.get("high", {}).get(output)
                if a is not None and b is not None and a != 0:
                    ratios.append(((b - a) / a) / ((high - low) / low))
            if ratios:
                table[key][output] = ratios
    return table


def trend_series(sweep: Sweep, rows: list[dict]
                 ) -> dict[str, dict[str, list[tuple[str, list[float], list[float]]]]]:
    """Per varied key and output, the output against the key's SI value: one series per
    combination of the other keys (its label, x sorted, y), as Figs. 2.12-2.13 and 3.7-3.8
    plot them. Points without the output (no crepe found) are left out, and so are keys given
    a single value (settings of the whole sweep, not trends)."""
    series: dict[str, dict[str, list[tuple[str, list[float], list[float]]]]] = {}
    trend_keys = [k for k, values in sweep.vary.items() if len(values) > 1]
    alone = sweep.design == "one_at_a_time"
    for key in trend_keys:
        others = [k for k in trend_keys if k != key]
        groups: dict[str, list[tuple[float, dict]]] = {}
        for row in rows:
            if alone and key not in row:  # another key's point, at this key's base value
                continue
            x = trend_value(sweep, row_overrides(sweep, row), key)
            label = ("the other keys at the base's values" if alone else
                     ", ".join(f"{k} = {row[k]}" for k in others if k in row) or "base")
            groups.setdefault(label, []).append((x, row))
        series[key] = {}
        for output in OUTPUTS:
            lines = []
            for label, points in groups.items():
                kept = sorted((x, row[output]) for x, row in points
                              if has_value(row.get(output)) and math.isfinite(x))
                if kept:
                    lines.append((label, [x for x, _ in kept], [y for _, y in kept]))
            if lines:
                series[key][output] = lines
    return series


def has_value(value: object) -> bool:
    """Whether a point's output is a number (None or NaN: not found, e.g. no crepe)."""
    return isinstance(value, int | float) and math.isfinite(value)


def produced_outputs(rows: list[dict]) -> list[str]:
    """The OUTPUTS the points' runs give (stretch and initial_modulus only with
    [tensile_test]), with or without a value at every point."""
    return [output for output in OUTPUTS if any(output in row for row in rows)]


def missing_outputs(rows: list[dict]) -> dict[str, int]:
    """Per output the runs give, how many points have no value of it (impact.md and
    trends.png say so)."""
    return {output: sum(not has_value(row.get(output)) for row in rows)
            for output in produced_outputs(rows)}


def impact_factors(sweep: Sweep, rows: list[dict]) -> dict[str, dict[str, float]]:
    """Table 2.1 impact factors: the mean of :func:`impact_pairs` over the pairs."""
    return {key: {output: sum(ratios) / len(ratios) for output, ratios in outputs.items()}
            for key, outputs in impact_pairs(sweep, rows).items()}


MISSING_PAIR = "n/a"
"""impact.md's cell for an output no pair of points gives for a key."""

UNDEFINED = "undefined (from 0)"
"""impact.md's cell for a key whose minimum is 0."""

FIGURES = ("impact.png", "trends.png")
"""The sweep's figures: one a run does not draw is removed, not left from an earlier run."""


def missing_line(rows: list[dict]) -> str:
    """How many of the points have no crepe wavelength, and no value of the other outputs
    (nothing without points)."""
    if not rows:
        return ""
    missing = missing_outputs(rows)
    others = ", ".join(f"{output} {count}" for output, count in missing.items()
                       if output != "wavelength" and count)
    return (f"{missing.get('wavelength', 0)} of {len(rows)} points had no crepe wavelength "
            "(no crepe formed, or folds further apart than the final profile can tell)"
            + (f"; points without {others}" if others else "") + ".\n")


def impact_markdown(sweep: Sweep, pairs: dict[str, dict[str, list[float]]],
                    rows: list[dict]) -> str:
    """impact.md: the mean over the pairs (the thesis's number), then the median and how
    many pairs are positive (how settled its sign is), every output a column; a key whose
    minimum is 0 has a row saying its impact is undefined; then how many points had no
    crepe wavelength (:func:`missing_line`)."""
    outputs = produced_outputs(rows)
    header = ["| parameter | " + " | ".join(outputs) + " |", "|---|" + "---|" * len(outputs)]
    undefined = zero_minimum_keys(sweep)
    zero_note = (f"\n{UNDEFINED}: {', '.join(undefined)} start(s) at 0, so the relative "
                 "change of the parameter ((max - min) / min) is not defined; see trends.png "
                 "for how the outputs move with it.\n" if undefined else "")

    def table(cell) -> list[str]:
        return header + [
            f"| {sweep.label(key)} | "
            + " | ".join(cell(row[o]) if o in row else MISSING_PAIR for o in outputs) + " |"
            for key, row in pairs.items()
        ] + [f"| {sweep.label(key)} | " + " | ".join([UNDEFINED] * len(outputs)) + " |"
             for key in undefined]

    mean = table(lambda r: f"{100 * sum(r) / len(r):.1f}%")
    median = table(lambda r: f"{100 * statistics.median(r):.1f}% "
                             f"({sum(1 for x in r if x > 0)}/{len(r)})")
    design = ("each parameter alone, the others at the base scene's values"
              if sweep.design == "one_at_a_time"
              else "the Cartesian product of the parameters' values")
    if not any(pairs.values()):
        return (f"Design: {design}.\n\nNo impact factors: they need a varied key that takes "
                "two or more numbers (a minimum and a maximum), and two points that differ "
                "only in it, with the outputs computed at both; so no impact.png either.\n"
                + zero_note + "\n" + missing_line(rows))
    return (f"Design: {design}.\n\n"
            "Impact factors (relative change of the output over relative change of the "
            "parameter, minimum to maximum, as the thesis's impact tables give them), mean "
            "over the pairs of points that differ only in the parameter; "
            f"{MISSING_PAIR}: no such pair with the output at both\n\n" + "\n".join(mean)
            + "\n\nMedian over the pairs (positive pairs / pairs)\n\n" + "\n".join(median)
            + "\n" + zero_note + "\n" + missing_line(rows))


def table_columns(sweep: Sweep, rows: list[dict]) -> list[str]:
    """points.csv's columns: the point, its varied and tied keys, then the outputs by name."""
    leading = ["point", *sweep.override_keys()]
    return leading + sorted({k for row in rows for k in row} - set(leading))


def write_csv(path: Path, columns: list[str], flat: list[dict]) -> None:
    """points.csv: a row per point."""
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(flat)


def si_columns(sweep: Sweep, rows: list[dict]) -> dict[str, list[float | None]]:
    """points.parquet's numeric columns of the varied and tied keys: ``"KEY [SI unit]"``
    (``[-]`` for a plain number) to the value at each row, for keys that are numbers."""
    from .plots import key_unit

    columns = {}
    for key in sweep.override_keys():
        values = [parameter_value(sweep, row_overrides(sweep, row), key) for row in rows]
        if any(math.isfinite(v) for v in values):
            columns[f"{key} [{key_unit(key)}]"] = [v if math.isfinite(v) else None
                                                   for v in values]
    return columns


def write_parquet(path: Path, sweep: Sweep, rows: list[dict], columns: list[str],
                  flat: list[dict]) -> None:
    """points.parquet: points.csv's columns (the varied and tied keys as given, as text),
    with the keys' SI numbers after them (:func:`si_columns`)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    overrides = sweep.override_keys()
    data = {c: [str(r[c]) if c in r and (isinstance(r[c], str) or c in overrides)
                else r.get(c) for r in flat] for c in columns}
    split = 1 + len(overrides)
    ordered = dict(list(data.items())[:split]) | si_columns(sweep, rows) \
        | dict(list(data.items())[split:])
    pq.write_table(pa.table(ordered), path)


def write_tables(sweep: Sweep, outcome: SweepOutcome, out_dir: Path) -> list[Path]:
    """points.csv, points.parquet, impact.md, impact.png (if there are impact factors) and
    trends.png (if there are trends) in ``out_dir``, moved into place together; a figure
    this run does not draw is removed."""
    from .plots import plot_impact, plot_trends

    rows = outcome.rows
    columns = table_columns(sweep, rows)
    flat = [{k: (json.dumps(v) if isinstance(v, list | dict) else v) for k, v in row.items()}
            for row in rows]
    pairs = impact_pairs(sweep, rows)
    writers: dict[str, Callable[[Path], object]] = {
        "points.csv": lambda path: write_csv(path, columns, flat),
        "points.parquet": lambda path: write_parquet(path, sweep, rows, columns, flat),
        "impact.md": lambda path: path.write_text(impact_markdown(sweep, pairs, rows)),
    }
    impacts = impact_factors(sweep, rows)
    if any(impacts.values()):
        # a key starting at 0 keeps its place, named, without a bar
        named = impacts | {f"{key}: {UNDEFINED}": {} for key in zero_minimum_keys(sweep)}
        writers["impact.png"] = lambda path: plot_impact(named, path)
    series = trend_series(sweep, rows)
    if any(series.values()):  # some key takes more than one value, with outputs
        writers["trends.png"] = lambda path: plot_trends(series, path, missing_outputs(rows),
                                                         len(rows))
    return write_together(Path(out_dir), writers)


def write_together(out_dir: Path, writers: dict[str, Callable[[Path], object]]) -> list[Path]:
    """Have each writer make its file (by name) at a temporary path in ``out_dir``, then move
    them all into place: a stop while they are made leaves the earlier set whole. The
    sweep's figures not made this time are removed."""
    made: dict[Path, Path] = {}
    try:
        for name, write in writers.items():
            target = out_dir / name
            made[target] = out_dir / f".{target.stem}.{uuid.uuid4().hex[:8]}.tmp{target.suffix}"
            write(made[target])
        for target, tmp in made.items():
            os.replace(tmp, target)
    finally:
        for tmp in made.values():
            tmp.unlink(missing_ok=True)
    for name in FIGURES:
        if name not in writers:
            (out_dir / name).unlink(missing_ok=True)
    return list(made)


def read_points(sweep_dir: Path) -> list[dict[str, str]]:
    """The points of a finished sweep, as its points.csv holds them (strings), one or more."""
    path = Path(sweep_dir) / "points.csv"
    if not path.is_file():
        raise CrepeError(f"{sweep_dir}: not a finished sweep (no points.csv; make one with "
                         "`crepe sweep SWEEP.toml -o DIR`)")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise CrepeError(f"{path}: no points")
    return rows


def cell_number(row: dict[str, str], column: str, path: Path) -> float:
    """A points.csv cell as a float (NaN for an empty cell: no wavelength found)."""
    text = row[column]
    if text in ("", "None", None):
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise CrepeError(f"{path}: {column} = {text!r} is not a number") from None
