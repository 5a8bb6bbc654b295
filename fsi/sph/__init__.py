"""The fluid: particles and their state, kernels, neighbour search, one
module per physical term (terms/), the rates they sum to, the integrators,
the time step and the guards that watch the state.

The lowest layer above fsi.config: it imports nothing from bodies, building,
the system, running or workflows (tests/test_layout.py reads the imports).
"""
