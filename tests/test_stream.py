"""The compiled trial stream and the batch kernel against their independent references.

Oracle for the stream: numpy itself (``Generator(PCG64(SeedSequence(seed, spawn_key=(k,))))``),
compared number for number, so the tolerance is zero: the two run the same integer algorithm
and the same conversion to a double. Oracle for the batch: the per-trial Python path
(``random_start`` with numpy's Generator, then ``relax``), compared bit for bit, since the batch
makes the same floating-point operations in the same order.
"""

import numpy as np
import pytest

from mspackings.enumerate import Deposition, Scene, random_start, relax, run_trials, trial_rng
from mspackings.enumerate._stream import next_double, seed_words, stream_for, stream_of

SEEDS = (0, 1, 2009, 2**32 - 1, 2**32, 2**40 + 5, 2**70 + 3, 2**96 - 1, 2**100, 2**130 + 11)
KEYS = (0, 1, 7, 12345, 2**32 - 1, 2**32 + 7, 2**62 + 1)


@pytest.mark.parametrize("seed", SEEDS)
def test_stream_is_numpys_number_for_number(seed):
    # seeds of one to five 32-bit words (short entropy padded to the pool size of four words,
    # exactly four, and longer entropy mixed in after the pool), keys of one and two words
    for key in KEYS:
        stream = np.zeros(4, dtype=np.uint64)
        stream_for(seed_words(seed), key, stream)
        got = np.array([next_double(stream) for _ in range(64)])
        assert np.array_equal(got, trial_rng(seed, key).random(64)), (seed, key)


def test_a_stream_continues_a_generator_where_it_stands():
    # oracle: the Generator itself, drawn on after the stream is taken (the stream must not
    # restart it, nor skip its numbers already drawn)
    rng = trial_rng(2009, 3)
    rng.random(5)
    stream = stream_of(rng)
    got = np.array([next_double(stream) for _ in range(64)])
    assert np.array_equal(got, rng.random(64))
    with pytest.raises(ValueError, match="generator must be a PCG64"):
        stream_of(np.random.Generator(np.random.MT19937(0)))


def test_a_different_seed_or_key_gives_a_different_stream():
    first = {}
    for seed in (0, 1):
        for key in (0, 1):
            stream = np.zeros(4, dtype=np.uint64)
            stream_for(seed_words(seed), key, stream)
            first[seed, key] = next_double(stream)
    assert len(set(first.values())) == 4


def test_seed_words_refuse_a_negative_seed():
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        seed_words(-1)


PROTOCOLS = {"default": Deposition(), "plain MD": Deposition(newton=False),
             "dt 0.05": Deposition(time_step=0.05), "unconverged": Deposition(max_steps=50)}


@pytest.mark.parametrize("n, width", [(1, 2.65), (3, 2.65), (7, 4.25314)])
@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_a_batch_is_the_per_trial_python_path_bit_for_bit(n, width, protocol):
    scene, protocol = Scene(n=n, width=width), PROTOCOLS[protocol]
    trials = [0, 1, 2, 3, 2**32 + 5]
    batch = run_trials(scene, 2**40 + 3, trials, protocol)
    for row, k in enumerate(trials):
        single = relax(scene, random_start(scene, trial_rng(2**40 + 3, k)), protocol)
        assert np.array_equal(batch.positions[row], single.positions)
        assert batch.steps[row] == single.steps and batch.converged[row] == single.converged
        assert batch.max_force[row] == single.max_force


def test_a_batch_longer_than_one_compiled_chunk_is_split_without_a_trace():
    from mspackings.enumerate import _relax
    scene = Scene(n=2, width=2.65)
    t = _relax.DEPOSIT_CHUNK + 3
    whole = run_trials(scene, 4, range(t), Deposition(max_steps=30))
    tail = run_trials(scene, 4, range(t - 5, t), Deposition(max_steps=30))
    for name in ("positions", "converged", "max_force", "steps"):
        assert np.array_equal(getattr(whole, name)[-5:], getattr(tail, name)), name


def test_an_empty_batch_is_empty():
    out = run_trials(Scene(n=3, width=2.65), 0, [])
    assert out.positions.shape == (0, 3, 2) and out.steps.size == 0


def test_native_128_bit_multiply_against_the_one_in_halves():
    import numba
    from mspackings.enumerate._stream import _mulhi, _mulhi_by_halves

    @numba.njit
    def both(a, b):
        return _mulhi(a, b), _mulhi_by_halves(a, b)

    rng = np.random.default_rng(4)
    top = np.iinfo(np.uint64).max
    cases = [(0, 0), (1, top), (top, top), (2**63, 2), (2**32, 2**32), (2**32 - 1, 2**32 + 1)]
    cases += [tuple(rng.integers(0, top, 2, dtype=np.uint64, endpoint=True)) for _ in range(2000)]
    for a, b in cases:
        fast, slow = both(np.uint64(a), np.uint64(b))
        assert fast == slow == (int(a) * int(b)) >> 64
