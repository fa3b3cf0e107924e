"""The in-memory catalog: an order-free index of states and the strict-order trial log.

:class:`StateIndex` holds the states (first packing, rattlers, spectrum, network key, where
they came from, gamma*) and decides identity (spectrum; Delta R without the mirror when mirror
images are kept apart; rattlers set aside in both): states may arrive in any order, from
trials or from exploration. :class:`Catalog` joins it to the per-trial log that sampling
needs (counts, spreads, first trials, the saturation rule), which is merged in strict trial
order so that the catalog is the same for any worker count or batch size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mspackings.enumerate import Scene
from mspackings.graphs import SAME_MICROSTATE, distance_from, paired_distances
from mspackings.stability import SPECTRUM_TOLERANCE, SpectrumIndex

__all__ = ["Catalog", "CatalogRows", "StateIndex", "counts_and_spreads", "NOT_MS",
           "NOT_CONVERGED", "UNWRITTEN"]

NOT_MS, NOT_CONVERGED, UNWRITTEN = -1, -2, -9


def counts_and_spreads(trial_state, trial_distance, n_states: int):
    """Per-state counts and spreads (largest Delta R to the first packing) from the trial log."""
    states = np.asarray(trial_state, dtype=np.int64)
    ms = states >= 0
    count = np.bincount(states[ms], minlength=n_states).astype(np.int64)
    spread = np.zeros(n_states)
    np.maximum.at(spread, states[ms], np.asarray(trial_distance, dtype=np.float64)[ms])
    return count, spread


@dataclass(frozen=True)
class CatalogRows:
    """What a commit stores of a catalog (:meth:`Catalog.rows`), by the store's array names.

    ``trials`` holds the trial log from trial ``trials_from`` on (``state``, ``distance``).
    ``states`` holds the first packings from state ``states_from`` on (``positions``,
    ``rattlers``, ``eigenvalues``, ``graph_key``) and, whole, the columns that change after a
    state is founded (``count``, ``spread``, ``first_trial``, ``explored``, ``gamma_star``).
    """

    trials_from: int
    states_from: int
    trials: dict
    states: dict

    @property
    def trials_done(self) -> int:
        return self.trials_from + len(self.trials["state"])

    @property
    def n_states(self) -> int:
        return len(self.states["count"])


class StateIndex:
    """Distinct states, order-free: each is its first packing and what identifies it.

    The spectrum is the key: a packing matches the lowest-numbered state whose first packing
    has its spectrum (within ``tolerance``). The spectrum cannot tell mirror images apart, so
    with ``mirror=False`` a match must also lie within Delta R* of that first packing without
    the mirror. Rattlers are left out of both views.
    """

    def __init__(self, scene: Scene, *, mirror: bool = True, tolerance: float = SPECTRUM_TOLERANCE):
        self.scene = scene
        self.mirror = mirror
        self.spectra = SpectrumIndex(tolerance)
        self.positions: list[np.ndarray] = []  # first packing of each state
        self.rattlers: list[np.ndarray] = []
        self.eigenvalues: list[np.ndarray] = []  # (2n,) NaN-padded
        self.graph_key: list[str] = []
        self.explored: list[bool] = []  # found by exploration
        self.gamma_star: list[float] = []  # NaN until computed
        self._distance_from: dict = {}  # (state, mirror) -> (first packing, its rattlers, f)

    def __len__(self) -> int:
        return len(self.graph_key)

    def distance(self, state, positions, rattlers, mirror=None) -> float:
        """Delta R from a state's first packing (over the mirror image too, by the setting)."""
        mirror = self.mirror if mirror is None else bool(mirror)
        first, first_rattlers = self.positions[state], self.rattlers[state]
        cached = self._distance_from.get((state, mirror))
        if cached is None or cached[0] is not first or cached[1] is not first_rattlers:
            cached = (first, first_rattlers,
                      distance_from(self.scene, first, rattlers_a=first_rattlers, mirror=mirror))
            self._distance_from[(state, mirror)] = cached
        return cached[2](positions, rattlers)

    def match(self, positions, rattlers, eigenvalues) -> tuple[int, float, int]:
        """(state, Delta R to its first packing, -1) of an MS packing; (-1, nan, twin) when it
        is new, ``twin`` being the lowest spectrum match (-1 if none).

        With mirror images identified the spectrum alone decides (it is blind to the mirror).
        With them apart, a spectrum match is also required to lie within Delta R* of the state's
        first packing without the mirror: of a mirror pair, only the right one does.
        """
        if self.mirror:
            state = self.spectra.find(eigenvalues)
            if state < 0:
                return -1, np.nan, -1
            return state, self.distance(state, positions, rattlers), -1
        candidates = self.spectra.matches(eigenvalues)
        for state in candidates:
            d = self.distance(state, positions, rattlers)
            if d < SAME_MICROSTATE:
                return state, d, -1
        return -1, np.nan, candidates[0] if candidates else -1

    def add(self, positions, rattlers, eigenvalues, key, explored=False) -> int:
        """A new state from its first packing; returns its number."""
        self.spectra.add(eigenvalues)
        self.positions.append(np.array(positions, dtype=np.float64))
        self.rattlers.append(np.array(rattlers, dtype=bool))
        self.eigenvalues.append(np.array(eigenvalues, dtype=np.float64))
        self.graph_key.append(key)
        self.explored.append(bool(explored))
        self.gamma_star.append(np.nan)
        return len(self) - 1

    @classmethod
    def from_arrays(cls, scene, positions, rattlers, eigenvalues, graph_key, *, explored=None,
                    gamma_star=None, mirror=True, tolerance=SPECTRUM_TOLERANCE) -> "StateIndex":
        """Rebuild an index from stored arrays (``explored`` False, ``gamma_star`` NaN by default)."""
        index = cls(scene, mirror=mirror, tolerance=tolerance)
        s = len(graph_key)
        for lam in eigenvalues:
            index.spectra.add(lam)
        index.positions = list(np.array(positions, dtype=np.float64).reshape(s, scene.n, 2))
        index.rattlers = list(np.array(rattlers, dtype=bool).reshape(s, scene.n))
        index.eigenvalues = list(np.array(eigenvalues, dtype=np.float64).reshape(s, 2 * scene.n))
        index.graph_key = [str(k) for k in graph_key]
        index.explored = [False] * s if explored is None else np.asarray(explored, dtype=bool).tolist()
        index.gamma_star = ([np.nan] * s if gamma_star is None else
                            np.asarray(gamma_star, dtype=np.float64).tolist())
        return index


