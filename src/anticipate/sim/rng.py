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

A copy of NumPy's own generator (``PCG64`` and its ``Generator``'s ``random()``,
``integers(0, 2**63)`` and ziggurat ``standard_normal()``) serves the Gymnasium envs: a
robot's generator is stepped inside their compiled call and draws the bits
``env.np_random`` would (tests/test_vector_env.py checks it against NumPy itself).
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
from numba.np.random import _constants as _zig  # NumPy's ziggurat tables, as numba ships them

from anticipate.sim._jit import helper, kernel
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


# ------------------------------------------------------------------------------------------
# NumPy's PCG64 (XSL-RR 128/64) and its Generator's random(), integers(0, 2**63) and
# standard_normal(), one generator a row: [state_hi, state_lo, inc_hi, inc_lo] (uint64)

_MUL_HI = np.uint64(0x2360ED051FC65DA4)
_MUL_LO = np.uint64(0x4385DF649FCCF645)
_U58, _U8, _U1, _U63, _U64 = (np.uint64(v) for v in (58, 8, 1, 63, 64))
_MANT = np.uint64(0x000FFFFFFFFFFFFF)
_KI = np.ascontiguousarray(_zig.ki_double, dtype=np.uint64)
_WI = np.ascontiguousarray(_zig.wi_double, dtype=np.float64)
_FI = np.ascontiguousarray(_zig.fi_double, dtype=np.float64)
_NOR_R = float(_zig.ziggurat_nor_r)
_NOR_INV_R = float(_zig.ziggurat_nor_inv_r)


@helper
def _mulhi(a, b):
    """The high 64 bits of the 128-bit product of two uint64."""
    a_lo, a_hi = a & _LOW32, a >> _S32
    b_lo, b_hi = b & _LOW32, b >> _S32
    lolo, hilo, lohi = a_lo * b_lo, a_hi * b_lo, a_lo * b_hi
    cross = (lolo >> _S32) + (hilo & _LOW32) + lohi
    return a_hi * b_hi + (hilo >> _S32) + (cross >> _S32)


@helper
def pcg_next64(P, i):
    """Generator i's next 64 bits: the LCG step of the 128-bit state, then XSL-RR."""
    hi, lo = P[i, 0], P[i, 1]
    mlo = lo * _MUL_LO
    mhi = _mulhi(lo, _MUL_LO) + lo * _MUL_HI + hi * _MUL_LO
    lo2 = mlo + P[i, 3]
    hi2 = mhi + P[i, 2] + (_U1 if lo2 < mlo else np.uint64(0))
    P[i, 0] = hi2
    P[i, 1] = lo2
    x = hi2 ^ lo2
    rot = hi2 >> _U58
    return (x >> rot) | (x << ((_U64 - rot) & _U63))


@helper
def pcg_double(P, i):
    """``Generator.random()``: 53 bits in [0, 1)."""
    return np.float64(pcg_next64(P, i) >> _S11) * (1.0 / 9007199254740992.0)


@helper
def pcg_key(P, i):
    """``Generator.integers(0, 2**63)``: a start key."""
    return pcg_next64(P, i) >> _U1


@helper
def pcg_normal(P, i):
    """``Generator.standard_normal()``: NumPy's 256-level ziggurat (``random_standard_normal``)."""
    while True:
        r = pcg_next64(P, i)
        idx = np.intp(r & np.uint64(0xFF))
        r = r >> _U8
        rabs = (r >> _U1) & _MANT
        x = np.float64(rabs) * _WI[idx]
        if r & _U1:
            x = -x
        if rabs < _KI[idx]:
            return x
        if idx == 0:
            while True:
                xx = -_NOR_INV_R * math.log1p(-pcg_double(P, i))
                yy = -math.log1p(-pcg_double(P, i))
                if yy + yy > xx * xx:
                    return -(_NOR_R + xx) if (rabs >> _U8) & _U1 else _NOR_R + xx
        elif (_FI[idx - 1] - _FI[idx]) * pcg_double(P, i) + _FI[idx] < math.exp(-0.5 * x * x):
            return x


@kernel
def pcg_draws(P, i, n, kind, out):
    """``n`` draws of generator i into ``out`` (kind 0: random, 1: standard_normal, 2:
    integers(0, 2**63), into a uint64 ``out``): for the tests against NumPy."""
    for j in range(n):
        if kind == 0:
            out[j] = pcg_double(P, i)
        elif kind == 1:
            out[j] = pcg_normal(P, i)
        else:
            out[j] = pcg_key(P, i)


def pcg_state(bit_generator: np.random.PCG64) -> tuple[int, int, int, int]:
    """A NumPy PCG64's state as the row the functions above step."""
    st = bit_generator.state
    if st["bit_generator"] != "PCG64":
        raise TypeError(f"need a PCG64 generator, got {st['bit_generator']}")
    s, inc = st["state"]["state"], st["state"]["inc"]
    m = (1 << 64) - 1
    return s >> 64, s & m, inc >> 64, inc & m


def pcg_set_state(bit_generator: np.random.PCG64, row: np.ndarray) -> None:
    """Write a row back into a NumPy PCG64 (an env's ``np_random``)."""
    st = bit_generator.state
    st["state"]["state"] = (int(row[0]) << 64) | int(row[1])
    st["state"]["inc"] = (int(row[2]) << 64) | int(row[3])
    st["has_uint32"], st["uinteger"] = 0, 0
    bit_generator.state = st
