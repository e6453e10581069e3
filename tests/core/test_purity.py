"""The core is importable without the web stack (STYLE.md: a pure core)."""

import pkgutil
import subprocess
import sys

import ttw_core


def test_core_imports_no_web_or_plotting_modules():
    modules = [m.name for m in pkgutil.walk_packages(ttw_core.__path__, "ttw_core.")]
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in "
        "{'fastapi', 'starlette', 'sqlalchemy', 'alembic', 'plotly', 'matplotlib', 'uvicorn', 'app'})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"ttw_core pulled in: {out.stdout.strip()}"
