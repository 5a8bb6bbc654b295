"""Rigid-body backends by name. Backends register under the entry-point group
`fsi.adapters` (see pyproject.toml), so fsi never imports one directly and a
third-party backend plugs in the same way."""
from __future__ import annotations

from importlib.metadata import entry_points

from fsi.bodies.types import RigidBodyAdapter, require_protocol
from fsi.config import ConfigError

DEFAULT_BACKEND = "builtin"


def available_backends() -> dict:
    return {entry.name: entry for entry in entry_points(group="fsi.adapters")}


def make_adapter(name: str, gravity_m_s2=(0.0, 0.0, -9.81), **options) -> RigidBodyAdapter:
    """A fresh backend instance; a clear error for an unknown name or a backend
    whose library is not installed."""
    backends = available_backends()
    if name not in backends:
        raise ConfigError(f"unknown rigid-body backend {name!r}; available: {', '.join(sorted(backends)) or 'none'}"
                          " (is fsi installed with pip?)")
    try:
        factory = backends[name].load()
    except ImportError as error:
        raise ConfigError(f"backend {name!r} cannot be used: {error}") from None
    adapter = factory(gravity_m_s2=gravity_m_s2, **options)
    require_protocol(adapter)
    return adapter


def check_backend(name: str) -> None:
    """Refuse, before any compute, a backend name that is unknown or whose
    library is not installed, without making one (a PyBullet backend opens
    a physics client)."""
    backends = available_backends()
    if name not in backends:
        raise ConfigError(f"unknown rigid-body backend {name!r}; available: {', '.join(sorted(backends)) or 'none'}"
                          " (is fsi installed with pip?)")
    try:
        backends[name].load()
    except ImportError as error:
        raise ConfigError(f"backend {name!r} cannot be used: {error}") from None
