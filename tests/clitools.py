"""Shared by the tests that drive the command line in a subprocess."""

import contextlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

COMMAND = [sys.executable, "-c", "import sys; from mspackings.workflows.cli import main; sys.exit(main())"]


def cli(*args, env=None, check=None, timeout=600, **kw):
    """Run ``mspackings ARGS`` (each made a string) with ``env`` (default: this process's
    environment); assert the exit code when ``check`` is given."""
    proc = subprocess.run(COMMAND + [str(a) for a in args], env=env, capture_output=True,
                          text=True, timeout=timeout, **kw)
    if check is not None:
        assert proc.returncode == check, proc.stderr
    return proc


@contextlib.contextmanager
def external_cluster(folder, env, workers=2):
    """A ``dask scheduler`` and ``dask worker --nworkers WORKERS`` (one thread each) started by
    hand, as a user would on a cluster; yields the scheduler's address. Both are stopped after."""
    dask = Path(sys.executable).parent / "dask"
    dask = str(dask) if dask.exists() else shutil.which("dask")
    file = Path(folder) / "scheduler.json"
    sched = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                              "--no-dashboard", "--scheduler-file", str(file)], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    started = None
    try:
        for _ in range(300):
            if file.exists() and file.stat().st_size:
                break
            time.sleep(0.1)
        started = subprocess.Popen([dask, "worker", "--scheduler-file", str(file), "--nworkers",
                                    str(workers), "--nthreads", "1", "--no-dashboard"], env=env,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        yield json.loads(file.read_text())["address"]
    finally:
        for proc in (started, sched):
            if proc is not None:
                proc.terminate()
                proc.wait(timeout=30)
