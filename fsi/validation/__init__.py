"""Validation cases, each comparing a run with experimental data."""
from __future__ import annotations

from fsi.config import ConfigError
from fsi.validation.common import ValidationCase, ValidationResult
from fsi.validation.adapter_swap import AdapterSwap
from fsi.validation.cylinder_entry import CylinderEntry
from fsi.validation.dambreak2d import DamBreak2D
from fsi.validation.dambreak3d import DamBreak3D
from fsi.validation.floating_box2d import FloatingBox2D
from fsi.validation.hydrostatic import Hydrostatic, HydrostaticConfig
from fsi.validation.lobovsky2d import Lobovsky2D
from fsi.validation.qiu2017 import BlockSinking, BuoyantBlockRising

__all__ = ["CASES", "DamBreak2D", "DamBreak3D", "FloatingBox2D", "Hydrostatic", "HydrostaticConfig", "Lobovsky2D",
           "ValidationCase", "ValidationResult", "get_case"]

CASES = {
    "dambreak2d": DamBreak2D,
    "hydrostatic2d": lambda **scheme: Hydrostatic(HydrostaticConfig(dim=2), **scheme),
    "hydrostatic3d": lambda **scheme: Hydrostatic(HydrostaticConfig(dim=3, end_time_s=5.0), **scheme),
    "lobovsky2d": Lobovsky2D,
    "dambreak3d": DamBreak3D,
    "floating_box2d": FloatingBox2D,
    "buoyant_block_rising": BuoyantBlockRising,
    "block_sinking": BlockSinking,
    "cylinder_entry": CylinderEntry,
    "adapter_swap": AdapterSwap,
}


def get_case(name: str, dim: int | None = None, **scheme) -> ValidationCase:
    """The case with the scheme options; dim: run a case that is a 3D
    extrusion of a 2D section (ValidationCase.dims) as that section."""
    try:
        factory = CASES[name]
    except KeyError:
        raise KeyError(f"unknown validation case {name!r}; known: {', '.join(sorted(CASES))}") from None
    case = factory(**scheme)
    if dim is not None and dim != case.dim:
        if dim not in case.dims:
            raise ConfigError(f"validation case {name!r} runs in {case.dim}D only, not {dim}D")
        case = case.in_dimension(dim)
    return case
