"""Shared by the Monte-Carlo tests of the Eq. 9 fit: how many seeds a study runs in the default run and in the
slow set."""

from __future__ import annotations

import pytest


def seed_counts(default: int, full: int):
    """Parametrise a Monte-Carlo test by its number of seeds: ``default`` in the default run, ``full`` (the
    criterion as its docstring states it) in the slow set."""
    return pytest.mark.parametrize("n_seeds", [default, pytest.param(full, marks=pytest.mark.slow)],
                                   ids=[f"{default}_seeds", f"{full}_seeds"])
