"""The doctests of every ttw_core module (issue 13: they are documentation that must stay true).

Each module with an example (``>>> ``) is found by walking the package, so a new example is run
without being listed here; a module without one is not collected.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

import ttw_core

MODULES = sorted(
    m.name for m in pkgutil.walk_packages(ttw_core.__path__, "ttw_core.")
    if ">>> " in (Path(ttw_core.__path__[0]).parent / (m.name.replace(".", "/") + ("/__init__.py" if m.ispkg else ".py"))
                  ).read_text(encoding="utf-8"))


def test_the_walk_finds_the_modules_with_examples():
    assert len(MODULES) >= 15 and "ttw_core.stability" in MODULES and "ttw_core.models.registry" in MODULES


@pytest.mark.parametrize("module", MODULES)
def test_doctests(module):
    mod = importlib.import_module(module)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    for test in doctest.DocTestFinder().find(mod, module):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.attempted > 0, f"{module}: no example ran"
    assert result.failed == 0, f"{module}: {result.failed} of {result.attempted} examples failed (output above)"
