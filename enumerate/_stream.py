"""A trial's random stream in compiled code: numpy's SeedSequence and PCG64, bit for bit.

Trial ``k`` of a campaign with ``seed`` draws from
``Generator(PCG64(SeedSequence(seed, spawn_key=(k,))))`` (:func:`._start.trial_rng`). Building
that object in Python costs tens of microseconds a trial and every draw through it is a call
into numpy; this module derives the same stream inside a compiled kernel, so that a whole batch
of trials runs in one call and a start is drawn at compiled speed, while every number stays the
one numpy gives (``tests/test_stream.py`` compares them).

The algorithms are numpy's (``numpy/random/bit_generator.pyx`` and ``_pcg64.pyx``, after
M. E. O'Neill's seed_seq and PCG): the seed and the key become 32-bit words, are hashed into a
pool of four words, the pool gives four 64-bit words, two of them the 128-bit PCG state and two
its increment; ``random()`` is the top 53 bits of the XSL-RR output over 2^53. The 32-bit
arithmetic runs in uint64 with explicit masks; the 128-bit state is a (high, low) pair of uint64.

A stream is a uint64 array ``(state_high, state_low, inc_high, inc_low)``.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ._jit import jit, jit_borrowing

__all__ = ["seed_words", "stream_for", "stream_of", "next_double"]

_U = np.uint64
M32 = _U(0xFFFFFFFF)
_INIT_A = _U(0x43B0D7E5)
_MULT_A = _U(0x931E8875)
_INIT_B = _U(0x8B51F9DD)
_MULT_B = _U(0x58F38DED)
_MIX_L = _U(0xCA01F9DD)
_MIX_R = _U(0x4973F715)
_S16 = _U(16)
_S32 = _U(32)
_S58 = _U(58)
_S63 = _U(63)
_S11 = _U(11)
_ONE = _U(1)
_ZERO = _U(0)
#: PCG's default 128-bit multiplier, high and low words.
_MUL_HI = _U(2549297995355413924)
_MUL_LO = _U(4865540595714422341)
POOL_SIZE = 4


def seed_words(seed: int) -> np.ndarray:
    """The 32-bit words numpy makes of a non-negative integer, lowest first (0 is one word)."""
    seed = int(seed)
    if seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed}")
    words = [seed & 0xFFFFFFFF]
    seed >>= 32
    while seed:
        words.append(seed & 0xFFFFFFFF)
        seed >>= 32
    return np.array(words, dtype=np.uint64)


def stream_of(generator: np.random.Generator) -> np.ndarray:
    """The stream that continues ``generator`` (a PCG64 one) where it stands: the numbers of
    its ``random()``, for a compiled caller."""
    state = generator.bit_generator.state
    if state["bit_generator"] != "PCG64":
        raise ValueError(f"generator must be a PCG64 Generator, got {state['bit_generator']}")
    s, inc = state["state"]["state"], state["state"]["inc"]
    low = (1 << 64) - 1
    return np.array([s >> 64, s & low, inc >> 64, inc & low], dtype=np.uint64)


@jit
def _hashmix(value, hash_const):
    """numpy's hashmix: returns (hashed value, next hash constant)."""
    value = (value ^ hash_const) & M32
    hash_const = (hash_const * _MULT_A) & M32
    value = (value * hash_const) & M32
    return value ^ (value >> _S16), hash_const


@jit
def _mix(x, y):
    result = ((_MIX_L * x) - (_MIX_R * y)) & M32
    return result ^ (result >> _S16)


