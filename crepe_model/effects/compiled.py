"""The decorators for numba kernels: cached, with floating-point contraction (FMA),
reciprocal and signed-zero relaxations, and numpy's error model (a division by zero gives
inf or NaN instead of raising; the checks are costly in the hot loop). NaN and infinity
semantics are kept, so the blow-up check of the loop still sees non-finite values.

Compiled kernels are cached in one folder per version of the package's source, not next to
the source: an FMU importer extracts the package to a new temporary folder on every load,
and a kernel that inlines a helper from another module must be recompiled when that module
changes. The folder is ``$CREPE_MODEL_CACHE_DIR`` or ``~/.cache/crepe_model`` (under
``$XDG_CACHE_HOME`` if set), then ``numba/<hash of the modules defining kernels>/``.
"""

import hashlib
import os
import re
from pathlib import Path

from numba import njit
from numba.core.caching import CacheImpl, InTreeCacheLocator

PACKAGE = Path(__file__).resolve().parents[1]


KERNEL_DECORATOR = re.compile(rb"^@(inline_|vector_|loop_)?kernel\b", re.MULTILINE)


def source_tree_hash(package: Path = PACKAGE, every_module: bool = False) -> str:
    """SHA-256 over the relative paths and contents of the package's compiled code: this
    file and every module defining a kernel (editing any other module keeps the cache); with
    ``every_module``, over all of the package's modules."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if every_module or path.name == "compiled.py" or KERNEL_DECORATOR.search(text):
            digest.update(path.relative_to(package).as_posix().encode())
            digest.update(text)
    return digest.hexdigest()[:16]


def cache_root() -> Path:
    """Where this version of the package keeps its compiled kernels."""
    base = os.environ.get("CREPE_MODEL_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        base = str(Path(xdg) / "crepe_model")
    return Path(base) / "numba" / source_tree_hash()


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
