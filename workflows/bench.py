"""Benchmarks: ``mspackings bench WHAT [--trials T] [--scene n5|n7] [--before DIR]`` (or
``python -m mspackings.workflows.bench WHAT ...``), WHAT one of :data:`RUNNERS`.

The engine (:mod:`._bench_engine`):

``deposit``: side by side in one process, trials per second of the engine (a campaign's batch,
classification included) and of the plain baseline (:mod:`._baseline`) for N = 3, 5, 7, 10 and
their ratios; where an N = 7 trial's time goes (start, dynamics, classification); ns per step
for N = 3, 7, 15, 30; then, at N = 7 (width 4.25314, gamma 1.85e-3, fmax 1e-14), the outcome
agreement of the Newton finish with plain MD on ``--trials`` starts and the table of error
against run time for the force threshold.

``timestep``: error against run time for the time step: the state distribution at dt = 0.05,
0.111, 0.157 and 0.222 (N = 5, width 2.65, height 6; ``--trials`` per dt, default 100,000),
chi-square and total-variation distance against dt = 0.05.

State distributions (:mod:`._bench_states`):

``distribution [--scene n5|n7]``: the engine against plain MD on the same trials.

``change --before FOLDER [--scene n5|n7]``: the state distribution of this engine against an
earlier commit's (its ``enumerate/`` unpacked in FOLDER), each on a seed of its own, for a
change that alters trajectories: chi-square and total-variation distance (N = 5 width 2.65
height 6 with 150,000 trials, N = 7 in the square cell with 100,000 by default).

``vibrated`` (:mod:`._bench_vibrated`): the vibrated-bed protocol (N = 4 and 7): ms per cycle
against ms per deposition trial, the time step's effect on the state distribution
(``--trials``: cycles per chain), and the correlation of the states along a chain.

``scaling`` (:mod:`._bench_scaling`): trials per second of a campaign on 1 and on 2 local
workers (N = 7), and the share of wall time the client spends merging and committing.

``walk [--scene n5|n7]`` (:mod:`._bench_walk`): the hard-disk walk (width 2.65, N = 5 by
default) in one process, the cost of an edge on a worker (trace task) and on the client (the
ordered merge, replayed), and the speed-up with the worker count those two costs allow.

Timings are medians over interleaved chunks (the machines are shared and noisy); ratios are
what to quote. The statistics are :mod:`._estimators`'.
"""

from __future__ import annotations

import argparse
import sys

from ._bench_common import DISTRIBUTION_SCENES, SCENE, machine
from ._bench_engine import (SPEED_SCENES, STEP_SCENES, TIME_STEPS, deposit, speed, stages,
                            step_cost, time_steps)
from ._bench_scaling import scaling
from ._bench_states import CHANGE_FORCE_SLACK, change, distribution
from ._bench_vibrated import vibrated
from ._bench_walk import PROJECTED_WORKERS, WALK_SCENES, walk_costs
from ._cli_base import BENCHMARKS, UsageError

__all__ = ["RUNNERS", "main", "machine", "SCENE", "DISTRIBUTION_SCENES", "SPEED_SCENES",
           "STEP_SCENES", "TIME_STEPS", "CHANGE_FORCE_SLACK", "speed", "stages", "step_cost",
           "deposit", "time_steps", "distribution", "change", "vibrated", "scaling", "walk_costs",
           "WALK_SCENES", "PROJECTED_WORKERS"]


def _given(args, **names) -> dict:
    """The options given on the command line, by the parameter name each benchmark takes them
    as (``names`` maps option to parameter): defaults are the benchmarks' own."""
    return {param: getattr(args, option) for option, param in names.items()
            if getattr(args, option) is not None}


#: Each benchmark, by its command-line name (the names of ``cli.BENCHMARKS``, tested), as a call
#: on the parsed options. Every option a benchmark takes is passed on; ``--before`` belongs to
#: ``change`` alone.
RUNNERS = {
    "deposit": lambda a: deposit(**_given(a, trials="trials")),
    "scaling": lambda a: scaling(**_given(a, trials="trials")),
    "vibrated": lambda a: vibrated(**_given(a, trials="cycles")),
    "distribution": lambda a: distribution(**_given(a, scene="which", trials="trials")),
    "timestep": lambda a: time_steps(**_given(a, trials="trials")),
    "change": lambda a: change(a.before, **_given(a, scene="which", trials="trials")),
    "walk": lambda a: walk_costs(**_given(a, scene="which")),
}


class _Parser(argparse.ArgumentParser):
    """Bad options are a :class:`UsageError` (one line, exit 2), as on the command line."""

    def error(self, message):
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    """The benchmarks' own parser (``mspackings bench`` hands its options on to it)."""
    parser = _Parser(prog="python -m mspackings.workflows.bench")
    parser.add_argument("what", choices=BENCHMARKS)
    parser.add_argument("--trials", type=int, default=None,
                        help="trials (vibrated: cycles per chain); default the benchmark's own")
    parser.add_argument("--scene", choices=sorted(DISTRIBUTION_SCENES), default=None,
                        help="distribution and change: the scene (n5: width 2.65, height 6; "
                             "n7: the square cell; default n7); walk: N = 5 or 7 at width "
                             "2.65 (default n5)")
    parser.add_argument("--before", default=None,
                        help="change: a folder holding an earlier commit's enumerate/ (made by "
                             "git archive REV enumerate | tar -x -C FOLDER)")
    return parser


def main(argv=None) -> int:
    """Run one benchmark; its tables go to standard output. Bad options raise
    :class:`UsageError` (``mspackings bench`` prints it as one line and exits 2)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.trials is not None and args.trials < 1:
        parser.error(f"--trials must be an integer >= 1, got {args.trials}")
    if args.what == "change" and args.before is None:
        parser.error("change needs --before FOLDER")
    if args.what != "change" and args.before is not None:
        parser.error(f"--before: only change takes it, not {args.what}")
    if args.what == "walk" and args.trials is not None:
        parser.error("--trials: walk takes none (it walks its scene to the end)")
    RUNNERS[args.what](args)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UsageError as exc:
        print(f"python -m mspackings.workflows.bench: error: {exc}", file=sys.stderr)
        sys.exit(2)
