"""Docstring examples are tests: they pin real outputs (keys, tolerances, analytic cases)."""

import doctest
import importlib

import pytest

MODULES = [
    "mspackings.enumerate._scene",
    "mspackings.enumerate._vertices",
    "mspackings.stability._analysis",
    "mspackings.stability._spectrum",
    "mspackings.graphs._canonical",
    "mspackings.graphs._distance",
    "mspackings.graphs._network",
    "mspackings.graphs._queries",
    "mspackings.graphs._transitions",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0
    assert result.failed == 0


def test_no_lower_layer_imports_a_higher_one():
    import pathlib
    import mspackings.enumerate as e
    root = pathlib.Path(e.__file__).parent.parent
    order = ["enumerate", "stability", "graphs", "workflows"]
    for rank, layer in enumerate(order):
        folder = pathlib.Path(importlib.import_module(f"mspackings.{layer}").__file__).parent
        for path in folder.glob("*.py"):
            text = path.read_text()
            for higher in order[rank + 1:]:
                assert f"mspackings.{higher}" not in text, (path, higher)
            assert "import zarr" not in text or layer == "workflows", path
    assert root.exists()
