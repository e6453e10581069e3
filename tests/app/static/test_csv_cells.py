"""The dashboard's CSV export (app/static/js/ui.js) neutralises cells a spreadsheet would run as a
formula (issue 12, 6). Runs the shipped ES module with node (the browser test does the same in
Chromium, through a real download); skipped where node is missing."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

UI = Path(__file__).resolve().parents[3] / "app" / "static" / "js" / "ui.js"
NODE = shutil.which("node")


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_formula_like_text_is_prefixed_and_numbers_are_not():
    script = (f"import {{ toCsv }} from {json.dumps(UI.as_uri())};\n"
              "process.stdout.write(toCsv(['vehicle', 'x'], [['=HYPERLINK(\"http://x\")', -1.5], ['+1', 2],"
              " ['-cmd', -0.25], ['@SUM(A1)', 0], ['\\tTAB', 1], ['plain, with comma', null], ['a-b', NaN]]));")
    out = subprocess.run([NODE, "--input-type=module", "-e", script], capture_output=True, text=True, timeout=30,
                         check=True).stdout
    assert out.splitlines() == [
        "vehicle,x",
        "\"'=HYPERLINK(\"\"http://x\"\")\",-1.5",
        "'+1,2",
        "'-cmd,-0.25",
        "'@SUM(A1),0",
        "'\tTAB,1",
        '"plain, with comma",',
        "a-b,",
    ]
