"""How the blocks of a campaign's trials run on Dask: one plan per kind of protocol.

A plan submits tasks (at most a few per worker in flight), receives their results and hands
the campaign loop blocks of consecutive trials (``ready``: start trial -> BatchResult) to merge
in strict order. A protocol whose trials depend on earlier ones (the vibrated chains) also
names the rows it must store at each commit to be resumed (``commit_rows``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._batch import join_parts, run_batch, run_chain_part

__all__ = ["PlanArgs", "BatchPlan", "ChainPlan"]


@dataclass(frozen=True)
class PlanArgs:
    """What a plan runs: the campaign's client, scene, protocol settings, seed and identity
    option, trials per task, the trial bound, the worker count, the first trial not merged,
    and the protocol's ``commits/`` rows of the last commit (a resume; else empty)."""

    client: object
    scene: object
    protocol: object
    seed: int
    mirror: bool
    batch_size: int
    max_trials: int
    workers: int
    next_start: int
    last_rows: dict = field(default_factory=dict)


class BatchPlan:
    """Deposition: independent batches of consecutive trials, at most 4 per worker in flight."""

    def __init__(self, args: PlanArgs):
        self.client = args.client
        self.task = (args.scene.to_dict(), args.protocol.to_dict(), args.seed)
        self.mirror, self.batch_size = args.mirror, args.batch_size
        self.max_trials = args.max_trials
        self.max_in_flight = 4 * args.workers
        self.next_start = args.next_start
        self.pending: dict = {}
        self.ready: dict = {}  # start trial -> BatchResult, waiting for the merge

    def submit(self) -> list:
        new = []
        while len(self.pending) + len(self.ready) < self.max_in_flight \
                and self.next_start < self.max_trials:
            stop = min(self.next_start + self.batch_size, self.max_trials)
            future = self.client.submit(run_batch, *self.task, self.next_start, stop, self.mirror,
                                        pure=False)
            self.pending[future.key] = future
            new.append(future)
            self.next_start = stop
        return new

    def receive(self, future):
        batch = future.result()
        self.pending.pop(future.key, None)
        self.ready[batch.start] = batch

    def merged(self, batch, count):
        pass

    def commit_rows(self, trials_done) -> dict:
        """The rows of the protocol's per-commit arrays (``commits/``) at ``trials_done``."""
        return {}

    def cancel(self):
        for future in self.pending.values():
            future.cancel()


class ChainPlan(BatchPlan):
    """Vibrated chains: a block of cycles is one task per group of chains, each task depending
    on its group's task of the previous block; a block is merged once all its groups are in."""

    def __init__(self, args: PlanArgs):
        super().__init__(args)
        k = args.protocol.chains
        self.k, self.n = k, args.scene.n
        groups = min(k, args.workers)
        bounds = [round(g * k / groups) for g in range(groups + 1)]
        self.groups = [tuple(range(bounds[g], bounds[g + 1])) for g in range(groups)]
        self.cycles = max(1, math.ceil(args.batch_size / max(len(g) for g in self.groups)))
        self.first = args.next_start  # trials below it are merged already (a resume)
        self.next_cycle = args.next_start // k
        self.blocks: dict = {}  # first cycle -> {group: ChainPart}
        self.group_of: dict = {}  # future key -> group
        self.max_blocks = 4
        self.outputs: dict = {}  # trial -> positions of merged trials of the last two cycles
        if self.next_cycle == 0:
            self.previous = [None] * groups
        else:
            starts = np.asarray(args.last_rows["chain_positions"], dtype=np.float64)
            self.previous = [starts[list(g)] for g in self.groups]
            for c in range(k):
                self.outputs[(self.next_cycle - 1) * k + c] = starts[c]

    def submit(self) -> list:
        new = []
        while len(self.blocks) < self.max_blocks and self.next_cycle * self.k < self.max_trials:
            j0 = self.next_cycle
            j1 = min(j0 + self.cycles, math.ceil(self.max_trials / self.k))
            self.blocks[j0] = {}
            for g, chains in enumerate(self.groups):
                future = self.client.submit(run_chain_part, *self.task, chains, j0, j1,
                                            self.previous[g], self.mirror, pure=False)
                self.group_of[future.key] = g
                self.pending[future.key] = future
                self.previous[g] = future
                new.append(future)
            self.next_cycle = j1
        return new

    def receive(self, future):
        part = future.result()
        self.pending.pop(future.key, None)
        parts = self.blocks[part.j0]
        parts[self.group_of.pop(future.key)] = part
        if len(parts) == len(self.groups):
            del self.blocks[part.j0]
            start = max(self.first, part.j0 * self.k)
            # a resume in the middle of a cycle runs that cycle again from its start: the trials
            # of it merged before the resume end where their chains' next cycle starts
            for p in parts.values():
                for row in np.flatnonzero(p.trial < start):
                    self.outputs[int(p.trial[row])] = p.result.positions[row]
            self.ready[start] = join_parts(list(parts.values()), start)

    def merged(self, batch, count):
        for row in range(count):
            self.outputs[batch.start + row] = batch.positions[row]
        done = batch.start + count
        low = (done // self.k - 1) * self.k
        for t in [t for t in self.outputs if t < low]:
            del self.outputs[t]

    def commit_rows(self, trials_done) -> dict:
        """``chain_positions`` (K, n, 2): where each chain's cycle ``trials_done // K`` starts
        (NaN at cycle 0); a resume reads its own commit's row."""
        j = trials_done // self.k
        out = np.full((self.k, self.n, 2), np.nan)
        if j > 0:
            for c in range(self.k):
                out[c] = self.outputs[(j - 1) * self.k + c]
        return {"chain_positions": out}

    def cancel(self):
        super().cancel()
        self.blocks.clear()
