"""The benchmarks' tables run and say what they measure, at tiny sizes: these are not timings,
and nothing here depends on how fast the machine is."""

import io
import re

import numpy as np
import pytest

from mspackings.workflows import bench
from mspackings.workflows._cli_base import UsageError


def collect():
    lines = []
    return lines, lambda *a: lines.append(" ".join(str(x) for x in a))


@pytest.mark.slow  # every scene of the speed table, each run
def test_speed_table_has_every_scene():
    lines, say = collect()
    ratios = bench.speed(trials=20, repeats=1, say=say)
    assert sorted(ratios) == [n for n, *_ in bench.SPEED_SCENES]
    assert all(np.isfinite(r) and r > 0 for r in ratios.values()), ratios
    for n, *_ in bench.SPEED_SCENES:
        assert any(re.match(rf"\s+{n}\s+[\d.]+\s+[\d.]+\s+[\d.]+x", line) for line in lines), n


@pytest.mark.slow  # every stage of a trial timed, and the step costs: 46 s on a new machine
def test_stage_and_step_tables():
    lines, say = collect()
    bench.stages(trials=10, repeats=1, say=say)
    bench.step_cost(trials=4, repeats=1, say=say)
    text = "\n".join(lines)
    for stage in ("random start", "dynamics + Newton finish", "classification"):
        assert stage in text
    for n, *_ in bench.STEP_SCENES:
        assert re.search(rf"^\s+{n}\s+\d+\s+\d+\s+[\d.]+x$", text, re.M), n


def test_distribution_tables_compare_outcomes():
    out = io.StringIO()
    p = bench.distribution("n5", trials=30, out=out)
    text = out.getvalue()
    assert p == 1.0  # the same trials: the finish changes no outcome
    assert "trials in another outcome than plain MD's: 0" in text and "chi-square" in text
    out = io.StringIO()
    bench.time_steps(trials=30, out=out)
    rows = [line for line in out.getvalue().splitlines() if re.match(r"\s+0\.\d{3}\s", line)]
    assert [float(r.split()[0]) for r in rows] == list(bench.TIME_STEPS)


def test_vibrated_benchmark_runs_and_reports_each_table():
    out = io.StringIO()
    bench.vibrated(cycles=11, out=out)
    text = out.getvalue()
    for needle in ("[cost]", "N=4: vibrated", "N=7: vibrated", "TV between the two time steps",
                   "lag  10:", "independent:"):
        assert needle in text, text


def test_change_refuses_a_folder_without_an_engine(tmp_path):
    with pytest.raises(UsageError, match="--before: .* holds no enumerate/__init__.py"):
        bench.change(str(tmp_path), trials=1)


def test_the_command_line_offers_every_benchmark_and_passes_every_option(monkeypatch):
    from mspackings.workflows import cli
    assert set(bench.RUNNERS) == set(cli.BENCHMARKS)
    seen = []
    monkeypatch.setattr(bench, "main", lambda argv: seen.append(argv) or 0)
    assert cli.main(["bench", "change", "--before", "/x", "--scene", "n5", "--trials", "7"]) == 0
    assert seen == [["change", "--scene", "n5", "--trials", "7", "--before", "/x"]]


@pytest.mark.parametrize("argv, called", [
    (["deposit", "--trials", "7"], ("deposit", {"trials": 7})),
    (["deposit"], ("deposit", {})),
    (["timestep", "--trials", "7", "--scene", "n5"], ("time_steps", {"trials": 7})),
    (["vibrated", "--trials", "7"], ("vibrated", {"cycles": 7})),
    (["scaling", "--trials", "7"], ("scaling", {"trials": 7})),
    (["distribution", "--scene", "n5", "--trials", "7"],
     ("distribution", {"which": "n5", "trials": 7})),
    (["change", "--before", "/x", "--scene", "n5"], ("change", ("/x",), {"which": "n5"})),
])
def test_each_benchmark_gets_the_options_it_takes(monkeypatch, argv, called):
    seen = []
    for name in ("deposit", "time_steps", "vibrated", "scaling", "distribution", "change"):
        monkeypatch.setattr(bench, name, lambda *a, _name=name, **k: seen.append(
            (_name, a, k) if a else (_name, k)))
    assert bench.main(argv) == 0
    assert seen == [called]


@pytest.mark.parametrize("argv, message", [
    (["change"], "change needs --before FOLDER"),
    (["deposit", "--before", "/x"], "--before: only change takes it"),
    (["deposit", "--trials", "0"], "--trials must be an integer >= 1"),
    (["walk", "--trials", "3"], "--trials: walk takes none"),
    (["walk", "--scene", "n9"], "invalid choice: 'n9'"),
])
def test_bad_benchmark_options_are_refused_in_one_line(capsys, argv, message):
    with pytest.raises(UsageError, match=re.escape(message)):
        bench.main(argv)
    from mspackings.workflows import cli
    assert cli.main(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mspackings: error: ") and message in err and err.count("\n") == 1


def test_walk_benchmark_measures_both_sides_and_bounds_the_speedup_by_the_merge():
    from mspackings.enumerate import Scene
    out = io.StringIO()
    costs = bench.walk_costs(scene=Scene(n=3, width=2.65), repeats=1, out=out)
    text = out.getvalue()
    assert costs["edges"] == 210 and costs["trace_us"] > 0 and costs["merge_us"] > 0
    speedup, share = costs["speedup"], costs["client_share"]
    assert speedup[1] == 1.0
    # more workers never slow the walk, and never beyond what the serial merge allows
    ceiling = max(costs["trace_us"], costs["merge_us"]) / costs["merge_us"]
    counts = sorted(speedup)
    assert all(speedup[a] <= speedup[b] <= ceiling * (1 + 1e-12) for a, b in zip(counts, counts[1:]))
    assert all(0 < share[w] <= 1 for w in counts)
    for workers in bench.PROJECTED_WORKERS:
        assert re.search(rf"^\s+{workers}\s+[\d.]+\s+[\d.]+x\s+\d+ %$", text, re.M), workers
    assert "assumptions:" in text and "ceiling on any cluster" in text
