"""The import architecture: the import-linter contracts in pyproject.toml hold for the installed
package, and they do catch violations (shown on a throwaway package that breaks each of them)."""

import importlib.util
import pathlib
import subprocess
import sys

import pytest

PYPROJECT = pathlib.Path(__file__).resolve().parents[1] / "pyproject.toml"
LINT_IMPORTS = pathlib.Path(sys.executable).parent / "lint-imports"


def lint_imports(config, cwd):
    """Run this environment's ``lint-imports`` on a config file, from ``cwd`` (put on sys.path).

    Returns
    -------
    subprocess.CompletedProcess
    """
    if not LINT_IMPORTS.exists():
        pytest.fail(f"{LINT_IMPORTS} is missing: pip install '.[test]'")
    return subprocess.run([str(LINT_IMPORTS), "--no-cache", "--no-logo", str(config)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_import_contracts_hold(tmp_path):
    # run from an empty folder: the checkout's raw folders stay off sys.path
    result = lint_imports(PYPROJECT, tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "3 kept, 0 broken" in result.stdout


def test_import_contracts_catch_violations(tmp_path):
    # the same contracts on "fakepkg", a namespace package laid out like mspackings
    (tmp_path / "pyproject.toml").write_text(PYPROJECT.read_text().replace("mspackings.",
                                                                            "fakepkg."))
    files = {
        "enumerate/__init__.py": "from fakepkg.workflows import run\n",
        "enumerate/_jit.py": "kernel = None\n",
        "stability/__init__.py": "from fakepkg.enumerate._jit import kernel\n",
        "graphs/__init__.py": "",
        "workflows/__init__.py": "run = None\n",
        "workflows/_store.py": "from zarr.core.sync import sync\n",
    }
    for name, text in files.items():
        path = tmp_path / "fakepkg" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    result = lint_imports(tmp_path / "pyproject.toml", tmp_path)
    assert result.returncode == 1, result.stdout + result.stderr
    out = result.stdout
    assert "0 kept, 3 broken" in out, out
    assert "fakepkg.enumerate -> fakepkg.workflows (l.1)" in out, out
    assert "fakepkg.stability -> fakepkg.enumerate._jit (l.1)" in out, out
    assert "fakepkg.workflows._store -> zarr.core.sync (l.1)" in out, out


def test_no_lower_layer_imports_a_higher_one():
    # a plain text check, kept alongside import-linter's (it also keeps zarr out of the lower layers)
    order = ["enumerate", "stability", "graphs", "workflows"]
    for rank, layer in enumerate(order):
        spec = importlib.util.find_spec(f"mspackings.{layer}")  # found, not imported
        folder = pathlib.Path(spec.origin).parent
        for path in folder.glob("*.py"):
            text = path.read_text()
            for higher in order[rank + 1:]:
                assert f"mspackings.{higher}" not in text, (path, higher)
            assert "import zarr" not in text or layer == "workflows", path
