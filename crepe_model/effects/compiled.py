"""The decorators for numba kernels: cached, with floating-point contraction (FMA),
reciprocal and signed-zero relaxations, and numpy's error model (a division by zero gives
inf or NaN instead of raising; the checks are costly in the hot loop). NaN and infinity
semantics are kept, so the blow-up check of the loop still sees non-finite values."""

from numba import njit

FASTMATH = frozenset({"contract", "arcp", "nsz"})

kernel = njit(cache=True, fastmath=set(FASTMATH), error_model="numpy")

# for small helpers taking a namedtuple of arrays, called per particle or per pair: inlined
# at the numba level, so no reference counting of the tuple's arrays happens per call
inline_kernel = njit(cache=True, fastmath=set(FASTMATH), error_model="numpy", inline="always")
