"""Finding a scenario: by its registered name, by a file, or by a module.

    car_park                     registered under the entry-point group `fsi.scenarios`
                                 (pyproject.toml: NAME = "package.module:SCENARIO")
    path/to/my_scene.py          a user's file holding a SCENARIO = ScenarioEntry(...)
    my_package.my_scenes:flood   a ScenarioEntry (or a module with a SCENARIO) importable by name

Each comes back as a ScenarioEntry whose `source` is the string that found
it, so that `fsi run --restart` and `fsi ensemble`'s members, in other
processes, find the same scene. The library imports no scene itself:
the shipped ones (fsi.scenarios) are found like anybody's.
"""
from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import sys
from importlib.metadata import entry_points
from pathlib import Path

from fsi.config import ConfigError
from fsi.run.scene import ScenarioEntry

GROUP = "fsi.scenarios"


def _points() -> dict:
    """The entry points of the group by their registered names, none of them loaded."""
    return {point.name: point for point in sorted(entry_points(group=GROUP), key=lambda p: p.name)}


def _loaded(point) -> ScenarioEntry:
    entry = point.load()
    if not isinstance(entry, ScenarioEntry):
        raise ConfigError(f"entry point {point.name!r} of {GROUP} ({point.value}) is not a ScenarioEntry")
    return dataclasses.replace(entry, source=point.name)


def scenario_names() -> list[str]:
    """The registered scenarios' names, without importing any of them."""
    return list(_points())


def scenario_entries() -> dict[str, ScenarioEntry]:
    """Every registered scenario (each module imported), by name, in the order of their names."""
    return {name: _loaded(point) for name, point in _points().items()}


def is_scene_file(text: str) -> bool:
    """Whether a scene's source names a file (rather than MODULE:ATTRIBUTE)."""
    return text.endswith(".py") or ("/" in text and ":" not in text)


def is_scene_source(text: str) -> bool:
    """Whether a command-line name is a file or MODULE:ATTRIBUTE rather than a registered name."""
    return is_scene_file(text) or ":" in text


def get_scenario(name: str) -> ScenarioEntry:
    """A registered scenario, a user's file or MODULE:ATTRIBUTE (see the module's doc)."""
    if is_scene_source(name):
        return load_scenario(name)
    points = _points()
    if name not in points:
        raise KeyError(f"unknown scenario {name!r}; known: {', '.join(points)}")
    return _loaded(points[name])      # that scene's module only


def load_scenario(source: str) -> ScenarioEntry:
    """The ScenarioEntry of a file path or of MODULE:ATTRIBUTE."""
    if is_scene_file(source):
        path = Path(source).expanduser().resolve()
        if not path.is_file():
            raise ConfigError(f"scene file {source!r} does not exist")
        found = _module_from_file(path)
        entry = getattr(found, "SCENARIO", None)
        where = f"{source} has no SCENARIO = ScenarioEntry(...)"
        resolved = str(path)
    else:
        module_name, _, attribute = source.partition(":")
        try:
            found = importlib.import_module(module_name)
        except ImportError as error:
            raise ConfigError(f"cannot import {module_name!r} for scene {source!r}: {error}") from None
        entry = getattr(found, attribute or "SCENARIO", None)
        if entry is not None and not isinstance(entry, ScenarioEntry):
            entry = getattr(entry, "SCENARIO", entry)          # MODULE:SUBMODULE
        where = f"{module_name} has no ScenarioEntry {attribute or 'SCENARIO'!r}"
        resolved = source
    if not isinstance(entry, ScenarioEntry):
        raise ConfigError(where)
    return dataclasses.replace(entry, source=resolved)


def _module_from_file(path: Path):
    """A user's scene file imported as a module of its own name (one per
    path, so that two files called scene.py do not collide)."""
    name = f"fsi_user_scene_{path.stem}_{hashlib.sha1(str(path).encode()).hexdigest()[:8]}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module
