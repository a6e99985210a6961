"""Run every module's docstring Examples as doctests, against the installed package.

Collected this way (rather than ``--doctest-modules`` on ``src/``) so they test whichever promp
is imported, editable or not.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import promp

MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(promp.__path__, prefix="promp.")
    if not m.name.endswith("__main__")
)


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(
        module,
        optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
        verbose=False,
        report=True,
    )
    assert result.failed == 0, f"{result.failed} of {result.attempted} doctests failed in {name}"


def test_modules_have_examples() -> None:
    """The public modules document their use with at least one example."""
    finder = doctest.DocTestFinder()
    with_examples = [
        n for n in MODULES if any(t.examples for t in finder.find(importlib.import_module(n)))
    ]
    assert len(with_examples) >= 15, with_examples
