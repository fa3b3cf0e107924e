"""Reports: the paper's figures, catalog comparison, N_s^tot against N, error against run time.

``report(store, out)`` writes PNG figures, ``report.json`` (every number behind them) and
``report.md``; ``compare(a, b)`` is MODEL.md's figure 3; ``scaling(stores)`` is figure 2b.
Figures use matplotlib's Agg backend.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from mspackings.enumerate import Scene, relax
from mspackings.graphs import SAME_MICROSTATE, distance
from mspackings.stability import analyze, stiffness_threshold

from ._estimators import chao1, coverage, fit_exponential, good_turing_unseen, states_curve, wilson_interval
from ._store import StoreError, open_catalog, store_lock

__all__ = ["report", "compare", "scaling", "MAX_PAIRS", "STIFFNESS_STATES"]

#: Pairs of distinct states sampled at most for the distribution of Delta R between states.
MAX_PAIRS = 100_000
#: How many of the most frequent states ``--stiffness`` follows.
STIFFNESS_STATES = 10
#: Checkpoints at most on the curves of the unseen probability.
CHECKPOINTS = 200


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 10, "figure.dpi": 120})
    return plt


def _seconds_at(commits, trials):
    t, s = commits["trials_done"], commits["wall_seconds"]
    if t.size == 0:
        return np.full(np.shape(trials), np.nan)
    return np.interp(trials, np.concatenate([[0], t]), np.concatenate([[0.0], s]))


def _centroids(scene, positions, rattlers):
    out = np.empty((len(positions), 2))
    for k, (p, r) in enumerate(zip(positions, rattlers)):
        c = p[~r].mean(axis=0)
        if c[0] > scene.width / 2:
            c[0] = scene.width - c[0]
        out[k] = c
    return out


def _state_distances(scene, cat, mirror, seed=0):
    st = cat.states
    s = len(st["count"])
    pairs = s * (s - 1) // 2
    if pairs <= MAX_PAIRS:
        idx = [(i, j) for i in range(s) for j in range(i)]
    else:
        rng = np.random.default_rng(seed)
        i = rng.integers(0, s, MAX_PAIRS)
        j = rng.integers(0, s - 1, MAX_PAIRS)
        j = np.where(j >= i, j + 1, j)
        idx = list(zip(i.tolist(), j.tolist()))
    d = np.array([distance(scene, st["positions"][i], st["positions"][j], rattlers_a=st["rattlers"][i],
                           rattlers_b=st["rattlers"][j], mirror=mirror) for i, j in idx])
    return d, len(idx), pairs


def _unseen_curve(cat):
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


def _stiffness(path, scene, cat, states):
    """gamma* of the chosen states, stored under stiffness/ (reused when present)."""
    import zarr
    st = cat.states
    s = len(st["count"])
    with store_lock(path):
        group = zarr.open_group(str(path), mode="r+", use_consolidated=False)
        have = "stiffness" in group and group["stiffness/gamma_star"].shape[0] == s
        if have:
            g = group["stiffness"]
            gamma_star, gammas, centroids = g["gamma_star"][:], g["gammas"][:], g["centroids"][:]
            done = ~np.isnan(gamma_star) | np.asarray(g["computed"][:], dtype=bool)
        else:
            gamma_star = np.full(s, np.nan)
            gammas = np.full((s, 1), np.nan)
            centroids = np.full((s, 1, 2), np.nan)
            done = np.zeros(s, dtype=bool)
        todo = [k for k in states if not done[k]]
        paths = {k: stiffness_threshold(scene, st["positions"][k]) for k in todo}
        if todo:
            width = max([gammas.shape[1]] + [p.gammas.size for p in paths.values()])
            grown_g = np.full((s, width), np.nan)
            grown_c = np.full((s, width, 2), np.nan)
            grown_g[:, :gammas.shape[1]] = gammas
            grown_c[:, :gammas.shape[1]] = centroids
            for k, p in paths.items():
                gamma_star[k] = p.gamma_star
                grown_g[k, :p.gammas.size] = p.gammas
                grown_c[k, :p.gammas.size] = p.centroids
                done[k] = True
            gammas, centroids = grown_g, grown_c
            sub = group.require_group("stiffness")
            for name, value in (("gamma_star", gamma_star), ("gammas", gammas),
                                ("centroids", centroids), ("computed", done)):
                if name in sub:
                    del sub[name]
                sub.create_array(name, shape=value.shape, dtype=value.dtype,
                                 fill_value=False if value.dtype == bool else np.nan)[...] = value
    return gamma_star, gammas, centroids


def report(store, out, *, stiffness: bool = False, stiffness_states: int = STIFFNESS_STATES) -> dict:
    """Write the figures, ``report.json`` and ``report.md`` of one store into ``out``.

    Returns the dict written to ``report.json``.
    """
    cat = open_catalog(store)
    a, st, commits = cat.attrs, cat.states, cat.commits
    scene = Scene.from_dict(a["scene"])
    mirror = a["identity"]["mirror"]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plt = _plt()
    t_done, s = a["trials_done"], a["n_states"]
    counts = st["count"]
    ms = int(counts.sum())
    seconds = float(a["wall_seconds"])
    rate = t_done / seconds if seconds > 0 else math.nan
    factor = a.get("saturation_factor") or 10.0
    last = a["last_new_trial"]
    # the sampling side counts only states trials met (an explored store also holds others)
    sampled = counts > 0
    s_sampled = int(sampled.sum())
    need = (0 if a.get("saturated") else max(0, math.ceil(factor * (last + 1)) - t_done)
            if last >= 0 else math.nan)
    est, lo, hi = chao1(counts[sampled]) if ms else (0.0, 0.0, 0.0)
    summary = {
        "store": str(store), "scene": a["scene"], "protocol": a["protocol"], "seed": a["seed"],
        "trials": t_done, "ms_trials": ms, "states": s, "states_sampled": s_sampled,
        "last_new_trial": last,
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
    figures = []

    # the sampling figures need trials (an explored store may have none yet)
    summary["probabilities"] = {"state": [], "p": [], "low": [], "high": [], "scaled_index": [],
                                "n_s_tot_used": 0.0}
    summary["unseen"] = {}
    if t_done:
        # saturation: N_s against N_t and against seconds
        curve_t, curve_s = states_curve(st["first_trial"][st["first_trial"] >= 0], t_done)
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        ax[0].step(curve_t, curve_s, where="post")
        ax[0].set_xscale("log")
        ax[0].set_xlabel("trials N_t")
        ax[0].set_ylabel("distinct MS states N_s")
        if last >= 0:
            ax[0].axvline(factor * (last + 1), color="C3", ls="--", label=f"{factor:g} x (last new + 1)")
            ax[0].legend(loc="lower right")
        ax[1].step(_seconds_at(commits, curve_t), curve_s, where="post")
        ax[1].set_xlabel("wall-clock time (s)")
        ax[1].set_ylabel("distinct MS states N_s")
        fig.suptitle("Saturation")
        fig.tight_layout()
        figures.append(_save(fig, out / "saturation.png", plt))

        # sorted probabilities with Wilson intervals
        order = np.flatnonzero(sampled)[np.argsort(-counts[sampled], kind="stable")]
        p = counts[order] / ms if ms else np.zeros(0)
        low, high = wilson_interval(counts[order], ms) if ms else (np.zeros(0), np.zeros(0))
        total = max(float(s_sampled), est)
        k = np.arange(1, s_sampled + 1)
        scaled = (k + total - s_sampled) / total if total else k
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for axis, x, label in ((ax[0], k, "rank k"), (ax[1], scaled, "(k + N_s^tot - N_s) / N_s^tot")):
            axis.errorbar(x, p, yerr=[p - low, high - p], fmt="o", ms=3, capsize=2)
            axis.set_yscale("log")
            axis.set_xlabel(label)
            axis.set_ylabel("probability P_k")
        ax[1].set_title("N_s^tot = max(N_s, Chao1)", fontsize=9)
        fig.suptitle("Sorted probabilities (Wilson 95 % intervals)")
        fig.tight_layout()
        figures.append(_save(fig, out / "probabilities.png", plt))
        summary["probabilities"] = {"state": order.tolist(), "p": p.tolist(), "low": low.tolist(),
                                    "high": high.tolist(), "scaled_index": np.asarray(scaled).tolist(),
                                    "n_s_tot_used": total}

        # what is still unseen
        unseen = _unseen_curve(cat)
        secs = _seconds_at(commits, np.array(unseen["trials"], dtype=float)).tolist()
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for axis, x, label in ((ax[0], unseen["trials"], "trials"), (ax[1], secs, "wall-clock time (s)")):
            axis.plot(x, unseen["p_new"], label="P(new state), Good-Turing f1/N_t")
            axis.set_xscale("log")
            axis.set_yscale("log")
            axis.set_xlabel(label)
            axis.set_ylabel("probability")
            twin = axis.twinx()
            twin.plot(x, unseen["chao1"], color="C1", label="Chao1 (lower bound on N_s^tot)")
            twin.fill_between(x, unseen["chao1_low"], unseen["chao1_high"], color="C1", alpha=0.2)
            twin.set_ylabel("states")
        lines = ax[0].get_lines() + twin.get_lines()
        ax[0].legend(lines, [ln.get_label() for ln in lines], loc="upper right", fontsize=8)
        fig.suptitle("What is still unseen")
        fig.tight_layout()
        figures.append(_save(fig, out / "unseen.png", plt))
        summary["unseen"] = {**unseen, "seconds": secs}

    # distances between states (D) and within states (C)
    d, used, pairs = _state_distances(scene, cat, mirror) if s > 1 else (np.zeros(0), 0, 0)
    finite = d[np.isfinite(d)]
    spread = st["spread"]
    fig, ax = plt.subplots(figsize=(6, 4))
    pos_spread = spread[spread > 0]
    logs = np.log10(np.concatenate([finite[finite > 0], pos_spread, [SAME_MICROSTATE]]))
    bins = np.linspace(np.floor(logs.min()), np.ceil(logs.max()), 61)  # one set for both
    if finite.size:
        ax.hist(np.log10(finite[finite > 0]), bins=bins, alpha=0.7,
                label=f"D: between states ({used} pairs)")
    if pos_spread.size:
        ax.hist(np.log10(pos_spread), bins=bins, alpha=0.7, label="C: within a state (spread)")
    ax.axvline(math.log10(SAME_MICROSTATE), color="k", ls="--", label="Delta R* = 0.01")
    ax.set_xlabel("log10 Delta R (sigma_s)")
    ax.set_ylabel("count")
    ax.legend(fontsize=8)
    fig.tight_layout()
    figures.append(_save(fig, out / "distances.png", plt))
    summary["distances"] = {"between_states": finite.tolist(), "pairs_sampled": used, "pairs_total": pairs,
                            "infinite_pairs": int((~np.isfinite(d)).sum()), "within_state_spread": spread.tolist()}

    # centroids
    cen = _centroids(scene, st["positions"], st["rattlers"]) if s else np.zeros((0, 2))
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.scatter(cen[:, 0], cen[:, 1], s=12)
    ax.set_xlabel("x_c (sigma_s)")
    ax.set_ylabel("y_c (sigma_s)")
    ax.set_title("Centroids of the states (mirror image with x_c <= L/2)", fontsize=9)
    fig.tight_layout()
    figures.append(_save(fig, out / "centroids.png", plt))
    summary["centroids"] = cen.tolist()

    if stiffness and s:
        chosen = order[:stiffness_states].tolist()
        gamma_star, gammas, centroids = _stiffness(Path(store), scene, cat, chosen)
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for k in chosen:
            ok = ~np.isnan(gammas[k])
            ax[0].plot(centroids[k, ok, 0], centroids[k, ok, 1], lw=1)
        ax[0].set_xlabel("x_c (sigma_s)")
        ax[0].set_ylabel("y_c (sigma_s)")
        ax[0].set_title("centroid paths from gamma = 1e-7 to gamma*", fontsize=9)
        gs = gamma_star[chosen]
        gs = gs[np.isfinite(gs)]
        if gs.size:
            ax[1].hist(np.log10(gs), bins=20)
        ax[1].set_xlabel("log10 gamma*")
        ax[1].set_ylabel("states")
        fig.tight_layout()
        figures.append(_save(fig, out / "stiffness.png", plt))
        summary["stiffness"] = {"states": chosen, "gamma_star": gamma_star[chosen].tolist()}

    explore = a.get("explore") or {}
    if explore.get("n_vertices"):
        summary["completeness"] = completeness(cat)
        finite_g = st["gamma_star"][np.isfinite(st["gamma_star"])]
        if finite_g.size:
            fig, ax = plt.subplots(figsize=(5, 4))
            ax.hist(np.log10(finite_g), bins=30)
            ax.set_xlabel("log10 gamma*")
            ax.set_ylabel("states")
            ax.set_title(f"gamma* of {finite_g.size} of {s} states (whole catalog)", fontsize=9)
            fig.tight_layout()
            figures.append(_save(fig, out / "gamma_star_catalog.png", plt))

    summary["figures"] = [f.name for f in figures]
    (out / "report.json").write_text(json.dumps(summary, indent=1, default=_json))
    (out / "report.md").write_text(_markdown(summary))
    return summary


def _upper_95(trials: int) -> float:
    """95 % upper bound on a probability never seen in ``trials`` trials (about 3 / trials)."""
    return -math.expm1(math.log(0.05) / trials) if trials > 0 else math.nan


def completeness(cat) -> dict:
    """The completeness statement of an explored catalog (a :class:`StoredCatalog`).

    The walk's closure and size; states by origin; the 95 % upper bound on the probability of a
    state exploration found and no trial did (about 3 / N_t); and the certificate from sampling:
    when no trial met a state outside the explored set, the probability mass outside it is below
    that same bound at 95 %. States found by trials and not by exploration are listed: they are
    evidence that the walk is incomplete (``explore`` again seeds a walk from them).
    """
    e = cat.attrs["explore"]
    st = cat.states
    origin = st["origin"]
    trials = int(cat.attrs["trials_done"])
    sampled_only = np.flatnonzero(origin == 2).tolist()
    trials_outside = int(st["count"][sampled_only].sum()) if sampled_only else 0
    bound = _upper_95(trials)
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
    }


def _completeness_markdown(c) -> list:
    lines = ["", "## Completeness (exploration)", "",
             f"- walk {'closed (every edge traced)' if c['walk_closed'] else 'NOT closed'}: "
             f"{c['vertices']} vertices ({c['ms_vertices']} MS, {c['marginal_vertices']} marginal), "
             f"{c['edges']} edges, {c['degenerate_traces']} degenerate and {c['failed_traces']} "
             f"failed traces, {c['explore_seconds']:.0f} s; a degenerate end (more than 2N "
             f"constraints closing at once) is not walked on, only carried to the soft scene, and a "
             f"failed trace leaves its edge unknown, so closure is complete only up to those",
             f"- states: {c['states']}; explored {c['explored']}, sampled {c['sampled']}, "
             f"explored only {c['explored_only']}"]
    if c["trials"]:
        lines.append(f"- each state never sampled has probability below "
                     f"{c['never_sampled_probability_below_95']:.3g} at 95 % ({c['trials']} trials)")
    if c["sampled_only"]:
        lines.append(f"- **{len(c['sampled_only'])} states were sampled but not explored** (states "
                     f"{c['sampled_only'][:20]}, {c['trials_outside_explored']} trials): the walk is "
                     f"incomplete; `mspackings explore` again seeds a walk from them")
    elif c["trials"]:
        lines.append(f"- certificate: {c['trials']} trials met no state outside the explored set, so "
                     f"the missing probability mass is below {c['missing_mass_below_95']:.3g} at 95 %")
    return lines


def _json(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(type(value))


def _save(fig, path, plt):
    fig.savefig(path)
    plt.close(fig)
    return path


def _markdown(r) -> str:
    sc = r["scene"]
    lines = [
        f"# Campaign report: N = {sc['n']}, width {sc['width']:g}, gamma {sc['gamma']:g}",
        "",
        f"- trials {r['trials']} ({r['ms_trials']} MS), {r['states']} states ({r['states_sampled']} met "
        f"by trials), newest found at trial {r['last_new_trial']}; saturated: {r['saturated']} "
        f"(factor {r['saturation_factor']:g})",
        f"- cost: {r['wall_seconds']:.1f} s of wall time, {r['trials_per_second']:.1f} trials/s",
        f"- chance that the next trial finds a new state (Good-Turing f1/N_t): {r['p_new_good_turing']:.3g};"
        f" sample coverage {r['coverage']:.4f}",
        f"- Chao1: {r['chao1']:.1f} states (95 % {r['chao1_95'][0]:.1f} to {r['chao1_95'][1]:.1f}), a lower"
        " bound on N_s^tot: with probabilities spanning decades it is biased low",
        f"- further trials before the saturation rule can be met: at least "
        f"{r['further_trials_needed_at_least']} (about {r['further_seconds_at_measured_rate']:.0f} s at the"
        " measured rate)",
        f"- identity disagreements {r['identity_disagreements']}, spread violations {r['spread_violations']}",
        "",
        "The numerical side of the error (time step, force threshold) is in the engine's benchmark:"
        " `python -m mspackings.workflows.bench deposit`.",
        "",
        "Figures: " + ", ".join(f"[{f}]({f})" for f in r["figures"]),
        "",
    ]
    if "completeness" in r:
        lines += _completeness_markdown(r["completeness"]) + [""]
    return "\n".join(lines)


def _same_system(sa: dict, sb: dict):
    a, b = Scene.from_dict(sa), Scene.from_dict(sb)
    if a.n != b.n or not np.array_equal(a.diameters, b.diameters):
        raise StoreError(f"the stores hold different systems (n {a.n} and {b.n}, ratio "
                         f"{a.ratio:g} and {b.ratio:g}); compare needs the same disks")
    return a, b


def _half_difference(cat, states) -> np.ndarray:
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


def compare(store_a, store_b, out=None) -> dict:
    """MODEL.md's figure 3: states of A against those of B (the experiment against the simulation)."""
    ca, cb = open_catalog(store_a), open_catalog(store_b)
    scene_a, scene_b = _same_system(ca.attrs["scene"], cb.attrs["scene"])
    mirror = ca.attrs["identity"]["mirror"] and cb.attrs["identity"]["mirror"]
    sa, sb = ca.states, cb.states
    na, nb = len(sa["count"]), len(sb["count"])
    # a measured catalog knows no rattlers: then Delta R runs over all disks on both sides
    measured = "measured" in (ca.attrs["protocol"].get("name"), cb.attrs["protocol"].get("name"))
    none = np.zeros(scene_b.n, dtype=bool)
    dist = np.full((na, nb), np.inf)
    for i in range(na):
        for j in range(nb):
            dist[i, j] = distance(scene_b, sa["positions"][i], sb["positions"][j],
                                  rattlers_a=none if measured else sa["rattlers"][i],
                                  rattlers_b=none if measured else sb["rattlers"][j],
                                  mirror=mirror)
    srt = np.sort(dist, axis=1)
    d_n = srt[:, 0] if nb else np.full(na, np.inf)
    d_nn = srt[:, 1] if nb > 1 else np.full(na, np.inf)
    cost = np.where(np.isfinite(dist), dist, 1e9)
    rows, cols = linear_sum_assignment(cost) if na and nb else (np.zeros(0, int), np.zeros(0, int))
    good = dist[rows, cols] < SAME_MICROSTATE
    match = dict(zip(rows[good].tolist(), cols[good].tolist()))
    pa = sa["count"] / max(1, sa["count"].sum())
    pb = sb["count"] / max(1, sb["count"].sum())
    matched_a = np.array(sorted(match))
    p_a = pa[matched_a] if matched_a.size else np.zeros(0)
    p_b = pb[[match[i] for i in matched_a]] if matched_a.size else np.zeros(0)
    rms = float(np.sqrt(np.mean((p_a - p_b) ** 2)) / pb.max()) if matched_a.size else math.nan
    # the rms that sampling alone leaves: from the difference of two independent halves of each
    # catalog, var(P_half1 - P_half2) = 4 var(P), so var(P_A - P_B) ~ (h_A^2 + h_B^2) / 4
    h_a = _half_difference(ca, matched_a)
    h_b = _half_difference(cb, np.array([match[i] for i in matched_a], dtype=int))
    rms_sampling = (float(0.5 * np.sqrt(np.mean(h_a ** 2) + np.mean(h_b ** 2)) / pb.max())
                    if matched_a.size else math.nan)
    unmatched = [i for i in range(na) if i not in match]
    not_ms = 0
    for i in unmatched:
        if "model_stable" in sa:  # a measured catalog relaxed its states in the model already
            not_ms += int(not sa["model_stable"][i])
            continue
        res = relax(scene_b, sa["positions"][i])
        if not (res.converged and analyze(scene_b, res.positions).stable):
            not_ms += 1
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
        plt = _plt()
        fig, ax = plt.subplots(figsize=(6, 4))
        x = np.arange(1, na + 1)
        ax.semilogy(x, np.where(np.isfinite(d_n[order]), d_n[order], np.nan), "o", ms=3, label="Delta R_n")
        ax.semilogy(x, np.where(np.isfinite(d_nn[order]), d_nn[order], np.nan), "s", ms=3, label="Delta R_nn")
        ax.axhline(SAME_MICROSTATE, color="k", ls="--", label="Delta R*")
        ax.set_xlabel("state of A, sorted by Delta R_n")
        ax.set_ylabel("Delta R to B (sigma_s)")
        ax.set_title(f"k* = {len(match)} of {na} matched", fontsize=9)
        ax.legend(fontsize=8)
        fig.tight_layout()
        _save(fig, out / "compare_distances.png", plt)
        fig, ax = plt.subplots(figsize=(5, 5))
        ax.loglog(p_b, p_a, "o", ms=3)
        if p_b.size:
            lim = [min(p_a.min(), p_b.min()) / 2, max(p_a.max(), p_b.max()) * 2]
            ax.plot(lim, lim, "k--", lw=1)
        ax.set_xlabel("P_k in B")
        ax.set_ylabel("P_k in A")
        ax.set_title(f"matched states, rms = {rms:.3g}", fontsize=9)
        fig.tight_layout()
        _save(fig, out / "compare_probabilities.png", plt)
        (out / "compare.json").write_text(json.dumps(result, indent=1, default=_json))
    return result


