"""The seed paper's scenarios, installed as fsi.scenarios and registered
under the entry-point group `fsi.scenarios` (pyproject.toml): each module
holds a frozen config, a `build(config) -> fsi.run.scene.Scene` and a
SCENARIO entry, and runs as `fsi run NAME` or `python scenarios/NAME.py`.
A scene file of your own is written the same way and runs as
`fsi run path/to/scene.py`."""
