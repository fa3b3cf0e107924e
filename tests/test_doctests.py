"""Docstring examples are tests: they pin real outputs (keys, tolerances, analytic cases).

Every docstring example of the *installed* package runs, one test per docstring. The modules are
found and imported by their ``mspackings.*`` names (walking the four subpackages), never as the
raw folders of the checkout: pytest's ``--doctest-modules`` imports files by path, which in an
editable install gives them top-level names such as ``graphs._fast`` (a second copy of the
package, and ``enumerate`` would shadow the builtin's name).
"""

import doctest
import importlib
import pkgutil

import pytest

SUBPACKAGES = ["mspackings.enumerate", "mspackings.stability", "mspackings.graphs",
               "mspackings.workflows"]
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def package_modules():
    """Names of the subpackages and of every module in them, as installed.

    Returns
    -------
    list of str
    """
    names = []
    for name in SUBPACKAGES:
        package = importlib.import_module(name)
        names.append(name)
        names += [m.name for m in pkgutil.walk_packages(package.__path__, prefix=name + ".")]
    return names


def docstring_examples():
    """Every docstring with examples in the package, as ``doctest.DocTest`` objects.

    Returns
    -------
    list of doctest.DocTest
    """
    finder = doctest.DocTestFinder(exclude_empty=True)
    found = []
    for name in package_modules():
        found += [t for t in finder.find(importlib.import_module(name)) if t.examples]
    return sorted(found, key=lambda t: t.name)


EXAMPLES = docstring_examples()


@pytest.mark.parametrize("test", EXAMPLES, ids=[t.name for t in EXAMPLES])
def test_docstring_examples(test):
    out = []
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    result = runner.run(test, out=out.append)
    assert result.failed == 0, "".join(out)


def test_examples_come_from_every_layer_of_the_installed_package():
    names = [t.name for t in EXAMPLES]
    assert any(n.startswith("mspackings.workflows._estimators.") for n in names)
    for package in SUBPACKAGES:
        assert any(n.startswith(package + ".") for n in names), package
