"""Rigid bodies: their types (state, force, each field's frame and units)
and the protocol a backend implements (types), the backend registry
(backends), the coupling that places boundary particles from body states and
sums the fluid's wrenches (coupling), prescribed motions and wavemakers
(motion, waves) and quaternion arithmetic (rotation).

Above fsi.sph; below building, the system and running.
"""
