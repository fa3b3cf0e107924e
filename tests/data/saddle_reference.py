"""Write the start positions of the saddle regression of ``tests/test_finish.py``.

    git archive 46dadf9 enumerate | tar -x -C OLD      # the start sampler they were drawn by
    python tests/data/saddle_reference.py OLD          # writes tests/data/saddle_starts.npz

Trials 406, 1098 and 2930 of seed 1 (N = 7, width 4.25314), drawn by the start sampler of
commit 46dadf9: with the deposition time step of then, 1/20 of the shortest contact period,
their trajectories pass the saddle between a state and its mirror image, and a Newton finish
that takes any balanced point (no curvature check) stops all three on that saddle. A trial
number names a start only through its sampler; the positions are what the test keeps. Keys: ``positions`` (3, 7, 2), ``trials``, ``seed``, ``n``, ``width``,
``time_step_fraction`` and ``commit``.
"""

import sys
from pathlib import Path

import numpy as np

from mspackings.workflows._bench_states import load_engine

TRIALS, SEED, N, WIDTH, COMMIT, FRACTION = (406, 1098, 2930), 1, 7, 4.25314, "46dadf9", 1 / 20


def main(folder: str) -> None:
    old = load_engine(folder)
    scene = old.Scene(n=N, width=WIDTH)
    positions = np.array([old.random_start(scene, old.trial_rng(SEED, k)) for k in TRIALS])
    out = Path(__file__).parent / "saddle_starts.npz"
    np.savez_compressed(out, positions=positions, trials=np.array(TRIALS), seed=SEED, n=N,
                        width=WIDTH, time_step_fraction=FRACTION, commit=np.str_(COMMIT))
    print(f"{out}: the starts of trials {TRIALS} of seed {SEED} by the sampler of {COMMIT}")


if __name__ == "__main__":
    main(*sys.argv[1:])
