"""The random streams of :func:`~mr_gym.symbolic.ik.robust.ikin`: ``seed=`` as the compiled kernel draws from it.

A solve's restarts start from ``np.random.default_rng(seed).uniform(lo, hi)``; the kernel draws those numbers
itself (:mod:`~mr_gym.symbolic.jit.pcg64`), from a PCG64 state (uint64[4]) and the entropy words it is seeded
from at its first draw. Here a ``seed`` (an integer, a list, a SeedSequence, a Generator, ``None``) becomes that
state and those words, one pose's or a batch's (``SeedSequence(seed)``'s children, as :func:`generators` gives
the NumPy reference), and a Generator passed in is advanced afterwards as if it had been drawn from.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["NO_WORDS", "UNSEEDED", "advance", "generators", "stream", "streams"]

#: a stream not seeded yet (the kernel seeds it from the entropy words at its first draw), and no words
UNSEEDED, NO_WORDS = np.zeros(4, np.uint64), np.zeros(0, np.uint64)


@functools.cache
def _pcg64():
    """The SeedSequence and PCG64 kernels, imported (with numba) when a stream is first seeded here."""
    from ..jit import pcg64

    return pcg64


def _words(x) -> list:
    """A non-negative integer's 32-bit words, least significant first (SeedSequence's coercion)."""
    x, out = int(x), []
    while True:
        out.append(x & 0xFFFFFFFF)
        x >>= 32
        if not x:
            return out


def _entropy_words(seq: np.random.SeedSequence):
    """The assembled entropy of ``seq`` as the kernel's words (uint64, each < 2^32), as SeedSequence mixes it:
    its entropy's words, padded to the pool when a spawn key follows, then the spawn key's words; ``None``
    when it is not the plain kind the kernel mixes (another pool size, an entropy array)."""
    ent = seq.entropy
    if seq.pool_size != 4 or not (isinstance(ent, int) or (isinstance(ent, (list, tuple)) and
                                                            all(isinstance(e, int) for e in ent))):  # fmt: skip
        return None
    run = [w for e in (ent if isinstance(ent, (list, tuple)) else [ent]) for w in _words(e)]
    spawn = [w for k in seq.spawn_key for w in _words(k)]
    if spawn and len(run) < 4:
        run += [0] * (4 - len(run))
    return np.array(run + spawn, np.uint64)


def stream(seed):
    """The kernel's stream of ``np.random.default_rng(seed)``: a PCG64 state (uint64[4]), the entropy words
    it is seeded from at its first draw, and the Generator to advance afterwards when ``seed`` is one (its
    PCG64 state read, used and written back: the draws are its own; another bit generator seeds a fresh
    stream from four of its words). A plain integer seed costs no SeedSequence object."""
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
        return np.zeros(4, np.uint64), np.array(_words(seed), np.uint64), None
    if isinstance(seed, np.random.Generator):
        bitgen = seed.bit_generator
        if isinstance(bitgen, np.random.PCG64):
            st, mask = bitgen.state["state"], (1 << 64) - 1
            state = np.array([st["state"] >> 64, st["state"] & mask, st["inc"] >> 64, st["inc"] & mask], np.uint64)
            return state, NO_WORDS, seed
        seed = np.random.SeedSequence(seed.integers(0, 2**63, 4).tolist())
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)  # checks the seed
    words = _entropy_words(seq)
    if words is not None:
        return np.zeros(4, np.uint64), words, None
    state = np.empty(4, np.uint64)  # seeded here, as NumPy does
    _pcg64().pcg64_seed(seq.generate_state(4, np.uint64), state)
    return state, NO_WORDS, None


def advance(generator, state):
    """Write a used stream's state back into the Generator it was read from (``None``: nothing to do)."""
    if generator is not None:
        st = dict(generator.bit_generator.state)
        st["state"] = {"state": int(state[0]) << 64 | int(state[1]), "inc": int(state[2]) << 64 | int(state[3])}
        generator.bit_generator.state = st


def generators(seed, B, batched):
    """One generator a pose: ``default_rng(seed)`` alone; pose ``b`` of a batch from ``SeedSequence(seed)``'s
    ``b``-th child (a Generator as ``seed`` is used as it is for a single pose)."""
    if not batched:
        return [np.random.default_rng(seed)]
    return [np.random.default_rng(child) for child in _children(seed, B)]


def _children(seed, B):
    """``SeedSequence(seed).spawn(B)``: the seeds of a batch's poses (a Generator's own SeedSequence)."""
    if isinstance(seed, np.random.Generator):
        seed = seed.bit_generator.seed_seq if hasattr(seed.bit_generator, "seed_seq") else None
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return seq.spawn(B)


def streams(seed, B, batched):
    """The kernel's streams for a call, as :func:`stream`'s but (B, 4) states and (B, k) words: one pose's,
    or ``SeedSequence(seed)``'s children (as :func:`generators`) for a batch (the Generator to advance: one
    pose only)."""
    if not batched:
        state, words, generator = stream(seed)
        return state[None], words[None], generator
    streams = [stream(child) for child in _children(seed, B)]
    width = max(len(w) for _, w, _ in streams)
    if any(len(w) != width for _, w, _ in streams):  # spawn keys of different lengths: seed them here
        four, kernels = np.empty(4, np.uint64), _pcg64()
        for state, w, _ in streams:
            if len(w):
                kernels.seed_sequence_words(w, four)
                kernels.pcg64_seed(four, state)
        return np.array([st for st, _, _ in streams]), np.zeros((B, 0), np.uint64), None
    return np.array([st for st, _, _ in streams]), np.array([w for _, w, _ in streams]).reshape(B, width), None
