"""Before any test is collected, the fsi under test must import with its
dependencies. Where it does not (`pytest` from a Python that fsi was not
installed into: a shell in which the clone's `.venv` is not activated, or no
install yet), one line says which Python lacks what and how to fix it,
instead of an import error for every test file."""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _missing_module() -> str | None:
    """The module that fsi's core fails to import for, or None."""
    try:
        import fsi.system  # noqa: F401  the package and the dependencies of its compiled core
    except ImportError as error:
        return error.name or str(error)
    return None


def _fix() -> str:
    venv = ROOT / ".venv"
    if (venv / "bin" / "python").exists() and Path(sys.prefix).resolve() != venv.resolve():
        return f"activate the environment it was installed into first: . {venv}/bin/activate"
    return 'install it into this Python first: pip install ".[test]" (the README)'


def pytest_configure(config):
    missing = _missing_module()
    if missing is not None:
        raise pytest.UsageError(f"fsi's tests cannot import {missing!r} with {sys.executable}; {_fix()}")
