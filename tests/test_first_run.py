"""A machine's first run: the engine's compile split over the workers, the same trials after it."""

import os
import subprocess
import sys
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest

from mspackings.enumerate import Deposition, Scene, Vibrated, precompile, run_trials
from mspackings.workflows import _campaign
from mspackings.workflows._protocols import protocol_spec
from mspackings.workflows._runner import Job


def test_precompile_refuses_an_unknown_part():
    with pytest.raises(ValueError, match=r"parts must be among \('newton'"):
        precompile(Scene(n=3, width=2.65), ["integrator"])


def test_tasks_on_workers_run_one_a_worker(client):
    pids = Job.on_workers(SimpleNamespace(client=client), [(os.getpid,), (os.getpid,)])
    assert len(set(pids)) == 2 and os.getpid() not in pids


@pytest.mark.parametrize("local, workers, protocol, compiled, split", [
    (True, 2, Deposition(), False, True),
    (True, 2, Deposition(), True, False),  # compiled before: nothing to share
    (True, 1, Deposition(), False, False),  # one worker compiles it all anyway
    (False, 2, Deposition(), False, False),  # a scheduler's workers may not share the cache
    (True, 2, Vibrated(small_diameter=4.0), False, False),  # a protocol without shares
])
def test_the_compile_is_shared_only_where_it_helps(monkeypatch, local, workers, protocol,
                                                   compiled, split):
    scene = Scene(n=3, width=2.65)
    calls = []
    job = SimpleNamespace(local=local, workers=workers, target=SimpleNamespace(
        protocol=protocol, scene=scene), on_workers=calls.append)
    monkeypatch.setattr(_campaign, "compiled_before", lambda: compiled)
    monkeypatch.setattr(_campaign, "cache_enabled", lambda: True)
    _campaign._compile_first(job)
    shares = protocol_spec(protocol).compile_shares
    assert calls == ([[(share, scene.to_dict()) for share in shares]] if split else [])
    if split:
        assert len(shares) == 2


def test_no_shared_compile_without_the_disk_cache_and_a_failed_share_is_left_to_the_batches(
        monkeypatch):
    job = SimpleNamespace(local=True, workers=2, target=SimpleNamespace(
        protocol=Deposition(), scene=Scene(n=3, width=2.65)))
    monkeypatch.setattr(_campaign, "compiled_before", lambda: False)
    calls = []
    job.on_workers = calls.append
    monkeypatch.setattr(_campaign, "cache_enabled", lambda: False)  # nothing a worker could read
    _campaign._compile_first(job)
    assert calls == []

    def fail(tasks):
        raise RuntimeError("a share failed")
    job.on_workers = fail
    monkeypatch.setattr(_campaign, "cache_enabled", lambda: True)
    _campaign._compile_first(job)  # no error: only a speed-up

    def interrupted(tasks):
        raise _campaign.Interrupted
    job.on_workers = interrupted
    with pytest.raises(_campaign.Interrupted):
        _campaign._compile_first(job)


@pytest.mark.slow
def test_the_batch_kernel_finds_its_precompiled_parts(env):
    """Each part is typed as the batch calls it, so the batch adds no signature to a part's
    functions (a differing argument type or a lost literal would add one) and runs the same
    trials as a batch compiled whole (this process's, compiled or loaded either way)."""
    code = textwrap.dedent("""
        import numpy as np
        from mspackings.enumerate import Scene, precompile, run_trials
        from mspackings.enumerate import _finish, _forcefield, _integrator, _start, _stream
        functions = {"_newton": _finish._newton, "_basin": _finish._basin,
                     "_settles": _finish._settles, "_heads_to": _finish._heads_to,
                     "_offsets": _finish._offsets, "_advance": _integrator._advance,
                     "_mechanical_energy": _integrator._mechanical_energy,
                     "_potential_energy": _forcefield._potential_energy,
                     "_sample": _start._sample, "stream_for": _stream.stream_for}
        scene = Scene(n=4, width=2.65)
        precompile(scene)
        before = {name: list(f.signatures) for name, f in functions.items()}
        trials = run_trials(scene, 3, range(6))
        after = {name: list(f.signatures) for name, f in functions.items()}
        assert all(len(s) == 1 for s in before.values()), before
        assert after == before, {k: v for k, v in after.items() if v != before[k]}
        np.savez("trials.npz", positions=trials.positions, converged=trials.converged,
                 max_force=trials.max_force, steps=trials.steps)
    """)
    cwd = env["NUMBA_CACHE_DIR"] + "-first-run"
    os.makedirs(cwd, exist_ok=True)
    run_env = dict(env, MSPACKINGS_NUMBA_CACHE="0")  # nothing from the disk: all typed here
    proc = subprocess.run([sys.executable, "-c", code], env=run_env, cwd=cwd,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    here = run_trials(Scene(n=4, width=2.65), 3, range(6))
    with np.load(os.path.join(cwd, "trials.npz")) as there:
        for name in ("positions", "converged", "max_force", "steps"):
            np.testing.assert_array_equal(there[name], getattr(here, name), err_msg=name)
