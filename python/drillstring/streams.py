"""Per-case random streams of a study, created fast for many cases at once.

The stream of quantity ``name`` in case ``i`` of a study seeded with ``seed`` is, by definition,
:func:`case_rng`: ``numpy.random.Generator(PCG64(SeedSequence(seed, spawn_key=(i, tag))))``
with ``tag`` the CRC-32 of ``name``. Building one costs ~18 us (most of it inside numpy's
``SeedSequence`` and ``PCG64`` constructors), which made drawing the inputs of a 10,000-case
study (0.72 s) the largest serial part of a study, ~8 % of its wall time on two threads.

:func:`case_draws` produces the same streams without constructing them: it runs numpy's
documented, stream-stable seeding algorithms -- ``SeedSequence`` entropy mixing and
``generate_state`` (``numpy/random/bit_generator.pyx``) and PCG64's ``srandom``
(``pcg64.h``) -- vectorised over the cases, and loads each case's state into one reused
generator. ``tests/test_streams.py`` checks it state for state and draw for draw against
:func:`case_rng`, including multi-word seeds and case indices.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np

__all__ = ["case_draws", "case_rng", "stream_tag"]

T = TypeVar("T")

# SeedSequence constants (numpy/random/bit_generator.pyx).
_POOL_SIZE = 4
_INIT_A, _MULT_A = 0x43B0D7E5, 0x931E8875
_INIT_B, _MULT_B = 0x8B51F9DD, 0x58F38DED
_MIX_MULT_L, _MIX_MULT_R = 0xCA01F9DD, 0x4973F715
_MASK32 = 0xFFFFFFFF
# PCG64's 128-bit LCG multiplier (PCG_DEFAULT_MULTIPLIER_128).
_PCG_MULT = 0x2360ED051FC65DA44385DF649FCCF645
_MASK128 = (1 << 128) - 1


def stream_tag(name: str) -> int:
    """The spawn-key tag of quantity ``name``: its CRC-32."""
    return zlib.crc32(name.encode("utf-8"))


def case_rng(seed: int, case: int, name: str) -> np.random.Generator:
    """The generator of quantity ``name`` in case ``case`` of a study seeded with ``seed``."""
    ss = np.random.SeedSequence(seed, spawn_key=(case, stream_tag(name)))
    return np.random.Generator(np.random.PCG64(ss))


def case_draws(
    seed: int,
    cases: Sequence[int] | np.ndarray,
    name: str,
    draw: Callable[[np.random.Generator], T],
) -> list[T]:
    """``[draw(case_rng(seed, i, name)) for i in cases]``, computed without building a
    generator per case. ``draw`` must use its generator only during the call."""
    cases = np.asarray(cases, dtype=np.int64)
    if cases.size and cases.min() < 0:
        raise ValueError(f"case indices must be >= 0, got {int(cases.min())}")
    bit_generator = np.random.PCG64()
    rng = np.random.Generator(bit_generator)
    state = {"bit_generator": "PCG64", "state": {}, "has_uint32": 0, "uinteger": 0}
    out = []
    for s, inc in _pcg64_states(seed, cases.astype(np.uint64), stream_tag(name)):
        state["state"] = {"state": s, "inc": inc}
        bit_generator.state = state
        out.append(draw(rng))
    return out


def _words(n: int) -> list[int]:
    """numpy's ``_int_to_uint32_array``: little-endian 32-bit words, ``[0]`` for 0."""
    words = [] if n else [0]
    while n:
        words.append(n & _MASK32)
        n >>= 32
    return words


def _pcg64_states(seed: int, cases: np.ndarray, tag: int) -> list[tuple[int, int]]:
    """``(state, inc)`` of ``PCG64(SeedSequence(seed, spawn_key=(case, tag)))`` per case."""
    run = _words(seed)
    # With a spawn key the run entropy is zero-padded to the pool size (numpy >= 1.19).
    run += [0] * (_POOL_SIZE - len(run))
    out: list[tuple[int, int]] = [(0, 0)] * len(cases)
    wide = cases > np.uint64(_MASK32)
    for group, n_case_words in ((~wide, 1), (wide, 2)):
        where = np.flatnonzero(group)
        if where.size == 0:
            continue
        c = cases[where]
        case_words = [(c >> np.uint64(32 * k) & np.uint64(_MASK32)).astype(np.uint32)
                      for k in range(n_case_words)]
        entropy = [np.uint32(w) for w in run] + case_words + [np.uint32(w) for w in _words(tag)]
        pool = _mix_entropy(entropy, where.size)
        words = _generate_state(pool, 8)
        u64 = [words[2 * k].astype(np.uint64) | words[2 * k + 1].astype(np.uint64) << np.uint64(32)
               for k in range(4)]
        for j, i in enumerate(where):
            initstate = int(u64[0][j]) << 64 | int(u64[1][j])
            initseq = int(u64[2][j]) << 64 | int(u64[3][j])
            # pcg_setseq_128_srandom_r: state = 0, step, += initstate, step.
            inc = (initseq << 1 | 1) & _MASK128
            state = (((inc + initstate) & _MASK128) * _PCG_MULT + inc) & _MASK128
            out[i] = (state, inc)
    return out


def _hasher(init: int, mult: int) -> Callable[[np.ndarray], np.ndarray]:
    """SeedSequence's ``hashmix`` with its running multiplier started at ``init`` and
    advanced by ``mult`` at every call (``mix_entropy`` uses ``INIT_A``/``MULT_A``,
    ``generate_state`` the same step with ``INIT_B``/``MULT_B``)."""
    hash_const = init

    def hashmix(value: np.ndarray) -> np.ndarray:
        nonlocal hash_const
        value = value ^ np.uint32(hash_const)
        hash_const = hash_const * mult & _MASK32
        value = value * np.uint32(hash_const)
        return value ^ value >> np.uint32(16)

    return hashmix


def _mix_entropy(entropy: list, n: int) -> list[np.ndarray]:
    """``SeedSequence.mix_entropy`` on ``n`` entropy arrays at once (words as uint32 arrays
    over the cases, or scalars shared by all)."""
    hashmix = _hasher(_INIT_A, _MULT_A)

    def mix(x, y):
        r = np.uint32(_MIX_MULT_L) * x - np.uint32(_MIX_MULT_R) * y
        return r ^ r >> np.uint32(16)

    zero = np.zeros(n, dtype=np.uint32)
    pool = [hashmix(np.broadcast_to(entropy[i], n) if i < len(entropy) else zero)
            for i in range(_POOL_SIZE)]
    for src in range(_POOL_SIZE):
        for dst in range(_POOL_SIZE):
            if src != dst:
                pool[dst] = mix(pool[dst], hashmix(pool[src]))
    for src in range(_POOL_SIZE, len(entropy)):
        for dst in range(_POOL_SIZE):
            pool[dst] = mix(pool[dst], hashmix(np.broadcast_to(entropy[src], n)))
    return pool


def _generate_state(pool: list[np.ndarray], n_words: int) -> list[np.ndarray]:
    """``SeedSequence.generate_state`` as ``n_words`` uint32 words per case."""
    hashmix = _hasher(_INIT_B, _MULT_B)
    return [hashmix(pool[i % _POOL_SIZE]) for i in range(n_words)]
