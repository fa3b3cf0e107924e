"""The import architecture: the import-linter contracts in pyproject.toml hold for the installed
package, and they do catch violations (shown on a throwaway package that breaks each of them);
the workflows modules import each other without a cycle, function-level imports included."""

import ast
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


def _workflows_imports():
    """Each module of mspackings.workflows -> the modules of it that it imports, anywhere in its
    body (function-level imports too), found with ast; an import of the package itself is an
    edge to its ``__init__``."""
    package = "mspackings.workflows"
    folder = pathlib.Path(importlib.util.find_spec(package).origin).parent
    names = {p.stem: package if p.stem == "__init__" else f"{package}.{p.stem}"
             for p in folder.glob("*.py")}
    known = set(names.values())
    graph = {}
    for stem, module in names.items():
        edges = set()
        for node in ast.walk(ast.parse((folder / f"{stem}.py").read_text())):
            if isinstance(node, ast.Import):
                edges |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module
                if node.level:  # relative to the package (level 1 is the package itself)
                    parts = package.split(".")[:len(package.split(".")) - node.level + 1]
                    base = ".".join(parts + ([node.module] if node.module else []))
                edges |= {f"{base}.{a.name}" if f"{base}.{a.name}" in known else base
                          for a in node.names}
        graph[module] = sorted(edges & known - {module})
    return graph


def _a_cycle(graph):
    """One import cycle of ``graph`` as a list of modules (first == last), or None."""
    state = {}

    def visit(node, path):
        state[node] = "open"
        for nxt in graph[node]:
            if state.get(nxt) == "open":
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt, path + [nxt])):
                return found
        state[node] = "done"
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start, [start])):
            return found
    return None


def test_the_workflows_modules_import_each_other_without_a_cycle():
    graph = _workflows_imports()
    # it sees imports at the top and inside functions (``main`` imports its commands' module)
    assert "mspackings.workflows._batch" in graph["mspackings.workflows._plans"]
    assert "mspackings.workflows._cli_jobs" in graph["mspackings.workflows.cli"]
    assert _a_cycle(graph) is None, " -> ".join(_a_cycle(graph))


def test_the_cycle_finder_finds_a_cycle():
    assert _a_cycle({"a": ["b"], "b": ["c"], "c": []}) is None
    assert _a_cycle({"a": ["b"], "b": ["c"], "c": ["a"]}) == ["a", "b", "c", "a"]
