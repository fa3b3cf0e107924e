"""Reports: the paper's figures, catalog comparison, N_s^tot against N, error against run time.

``report(store, out)`` writes PNG figures, ``report.json`` (every number behind them) and
``report.md``; ``compare(a, b)`` matches two catalogs (the paper's figure 3); ``scaling(stores)``
fits N_s^tot ~ exp(a N) (figure 2b). The estimators are described in docs/model.md,
"Probabilities, scaling, comparison". This module assembles the report; the statistics are in
``_summaries``, the geometry in ``_state_geometry``, the figures (matplotlib, Agg backend) in
``_figures``, the text in ``_markdown`` and the stored gamma* sweeps in ``_store``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from mspackings.enumerate import Scene
from mspackings.graphs import SAME_MICROSTATE
from mspackings.stability import stiffness_threshold

from . import _figures as fig
from ._estimators import states_curve
from ._markdown import markdown
from ._state_geometry import (MAX_PAIRS, centroids, count_not_ms, distance_matrix, match_states,
                              same_system, state_distances)
from ._store import open_catalog, read_stiffness, write_stiffness
from ._summaries import (completeness, matched_probabilities, probability_table, sampling_summary,
                         scaling_fit, scaling_rows, seconds_at, unseen_curve)

__all__ = ["report", "compare", "scaling", "completeness", "MAX_PAIRS", "STIFFNESS_STATES"]

#: How many of the most frequent states ``--stiffness`` follows.
STIFFNESS_STATES = 10


def _stiffness(path, scene, cat, states):
    """gamma* of the chosen states, stored under stiffness/ (reused when present)."""
    st = cat.states
    s = len(st["count"])
    gamma_star, gammas, paths_c, done = read_stiffness(path, s)
    todo = [k for k in states if not done[k]]
    paths = {k: stiffness_threshold(scene, st["positions"][k]) for k in todo}
    if todo:
        width = max([gammas.shape[1]] + [p.gammas.size for p in paths.values()])
        grown_g = np.full((s, width), np.nan)
        grown_c = np.full((s, width, 2), np.nan)
        grown_g[:, :gammas.shape[1]] = gammas
        grown_c[:, :gammas.shape[1]] = paths_c
        for k, p in paths.items():
            gamma_star[k] = p.gamma_star
            grown_g[k, :p.gammas.size] = p.gammas
            grown_c[k, :p.gammas.size] = p.centroids
            done[k] = True
        gammas, paths_c = grown_g, grown_c
        write_stiffness(path, gamma_star, gammas, paths_c, done)
    return gamma_star, gammas, paths_c


def report(store, out, *, stiffness: bool = False, stiffness_states: int = STIFFNESS_STATES) -> dict:
    """Write the figures, ``report.json`` and ``report.md`` of one store into ``out``.

    Parameters
    ----------
    store : str or path-like
        The catalog store.
    out : str or path-like
        The folder written (created when missing).
    stiffness : bool
        Also follow the ``stiffness_states`` most frequent states to gamma*; the sweeps are
        stored back under the store's ``stiffness/`` group and reused by later reports.
    stiffness_states : int
        How many states ``stiffness`` follows.

    Returns
    -------
    dict
        The dict written to ``report.json``.
    """
    cat = open_catalog(store)
    a, st, commits = cat.attrs, cat.states, cat.commits
    scene = Scene.from_dict(a["scene"])
    mirror = a["identity"]["mirror"]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_done, s = a["trials_done"], a["n_states"]
    counts = st["count"]
    summary = sampling_summary(store, a, counts)
    figures = []

    # the sampling figures need trials (an explored store may have none yet)
    order, p, low, high, scaled, total = probability_table(counts, summary["chao1"])
    summary["probabilities"] = {"state": order.tolist(), "p": p.tolist(), "low": low.tolist(),
                                "high": high.tolist(), "scaled_index": np.asarray(scaled).tolist(),
                                "n_s_tot_used": total}
    summary["unseen"] = {}
    if t_done:
        factor, last = summary["saturation_factor"], summary["last_new_trial"]
        curve_t, curve_s = states_curve(st["first_trial"][st["first_trial"] >= 0], t_done)
        figures.append(fig.saturation(out / "saturation.png", curve_t, curve_s,
                                      seconds_at(commits, curve_t), factor, last))
        figures.append(fig.probabilities(out / "probabilities.png", p, low, high, scaled))
        unseen = unseen_curve(cat)
        secs = seconds_at(commits, np.array(unseen["trials"], dtype=float)).tolist()
        figures.append(fig.unseen(out / "unseen.png", unseen, secs))
        summary["unseen"] = {**unseen, "seconds": secs}

    # distances between states (D) and within states (C)
    d, used, pairs = state_distances(scene, cat, mirror) if s > 1 else (np.zeros(0), 0, 0)
    finite = d[np.isfinite(d)]
    spread = st["spread"]
    figures.append(fig.distances(out / "distances.png", finite, used, spread, SAME_MICROSTATE))
    summary["distances"] = {"between_states": finite.tolist(), "pairs_sampled": used, "pairs_total": pairs,
                            "infinite_pairs": int((~np.isfinite(d)).sum()), "within_state_spread": spread.tolist()}

    cen = centroids(scene, st["positions"], st["rattlers"]) if s else np.zeros((0, 2))
    figures.append(fig.centroids(out / "centroids.png", cen))
    summary["centroids"] = cen.tolist()

    if stiffness and s:
        chosen = order[:stiffness_states].tolist()
        gamma_star, gammas, paths = _stiffness(Path(store), scene, cat, chosen)
        figures.append(fig.stiffness(out / "stiffness.png", chosen, gamma_star, gammas, paths))
        summary["stiffness"] = {"states": chosen, "gamma_star": gamma_star[chosen].tolist()}

    explore = a.get("explore") or {}
    if explore.get("n_vertices"):
        summary["completeness"] = completeness(cat)
        finite_g = st["gamma_star"][np.isfinite(st["gamma_star"])]
        if finite_g.size:
            figures.append(fig.gamma_star_catalog(out / "gamma_star_catalog.png", finite_g, s))

    summary["figures"] = [f.name for f in figures]
    (out / "report.json").write_text(json.dumps(summary, indent=1, default=_json))
    (out / "report.md").write_text(markdown(summary))
    return summary


def _json(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(type(value))


def compare(store_a, store_b, out=None) -> dict:
    """Match the states of A to those of B (the paper's figure 3: experiment against simulation).

    Parameters
    ----------
    store_a, store_b : str or path-like
        Two catalog stores of the same disks.
    out : str or path-like, optional
        A folder for ``compare.json`` and the two figures.

    Returns
    -------
    dict
        k*, the matching, Delta R to the nearest and next-nearest state of B, the matched P_k,
        their rms difference and the rms sampling alone leaves (docs/model.md), and how many
        unmatched states of A are not MS in B's scene.
    """
    ca, cb = open_catalog(store_a), open_catalog(store_b)
    scene_a, scene_b = same_system(ca.attrs["scene"], cb.attrs["scene"])
    mirror = ca.attrs["identity"]["mirror"] and cb.attrs["identity"]["mirror"]
    sa, sb = ca.states, cb.states
    na, nb = len(sa["count"]), len(sb["count"])
    # a measured catalog knows no rattlers: then Delta R runs over all disks on both sides
    measured = "measured" in (ca.attrs["protocol"].get("name"), cb.attrs["protocol"].get("name"))
    dist = distance_matrix(scene_b, sa, sb, mirror, measured)
    match, d_n, d_nn = match_states(dist)
    matched_a, p_a, p_b, rms, rms_sampling = matched_probabilities(ca, cb, match)
    unmatched = [i for i in range(na) if i not in match]
    not_ms = count_not_ms(scene_b, sa, unmatched)
    order = np.argsort(d_n, kind="stable")
    result = {"store_a": str(store_a), "store_b": str(store_b), "states_a": na, "states_b": nb,
              "protocol_a": ca.attrs["protocol"].get("name"),
              "protocol_b": cb.attrs["protocol"].get("name"), "all_disks": measured,
              "k_star": len(match), "matched": {str(k): v for k, v in match.items()},
              "delta_r_nearest": d_n[order].tolist(), "delta_r_next": d_nn[order].tolist(),
              "order": order.tolist(), "p_a": p_a.tolist(), "p_b": p_b.tolist(), "rms": rms,
              "rms_sampling": rms_sampling,
              "unmatched": unmatched, "unmatched_not_ms_in_b": not_ms,
              "unmatched_not_ms_fraction": not_ms / len(unmatched) if unmatched else math.nan}
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        fig.compare_distances(out / "compare_distances.png", d_n[order], d_nn[order], SAME_MICROSTATE,
                              len(match), na)
        fig.compare_probabilities(out / "compare_probabilities.png", p_a, p_b, rms)
        (out / "compare.json").write_text(json.dumps(result, indent=1, default=_json))
    return result


def scaling(stores, out=None) -> dict:
    """N_s^tot against N over several stores and the fitted a of N_s^tot ~ exp(a N).

    A store counts as complete when its campaign is saturated or its exploration's walk closed;
    ``a_saturated_only`` fits the complete ones.

    Parameters
    ----------
    stores : iterable of str or path-like
        The catalog stores.
    out : str or path-like, optional
        A folder for ``scaling.json`` and ``scaling.png``.

    Returns
    -------
    dict
        One row per store (``campaigns``) and the fits ``a``, ``a_stderr``, ``b``,
        ``a_saturated_only`` and ``a_saturated_only_stderr``.
    """
    rows = scaling_rows(stores)
    result = scaling_fit(rows)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        used = [r for r in rows if r["states"] > 0]
        fig.scaling(out / "scaling.png", rows, used, result["a"], result["a_stderr"], result["b"])
        (out / "scaling.json").write_text(json.dumps(result, indent=1, default=_json))
    return result
