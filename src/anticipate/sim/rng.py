"""Counter-based random numbers for the kernel, and the seed tree for everything else.

Inside the compiled kernel every random number is a pure function of named coordinates:
``splitmix64(key + counter * GOLDEN)`` where ``key`` is a 64-bit key of one life (derived with
:class:`numpy.random.SeedSequence` from the run seed, generation, individual and life) and
``counter`` packs (epoch, step, stream).  Nothing depends on which thread, chunk or SIMD lane
computes it, so results are identical for any batch size or thread count.

Gaussian sensor noise is drawn by inversion: 12 bits of the hash pick a cell of a table of
``NORMAL_CELLS`` standard-normal quantiles and 20 bits interpolate linearly inside it.  A
table lookup vectorises (a gather) where ``log``/``cos`` of Box-Muller do not.  The two outer
cells are clamped at the quantiles of 1/(4N) and 1 - 1/(4N), so draws lie within +-3.84
standard deviations; the table is rescaled to unit variance.
"""

from __future__ import annotations

from statistics import NormalDist

import numpy as np

from anticipate.sim._jit import helper
from anticipate.sim._math import like

GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_S32 = np.uint64(32)
_S20 = np.uint64(20)
_LOW32 = np.uint64(0xFFFFFFFF)
_LOW20 = np.uint64(0xFFFFF)

#: counter layout: epoch << EPOCH_SHIFT | step << STEP_SHIFT | stream
EPOCH_SHIFT = 28
STEP_SHIFT = 4
MAX_STEPS = 1 << (EPOCH_SHIFT - STEP_SHIFT)  # steps per epoch the counter can address
MAX_STREAMS = 1 << STEP_SHIFT

# streams of the start draw (step 0) and of the noise (steps >= 1)
STREAM_START = 0  # robot x, y, heading, target x, y, from attempt-indexed counters

NORMAL_CELLS = 4096


def _normal_table(n: int = NORMAL_CELLS) -> np.ndarray:
    nd = NormalDist()
    u = np.arange(n + 1, dtype=np.float64) / n
    u[0] = 0.25 / n
    u[-1] = 1.0 - 0.25 / n
    q = np.array([nd.inv_cdf(float(v)) for v in u])
    # variance of the piecewise-linear inverse CDF: mean over cells of (a^2 + ab + b^2) / 3
    a, b = q[:-1], q[1:]
    var = np.mean((a * a + a * b + b * b) / 3.0)
    return q / np.sqrt(var)


NORMAL_TABLE: np.ndarray = _normal_table()
#: The same table in each kernel precision (the float32 kernel interpolates in float32).
NORMAL_TABLES: dict[str, np.ndarray] = {"float64": NORMAL_TABLE,
                                        "float32": NORMAL_TABLE.astype(np.float32)}


@helper
def splitmix64(z: np.uint64) -> np.uint64:
    """The splitmix64 finaliser: a bijection of 64-bit integers with good avalanche."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@helper
def counter(epoch: int, step: int, stream: int) -> np.uint64:
    """Pack (epoch, step, stream) into one 64-bit counter."""
    return ((np.uint64(epoch) << np.uint64(EPOCH_SHIFT))
            | (np.uint64(step) << np.uint64(STEP_SHIFT)) | np.uint64(stream))


@helper
def hash64(key: np.uint64, ctr: np.uint64) -> np.uint64:
    """The random 64-bit word at coordinate ``ctr`` of stream ``key``."""
    return splitmix64(key + ctr * GOLDEN)


@helper
def uniform(key: np.uint64, ctr: np.uint64) -> float:
    """A uniform double in [0, 1) (53 random bits)."""
    return float(hash64(key, ctr) >> _S11) * (1.0 / 9007199254740992.0)


@helper
def normal_from_bits(bits: np.uint64, table: np.ndarray) -> float:
    """A standard normal from the low 32 bits of ``bits`` (see module docstring)."""
    cell = (bits >> _S20) & np.uint64(NORMAL_CELLS - 1)
    # in the table's type (float32 in a float32 kernel); 20 bits are exact in either
    frac = like(table, np.int32(bits & _LOW20)) * like(table, 1.0 / 1048576.0)
    i = np.intp(cell)
    a = table[i]
    return a + (table[i + 1] - a) * frac


@helper
def normal_pair(key: np.uint64, ctr: np.uint64, table: np.ndarray) -> tuple[float, float]:
    """Two independent standard normals from one 64-bit word."""
    h = hash64(key, ctr)
    return normal_from_bits(h & _LOW32, table), normal_from_bits(h >> _S32, table)


def life_keys(entropy: int | tuple[int, ...] | list[int], n: int) -> np.ndarray:
    """``n`` 64-bit keys, one a life, from a SeedSequence over ``entropy`` (e.g. (seed, gen))."""
    ss = np.random.SeedSequence(entropy)
    return ss.generate_state(n, dtype=np.uint64)
