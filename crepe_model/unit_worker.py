"""Live evaluations of the CrepingUnit in a worker process.

The FMU runs inside its host's Python process. Running the numba engine there, through
pythonfmu 0.6.9's wrapper, corrupted the host's heap (an abort at exit in about half the
runs, measured with fmpy); the same evaluation run directly, or in table mode through the
wrapper, never did. So live evaluations (fidelity >= 1) run in a worker process,
``python -m crepe_model.unit_worker``, started at the first live evaluation and kept warm
(one per folder the package is loaded from: each load of an FMU extracts it anew);
it reads one JSON request per line and answers one JSON line (floats round-trip exactly).
A crash of the model can then never take the host down: the instance reports it and starts
a new worker at the next evaluation.
"""

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import threading
import traceback
from pathlib import Path

from .children import die_with_parent

PACKAGE_ROOT = str(Path(__file__).resolve().parents[1])
HOST_PID = "CREPE_UNIT_HOST_PID"


class Worker:
    """The worker processes, one per package folder, started on first use; ``evaluate`` has
    unit.evaluate's signature. ``last_cache`` holds the engine's numba cache hits and misses
    so far."""

    def __init__(self) -> None:
        self.processes: dict[str, subprocess.Popen] = {}  # package_root -> its worker
        self.lock = threading.Lock()
        self.last_cache: dict[str, int] = {}

    def start(self, package_root: str) -> subprocess.Popen:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (package_root, env.get("PYTHONPATH"))
                                            if p)
        env[HOST_PID] = str(os.getpid())
        errors = tempfile.TemporaryFile("w+")  # read back if the worker dies
        process = subprocess.Popen([sys.executable, "-m", "crepe_model.unit_worker"],
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                   stderr=errors, text=True, env=env, cwd=package_root)
        process.errors = errors
        return process

    def process_for(self, package_root: str) -> subprocess.Popen:
        """The running worker of ``package_root``. A worker whose folder has gone (the
        importer of an earlier FMU load deleted its extraction) reads its scene from there,
        so it is stopped; so is one that has exited."""
        for root, process in list(self.processes.items()):
            if process.poll() is None and Path(root).is_dir():
                continue
            if process.poll() is None:
                process.kill()
                process.wait()
            del self.processes[root]
        if package_root not in self.processes:
            self.processes[package_root] = self.start(package_root)
        return self.processes[package_root]

    def evaluate(self, inputs: dict, material: dict, fidelity: int,
                 package_root: str = PACKAGE_ROOT) -> tuple[dict, bool]:
        """unit.evaluate in the worker of ``package_root`` (the folder holding the
        crepe_model package: an FMU instance passes its own resources folder, since the
        importer may delete the folder the package was first imported from)."""
        with self.lock:
            process = self.process_for(package_root)
            request = json.dumps({"inputs": inputs, "material": material,
                                  "fidelity": fidelity})
            try:
                process.stdin.write(request + "\n")
                process.stdin.flush()
                line = process.stdout.readline()
            except OSError:
                line = ""
            except BaseException:  # Ctrl-C while it ran: its reply would answer the next
                process.kill()  # request, so the worker goes, and the next one starts anew
                process.wait()
                del self.processes[package_root]
                raise
            if not line:
                code = process.wait()
                del self.processes[package_root]
                raise RuntimeError(f"the live-evaluation worker stopped (exit code {code})"
                                   + last_words(process.errors))
        reply = json.loads(line)
        if "error" in reply:
            raise RuntimeError(f"live evaluation failed in the worker:\n{reply['error']}")
        self.last_cache = reply["cache"]
        return reply["response"], reply["formed"]


def last_words(errors, characters: int = 2000) -> str:
    """The end of what a stopped worker wrote to its stderr (empty if nothing)."""
    errors.seek(0)
    text = errors.read()[-characters:].strip()
    return f"; its last output:\n{text}" if text else ""


WORKER = Worker()


def serve() -> None:
    """The worker's loop: requests on stdin, replies on the original stdout. It dies with
    its host: a master killed during a live evaluation must not leave it running."""
    die_with_parent(int(os.environ.get(HOST_PID, os.getppid())))
    replies = os.fdopen(os.dup(sys.stdout.fileno()), "w")
    sys.stdout = sys.stderr  # nothing else may write into the reply stream
    from . import integrator
    from .unit import evaluate

    with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C of the host's terminal: it goes
        answer(sys.stdin, replies, evaluate, integrator)


def answer(requests, replies, evaluate, integrator) -> None:
    """Reply to each request until stdin closes."""
    for line in requests:
        request = json.loads(line)
        try:
            response, formed = evaluate(request["inputs"], request["material"],
                                        request["fidelity"])
            stats = integrator.advance.stats
            reply = {"response": response, "formed": formed,
                     "cache": {"hits": sum(stats.cache_hits.values()),
                               "misses": sum(stats.cache_misses.values())}}
        except Exception:
            reply = {"error": traceback.format_exc()}
        replies.write(json.dumps(reply) + "\n")
        replies.flush()


if __name__ == "__main__":
    serve()
