"""The report's figures (matplotlib, Agg backend): one function per PNG, each returns its path.

The numbers drawn are computed elsewhere (``_summaries``, ``_state_geometry``); here they are
only drawn. The figures are those of docs/model.md.
"""

from __future__ import annotations

import math

import numpy as np


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend, with the report's font size and resolution."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 10, "figure.dpi": 120})
    return plt


def _save(fig, path):
    plt = pyplot()
    fig.savefig(path)
    plt.close(fig)
    return path


def saturation(path, curve_t, curve_s, curve_seconds, factor, last):
    """N_s against trials and against wall-clock seconds, with the saturation rule's mark."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].step(curve_t, curve_s, where="post")
    ax[0].set_xscale("log")
    ax[0].set_xlabel("trials N_t")
    ax[0].set_ylabel("distinct MS states N_s")
    if last >= 0:
        ax[0].axvline(factor * (last + 1), color="C3", ls="--", label=f"{factor:g} x (last new + 1)")
        ax[0].legend(loc="lower right")
    ax[1].step(curve_seconds, curve_s, where="post")
    ax[1].set_xlabel("wall-clock time (s)")
    ax[1].set_ylabel("distinct MS states N_s")
    fig.suptitle("Saturation")
    fig.tight_layout()
    return _save(fig, path)


def probabilities(path, p, low, high, scaled):
    """Sorted probabilities with their Wilson intervals, by rank and by scaled rank."""
    plt = pyplot()
    k = np.arange(1, p.size + 1)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for axis, x, label in ((ax[0], k, "rank k"), (ax[1], scaled, "(k + N_s^tot - N_s) / N_s^tot")):
        axis.errorbar(x, p, yerr=[p - low, high - p], fmt="o", ms=3, capsize=2)
        axis.set_yscale("log")
        axis.set_xlabel(label)
        axis.set_ylabel("probability P_k")
    ax[1].set_title("N_s^tot = max(N_s, Chao1)", fontsize=9)
    fig.suptitle("Sorted probabilities (Wilson 95 % intervals)")
    fig.tight_layout()
    return _save(fig, path)


def unseen(path, curve, seconds):
    """Good-Turing P(new state) and Chao1 against trials and against seconds."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for axis, x, label in ((ax[0], curve["trials"], "trials"), (ax[1], seconds, "wall-clock time (s)")):
        axis.plot(x, curve["p_new"], label="P(new state), Good-Turing f1/N_t")
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.set_xlabel(label)
        axis.set_ylabel("probability")
        twin = axis.twinx()
        twin.plot(x, curve["chao1"], color="C1", label="Chao1 (lower bound on N_s^tot)")
        twin.fill_between(x, curve["chao1_low"], curve["chao1_high"], color="C1", alpha=0.2)
        twin.set_ylabel("states")
    lines = ax[0].get_lines() + twin.get_lines()
    ax[0].legend(lines, [ln.get_label() for ln in lines], loc="upper right", fontsize=8)
    fig.suptitle("What is still unseen")
    fig.tight_layout()
    return _save(fig, path)


def distances(path, between, pairs_used, spread, threshold):
    """Histograms of log10 Delta R between states (D) and within states (C), one set of bins."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    pos_spread = spread[spread > 0]
    logs = np.log10(np.concatenate([between[between > 0], pos_spread, [threshold]]))
    bins = np.linspace(np.floor(logs.min()), np.ceil(logs.max()), 61)  # one set for both
    if between.size:
        ax.hist(np.log10(between[between > 0]), bins=bins, alpha=0.7,
                label=f"D: between states ({pairs_used} pairs)")
    if pos_spread.size:
        ax.hist(np.log10(pos_spread), bins=bins, alpha=0.7, label="C: within a state (spread)")
    ax.axvline(math.log10(threshold), color="k", ls="--", label="Delta R* = 0.01")
    ax.set_xlabel("log10 Delta R (sigma_s)")
    ax.set_ylabel("count")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def centroids(path, cen):
    """The centroids of the states, each as its mirror image with x_c <= L/2."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.scatter(cen[:, 0], cen[:, 1], s=12)
    ax.set_xlabel("x_c (sigma_s)")
    ax.set_ylabel("y_c (sigma_s)")
    ax.set_title("Centroids of the states (mirror image with x_c <= L/2)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def stiffness(path, chosen, gamma_star, gammas, paths):
    """The chosen states' centroid paths up to gamma* and the histogram of their log10 gamma*."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for k in chosen:
        ok = ~np.isnan(gammas[k])
        ax[0].plot(paths[k, ok, 0], paths[k, ok, 1], lw=1)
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
    return _save(fig, path)


def gamma_star_catalog(path, finite_g, n_states):
    """Histogram of log10 gamma* over the whole (explored) catalog."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.hist(np.log10(finite_g), bins=30)
    ax.set_xlabel("log10 gamma*")
    ax.set_ylabel("states")
    ax.set_title(f"gamma* of {finite_g.size} of {n_states} states (whole catalog)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def compare_distances(path, d_n, d_nn, threshold, k_star, n_a):
    """Delta R_n and Delta R_nn of A's states to B's, sorted by Delta R_n."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    x = np.arange(1, n_a + 1)
    ax.semilogy(x, np.where(np.isfinite(d_n), d_n, np.nan), "o", ms=3, label="Delta R_n")
    ax.semilogy(x, np.where(np.isfinite(d_nn), d_nn, np.nan), "s", ms=3, label="Delta R_nn")
    ax.axhline(threshold, color="k", ls="--", label="Delta R*")
    ax.set_xlabel("state of A, sorted by Delta R_n")
    ax.set_ylabel("Delta R to B (sigma_s)")
    ax.set_title(f"k* = {k_star} of {n_a} matched", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def compare_probabilities(path, p_a, p_b, rms):
    """P_k in A against P_k in B for the matched states."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.loglog(p_b, p_a, "o", ms=3)
    if p_b.size:
        lim = [min(p_a.min(), p_b.min()) / 2, max(p_a.max(), p_b.max()) * 2]
        ax.plot(lim, lim, "k--", lw=1)
    ax.set_xlabel("P_k in B")
    ax.set_ylabel("P_k in A")
    ax.set_title(f"matched states, rms = {rms:.3g}", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def scaling(path, rows, used, a, se, b):
    """N_s^tot against N (o complete, x not) with the fitted exp(a N + b)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 4))
    for r in rows:
        ax.semilogy(r["n"], max(r["states"], 0.5), "o" if r["complete"] else "x",
                    color="C0" if r["complete"] else "C3")
    if math.isfinite(a):
        xs = np.linspace(min(r["n"] for r in used), max(r["n"] for r in used), 50)
        ax.semilogy(xs, np.exp(a * xs + b), "k--", lw=1, label=f"a = {a:.2f} +- {se:.2f}")
        ax.legend(fontsize=8)
    ax.set_xlabel("N")
    ax.set_ylabel("N_s^tot (o complete, x not)")
    fig.tight_layout()
    return _save(fig, path)
