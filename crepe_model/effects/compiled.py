"""The decorators for numba kernels: cached, with floating-point contraction (FMA),
reciprocal and signed-zero relaxations, and numpy's error model (a division by zero gives
inf or NaN instead of raising; the checks are costly in the hot loop). NaN and infinity
semantics are kept, so the blow-up check of the loop still sees non-finite values.

Compiled kernels are cached in one folder per version of the package's source, not next to
the source: an FMU importer extracts the package to a new temporary folder on every load,
and a kernel that inlines a helper or reads a constant from another module must be
recompiled when that module changes. The folder is ``$CREPE_MODEL_CACHE_DIR`` or
``~/.cache/crepe_model`` (under ``$XDG_CACHE_HOME`` if set), then
``numba/<hash of the compiled code>/`` (:func:`source_tree_hash`). A
``$CREPE_MODEL_CACHE_DIR`` that cannot be written to is a :class:`CrepeError` (raised where
the first kernel module is imported); an unwritable default folder gives a warning and a
per-user folder under the system's temporary directory instead.
"""

import functools
import hashlib
import os
import re
import tempfile
from pathlib import Path

from numba import njit
from numba.core.caching import CacheImpl, InTreeCacheLocator

from ..errors import CrepeError, warn

PACKAGE = Path(__file__).resolve().parents[1]


KERNEL_DECORATOR = re.compile(rb"^@(inline_|vector_|loop_)?kernel\b", re.MULTILINE)


def compiled_code(package: Path = PACKAGE) -> list[Path]:
    """The modules whose source the compiled kernels depend on, in path order: every module
    of the ``effects`` subpackage (the kernels, these decorators, and modules without a
    kernel whose globals the kernels read, such as ``ledger``'s slot indices: numba freezes a
    global's value into the compiled code) and every other module defining a kernel
    (``integrator``, ``bench``). Kernels must read globals only from these modules
    (tests/test_cache_key.py checks every name a kernel reads through an import)."""
    return [path for path in sorted(package.rglob("*.py"))
            if path.relative_to(package).parts[0] == "effects"
            or KERNEL_DECORATOR.search(path.read_bytes())]


def source_tree_hash(package: Path = PACKAGE, every_module: bool = False) -> str:
    """SHA-256 over the relative paths and contents of the package's compiled code
    (:func:`compiled_code`: editing any other module keeps the cache); with
    ``every_module``, over all of the package's modules."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")) if every_module else compiled_code(package):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


@functools.cache
def cache_root() -> Path:
    """Where this version of the package keeps its compiled kernels (made here if missing)."""
    given = os.environ.get("CREPE_MODEL_CACHE_DIR")
    if given:
        root = Path(given) / "numba" / source_tree_hash()
        problem = unusable(root)
        if problem:
            raise CrepeError(f"CREPE_MODEL_CACHE_DIR={given}: cannot keep the compiled kernels "
                             f"there ({problem}); give a writable folder, or unset it")
        return root
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    default = Path(xdg) / "crepe_model"
    problem = unusable(default / "numba" / source_tree_hash())
    if not problem:
        return default / "numba" / source_tree_hash()
    user = f"-{os.getuid()}" if hasattr(os, "getuid") else ""
    fallback = Path(tempfile.gettempdir()) / f"crepe_model{user}"
    root = fallback / "numba" / source_tree_hash()
    second = unusable(fallback, private=True) or unusable(root)
    if second:
        raise CrepeError(f"cannot keep the compiled kernels in {default} ({problem}) nor in "
                         f"{fallback} ({second}); set CREPE_MODEL_CACHE_DIR to a writable folder")
    warn(f"compiled kernels kept in {fallback}, not {default} ({problem}): they may be compiled "
         "again after a reboot; set CREPE_MODEL_CACHE_DIR to a writable folder to keep them")
    return root


def unusable(folder: Path, private: bool = False) -> str | None:
    """Why ``folder`` cannot hold compiled kernels (None: it can, and now exists): it cannot be
    made or written to, or, ``private`` (made for this user only), it is another user's."""
    try:
        folder.mkdir(mode=0o700 if private else 0o777, parents=True, exist_ok=True)
        if private and hasattr(os, "getuid") and folder.stat().st_uid != os.getuid():
            return f"{folder} belongs to another user"
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as error:
        return error.strerror or str(error)
    return None


class PackageCacheLocator(InTreeCacheLocator):
    """numba cache locator for this package's kernels: the folder of :func:`cache_root`,
    keyed by the module's path inside the package (so it is the same wherever the package
    was extracted). Source stamps are content hashes (numba >= 0.60)."""

    def __init__(self, py_func, py_file):
        super().__init__(py_func, py_file)
        relative = Path(py_file).resolve().parent.relative_to(PACKAGE)
        self._cache_path = str(cache_root() / relative)

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            Path(py_file).resolve().relative_to(PACKAGE)
        except ValueError:
            return None  # not one of ours: numba's own locators decide
        return super().from_function(py_func, py_file)  # None if the folder is not writable


if PackageCacheLocator not in CacheImpl._locator_classes:
    CacheImpl._locator_classes.insert(0, PackageCacheLocator)

FASTMATH = frozenset({"contract", "arcp", "nsz"})

kernel = njit(cache=True, fastmath=set(FASTMATH), error_model="numpy")

# for the time-step loop: it releases the GIL, so runs of separate systems (the pulls of one
# tensile test) go on in parallel threads
loop_kernel = njit(cache=True, fastmath=set(FASTMATH), error_model="numpy", nogil=True)

# for small helpers taking a namedtuple of arrays, called per particle or per pair: inlined
# at the numba level, so no reference counting of the tuple's arrays happens per call
inline_kernel = njit(cache=True, fastmath=set(FASTMATH), error_model="numpy", inline="always")

# for loops meant to vectorise: floating-point reassociation lets a reduction or a sum be
# reordered across SIMD lanes (results change in the last bits, not beyond)
vector_kernel = njit(cache=True, fastmath=set(FASTMATH | {"reassoc"}), error_model="numpy")
