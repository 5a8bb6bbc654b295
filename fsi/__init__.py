"""fsi: weakly compressible SPH coupled to rigid bodies.

Two subpackages live outside this folder, at the top of the repository as
the design asks: `adapters/` (the rigid-body backends) and `scenarios/` (the
seed's scenes). An install maps them in as `fsi.adapters` and
`fsi.scenarios` (pyproject.toml's package-dir). Imported from a checkout
instead (`python -m pytest` or an editor run from the repository root puts
the checkout's `fsi/` first on the path), the finder below maps the same two
names onto those folders, so that both ways import one and the same code.
"""
from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_OUTSIDE = ("adapters", "scenarios")


class _CheckoutSubpackages(importlib.abc.MetaPathFinder):
    """Finds fsi.adapters and fsi.scenarios (and their modules) in the
    checkout's top-level folders; installed, they sit inside fsi/ and this
    finder is never registered."""

    def __init__(self, root: Path):
        self.root = root

    def find_spec(self, fullname, path=None, target=None):
        parts = fullname.split(".")
        if len(parts) < 2 or parts[0] != __name__ or parts[1] not in _OUTSIDE:
            return None
        folder = self.root.joinpath(*parts[1:-1])
        return importlib.machinery.PathFinder.find_spec(fullname, [str(folder)])


def _register_checkout_finder() -> None:
    root = _HERE.parent
    if all((_HERE / name).is_dir() for name in _OUTSIDE):
        return                                    # installed: the subpackages are here
    if not all((root / name / "__init__.py").is_file() for name in _OUTSIDE):
        return
    if not any(isinstance(finder, _CheckoutSubpackages) for finder in sys.meta_path):
        sys.meta_path.insert(0, _CheckoutSubpackages(root))


_register_checkout_finder()
