"""The README's Python examples run as written (each fenced ``python`` block, in a fresh namespace).

A block that needs a package ttw does not depend on (matplotlib, only for plotting) is skipped when the
package is missing, saying so; ``plt.show`` is replaced by a no-op with the Agg backend.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs(index, capsys):
    code = BLOCKS[index]
    if "matplotlib" in code:
        mpl = pytest.importorskip("matplotlib", reason="the example plots with matplotlib (not a ttw dependency)")
        mpl.use("Agg")
        import matplotlib.pyplot as plt
        plt.show = lambda *a, **k: None
    exec(compile(code, f"README.md python block {index}", "exec"), {"__name__": "__readme__"})
    capsys.readouterr()
