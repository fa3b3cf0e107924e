"""The ``mspackings`` command line: campaign, explore, states, info, report, scaling, compare,
import, export, bench.

Errors are one line, ``mspackings: error: ...``, never a traceback. Exit codes: 0 done; 1 a
runtime failure after committing what was done (not a batch half-merged); 2 bad input, a store
of another format or in use; 130 on SIGINT or SIGTERM, after committing.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")  # BLAS on one thread in the client too

import argparse  # noqa: E402
import sys  # noqa: E402

from ._cli_base import BENCHMARKS, PROG, SCENE_OPTIONS, UsageError  # noqa: E402

__all__ = ["main", "build_parser", "PROG", "BENCHMARKS", "SCENE_OPTIONS", "UsageError"]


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
    parser.add_argument("--connect-timeout", type=_float, default=None,
                        help="seconds to wait for --scheduler (default 10)")
    parser.add_argument("--commit-interval", type=_float,
                        help="seconds between commits, at least (default 5)")
    parser.add_argument("--json", action="store_true")
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument("-v", "--verbose", action="store_true")
    loud.add_argument("-q", "--quiet", action="store_true")


def _scene_options(parser):
    group = parser.add_argument_group("scene (for a new store, over the default N = 4, width "
                                      "2.65; must match a resumed one)")
    for name in SCENE_OPTIONS:
        group.add_argument(f"--{name}", type=_int if name == "n" else _float)


def _protocol_options(parser):
    """``--protocol`` and one option per settings field of every registered campaign protocol."""
    from ._cli_jobs import protocol_fields
    from ._protocols import campaign_protocols
    parser.add_argument("--protocol", choices=sorted(campaign_protocols()),
                        help="default deposition (or the store's)")
    group = parser.add_argument_group("protocol settings (for a new store; must match a "
                                      "resumed one)")
    for field, (kind, text, owners) in protocol_fields().items():
        flag = f"--{field.replace('_', '-')}"
        where = f" [{', '.join(owners)}]"
        if kind is bool:
            group.add_argument(flag, action=argparse.BooleanOptionalAction, default=None,
                               help=text + where)
        else:
            group.add_argument(flag, type=_int if kind is int else _float,
                               help=(text + where).replace("%", "%%"))


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description="Enumerate mechanically stable packings of disks.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    c = sub.add_parser("campaign", help="run or resume a saturation campaign into STORE")
    c.add_argument("store")
    _scene_options(c)
    _protocol_options(c)
    c.add_argument("--seed", type=_int, help="campaign seed (default 0)")
    c.add_argument("--no-mirror", action="store_true", default=None,
                   help="keep a packing and its mirror image apart (identity option)")
    c.add_argument("--batch-size", type=_int, help="trials per Dask task (default 512)")
    c.add_argument("--min-trials", type=_int, help="default 100")
    c.add_argument("--max-trials", type=_int, help="default 10,000,000")
    c.add_argument("--saturation-factor", type=_float, help="default 10")
    _run_options(c)

    e = sub.add_parser("explore", help="enumerate every state of a scene into STORE (vertex walk)")
    e.add_argument("store")
    _scene_options(e)
    e.add_argument("--seed", type=_int, help="the seed a later campaign on STORE samples with")
    e.add_argument("--no-mirror", action="store_true", default=None,
                   help="keep a packing and its mirror image apart (identity option)")
    e.add_argument("--ceiling", type=_float, help="artificial ceiling (default: all diameters + 1)")
    e.add_argument("--seeds", type=_int, help="deposition seeds of a new walk (default 4)")
    e.add_argument("--max-vertices", type=_int, help="default 10,000,000")
    e.add_argument("--no-saddles", action="store_true",
                   help="skip the saddle search (the catalog is then not closed under it)")
    e.add_argument("--no-escape", action="store_true", help="skip the escape moves")
    e.add_argument("--no-gamma-star", action="store_true", help="skip gamma* of the states")
    e.add_argument("--chunk", type=_int, help="edge traces per Dask task (default 2048)")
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
    b.add_argument("what", choices=BENCHMARKS)
    b.add_argument("--trials", type=_int, default=None)
    b.add_argument("--scene", default=None,
                   help="distribution and change: the scene (n5: width 2.65, height 6; n7: the "
                        "square cell; default n7); checked by the benchmarks' own parser")
    b.add_argument("--before", default=None,
                   help="change: a folder holding an earlier commit's enumerate/")
    return parser


def main(argv=None) -> int:
    """Entry point of the ``mspackings`` command."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        from . import _cli_jobs, _cli_tables
        module = _cli_jobs if args.command in ("campaign", "explore") else _cli_tables
        return getattr(module, f"cmd_{args.command}")(args)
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
