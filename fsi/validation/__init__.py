"""Validation cases, each comparing a run with experimental data.

Each is registered under the entry-point group `fsi.validation`
(pyproject.toml: NAME = "package.module:FACTORY", a factory taking the
scheme options), as backends are under `fsi.adapters` and scenarios under
`fsi.scenarios`: a package of its own cases registers them the same way.
"""
from __future__ import annotations

from importlib.metadata import entry_points

from fsi.config import ConfigError
from fsi.validation.common import ValidationCase

__all__ = ["GROUP", "ValidationCase", "case_factories", "get_case"]

GROUP = "fsi.validation"


def case_factories() -> dict:
    """name -> factory(**scheme) of every registered case, in the order of their names."""
    return {point.name: point for point in sorted(entry_points(group=GROUP), key=lambda p: p.name)}


def get_case(name: str, dim: int | None = None, **scheme) -> ValidationCase:
    """The case with the scheme options; dim: run a case that is a 3D
    extrusion of a 2D section (ValidationCase.dims) as that section."""
    factories = case_factories()
    if name not in factories:
        raise KeyError(f"unknown validation case {name!r}; known: {', '.join(sorted(factories))}")
    case = factories[name].load()(**scheme)
    if dim is not None and dim != case.dim:
        if dim not in case.dims:
            raise ConfigError(f"validation case {name!r} runs in {case.dim}D only, not {dim}D")
        case = case.in_dimension(dim)
    return case
