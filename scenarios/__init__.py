"""The seed paper's scenarios, installed as fsi.scenarios: each module holds a
frozen config, a `build(config) -> fsi.run.scene.Scene` and a SCENARIO entry, and
runs as `python scenarios/NAME.py` or `fsi run NAME`."""
