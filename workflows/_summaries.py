"""The report's statistics tables: headline numbers, probabilities, the unseen curve,
completeness, compare's sampling noise and the scaling fit (docs/model.md).

The estimators themselves are in ``_estimators``; here they are applied to a stored catalog.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np

from mspackings.enumerate import Scene, kernels_for
from mspackings.graphs import transition_graph

from ._estimators import chao1, coverage, fit_exponential, good_turing_unseen, wilson_interval
from ._schema import FIRST_REACH, VERTEX_KINDS
from ._store import open_catalog

#: Checkpoints at most on the curves of the unseen probability.
CHECKPOINTS = 200


def seconds_at(commits, trials):
    """Wall-clock seconds at ``trials``, interpolated between the store's commits."""
    t, s = commits["trials_done"], commits["wall_seconds"]
    if t.size == 0:
        return np.full(np.shape(trials), np.nan)
    return np.interp(trials, np.concatenate([[0], t]), np.concatenate([[0.0], s]))


def sampling_summary(store, a, counts) -> dict:
    """The headline numbers of a store's sampling: trials, states, cost, unseen, saturation.

    ``a`` is the store's attributes and ``counts`` the trials of each state; the sampling side
    counts only states trials met (an explored store also holds others).
    """
    t_done = a["trials_done"]
    ms = int(counts.sum())
    seconds = float(a["wall_seconds"])
    rate = t_done / seconds if seconds > 0 else math.nan
    factor = a.get("saturation_factor") or 10.0
    last = a["last_new_trial"]
    sampled = counts > 0
    need = (0 if a.get("saturated") else max(0, math.ceil(factor * (last + 1)) - t_done)
            if last >= 0 else math.nan)
    est, lo, hi = chao1(counts[sampled]) if ms else (0.0, 0.0, 0.0)
    return {
        "store": str(store), "scene": a["scene"], "protocol": a["protocol"], "seed": a["seed"],
        "trials": t_done, "ms_trials": ms, "states": a["n_states"],
        "states_sampled": int(sampled.sum()), "last_new_trial": last,
        "saturated": a.get("saturated"), "saturation_factor": factor,
        "wall_seconds": seconds, "trials_per_second": rate,
        "p_new_good_turing": good_turing_unseen(counts, t_done) if t_done else math.nan,
        "coverage": coverage(counts) if ms else math.nan,
        "chao1": est, "chao1_95": [lo, hi],
        "further_trials_needed_at_least": need,
        "further_seconds_at_measured_rate": need / rate if rate and not math.isnan(rate) else math.nan,
        "identity_disagreements": a["identity_disagreements"]["count"],
        "spread_violations": a["spread_violations"]["count"],
    }


def probability_table(counts, n_s_tot_estimate):
    """The sampled states by decreasing count, their P_k, Wilson 95 % intervals and scaled rank.

    Returns ``order, p, low, high, scaled, total``: the scaled rank is
    (k + N_s^tot - N_s) / N_s^tot with N_s^tot = ``total`` = max(N_s, ``n_s_tot_estimate``).
    """
    ms = int(counts.sum())
    sampled = counts > 0
    s_sampled = int(sampled.sum())
    order = np.flatnonzero(sampled)[np.argsort(-counts[sampled], kind="stable")]
    p = counts[order] / ms if ms else np.zeros(0)
    low, high = wilson_interval(counts[order], ms) if ms else (np.zeros(0), np.zeros(0))
    total = max(float(s_sampled), n_s_tot_estimate)
    k = np.arange(1, s_sampled + 1)
    scaled = (k + total - s_sampled) / total if total else k
    return order, p, low, high, scaled, total


def unseen_curve(cat) -> dict:
    """Good-Turing P(new state), coverage and Chao1 over the first trials, at log-spaced marks."""
    state = cat.trials["state"]
    t_done = state.size
    if t_done == 0:
        return {k: [] for k in ("trials", "p_new", "coverage", "chao1", "chao1_low", "chao1_high")}
    marks = np.unique(np.geomspace(1, t_done, min(CHECKPOINTS, t_done)).astype(np.int64))
    rows = {k: [] for k in ("trials", "p_new", "coverage", "chao1", "chao1_low", "chao1_high")}
    s = len(cat.states["count"])
    for t in marks:
        part = state[:t]
        counts = np.bincount(part[part >= 0], minlength=s)
        counts = counts[counts > 0]
        est, lo, hi = chao1(counts) if counts.size else (0.0, 0.0, 0.0)
        rows["trials"].append(int(t))
        rows["p_new"].append(good_turing_unseen(counts, int(t)))
        rows["coverage"].append(coverage(counts) if counts.size else math.nan)
        rows["chao1"].append(est)
        rows["chao1_low"].append(lo)
        rows["chao1_high"].append(hi)
    return rows


def _upper_95(trials: int) -> float:
    """95 % upper bound on a probability never seen in ``trials`` trials (about 3 / trials)."""
    return -math.expm1(math.log(0.05) / trials) if trials > 0 else math.nan


