"""The reading commands: ``states``, ``info``, ``report``, ``scaling``, ``compare``,
``import``, ``export``, ``bench``."""

from __future__ import annotations

import json
import math
import os

import numpy as np

from ._cli_base import UsageError

__all__ = ["cmd_states", "cmd_info", "cmd_report", "cmd_scaling", "cmd_compare", "cmd_import",
           "cmd_export", "cmd_bench", "state_rows", "ORIGINS"]


def _open(store):
    from mspackings.workflows import StoreError, open_catalog
    try:
        return open_catalog(store)
    except StoreError as exc:
        raise UsageError(str(exc)) from None
    except FileNotFoundError:
        raise UsageError(f"store {store!r} does not exist") from None


#: ``states["origin"]`` as words: found by exploration, by sampling, or both.
ORIGINS = ("none", "explored", "sampled", "both")


def state_rows(cat) -> list[dict]:
    st = cat.states
    ms = int(st["count"].sum())
    rows = []
    n = cat.attrs["scene"]["n"]
    for k in range(cat.attrs["n_states"]):
        lam = st["eigenvalues"][k]
        rows.append({"state": k, "count": int(st["count"][k]),
                     "probability": float(st["count"][k]) / ms if ms else math.nan,
                     "rattlers": int(st["rattlers"][k].sum()),
                     "modes": int((~np.isnan(lam)).sum()),
                     "graph_key": str(st["graph_key"][k]), "first_trial": int(st["first_trial"][k]),
                     "spread": float(st["spread"][k]), "n": n,
                     "origin": ORIGINS[int(st["origin"][k])],
                     "gamma_star": float(st["gamma_star"][k])})
    return rows


def cmd_states(args) -> int:
    from mspackings.enumerate import Scene
    from mspackings.graphs import group_by_network
    cat = _open(args.store)
    rows = state_rows(cat)
    if args.by_network:
        scene = Scene.from_dict(cat.attrs["scene"])
        groups = group_by_network(scene, cat.states["graph_key"], cat.states["positions"],
                                  cat.states["rattlers"], mirror=cat.attrs["identity"]["mirror"])
        out = [{"graph_key": g.key, "states": list(g.states),
                "count": int(sum(rows[s]["count"] for s in g.states)),
                "max_distance": g.max_distance} for g in groups]
        if args.json:
            print(json.dumps(out))
        else:
            print(f"{'states':>8} {'count':>8} {'max dR':>10}  graph key / states")
            for g in out:
                print(f"{len(g['states']):8d} {g['count']:8d} {g['max_distance']:10.3g}  "
                      f"{g['graph_key'][-24:]}  {g['states']}")
        return 0
    if args.json:
        print(json.dumps(rows))
        return 0
    print(f"{'state':>6} {'count':>9} {'prob':>9} {'ratt':>4} {'modes':>5} {'first':>8} "
          f"{'spread':>9} {'origin':>8} {'gamma*':>9}  graph key")
    for r in rows:
        print(f"{r['state']:6d} {r['count']:9d} {r['probability']:9.3g} {r['rattlers']:4d} "
              f"{r['modes']:5d} {r['first_trial']:8d} {r['spread']:9.2g} {r['origin']:>8} "
              f"{r['gamma_star']:9.3g}  ...{r['graph_key'][-20:]}")
    return 0


def cmd_info(args) -> int:
    cat = _open(args.store)
    a = cat.attrs
    keys = ("format", "scene", "protocol", "seed", "identity", "versions", "trials_done",
            "n_states", "last_new_trial", "saturation_factor", "saturated", "wall_seconds",
            "identity_disagreements", "spread_violations", "import", "explore")
    info = {k: a.get(k) for k in keys}
    if args.json:
        print(json.dumps(info))
        return 0
    for k in keys:
        v = info[k]
        if k in ("import", "explore") and (v is None or k == "explore" and not v.get("n_vertices")):
            continue
        if k == "explore":
            v = {key: v.get(key) for key in ("n_vertices", "n_edges", "ms_vertices",
                                             "marginal_vertices", "n_degenerate", "n_failed",
                                             "closed", "stage", "wall_seconds")}
        if isinstance(v, dict) and "trials" in v:
            v = f"{v['count']} (trials {v['trials'][:10]}{'...' if v['count'] > 10 else ''})"
        print(f"{k:>24}: {v}")
    return 0


