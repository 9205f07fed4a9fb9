"""NumPy's random stream inside a kernel: the numbers of ``np.random.default_rng(seed).uniform(lo, hi)``.

NumPy's SeedSequence (O'Neill's seed_seq_fe: a pool of four 32-bit words mixed from the seed's words) seeds
PCG64 (PCG XSL RR 128/64), the bit generator of ``np.random.default_rng``; both are written out here and
tested equal number for number. A PCG64 state is uint64[4]: (state high, state low, increment high,
increment low), 128-bit arithmetic in 64-bit halves; a state whose increment is even (PCG's is odd) is not
seeded yet.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["draw_uniform", "pcg64_double", "pcg64_seed", "seed_sequence_words"]

_U = np.uint64
_MULT_HI, _MULT_LO = _U(2549297995355413924), _U(4865540595714422341)  # PCG_DEFAULT_MULTIPLIER_128
_M32, _ONE, _ZERO = _U(0xFFFFFFFF), _U(1), _U(0)
_S11, _S32, _S58, _S63, _S64 = _U(11), _U(32), _U(58), _U(63), _U(64)


_INIT_A, _MULT_A, _INIT_B, _MULT_B = _U(0x43B0D7E5), _U(0x931E8875), _U(0x8B51F9DD), _U(0x58F38DED)
_MIX_L, _MIX_R, _S16 = _U(0xCA01F9DD), _U(0x4973F715), _U(16)


@njit(cache=True, nogil=True)
def _hashmix(v, h):
    """SeedSequence's ``hashmix`` (32-bit words held in uint64: numba widens narrow integers); ``h`` (1,)
    the running hash constant, advanced."""
    v = (v ^ h[0]) & _M32
    h[0] = (h[0] * _MULT_A) & _M32
    v = (v * h[0]) & _M32
    return v ^ (v >> _S16)


@njit(cache=True, nogil=True)
def _mix(x, y):
    r = (_MIX_L * x - _MIX_R * y) & _M32
    return r ^ (r >> _S16)


@njit(cache=True, nogil=True)
def seed_sequence_words(entropy, out):
    """``out`` (uint64[4]) = ``SeedSequence(...).generate_state(4, np.uint64)`` from the sequence's assembled
    entropy (its seed's 32-bit words, least significant first; padded to four and followed by the spawn
    key's words for a spawned child): the pool mixed, then drawn through the second hash."""
    pool = np.zeros(4, np.uint64)
    h = np.full(1, _INIT_A)
    n = entropy.shape[0]
    for i in range(4):
        pool[i] = _hashmix(_U(entropy[i]) if i < n else _ZERO, h)
    for i_src in range(4):
        for i_dst in range(4):
            if i_src != i_dst:
                pool[i_dst] = _mix(pool[i_dst], _hashmix(pool[i_src], h))
    for i_src in range(4, n):
        for i_dst in range(4):
            pool[i_dst] = _mix(pool[i_dst], _hashmix(_U(entropy[i_src]), h))
    hb = _INIT_B
    for i in range(4):
        pair = _ZERO
        for half in range(2):
            v = (pool[(2 * i + half) % 4] ^ hb) & _M32
            hb = (hb * _MULT_B) & _M32
            v = (v * hb) & _M32
            pair |= (v ^ (v >> _S16)) << (_S32 * _U(half))
        out[i] = pair


@njit(cache=True, nogil=True)
def _mulhi64(a, b):
    """The high 64 bits of the 128-bit product ``a b``."""
    a0, a1, b0, b1 = a & _M32, a >> _S32, b & _M32, b >> _S32
    p0, p1, p2, p3 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    return p3 + (p1 >> _S32) + (p2 >> _S32) + (((p0 >> _S32) + (p1 & _M32) + (p2 & _M32)) >> _S32)


@njit(cache=True, nogil=True)
def _pcg64_step(st):
    """``state = state * MULT + inc`` (mod 2^128)."""
    hi = _mulhi64(st[1], _MULT_LO) + st[0] * _MULT_LO + st[1] * _MULT_HI
    lo = st[1] * _MULT_LO
    lo2 = lo + st[3]
    st[0] = hi + st[2] + (_ONE if lo2 < lo else _ZERO)
    st[1] = lo2


@njit(cache=True, nogil=True)
def pcg64_seed(words, st):
    """``st`` = the PCG64 state NumPy seeds from ``words = SeedSequence(seed).generate_state(4, np.uint64)``
    (``pcg64_set_seed``: initstate ``words[0:2]``, sequence ``words[2:4]``, high word first)."""
    st[2] = (words[2] << _ONE) | (words[3] >> _S63)
    st[3] = (words[3] << _ONE) | _ONE
    st[0], st[1] = _ZERO, _ZERO
    _pcg64_step(st)
    lo = st[1] + words[1]
    st[0] = st[0] + words[0] + (_ONE if lo < st[1] else _ZERO)
    st[1] = lo
    _pcg64_step(st)


@njit(cache=True, nogil=True)
def pcg64_double(st):
    """The next double in [0, 1) of the stream, as ``Generator.random()``: 53 bits of the XSL RR output."""
    _pcg64_step(st)
    x = st[0] ^ st[1]
    rot = st[0] >> _S58
    r = (x >> rot) | (x << ((_S64 - rot) & _S63))
    return np.float64(r >> _S11) * (1.0 / 9007199254740992.0)


@njit(cache=True, nogil=True)
def draw_uniform(theta, lo, hi, st, entropy):
    """``theta = lo + (hi - lo) * U[0, 1)``, joint by joint: ``Generator.uniform(lo, hi)``'s numbers; the
    stream ``st`` seeded from ``entropy`` first if it is not yet."""
    if (st[3] & _ONE) == _ZERO:
        words = np.empty(4, np.uint64)
        seed_sequence_words(entropy, words)
        pcg64_seed(words, st)
    for j in range(theta.shape[0]):
        theta[j] = lo[j] + (hi[j] - lo[j]) * pcg64_double(st)
