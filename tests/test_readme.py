"""The README's examples run as written.

* every fenced ``python`` block, in a fresh namespace (a block that needs a package ttw does not depend on,
  matplotlib, is skipped when it is missing, saying so; ``plt.show`` is a no-op with the Agg backend);
* every ``ttw`` command in a fenced shell block (``bash``, ``sh``, ``console``, ``shell``) and in inline code
  (`` `ttw mode-shapes --speed 60` ``), with ``[optional]`` parts of a synopsis left out: the study commands
  in-process through :func:`app.cli.main` (exit status 0, something printed), in a scratch directory holding
  ``run.csv`` (the shipped example log) and a scratch data directory; ``ttw serve`` as a real process
  that must answer ``GET /api/v1/health`` and is then stopped. ``pip install`` and ``pytest`` in the same
  blocks are not run (CI runs them itself).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
TEXT = README.read_text(encoding="utf-8")
BLOCKS = re.findall(r"```python\n(.*?)```", TEXT, flags=re.S)
SHELL_BLOCKS = re.findall(r"```(?:bash|sh|shell|console)\n(.*?)```", TEXT, flags=re.S)
#: Seconds ``ttw serve`` may take to answer /health on a loaded 2-core machine.
SERVE_TIMEOUT_S = 90


def _commands() -> list[str]:
    """Every ``ttw ...`` command of the README, once, in the order it first appears."""
    found: list[str] = []
    for block in SHELL_BLOCKS:
        for line in block.splitlines():
            line = line.split(" #", 1)[0].strip().removeprefix("$ ")
            for part in re.split(r"\s*(?:&&|;|\|\|)\s*", line):
                if part.startswith("ttw "):
                    found.append(part)
    text_outside_blocks = re.sub(r"```.*?```", "", TEXT, flags=re.S)
    found += re.findall(r"`(ttw [^`]+)`", text_outside_blocks)
    out: list[str] = []
    for cmd in found:
        cmd = re.sub(r"\s*\[[^\]]*\]", "", cmd).strip()  # a synopsis' optional parts
        if cmd not in out:
            out.append(cmd)
    return out


COMMANDS = _commands()
STUDY_COMMANDS = [c for c in COMMANDS if not c.startswith("ttw serve")]
#: ``ttw serve`` once per distinct set of flags; a command whose flags another one extends is covered by it.
SERVE_COMMANDS = [c for c in COMMANDS if c.startswith("ttw serve")
                  and not any(o != c and o.startswith(c + " ") for o in COMMANDS)]


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 3


def test_the_readme_has_cli_examples():
    # The issue-14 examples, which exited 2 before the CLI had a default vehicle.
    assert {"ttw mode-shapes --speed 60", "ttw simulate --speed 65"} <= set(COMMANDS)
    assert SERVE_COMMANDS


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


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A working directory with ``run.csv`` (the shipped example log) and a data directory of its own."""
    from ttw_core.io import example_log_path

    shutil.copy(example_log_path(), tmp_path / "run.csv")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TTW_DATA_DIR", str(tmp_path / "data"))
    from app.core.config import get_settings

    get_settings.cache_clear()
    yield tmp_path
    get_settings.cache_clear()


@pytest.mark.parametrize("command", STUDY_COMMANDS)
def test_readme_cli_command_runs(command, scratch, capsys):
    from app.cli import main

    status = main(shlex.split(command)[1:])
    out, err = capsys.readouterr()
    assert status == 0, f"{command!r} exited {status}: {err}"
    assert out.strip(), f"{command!r} printed nothing"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("command", SERVE_COMMANDS)
def test_readme_serve_command_starts(command, tmp_path):
    port = _free_port()
    root = str(README.parent)
    env = {**os.environ, "TTW_DATA_DIR": str(tmp_path / "data"), "TTW_JOB_PROCESSES": "false",
           "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
    argv = [sys.executable, "-m", "app.cli", *shlex.split(command)[1:], "--host", "127.0.0.1", "--port", str(port)]
    proc = subprocess.Popen(argv, env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + SERVE_TIMEOUT_S
        while True:
            assert proc.poll() is None, f"{command!r} exited {proc.returncode}: {proc.stderr.read().decode()[-2000:]}"
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/health", timeout=2) as r:
                    assert r.status == 200
                    break
            except OSError:
                assert time.monotonic() < deadline, f"{command!r}: no answer on /health within {SERVE_TIMEOUT_S} s"
                time.sleep(0.3)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:  # pragma: no cover
            proc.kill()
            proc.wait()