class Catalog:
    """States (a :class:`StateIndex`) and the per-trial log, merged in strict trial order.

    An MS trial joins the state :meth:`StateIndex.match` gives, else it founds a new state. The
    other views are checked, not used: a trial with another network key than its state's first
    packing is an identity disagreement; one further than Delta R* from it is a spread
    violation (with mirror images apart: a trial that founds a state although a state of its
    spectrum exists that is not its mirror image). Explored states join the index in any order
    (:meth:`add_explored`); the trial log only ever grows at its end.
    """

    def __init__(self, scene: Scene, *, mirror: bool = True, tolerance: float = SPECTRUM_TOLERANCE,
                 states: StateIndex | None = None):
        self.scene = scene
        self.mirror = mirror
        self.states = states if states is not None else StateIndex(scene, mirror=mirror,
                                                                   tolerance=tolerance)
        s = len(self.states)
        self.count: list[int] = [0] * s  # per state, from the trial log
        self.first_trial: list[int] = [-1] * s
        self.spread: list[float] = [0.0] * s
        self.explored_disagreements: list[int] = []  # explored states whose key differs
        self.trial_state: list[int] = []
        self.trial_distance: list[float] = []
        self.last_new_trial = -1
        self.disagreements: list[int] = []
        self.violations: list[int] = []

    # --- the states' columns ---------------------------------------------------------------
    positions = property(lambda self: self.states.positions)
    rattlers = property(lambda self: self.states.rattlers)
    eigenvalues = property(lambda self: self.states.eigenvalues)
    graph_key = property(lambda self: self.states.graph_key)
    explored = property(lambda self: self.states.explored)
    gamma_star = property(lambda self: self.states.gamma_star)

    def rows(self, trials_from: int = 0, states_from: int = 0) -> CatalogRows:
        """What a commit stores when ``trials_from`` trials and ``states_from`` states are
        stored already (:class:`CatalogRows`: the rows from there on, the columns whole)."""
        st, s = self.states, states_from
        return CatalogRows(trials_from, s, trials={"state": self.trial_state[trials_from:],
                                                   "distance": self.trial_distance[trials_from:]},
                           states={"positions": st.positions[s:], "rattlers": st.rattlers[s:],
                                   "eigenvalues": st.eigenvalues[s:], "graph_key": st.graph_key[s:],
                                   "count": list(self.count), "spread": list(self.spread),
                                   "first_trial": list(self.first_trial),
                                   "explored": list(st.explored),
                                   "gamma_star": list(st.gamma_star)})

    # --- sizes ---------------------------------------------------------------------------
    @property
    def trials_done(self) -> int:
        return len(self.trial_state)

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def ms_trials(self) -> int:
        return int(sum(self.count))

    def singletons(self) -> int:
        return sum(1 for c in self.count if c == 1)

    def saturated(self, factor: float) -> bool:
        """trials_done >= factor * (last_new_trial + 1), with at least one state sampled.

        States from exploration alone do not count: the rule is about sampling.
        """
        return self.last_new_trial >= 0 and self.trials_done >= factor * (self.last_new_trial + 1)

    # --- merging -------------------------------------------------------------------------
    def _add_state(self, trial, positions, rattlers, eigenvalues, key, explored=False):
        state = self.states.add(positions, rattlers, eigenvalues, key, explored)
        self.count.append(0 if explored else 1)
        self.first_trial.append(trial)
        self.spread.append(0.0)
        if not explored:
            self.last_new_trial = trial
        return state

    def add_explored(self, positions, rattlers, eigenvalues, key) -> tuple[int, bool]:
        """Add an MS packing found by exploration: (its state, whether the state is new).

        It joins a known state by the same rule as a trial (the state is then marked explored)
        or founds one with no first trial and a count of 0. A key other than the joined state's
        is recorded in ``explored_disagreements``.
        """
        state, _, _ = self.states.match(positions, rattlers, eigenvalues)
        if state >= 0:
            if key != self.graph_key[state]:
                self.explored_disagreements.append(state)
            self.explored[state] = True
            return state, False
        return self._add_state(-1, positions, rattlers, eigenvalues, key, explored=True), True

    def sampled_only(self) -> list[int]:
        """States that trials found and exploration did not (evidence of an incomplete walk)."""
        return [s for s in range(self.n_states) if self.count[s] > 0 and not self.explored[s]]

    def merge_trial(self, trial, converged, stable, positions, rattlers, eigenvalues, key):
        """Merge one trial; must be called for trial == trials_done (strict order)."""
        self._check_order(trial)
        if not converged:
            self.trial_state.append(NOT_CONVERGED)
            self.trial_distance.append(np.nan)
            return
        if not stable:
            self.trial_state.append(NOT_MS)
            self.trial_distance.append(np.nan)
            return
        state, d, twin = self.states.match(positions, rattlers, eigenvalues)
        if state < 0:
            if twin >= 0 and self.states.distance(twin, positions, rattlers, mirror=True) >= SAME_MICROSTATE:
                # its spectrum's state is neither it nor its mirror image: what the spread
                # check would have flagged had the spectrum decided alone
                self.violations.append(trial)
            self._found(trial, positions, rattlers, eigenvalues, key)
            return
        self._join(trial, state, key)
        self._distance(trial, state, d)

    def _check_order(self, trial):
        if trial != self.trials_done:
            raise ValueError(f"trials must be merged in order: expected {self.trials_done}, "
                             f"got {trial}")

    def _found(self, trial, positions, rattlers, eigenvalues, key):
        """Trial ``trial`` founds a new state: its first packing, at Delta R 0."""
        self.trial_state.append(self._add_state(trial, positions, rattlers, eigenvalues, key))
        self.trial_distance.append(0.0)

    def _join(self, trial, state, key):
        """Trial ``trial`` joins a known state (its Delta R follows, :meth:`_distance`)."""
        if self.count[state] == 0:  # an explored state, sampled for the first time
            self.first_trial[state] = trial
            self.last_new_trial = trial
        self.count[state] += 1
        if key != self.graph_key[state]:
            self.disagreements.append(trial)
        self.trial_state.append(state)
        self.trial_distance.append(np.nan)

    def _distance(self, trial, state, d):
        """The Delta R of trial ``trial`` (the last joined, or one of a batch) to its state."""
        self.trial_distance[trial] = d
        if d > self.spread[state]:
            self.spread[state] = d
        if d >= SAME_MICROSTATE:
            self.violations.append(trial)

    def merge_batch(self, batch, stop: int | None = None, saturation=None) -> int:
        """Merge a batch's trials in order, those below ``stop`` (all by default).

        ``saturation = (factor, min_trials)`` stops the merge after the first trial at which the
        catalog is saturated (:meth:`saturated`) with at least ``min_trials`` done, as a
        campaign does. Returns the number of trials merged; the catalog is the one
        :meth:`merge_trial` gives trial by trial.

        With mirror images identified (the spectrum alone decides a trial's state) the batch's
        MS trials are looked up together among the states known at its start
        (:meth:`SpectrumIndex.find_batch`): a match there is final, since a state founded later
        has a higher number. The runs of trials between the others (no match yet: a new state,
        or one founded earlier in the batch; or an explored state never sampled) join the log
        at once, and their Delta R to their states' first packings are computed together at the
        end (``paired_distances``, the numbers ``merge_trial`` gives one by one). A merge that
        raises leaves the catalog part-merged: it is not to be committed (a campaign does not).
        """
        limit = batch.size if stop is None else max(0, min(batch.size, stop - batch.start))
        if limit:
            self._check_order(batch.start)
        if not self.states.mirror:
            return self._merge_rows(batch, limit, saturation)
        converged = batch.converged[:limit]
        ms = converged & batch.stable[:limit]
        known = np.full(limit, -1, dtype=np.int64)
        if ms.any():
            known[ms] = self.states.spectra.find_batch(batch.eigenvalues[:limit][ms])
        alone = ms & (known < 0)
        unsampled = np.asarray(self.count, dtype=np.int64) == 0
        if unsampled.any():
            alone |= ms & unsampled[np.maximum(known, 0)]
        entry = np.where(ms, known, np.where(converged, NOT_MS, NOT_CONVERGED)).tolist()
        deferred_rows, deferred_states = [], []  # joined, Delta R to come
        row = 0
        for event in np.flatnonzero(alone).tolist() + [limit]:
            # the run up to the next row merged alone, cut after the first trial at which
            # the catalog is saturated (the run cannot move that trial)
            last = max(row, self._saturation_row(batch.start, saturation))
            end = min(event, last + 1)
            self._join_run(batch, row, end, entry, deferred_rows, deferred_states)
            row = end
            if row > last or row == limit:
                break
            trial, lam = batch.start + row, batch.eigenvalues[row]
            state = self.states.spectra.find(lam) if known[row] < 0 else int(known[row])
            if state >= 0:
                self._join(trial, state, batch.keys[row])
                deferred_rows.append(row)
                deferred_states.append(state)
            else:
                self._found(trial, batch.positions[row], batch.rattlers[row], lam,
                            batch.keys[row])
            row += 1
            if self._saturation_row(batch.start, saturation) < row:  # saturated after it
                break
        if deferred_rows:
            found = paired_distances(
                self.scene, np.array([self.states.positions[k] for k in deferred_states]),
                batch.positions[deferred_rows],
                np.array([self.states.rattlers[k] for k in deferred_states]),
                batch.rattlers[deferred_rows], mirror=True)
            for r, state, d in zip(deferred_rows, deferred_states, found.tolist()):
                self._distance(batch.start + r, state, d)
        return row

    def _saturation_row(self, start, saturation) -> float:
        """The batch row (from trial ``start``) after which the catalog is saturated with
        the trials done at least ``min_trials``, as it stands (inf without ``saturation`` or
        before any state was sampled)."""
        if saturation is None or self.last_new_trial < 0:
            return math.inf
        factor, min_trials = saturation
        needed = factor * (self.last_new_trial + 1)
        if not math.isfinite(needed):  # an infinite factor never saturates (nor does NaN)
            return math.inf
        return max(min_trials, math.ceil(needed)) - 1 - start

    def _join_run(self, batch, row, end, entry, deferred_rows, deferred_states):
        """Rows ``row .. end - 1``: non-MS trials, or MS ones joining a state known at the
        batch's start that has been sampled before (their Delta R deferred)."""
        if end <= row:
            return
        start = batch.start
        self.trial_state.extend(entry[row:end])
        self.trial_distance.extend([np.nan] * (end - row))
        count, keys, graph_key = self.count, batch.keys, self.graph_key
        for r in range(row, end):
            state = entry[r]
            if state >= 0:
                count[state] += 1
                if keys[r] != graph_key[state]:
                    self.disagreements.append(start + r)
                deferred_rows.append(r)
                deferred_states.append(state)

    def _merge_rows(self, batch, limit, saturation) -> int:
        """Mirror images apart: each trial by :meth:`merge_trial` (the spectrum does not decide)."""
        for row in range(limit):
            self.merge_trial(batch.start + row, bool(batch.converged[row]), bool(batch.stable[row]),
                             batch.positions[row], batch.rattlers[row], batch.eigenvalues[row],
                             batch.keys[row])
            if self._saturation_row(batch.start, saturation) <= row:
                return row + 1
        return limit

    # --- rebuilding (resume) -------------------------------------------------------------
    @classmethod
    def from_arrays(cls, scene, *, positions, rattlers, eigenvalues, first_trial, graph_key,
                    trial_state, trial_distance, disagreements=(), violations=(), mirror=True,
                    tolerance=SPECTRUM_TOLERANCE, explored=None, gamma_star=None,
                    explored_disagreements=()) -> "Catalog":
        """Rebuild a catalog from stored arrays; counts and spreads come from the per-trial log.

        ``explored`` and ``gamma_star`` default to False and NaN (stores made before exploration).
        """
        states = StateIndex.from_arrays(scene, positions, rattlers, eigenvalues, graph_key,
                                        explored=explored, gamma_star=gamma_star, mirror=mirror,
                                        tolerance=tolerance)
        cat = cls(scene, mirror=mirror, tolerance=tolerance, states=states)
        s = len(states)
        cat.first_trial = [int(t) for t in first_trial]
        count, spread = counts_and_spreads(trial_state, trial_distance, s)
        cat.count = count.tolist()
        cat.spread = spread.tolist()
        cat.trial_state = np.asarray(trial_state, dtype=np.int64).tolist()
        cat.trial_distance = np.asarray(trial_distance, dtype=np.float64).tolist()
        cat.explored_disagreements = [int(k) for k in explored_disagreements]
        cat.last_new_trial = max(cat.first_trial) if s else -1
        cat.disagreements = [int(t) for t in disagreements]
        cat.violations = [int(t) for t in violations]
        return cat

    @classmethod
    def from_stored(cls, scene, stored, mirror: bool) -> "Catalog":
        """The catalog of a :class:`StoredCatalog` (what a resume continues from)."""
        st, attrs = stored.states, stored.attrs
        return cls.from_arrays(
            scene, positions=st["positions"], rattlers=st["rattlers"],
            eigenvalues=st["eigenvalues"], first_trial=st["first_trial"],
            graph_key=st["graph_key"], trial_state=stored.trials["state"],
            trial_distance=stored.trials["distance"],
            disagreements=attrs["identity_disagreements"]["trials"],
            violations=attrs["spread_violations"]["trials"], mirror=mirror,
            explored=st.get("explored"), gamma_star=st.get("gamma_star"),
            explored_disagreements=attrs.get("explore", {}).get("disagreements", []))
