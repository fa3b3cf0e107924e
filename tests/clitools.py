"""Shared by the tests that drive the command line in a subprocess."""

import subprocess
import sys

COMMAND = [sys.executable, "-c", "import sys; from mspackings.workflows.cli import main; sys.exit(main())"]


def cli(*args, env=None, check=None, timeout=600, **kw):
    """Run ``mspackings ARGS`` (each made a string) with ``env`` (default: this process's
    environment); assert the exit code when ``check`` is given."""
    proc = subprocess.run(COMMAND + [str(a) for a in args], env=env, capture_output=True,
                          text=True, timeout=timeout, **kw)
    if check is not None:
        assert proc.returncode == check, proc.stderr
    return proc
