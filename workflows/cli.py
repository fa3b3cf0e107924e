"""The ``mspackings`` command line: campaign, explore, states, info, report, scaling, compare,
import, export, bench.

Errors are one line, ``mspackings: error: ...``, never a traceback. Exit codes: 0 done; 1 a
runtime failure after committing what was done; 2 bad input, a store of another format or in
use; 130 on SIGINT or SIGTERM, after committing.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")  # BLAS on one thread in the client too

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

PROG = "mspackings"
#: The embedded default scene of ``mspackings campaign STORE`` (see README).
DEFAULT_SCENE = {"n": 4, "width": 2.65}
SCENE_OPTIONS = ("n", "width", "height", "ratio", "gamma", "fmax")


class UsageError(Exception):
    """Bad input: exit 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    return value


def _float(text):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _run_options(parser):
    """Where a Dask job runs, how often it commits, and what it prints (campaign, explore)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_int, default=None)
    where.add_argument("--scheduler", help="tcp://HOST:PORT or a scheduler file")
    parser.add_argument("--connect-timeout", type=_float, default=10.0)
    parser.add_argument("--commit-interval", type=_float, default=5.0)
    parser.add_argument("--json", action="store_true")
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument("-v", "--verbose", action="store_true")
    loud.add_argument("-q", "--quiet", action="store_true")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description="Enumerate mechanically stable packings of disks.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    c = sub.add_parser("campaign", help="run or resume a saturation campaign into STORE")
    c.add_argument("store")
    scene = c.add_argument_group("scene (for a new store; must match a resumed one)")
    scene.add_argument("--n", type=_int)
    scene.add_argument("--width", type=_float)
    scene.add_argument("--height", type=_float)
    scene.add_argument("--ratio", type=_float)
    scene.add_argument("--gamma", type=_float)
    scene.add_argument("--fmax", type=_float)
    c.add_argument("--protocol", choices=["deposition", "vibrated"], default=None,
                   help="default deposition (or the store's)")
    c.add_argument("--max-steps", type=_int, default=None, help="step budget of a trial")
    vib = c.add_argument_group("vibrated protocol (for a new store; must match a resumed one)")
    vib.add_argument("--small-diameter", type=_float, metavar="MM",
                     help="sigma_s in mm, sets the time unit (required with --protocol vibrated)")
    vib.add_argument("--chains", type=_int, help="independent chains K (default 8)")
    vib.add_argument("--shake-acceleration", type=_float, metavar="GAMMA",
                     help="peak acceleration A (2 pi f)^2 / g of the 50 Hz stage (default 10)")
    vib.add_argument("--tap-acceleration", type=_float, metavar="GAMMA",
                     help="peak acceleration of the 400 Hz stage (default 0.5)")
    c.add_argument("--seed", type=_int)
    c.add_argument("--no-mirror", action="store_true", default=None,
                   help="keep a packing and its mirror image apart (identity option)")
    c.add_argument("--batch-size", type=_int, default=32)
    c.add_argument("--min-trials", type=_int, default=100)
    c.add_argument("--max-trials", type=_int, default=10_000_000)
    c.add_argument("--saturation-factor", type=_float, default=None)
    _run_options(c)

    e = sub.add_parser("explore", help="enumerate every state of a scene into STORE (vertex walk)")
    e.add_argument("store")
    esc = e.add_argument_group("scene (for a new store; must match a resumed one)")
    for name in SCENE_OPTIONS:
        esc.add_argument(f"--{name}", type=_int if name == "n" else _float)
    e.add_argument("--seed", type=_int, help="the seed a later campaign on STORE samples with")
    e.add_argument("--no-mirror", action="store_true", default=None,
                   help="keep a packing and its mirror image apart (identity option)")
    e.add_argument("--ceiling", type=_float, help="artificial ceiling (default: all diameters + 1)")
    e.add_argument("--seeds", type=_int, default=4, help="deposition seeds of a new walk")
    e.add_argument("--max-vertices", type=_int, default=10_000_000)
    e.add_argument("--no-escape", action="store_true", help="skip the escape moves")
    e.add_argument("--no-gamma-star", action="store_true", help="skip gamma* of the states")
    e.add_argument("--chunk", type=_int, default=512, help="edge traces per Dask task")
    _run_options(e)

    s = sub.add_parser("states", help="the catalog of STORE as a table")
    s.add_argument("store")
    s.add_argument("--json", action="store_true")
    s.add_argument("--by-network", action="store_true")

    i = sub.add_parser("info", help="scene, protocol, seed, versions, progress of STORE")
    i.add_argument("store")
    i.add_argument("--json", action="store_true")

    r = sub.add_parser("report", help="figures, report.json and report.md of STORE")
    r.add_argument("store")
    r.add_argument("--out", required=True)
    r.add_argument("--stiffness", action="store_true",
                   help="also follow the most frequent states to gamma* (stored back)")
    r.add_argument("--stiffness-states", type=_int, default=10)

    sc = sub.add_parser("scaling", help="N_s^tot against N over several stores")
    sc.add_argument("stores", nargs="+")
    sc.add_argument("--out")

    cp = sub.add_parser("compare", help="the states of STORE_A against those of STORE_B")
    cp.add_argument("store_a")
    cp.add_argument("store_b")
    cp.add_argument("--out")

    im = sub.add_parser("import", help="a catalog (protocol measured) from tracked positions")
    im.add_argument("store")
    im.add_argument("file", help="CSV or NPZ with columns trial, x, y, diameter")
    isc = im.add_argument_group("scene, in sigma_s (n defaults to the file's usual disk count)")
    isc.add_argument("--n", type=_int)
    isc.add_argument("--width", type=_float, required=True)
    isc.add_argument("--ratio", type=_float)
    isc.add_argument("--gamma", type=_float)
    isc.add_argument("--fmax", type=_float)
    im.add_argument("--length-unit", choices=["sigma", "mm"], default="sigma")
    im.add_argument("--small-diameter", type=_float, metavar="MM",
                    help="sigma_s in mm (required with --length-unit mm)")
    im.add_argument("--same-microstate", type=_float, default=0.01, help="Delta R* (0.01)")
    im.add_argument("--overlap-tolerance", type=_float, default=0.05)
    im.add_argument("--diameter-tolerance", type=_float, default=0.05)
    im.add_argument("--no-mirror", action="store_true")
    im.add_argument("--json", action="store_true")

    ex = sub.add_parser("export", help="one packing per MS trial of STORE, in the import format")
    ex.add_argument("store")
    ex.add_argument("file", help="output .csv or .npz")
    ex.add_argument("--position-noise", type=_float, default=0.0, metavar="S",
                    help="Gaussian noise, sigma_s (the paper's tracking: 6e-6)")
    ex.add_argument("--seed", type=_int, default=0)

    b = sub.add_parser("bench", help="benchmarks (see mspackings.workflows.bench)")
    b.add_argument("what", choices=["deposit", "scaling", "vibrated", "distribution"])
    b.add_argument("--trials", type=_int, default=None)
    b.add_argument("--scene", choices=["n5", "n7"], default="n7",
                   help="distribution: the scene (n5: width 2.65, height 6; n7: the square cell)")
    return parser


# --- campaign ------------------------------------------------------------------------------
VIBRATED_OPTIONS = ("small_diameter", "chains", "shake_acceleration", "tap_acceleration")


def _scene_and_protocol(args):
    from mspackings.enumerate import Deposition, Scene, Vibrated

    given = {k: getattr(args, k) for k in SCENE_OPTIONS if getattr(args, k) is not None}
    vibrated = {k: getattr(args, k) for k in VIBRATED_OPTIONS if getattr(args, k) is not None}
    store_exists = os.path.isdir(args.store) and os.path.exists(os.path.join(args.store, "zarr.json"))
    if store_exists:
        from mspackings.workflows import StoreError
        from mspackings.workflows._store import _read_attrs
        try:
            attrs = _read_attrs(Path(args.store))
        except StoreError as exc:
            raise UsageError(str(exc)) from None
        stored = attrs["scene"]
        for key, value in given.items():
            if stored.get(key) != value:
                raise UsageError(f"--{key} {value:g} differs from the store's {key} = {stored.get(key)!r}; "
                                 f"a resumed campaign keeps its scene")
        protocol = attrs["protocol"]
        if args.protocol is not None and args.protocol != protocol.get("name"):
            raise UsageError(f"--protocol {args.protocol} differs from the store's protocol "
                             f"{protocol.get('name')!r}")
        for key, value in {**vibrated, **({} if args.max_steps is None
                                          else {"max_steps": args.max_steps})}.items():
            if protocol.get(key) != value:
                raise UsageError(f"--{key.replace('_', '-')} {value:g} differs from the store's "
                                 f"protocol ({key} = {protocol.get(key)!r})")
        return None, None
    try:
        scene = Scene(**{**DEFAULT_SCENE, **given})
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    steps = {} if args.max_steps is None else {"max_steps": args.max_steps}
    if args.protocol == "vibrated":
        if "small_diameter" not in vibrated:
            raise UsageError("--small-diameter MM is required with --protocol vibrated (it sets "
                             "the time unit t0 = sqrt(gamma sigma_s / g))")
        try:
            protocol = Vibrated(**vibrated, **steps)
            protocol.stages(scene)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    else:
        if vibrated:
            raise UsageError(f"--{next(iter(vibrated)).replace('_', '-')} needs --protocol vibrated")
        protocol = Deposition(**steps)
    return scene, protocol


def _live_printer(quiet: bool, verbose: bool, line_of, urgent=lambda snap: False):
    """Progress to stderr: a live line on a terminal, else a line every 10 s (each with -v,
    and whenever ``urgent(snap)``); None with -q."""
    if quiet:
        return None
    tty = sys.stderr.isatty()
    state = {"last": 0.0}

    def show(snap):
        now = time.monotonic()
        line = line_of(snap)
        if tty:
            sys.stderr.write("\r" + line)
            sys.stderr.flush()
        elif verbose or now - state["last"] >= 10.0 or urgent(snap):
            state["last"] = now
            sys.stderr.write(line + "\n")
    return show


def _progress_printer(quiet: bool, verbose: bool):
    return _live_printer(quiet, verbose, lambda snap: (
        f"trials {snap['trials_done']:>9d}  {snap['trials_per_second']:7.1f}/s  "
        f"states {snap['n_states']:>6d}  last new {snap['last_new_trial']:>8d}  "
        f"P(new) {snap['p_new']:.2e}"))


def _connect(args):
    from distributed import Client
    address = args.scheduler
    try:
        if os.path.isfile(address):
            return Client(scheduler_file=address, timeout=args.connect_timeout)
        return Client(address, timeout=args.connect_timeout)
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"--scheduler {address}: no answer within {args.connect_timeout:g} s ({exc})") from None


def _run_job(args, client, job):
    """Run a campaign or an exploration: the library's bad-input errors exit 2, the client is
    closed, a live progress line is ended."""
    from mspackings.workflows import StoreError
    try:
        return job()
    except (StoreError, ValueError) as exc:  # bad input found by the library (exit 2)
        raise UsageError(str(exc)) from None
    finally:
        if client is not None:
            client.close()
        if not args.quiet and sys.stderr.isatty():
            sys.stderr.write("\n")


def cmd_campaign(args) -> int:
    from mspackings.workflows import run_campaign

    if args.connect_timeout <= 0:
        raise UsageError(f"--connect-timeout must be > 0, got {args.connect_timeout:g}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be an integer >= 1, got {args.workers}")
    if args.batch_size < 1:
        raise UsageError(f"--batch-size must be an integer >= 1, got {args.batch_size}")
    if args.max_trials < 1 or args.min_trials < 0:
        raise UsageError("--max-trials must be >= 1 and --min-trials >= 0")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be an integer >= 0, got {args.seed}")
    if os.path.exists(args.store) and not os.path.isdir(args.store):
        raise UsageError(f"store {args.store!r} is a file, not a store directory")
    scene, protocol = _scene_and_protocol(args)
    factor = 10.0 if args.saturation_factor is None else args.saturation_factor
    if not (math.isfinite(factor) and factor >= 1):
        raise UsageError(f"--saturation-factor must be a finite number >= 1, got {factor:g}")
    client = _connect(args) if args.scheduler else None
    result = _run_job(args, client, lambda: run_campaign(
        scene, args.store, seed=args.seed, client=client, protocol=protocol,
        batch_size=args.batch_size, min_trials=args.min_trials, max_trials=args.max_trials,
        saturation_factor=factor, workers=args.workers or 2,
        commit_interval=args.commit_interval, mirror=None if args.no_mirror is None else False,
        progress=_progress_printer(args.quiet, args.verbose)))
    if result.sampled_only:
        _warn_sampled_only(result.sampled_only, "sampling found", "explore STORE again: it seeds "
                           "a walk from them")
    summary = result.to_dict()
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{result.stopped}: {result.trials_done} trials, {result.n_states} states, last new "
              f"state at trial {result.last_new_trial}, {result.wall_seconds:.1f} s "
              f"({result.trials_per_second:.1f} trials/s this run), saturated={result.saturated}")
    return 130 if result.stopped == "interrupted" else 0


# --- explore -------------------------------------------------------------------------------
def _explore_printer(quiet: bool, verbose: bool):
    return _live_printer(quiet, verbose, lambda snap: (
        f"{snap['stage']:>6}  vertices {snap['vertices_done']:>8d}/{snap['n_vertices']:<8d} "
        f"frontier {snap['frontier']:>7d}  MS vertices {snap['ms_vertices']:>6d}  "
        f"states {snap['n_states']:>5d}  {snap['traces_per_second']:7.0f} traces/s"),
        urgent=lambda snap: snap["stage"] != "walk")


def _warn_sampled_only(states, what, advice):
    """The loud line about states trials found outside the explored catalog."""
    sys.stderr.write(f"{PROG}: WARNING: {len(states)} states outside the explored catalog "
                     f"({what} them: states {list(states)[:20]}{' ...' if len(states) > 20 else ''}); "
                     f"evidence that the walk is incomplete; {advice}\n")


def _stored_scene_check(args, command):
    """For an existing store: options given must match its scene; None. Else a new Scene."""
    from mspackings.enumerate import Scene
    given = {k: getattr(args, k) for k in SCENE_OPTIONS if getattr(args, k) is not None}
    if os.path.isdir(args.store) and os.path.exists(os.path.join(args.store, "zarr.json")):
        stored = _open(args.store).attrs["scene"]
        for key, value in given.items():
            if stored.get(key) != value:
                raise UsageError(f"--{key} {value:g} differs from the store's {key} = "
                                 f"{stored.get(key)!r}; a resumed {command} keeps its scene")
        return None
    try:
        return Scene(**{**DEFAULT_SCENE, **given})
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def cmd_explore(args) -> int:
    from mspackings.workflows import run_exploration

    for name, low in (("workers", 1), ("seeds", 1), ("max_vertices", 1), ("chunk", 1)):
        value = getattr(args, name)
        if value is not None and value < low:
            raise UsageError(f"--{name.replace('_', '-')} must be an integer >= {low}, got {value}")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be an integer >= 0, got {args.seed}")
    if args.connect_timeout <= 0:
        raise UsageError(f"--connect-timeout must be > 0, got {args.connect_timeout:g}")
    if os.path.exists(args.store) and not os.path.isdir(args.store):
        raise UsageError(f"store {args.store!r} is a file, not a store directory")
    scene = _stored_scene_check(args, "exploration")
    client = _connect(args) if args.scheduler else None
    result = _run_job(args, client, lambda: run_exploration(
        scene, args.store, client=client, workers=args.workers or 2,
        mirror=None if args.no_mirror is None else False, seed=args.seed,
        ceiling=args.ceiling, seeds=args.seeds, max_vertices=args.max_vertices,
        escape=not args.no_escape, gamma_star=not args.no_gamma_star, chunk=args.chunk,
        commit_interval=args.commit_interval,
        progress=_explore_printer(args.quiet, args.verbose)))
    if result.sampled_only:
        _warn_sampled_only(result.sampled_only, "even after seeding a walk from them, the walk "
                           "has not found", "the walk is stopped (--max-vertices) or incomplete")
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(f"{result.stopped}: {result.n_vertices} vertices ({result.ms_vertices} MS, "
              f"{result.marginal_vertices} marginal), {result.n_edges} edges, "
              f"{result.n_degenerate} degenerate and {result.n_failed} failed traces, "
              f"closed={result.closed}; {result.n_states} states ({result.explored_states} "
              f"explored); {result.wall_seconds:.1f} s, {result.traces_per_second:.0f} traces/s")
    return 130 if result.stopped == "interrupted" else 0


# --- states and info -----------------------------------------------------------------------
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
    return bench.main([args.what, "--scene", args.scene]
                      + ([] if args.trials is None else ["--trials", str(args.trials)]))


def main(argv=None) -> int:
    """Entry point of the ``mspackings`` command."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        handler = {"campaign": cmd_campaign, "states": cmd_states, "info": cmd_info,
                   "report": cmd_report, "scaling": cmd_scaling, "compare": cmd_compare,
                   "import": cmd_import, "export": cmd_export, "bench": cmd_bench,
                   "explore": cmd_explore}[args.command]
        return handler(args)
    except UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (``| head``): nothing to report
        sys.stdout = open(os.devnull, "w")
        return 0
    except Exception as exc:  # noqa: BLE001 - a runtime failure is one line, exit 1
        print(f"{PROG}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
