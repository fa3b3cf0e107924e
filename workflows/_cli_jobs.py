"""``mspackings campaign`` and ``mspackings explore``: Dask jobs with progress and a summary.

The command line only converts types: every value is checked, and every default applied, by
the library (``_validate``, ``run_campaign``, ``run_exploration``); a bad value exits 2 with
the library's message, the parameter named as its option.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time

from ._cli_base import PROG, SCENE_OPTIONS, UsageError
from ._protocols import campaign_protocols, settings_options
from ._validate import InvalidParameter, store_exists

__all__ = ["cmd_campaign", "cmd_explore", "option_message", "protocol_fields"]


def option_message(exc) -> str:
    """The library's message, its parameter written as the command line's option."""
    text = str(exc)
    name = getattr(exc, "parameter", None)
    if isinstance(exc, InvalidParameter) and name and text.startswith(name):
        return f"--{name.replace('_', '-')}{text[len(name):]}"
    return text


def protocol_fields() -> dict:
    """Each settings field of a campaign protocol -> (type, help, the protocols that have it)."""
    out = {}
    for name, spec in campaign_protocols().items():
        for field, kind, default, text in settings_options(spec.settings):
            if default is not None and default is not dataclasses.MISSING:
                text = f"{text} (default {default:g})" if kind is not bool else text
            elif default is dataclasses.MISSING:
                text = f"{text} (required)"
            _, text, owners = out.get(field, (kind, text, ()))
            out[field] = (kind, text, owners + (name,))
    return out


def _scene_options(args) -> dict:
    return {k: getattr(args, k) for k in SCENE_OPTIONS if getattr(args, k) is not None}


def _protocol_options(args):
    """The protocol's settings given on the command line (a dict for the library), or None."""
    fields = protocol_fields()
    given = {f: getattr(args, f) for f in fields if getattr(args, f, None) is not None}
    name = args.protocol or (None if store_exists(args.store) else "deposition")
    if name is not None:
        for f in given:
            if name not in fields[f][2]:
                raise UsageError(f"--{f.replace('_', '-')} needs --protocol "
                                 f"{' or '.join(fields[f][2])}")
    if args.protocol is not None:
        given["name"] = args.protocol
    return given or None


def _live_printer(quiet: bool, verbose: bool, line_of, urgent=lambda snap: False):
    """Progress to stderr: a live line on a terminal, else a line every 10 s (each with -v,
    and whenever ``urgent(snap)``); None with -q. The snapshot a job sends before its first
    work (``starting``) says, on a machine that has not compiled the engine yet, that it is
    compiling now."""
    if quiet:
        return None
    tty = sys.stderr.isatty()
    state = {"last": 0.0}

    def show(snap):
        if snap.get("starting"):
            from mspackings.enumerate import cache_folder, compiled_before
            if not compiled_before():
                sys.stderr.write(f"{PROG}: compiling the engine, once per machine (about "
                                 f"half a minute on 2 cores; kept in {cache_folder()})\n")
            return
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


def _run_job(args, job):
    """Run a campaign or an exploration: the library's bad-input errors exit 2 (a parameter
    named as its option), a live progress line is ended."""
    from mspackings.workflows import StoreError
    try:
        return job()
    except (StoreError, ValueError) as exc:  # bad input found by the library (exit 2)
        raise UsageError(option_message(exc)) from None
    finally:
        if not args.quiet and sys.stderr.isatty():
            sys.stderr.write("\n")


#: Where a job runs and how often it commits: the options every job takes (``_run_options``).
RUN_OPTIONS = ("workers", "scheduler", "connect_timeout", "commit_interval")


def _job_options(args, names) -> dict:
    """The options the user gave (the library's defaults apply to the others)."""
    return {k: getattr(args, k) for k in names + RUN_OPTIONS if getattr(args, k, None) is not None}


def cmd_campaign(args) -> int:
    from mspackings.workflows import run_campaign

    protocol = _protocol_options(args)
    result = _run_job(args, lambda: run_campaign(
        _scene_options(args), args.store, protocol=protocol,
        mirror=None if args.no_mirror is None else False,
        progress=_progress_printer(args.quiet, args.verbose),
        **_job_options(args, ("seed", "batch_size", "min_trials", "max_trials",
                              "saturation_factor"))))
    if result.sampled_only:
        _warn_sampled_only(result.sampled_only, "sampling found", "explore STORE again: it seeds "
                           "a walk from them")
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(f"{result.stopped}: {result.trials_done} trials, {result.n_states} states, last new "
              f"state at trial {result.last_new_trial}, {result.wall_seconds:.1f} s "
              f"({result.trials_per_second:.1f} trials/s this run), saturated={result.saturated}")
    return 130 if result.stopped == "interrupted" else 0


def cmd_explore(args) -> int:
    from mspackings.workflows import run_exploration

    result = _run_job(args, lambda: run_exploration(
        _scene_options(args), args.store,
        mirror=None if args.no_mirror is None else False,
        saddles=not args.no_saddles, escape=not args.no_escape,
        gamma_star=not args.no_gamma_star,
        progress=_explore_printer(args.quiet, args.verbose),
        **_job_options(args, ("seed", "ceiling", "seeds", "max_vertices", "chunk"))))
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
        if result.walk_seconds > 0:
            share = 100 / result.walk_seconds
            print(f"walk: {result.walk_seconds:.1f} s; the client's process used "
                  f"{result.walk_client_cpu_seconds:.1f} s of CPU in it "
                  f"({share * result.walk_client_cpu_seconds:.1f} %; its main thread "
                  f"{share * result.walk_main_cpu_seconds:.1f} %, the rest Dask's threads)")
        if not result.closed:
            print(_open_walk_line(result))
    return 130 if result.stopped == "interrupted" else 0


def _open_walk_line(result) -> str:
    """What an open walk (stopped by --max-vertices or a signal) can say of the rest, and what
    it cannot: the known frontier's time at this run's mean time a vertex, while each vertex
    processed may find new ones."""
    head = (f"open walk: {result.vertices_done} of {result.n_vertices} vertices processed, "
            f"frontier {result.frontier}")
    if math.isnan(result.frontier_seconds):
        return f"{head}; this run processed no vertex, so there is no rate to estimate with"
    rate = result.run_vertices_done / result.walk_seconds
    return (f"{head}; {rate:.1f} vertices/s in this run; the known frontier alone would take "
            f"about {result.frontier_seconds:.0f} s more at that rate, and the walk more, "
            f"since it grows ({result.n_vertices / result.vertices_done:.2f} vertices found "
            f"per vertex processed)")