@intrinsic
def _mulhi(typingctx, a, b):
    """High 64 bits of the 128-bit product of two uint64 (one machine multiply: LLVM's i128)."""
    if a != types.uint64 or b != types.uint64:
        return None

    def codegen(context, builder, signature, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


@jit
def _mulhi_by_halves(a, b):
    """:func:`_mulhi` in 32-bit halves (the plain reference the tests hold it to)."""
    a_lo, a_hi = a & M32, a >> _S32
    b_lo, b_hi = b & M32, b >> _S32
    p0, p1, p2, p3 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
    mid = (p0 >> _S32) + (p1 & M32) + (p2 & M32)
    return p3 + (p1 >> _S32) + (p2 >> _S32) + (mid >> _S32)


@jit_borrowing
def _step(stream):
    """One PCG step: state = state * multiplier + inc (mod 2^128), in place."""
    hi, lo = stream[0], stream[1]
    low = lo * _MUL_LO
    high = _mulhi(lo, _MUL_LO) + lo * _MUL_HI + hi * _MUL_LO
    new_lo = low + stream[3]
    carry = _ONE if new_lo < low else _ZERO
    stream[0] = high + stream[2] + carry
    stream[1] = new_lo


@jit_borrowing
def next_double(stream):
    """The next ``Generator.random()`` of the stream: a double in [0, 1) (stream advanced)."""
    _step(stream)
    hi, lo = stream[0], stream[1]
    x = hi ^ lo
    rot = hi >> _S58
    out = (x >> rot) | (x << ((_U(64) - rot) & _S63))
    return np.float64(out >> _S11) * (1.0 / 9007199254740992.0)


@jit
def stream_for(seed_words, key, stream):
    """Seed ``stream`` (uint64 (4,)) as ``PCG64(SeedSequence(seed, spawn_key=(key,)))``.

    ``seed_words`` are the seed's words (:func:`seed_words`); ``key`` >= 0 is the trial index.
    """
    n_run = seed_words.shape[0]
    key_words = np.zeros(3, dtype=np.uint64)
    n_key = 1
    key_words[0] = _U(key) & M32
    rest = _U(key) >> _S32
    while rest > _ZERO:
        key_words[n_key] = rest & M32
        rest = rest >> _S32
        n_key += 1
    # the run entropy is padded with zeros to the pool size when a spawn key follows
    n_pad = max(n_run, POOL_SIZE)
    entropy = np.zeros(n_pad + n_key, dtype=np.uint64)
    for i in range(n_run):
        entropy[i] = seed_words[i]
    for i in range(n_key):
        entropy[n_pad + i] = key_words[i]
    pool = np.zeros(POOL_SIZE, dtype=np.uint64)
    hash_const = _INIT_A
    for i in range(POOL_SIZE):
        pool[i], hash_const = _hashmix(entropy[i], hash_const)
    for i_src in range(POOL_SIZE):
        for i_dst in range(POOL_SIZE):
            if i_src != i_dst:
                h, hash_const = _hashmix(pool[i_src], hash_const)
                pool[i_dst] = _mix(pool[i_dst], h)
    for i_src in range(POOL_SIZE, entropy.shape[0]):
        for i_dst in range(POOL_SIZE):
            h, hash_const = _hashmix(entropy[i_src], hash_const)
            pool[i_dst] = _mix(pool[i_dst], h)
    # generate_state(4, uint64): eight 32-bit words from the cycled pool, paired little-endian
    words = np.zeros(8, dtype=np.uint64)
    hash_const = _INIT_B
    for i in range(8):
        value = (pool[i % POOL_SIZE] ^ hash_const) & M32
        hash_const = (hash_const * _MULT_B) & M32
        value = (value * hash_const) & M32
        words[i] = value ^ (value >> _S16)
    seed_hi = words[0] | (words[1] << _S32)
    seed_lo = words[2] | (words[3] << _S32)
    seq_hi = words[4] | (words[5] << _S32)
    seq_lo = words[6] | (words[7] << _S32)
    # pcg_setseq_128_srandom_r: inc = (seq << 1) | 1; state = 0; step; state += seed; step
    stream[2] = (seq_hi << _ONE) | (seq_lo >> _S63)
    stream[3] = (seq_lo << _ONE) | _ONE
    stream[0] = _ZERO
    stream[1] = _ZERO
    _step(stream)
    lo = stream[1] + seed_lo
    carry = _ONE if lo < seed_lo else _ZERO
    stream[0] = stream[0] + seed_hi + carry
    stream[1] = lo
    _step(stream)