def sources(cat) -> dict:
    """Which stage of exploration reached each state (a :class:`StoredCatalog`).

    Returns
    -------
    dict
        Lists of state numbers: ``ms_vertices``, ``marginal_vertices`` and
        ``unstable_vertices`` (every state a carried vertex of that kind reached),
        ``degenerate_points`` (the states degenerate points reached: the first of each point's
        bases to reach one, and those its other bases were the first to reach), ``saddles``
        and ``escape`` (the states each of those stages was the first to reach),
        ``sampling`` (the states trials met); and ``unstable_vertices_only`` (reached by an
        unstable vertex and no MS or marginal one) and ``escape_only`` (found by the escape
        moves, a heuristic, and by no stage that the completeness claim rests on).
    """
    e, arrays, n_states = cat.attrs["explore"], cat.explore, int(cat.attrs["n_states"])
    out = {}
    if arrays:
        carried = int(e.get("n_carried", 0))
        state = np.asarray(arrays["vertex_state"][:carried])
        kind = np.asarray(arrays["vertex_kind"][:carried])
        for k, name in enumerate(VERTEX_KINDS[:3]):
            reached = state[(kind == k) & (state >= 0) & (state < n_states)]
            out[f"{name}_vertices"] = sorted(set(reached.tolist()))
        dead = np.asarray(arrays["dead_end_state"][:int(e.get("n_carried_dead_ends", 0))])
        out["degenerate_points"] = sorted(set(dead[(dead >= 0) & (dead < n_states)].tolist())
                                          | {k for k in e.get(FIRST_REACH["degenerate"], [])
                                             if k < n_states})
    else:
        for name in ("ms_vertices", "marginal_vertices", "unstable_vertices", "degenerate_points"):
            out[name] = []
    for stage in ("saddle", "escape"):
        out[f"{stage}s" if stage == "saddle" else stage] = sorted(
            k for k in e.get(FIRST_REACH[stage], []) if k < n_states)
    out["sampling"] = np.flatnonzero(cat.states["count"] > 0).tolist()
    minima = set(out["ms_vertices"]) | set(out["marginal_vertices"])
    out["unstable_vertices_only"] = sorted(set(out["unstable_vertices"]) - minima)
    out["escape_only"] = out["escape"]
    return out


def stored_transitions(cat) -> nx.Graph:
    """The transition graph of an explored catalog (a :class:`StoredCatalog`): the walk's
    single-contact moves and the soft saddles, with each state's energy and each edge's
    barriers (:func:`mspackings.graphs.transition_graph`)."""
    e, arrays, n_states = cat.attrs["explore"], cat.explore, int(cat.attrs["n_states"])
    if not arrays:
        return transition_graph([], [], n_states)
    scene = Scene.from_dict(cat.attrs["scene"])
    k = kernels_for(scene)
    energy = [float(k.potential_energy(np.ascontiguousarray(x), scene.params))
              for x in cat.states["positions"]]
    carried = int(e.get("n_carried", 0))
    state = np.where(np.arange(len(arrays["vertex_state"])) < carried,
                     arrays["vertex_state"], -1)
    saddles = arrays.get("saddle_states", np.zeros((0, 3), dtype=np.int32))
    return transition_graph(arrays["edges"], state, n_states, saddles=saddles[:, 1:],
                            saddle_energy=arrays.get("saddle_energy", np.zeros(0)),
                            state_energy=energy)


def completeness(cat) -> dict:
    """The completeness statement of an explored catalog (a :class:`StoredCatalog`).

    The walk's closure and size; states by origin; the 95 % upper bound on the probability of a
    state exploration found and no trial did (about 3 / N_t); and the certificate from sampling:
    when no trial met a state outside the explored set, the probability mass outside it is below
    that same bound at 95 %. States found by trials and not by exploration are listed: they are
    evidence that the walk is incomplete (``explore`` again seeds a walk from them).

    Parameters
    ----------
    cat : StoredCatalog
        A catalog whose ``attrs["explore"]`` holds a walk.

    Returns
    -------
    dict
        The statement, as written under ``completeness`` in ``report.json``.
    """
    e = cat.attrs["explore"]
    st = cat.states
    origin = st["origin"]
    trials = int(cat.attrs["trials_done"])
    sampled_only = np.flatnonzero(origin == 2).tolist()
    trials_outside = int(st["count"][sampled_only].sum()) if sampled_only else 0
    bound = _upper_95(trials)
    found = sources(cat)
    arrays = cat.explore or {}
    graph = stored_transitions(cat)
    return {
        "walk_closed": bool(e.get("closed")), "vertices": int(e["n_vertices"]),
        "edges": int(e["n_edges"]), "ms_vertices": int(e.get("ms_vertices", 0)),
        "marginal_vertices": int(e.get("marginal_vertices", 0)),
        "degenerate_traces": int(e.get("n_degenerate", 0)),
        "failed_traces": int(e.get("n_failed", 0)), "traces": int(e.get("traces", 0)),
        "explore_seconds": float(e.get("wall_seconds", 0.0)),
        "states": int(cat.attrs["n_states"]), "explored": int((origin & 1).sum()),
        "sampled": int((origin >= 2).sum()), "explored_only": int((origin == 1).sum()),
        "sampled_only": sampled_only, "trials": trials,
        "trials_outside_explored": trials_outside,
        "never_sampled_probability_below_95": bound,
        "missing_mass_below_95": bound if trials and not sampled_only else math.nan,
        "saddle_closed": int(e.get("saddle_searched", 0)) == int(cat.attrs["n_states"]),
        # a store of format /3 counted the saddles found under "n_saddles" and stored none
        "saddles": len(arrays["saddle_energy"]) if "saddle_energy" in arrays else None,
        "saddles_found": int(e.get("saddles_found", 0 if "saddle_energy" in arrays
                                   else e.get("n_saddles", 0))),
        "saddle_transitions": sum(1 for *_, n in graph.edges(data="saddles") if n),
        "transition_components": nx.number_connected_components(graph),
        "sources": {k: len(v) for k, v in found.items() if not k.endswith("_only")},
        "escape_only": found["escape_only"],
        "unstable_vertices_only": found["unstable_vertices_only"],
    }


