"""Regenerate the README's dashboard pictures (docs/screenshots/*.png) with the browser tests.

Run: ``python scripts/screenshots.py`` (needs Debian's chromium at /usr/bin/chromium). The browser
tests write into docs/screenshots only when ``TTW_WRITE_SCREENSHOTS=1``, which this script sets.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    env = dict(os.environ, TTW_WRITE_SCREENSHOTS="1")
    sys.exit(subprocess.call([sys.executable, "-m", "pytest", "-q", "-m", "browser", "tests/app/browser",
                              *sys.argv[1:]], cwd=ROOT, env=env))
