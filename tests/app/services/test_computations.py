"""app.services.computations: one explicit table of computations, nothing registered on import."""

import ast
from pathlib import Path

import pytest

import app.services as services_pkg
from app.services.computations import COMPUTATIONS, run_task
from app.services.tasks import SYNC_LIMITS, Task


def test_the_table_names_every_kind_of_the_size_rule_and_nothing_else():
    assert set(COMPUTATIONS) == set(SYNC_LIMITS)
    assert all(callable(fn) for fn in COMPUTATIONS.values())


def test_an_unknown_kind_names_the_known_ones():
    with pytest.raises(KeyError, match="root-locus"):
        run_task(Task("no-such-kind", "m", {}, {}))


def test_no_service_module_registers_by_decorator_or_looks_modules_up():
    """The computations are plain functions listed in one table: no decorator fills a registry,
    and no module is found again through importlib."""
    for path in Path(services_pkg.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                names = [ast.unparse(d) for d in node.decorator_list]
                assert not any(n.startswith("computation") for n in names), (path.name, node.name)
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert "importlib" not in mods, path.name


def test_computation_modules_import_the_container_only_for_types():
    """Imports run one way: container -> results -> computations -> analyses/... -> tasks."""
    for name in ("analyses", "simulations", "logs", "validation"):
        tree = ast.parse((Path(services_pkg.__file__).parent / f"{name}.py").read_text())
        top = [n for n in tree.body if isinstance(n, ast.ImportFrom)]
        assert not any(n.module in ("container", "computations", "results") and n.level == 1 for n in top), name