def half_difference(cat, states) -> np.ndarray:
    """P in one half of a catalog's trials minus P in the other, for ``states``.

    The halves are independent samples: even and odd trials, or for the vibrated protocol the
    first and the second half of its chains (the cycles of one chain are correlated).
    """
    log = cat.trials["state"]
    t = np.arange(log.size)
    protocol = cat.attrs["protocol"]
    chains = protocol.get("chains", 1) if protocol.get("name") == "vibrated" else 0
    first = (t % chains < chains // 2) if chains >= 2 else (t < log.size // 2) if chains \
        else (t % 2 == 0)
    out = []
    for half in (first, ~first):
        part = log[half]
        ms = max(1, int((part >= 0).sum()))
        out.append(np.bincount(part[part >= 0], minlength=cat.attrs["n_states"])[states] / ms)
    return out[0] - out[1]


def matched_probabilities(ca, cb, match: dict):
    """P_k of the matched states in A and in B, their rms difference and the rms sampling leaves.

    ``match`` maps states of ``ca`` to states of ``cb``. Both rms are relative to B's largest
    P_k; the sampling one follows from two independent halves of each catalog:
    var(P_half1 - P_half2) = 4 var(P), so var(P_A - P_B) ~ (h_A^2 + h_B^2) / 4.
    Returns ``matched_a, p_a, p_b, rms, rms_sampling``.
    """
    sa, sb = ca.states, cb.states
    pa = sa["count"] / max(1, sa["count"].sum())
    pb = sb["count"] / max(1, sb["count"].sum())
    matched_a = np.array(sorted(match))
    p_a = pa[matched_a] if matched_a.size else np.zeros(0)
    p_b = pb[[match[i] for i in matched_a]] if matched_a.size else np.zeros(0)
    rms = float(np.sqrt(np.mean((p_a - p_b) ** 2)) / pb.max()) if matched_a.size else math.nan
    h_a = half_difference(ca, matched_a)
    h_b = half_difference(cb, np.array([match[i] for i in matched_a], dtype=int))
    rms_sampling = (float(0.5 * np.sqrt(np.mean(h_a ** 2) + np.mean(h_b ** 2)) / pb.max())
                    if matched_a.size else math.nan)
    return matched_a, p_a, p_b, rms, rms_sampling


def scaling_rows(stores) -> list:
    """One row per store: N, states, trials and whether the store is complete.

    A store counts as complete when its campaign is saturated or its exploration's walk closed.
    """
    rows = []
    for path in stores:
        cat = open_catalog(path)
        explore = cat.attrs.get("explore") or {}
        rows.append({"store": str(path), "n": cat.attrs["scene"]["n"], "states": cat.attrs["n_states"],
                     "trials": cat.attrs["trials_done"], "saturated": bool(cat.attrs.get("saturated")),
                     "explored": bool(explore.get("n_vertices")),
                     "walk_closed": bool(explore.get("closed")),
                     "complete": bool(cat.attrs.get("saturated")) or bool(explore.get("closed"))})
    return rows


def scaling_fit(rows) -> dict:
    """The fit N_s^tot ~ exp(a N + b) over the rows with states, and over the complete ones."""
    use = [r for r in rows if r["states"] > 0]
    a, se, b = fit_exponential([r["n"] for r in use], [r["states"] for r in use])
    sat = [r for r in use if r["complete"]]
    a_sat, se_sat, _ = fit_exponential([r["n"] for r in sat], [r["states"] for r in sat])
    return {"campaigns": rows, "a": a, "a_stderr": se, "b": b, "a_saturated_only": a_sat,
            "a_saturated_only_stderr": se_sat}
