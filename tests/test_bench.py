"""The deposition benchmark's tables run and say what they measure (tiny sizes: not timings)."""

import re

from mspackings.workflows import bench


def collect():
    lines = []
    return lines, lambda *a: lines.append(" ".join(str(x) for x in a))


def test_speed_table_has_every_scene_and_the_engine_beats_the_plain_baseline():
    lines, say = collect()
    ratios = bench.speed(trials=20, repeats=1, say=say)
    assert sorted(ratios) == [n for n, *_ in bench.SPEED_SCENES]
    # the engine (Newton finish, twice the baseline's time step) is several times faster; a
    # ratio below 1 would mean the comparison is broken, whatever the machine's load
    assert all(r > 1.0 for r in ratios.values()), ratios
    assert any(re.match(r"\s+7\s+\d", line) for line in lines)


def test_stage_and_step_tables():
    lines, say = collect()
    bench.stages(trials=10, repeats=1, say=say)
    bench.step_cost(trials=4, repeats=1, say=say)
    text = "\n".join(lines)
    for stage in ("random start", "dynamics + Newton finish", "classification"):
        assert stage in text
    for n, *_ in bench.STEP_SCENES:
        assert re.search(rf"^\s+{n}\s+\d+\s+\d+\s+[\d.]+x$", text, re.M), n


def test_the_command_line_offers_every_benchmark_and_passes_every_option(monkeypatch):
    from mspackings.workflows import cli
    for name in cli.BENCHMARKS:  # each choice is a function of the benchmark module's
        assert callable(getattr(bench, {"timestep": "time_steps"}.get(name, name)))
    seen = []
    monkeypatch.setattr(bench, "main", lambda argv: seen.append(argv) or 0)
    assert cli.main(["bench", "change", "--before", "/x", "--scene", "n5", "--trials", "7"]) == 0
    assert seen == [["change", "--scene", "n5", "--trials", "7", "--before", "/x"]]