def cmd_report(args) -> int:
    from mspackings.workflows import report as rep
    _open(args.store)
    if args.stiffness_states < 1:
        raise UsageError("--stiffness-states must be an integer >= 1")
    summary = rep.report(args.store, args.out, stiffness=args.stiffness,
                         stiffness_states=args.stiffness_states)
    print(f"wrote {len(summary['figures'])} figures, report.json and report.md to {args.out}")
    return 0


def cmd_scaling(args) -> int:
    from mspackings.workflows import report as rep
    for store in args.stores:
        _open(store)
    result = rep.scaling(args.stores, args.out)
    for r in result["campaigns"]:
        how = ("walk closed" if r["walk_closed"] else "saturated" if r["saturated"]
               else "NOT complete")
        print(f"N={r['n']:3d}  states {r['states']:7d}  trials {r['trials']:10d}  "
              f"{how:<12}  {r['store']}")
    print(f"N_s^tot ~ exp(a N): a = {result['a']:.3f} +- {result['a_stderr']:.3f} (all); "
          f"a = {result['a_saturated_only']:.3f} +- {result['a_saturated_only_stderr']:.3f} "
          f"(complete only: saturated or walk closed)")
    return 0


def cmd_compare(args) -> int:
    from mspackings.workflows import StoreError
    from mspackings.workflows import report as rep
    _open(args.store_a)
    _open(args.store_b)
    try:
        result = rep.compare(args.store_a, args.store_b, args.out)
    except StoreError as exc:
        raise UsageError(str(exc)) from None
    print(f"k* = {result['k_star']} of {result['states_a']} states of A matched in B "
          f"({result['states_b']} states); rms = {result['rms']:.4g} (sampling alone: about "
          f"{result['rms_sampling']:.2g}); unmatched not MS in B: "
          f"{result['unmatched_not_ms_in_b']} of {len(result['unmatched'])}")
    return 0


def cmd_import(args) -> int:
    from mspackings.enumerate import Scene
    from mspackings.workflows import StoreError
    from mspackings.workflows._experiment import import_measured, read_packings

    if os.path.exists(args.store) and not os.path.isdir(args.store):
        raise UsageError(f"store {args.store!r} is a file, not a store directory")
    try:
        columns = read_packings(args.file)  # read once: for the usual disk count and the import
        n = args.n
        if n is None:
            counts = np.unique(columns["trial"], return_counts=True)[1]
            n = int(np.bincount(counts).argmax())
        scene = Scene(n=n, width=args.width, **{k: getattr(args, k) for k in ("ratio", "gamma", "fmax")
                                                 if getattr(args, k) is not None})
        result = import_measured(columns, args.store, scene, length_unit=args.length_unit,
                                 small_diameter=args.small_diameter,
                                 same_microstate=args.same_microstate, mirror=not args.no_mirror,
                                 overlap_tolerance=args.overlap_tolerance,
                                 diameter_tolerance=args.diameter_tolerance)
    except (StoreError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result.to_dict()))
        return 0
    skipped = ", ".join(f"{k} {v}" for k, v in result.skipped.items()) or "none"
    print(f"kept {result.trials_kept} of {result.trials_read} trials (skipped: {skipped}); "
          f"{result.n_states} microstates, {result.model_stable} MS when relaxed in the model")
    return 0


def cmd_export(args) -> int:
    from mspackings.workflows import StoreError
    from mspackings.workflows._experiment import export_packings
    _open(args.store)
    try:
        written = export_packings(args.store, args.file, position_noise=args.position_noise,
                                  seed=args.seed)
    except (StoreError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    print(f"wrote {written} packings to {args.file}")
    return 0


def cmd_bench(args) -> int:
    from mspackings.workflows import bench
    return bench.main([args.what] + ([] if args.scene is None else ["--scene", args.scene])
                      + ([] if args.trials is None else ["--trials", str(args.trials)])
                      + ([] if args.before is None else ["--before", args.before]))