def scaling(stores, out=None) -> dict:
    """N_s^tot against N over several stores and the fitted a of N_s^tot ~ exp(a N).

    A store counts as complete when its campaign is saturated or its exploration's walk closed;
    ``a_saturated_only`` fits the complete ones.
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
    use = [r for r in rows if r["states"] > 0]
    a, se, b = fit_exponential([r["n"] for r in use], [r["states"] for r in use])
    sat = [r for r in use if r["complete"]]
    a_sat, se_sat, _ = fit_exponential([r["n"] for r in sat], [r["states"] for r in sat])
    result = {"campaigns": rows, "a": a, "a_stderr": se, "b": b, "a_saturated_only": a_sat,
              "a_saturated_only_stderr": se_sat}
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        plt = _plt()
        fig, ax = plt.subplots(figsize=(5, 4))
        for r in rows:
            ax.semilogy(r["n"], max(r["states"], 0.5), "o" if r["complete"] else "x",
                        color="C0" if r["complete"] else "C3")
        if math.isfinite(a):
            xs = np.linspace(min(r["n"] for r in use), max(r["n"] for r in use), 50)
            ax.semilogy(xs, np.exp(a * xs + b), "k--", lw=1, label=f"a = {a:.2f} +- {se:.2f}")
            ax.legend(fontsize=8)
        ax.set_xlabel("N")
        ax.set_ylabel("N_s^tot (o complete, x not)")
        fig.tight_layout()
        _save(fig, out / "scaling.png", plt)
        (out / "scaling.json").write_text(json.dumps(result, indent=1, default=_json))
    return result
