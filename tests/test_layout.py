"""The package's layout and dependencies: what the code imports is what
pyproject.toml installs, and the checkout imports the same subpackages as
an install (`python -m pytest` from the repository root)."""
import ast
import os
import subprocess
import sys
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("fsi", "adapters", "scenarios")


def _normalised(name: str) -> str:
    return name.lower().replace("_", "-").replace(".", "-")


def declared_dependencies() -> set[str]:
    tomllib = pytest.importorskip("tomllib")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    names = set()
    for requirement in project["dependencies"]:
        name = requirement.split(";")[0]
        for stop in "<>=!~[ ":
            name = name.split(stop)[0]
        names.add(_normalised(name))
    return names


def imported_top_level_modules() -> dict[str, str]:
    """Every absolute import in the package's sources: module -> a file that imports it."""
    found = {}
    for folder in SOURCES:
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, ast.Import):
                    names = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    found.setdefault(name.split(".")[0], str(path.relative_to(ROOT)))
    return found


def test_every_third_party_import_is_a_declared_dependency():
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not a checkout")
    declared = declared_dependencies()
    providers = packages_distributions()
    missing = []
    for module, where in sorted(imported_top_level_modules().items()):
        if module in sys.stdlib_module_names or module == "fsi":
            continue
        distributions = {_normalised(d) for d in providers.get(module, [])}
        if not distributions & declared:
            missing.append(f"{module} (imported by {where}; installed by {sorted(distributions) or 'nothing'})")
    assert not missing, "imported but not in pyproject.toml's dependencies: " + "; ".join(missing)


def test_a_listed_dependency_that_is_missing_would_be_caught():
    """The check above reads the imports it should: a third-party module
    the code does import, and one it does not."""
    modules = imported_top_level_modules()
    assert {"numpy", "numba", "trimesh", "h5py", "fcl", "pybullet"} <= set(modules)
    assert "pandas" not in modules


def test_the_checkout_imports_the_subpackages_that_an_install_maps_in():
    """From the repository root the checkout's fsi/ shadows an installed
    one; fsi.adapters and fsi.scenarios must still import, from the
    checkout's top-level folders, and the suite's tests that use them must
    collect."""
    if not (ROOT / "adapters" / "__init__.py").is_file():
        pytest.skip("not a checkout")
    environment = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    probe = subprocess.run(
        [sys.executable, "-c", "import fsi, fsi.adapters.builtin, fsi.scenarios.car_park as c; "
         "print(fsi.__file__); print(fsi.adapters.builtin.__file__); print(c.__file__)"],
        cwd=ROOT, env=environment, capture_output=True, text=True, timeout=300)
    assert probe.returncode == 0, probe.stderr
    package, adapter, scenario = (Path(line).resolve() for line in probe.stdout.split())
    assert package == ROOT / "fsi" / "__init__.py"
    assert adapter == ROOT / "adapters" / "builtin.py"
    assert scenario == ROOT / "scenarios" / "car_park.py"
    collected = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
         "tests/test_builtin_adapter.py", "tests/test_ensemble.py"],
        cwd=ROOT, env=environment, capture_output=True, text=True, timeout=300)
    assert collected.returncode == 0, collected.stdout[-3000:] + collected.stderr[-3000:]


def test_every_subpackage_of_the_checkout_is_one_pyproject_installs():
    """A folder of fsi/ with an __init__.py that [tool.setuptools] packages
    does not name is missing from every install (CI caught fsi.sph.gpu so)."""
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not a checkout")
    tomllib = pytest.importorskip("tomllib")
    installed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(path.parent.relative_to(ROOT).parts) for path in (ROOT / "fsi").rglob("__init__.py")}
    assert found, "no subpackage found"
    assert found - installed == set(), f"not installed by pyproject.toml: {sorted(found - installed)}"
