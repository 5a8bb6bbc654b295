"""Particle state: a struct of arrays, one row per particle.

Every array has the particle index as its first axis. Positions and
velocities always carry three components; a 2D run keeps y = 0.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np
from numba import njit


class ParticleKind(IntEnum):
    FLUID = 0
    FIXED_BOUNDARY = 1     # DBC wall that never moves
    MOVING_BOUNDARY = 2    # DBC wall with prescribed motion (gate, piston)
    BODY_BOUNDARY = 3      # DBC particles of a body moved by the fluid
    BUFFER = 4             # an inlet's or outlet's buffer (fsi.sph.open_boundary): values imposed or extrapolated


NO_GROUP = -1

#: the relative error of storing a velocity, density or rate in single precision
SINGLE_ROUNDOFF = float(np.finfo(np.float32).eps) / 2

#: the dtype of every ParticleState array (see its docstring for why)
FIELD_DTYPES = {"position": np.float64, "velocity": np.float32, "density": np.float32, "mass": np.float32,
                "kind": np.int8, "group": np.int32, "reference_position": np.float64,
                "velocity_previous": np.float32, "density_previous": np.float32, "ghost_offset": np.float64,
                "identity": np.int32}


@dataclass
class ParticleState:
    """Time-varying particle data.

    position            (N, 3) float64 m
    velocity            (N, 3) float32 m/s
    density             (N,)   float32 kg/m^3
    mass                (N,)   float32 kg (per metre of depth in 2D)
    kind                (N,)   int8, a ParticleKind
    group               (N,)   int32, moving-boundary or body index, NO_GROUP otherwise
    reference_position  (N, 3) m, position at t = 0 (moving boundaries follow it);
                        (0, 3) in a case without moving groups (no bodies, no
                        prescribed motion), which never reads it
    velocity_previous   (N, 3) float32 m/s, v at step n-1 (Verlet)
    density_previous    (N,)   float32 kg/m^3, rho at step n-1 (Verlet)
    ghost_offset        (N, 3) m, boundary particles: from the particle to its
                        ghost node, its mirror image across the wall surface
                        (mDBC); zero for fluid; (0, 3) with plain DBC walls,
                        which never read it
    identity            (N,)   int32, the particle's index at t = 0: rows are
                        reordered for locality, so tracers and output follow this

    Precision is DualSPHysics's: positions in double, because a particle's
    step is a small increment on a large coordinate; velocity, density, their
    Verlet history and mass in single, as the rates are (fsi.sph.rates.Rates):
    48 bytes per particle less. Kernels read them into double arithmetic and
    store the result; NumPy code that sums products of them casts to double
    first. The validation metrics are unchanged (docs/performance.md).
    """

    position: np.ndarray
    velocity: np.ndarray
    density: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    group: np.ndarray
    reference_position: np.ndarray
    velocity_previous: np.ndarray
    density_previous: np.ndarray
    ghost_offset: np.ndarray
    identity: np.ndarray

    def __post_init__(self):
        #: counts the reorderings and removals of rows (permute, keep): an
        #: index of rows built from this state holds while it is unchanged
        self.row_revision = 0

    @classmethod
    def from_arrays(cls, position, velocity, density, mass, kind, group=None,
                    ghost_offset=None, reference_positions: bool = True) -> "ParticleState":
        """ghost_offset None: zero offsets for every particle; an empty (0, 3)
        array: none kept (DBC). reference_positions False: none kept (no
        moving groups). A 1e6-particle 3D case saves 48 B per particle."""
        position = np.array(position, dtype=FIELD_DTYPES["position"]).reshape(-1, 3)
        n = len(position)
        velocity = np.array(velocity, dtype=FIELD_DTYPES["velocity"]).reshape(n, 3)
        # np.array copies: a broadcast view is read-only
        density = np.array(np.broadcast_to(density, (n,)), dtype=FIELD_DTYPES["density"])
        mass = np.array(np.broadcast_to(mass, (n,)), dtype=FIELD_DTYPES["mass"])
        kind = np.array(np.broadcast_to(kind, (n,)), dtype=FIELD_DTYPES["kind"])
        group = np.array(np.broadcast_to(NO_GROUP if group is None else group, (n,)), dtype=FIELD_DTYPES["group"])
        return cls(position=position, velocity=velocity, density=density, mass=mass,
                   kind=kind, group=group,
                   reference_position=position.copy() if reference_positions else np.zeros((0, 3)),
                   velocity_previous=velocity.copy(), density_previous=density.copy(),
                   ghost_offset=np.zeros((n, 3)) if ghost_offset is None
                   else np.array(ghost_offset, dtype=FIELD_DTYPES["ghost_offset"]).reshape(-1 if len(ghost_offset) else 0, 3),
                   identity=np.arange(n, dtype=FIELD_DTYPES["identity"]))

    @property
    def count(self) -> int:
        return len(self.position)

    def forces(self, acceleration: np.ndarray, members: np.ndarray) -> np.ndarray:
        """(M, 3) float64 N: mass x acceleration (a force per unit mass, fsi.sph.rates.Rates)
        of the particles `members` selects, in double, since both are stored in
        single and these forces are summed over many particles."""
        return self.mass[members, None].astype(np.float64) * acceleration[members]

    @property
    def fluid(self) -> np.ndarray:
        return self.kind == ParticleKind.FLUID

    def _arrays(self):
        return [(f.name, getattr(self, f.name)) for f in fields(self)]

    def rows_mark(self) -> tuple:
        """A mark of this state's rows as they are numbered now, for an index
        built from them (kept with the index: it holds the state)."""
        return self, self.row_revision

    def same_rows(self, mark: tuple | None) -> bool:
        """Whether `mark` (rows_mark) is this state's, with its rows numbered
        as they were then: no permute or keep since, so an index built then holds."""
        return mark is not None and mark[0] is self and mark[1] == self.row_revision

    def permute(self, order: np.ndarray) -> None:
        """Row i becomes row order[i] of every per-particle array (the
        optional ones left empty stay empty). A full permutation is applied in
        place, without a copy of the largest array (24 B per particle at a
        re-sort); a shorter `order` selects rows into new arrays."""
        count = self.count
        self.row_revision += 1
        in_place = len(order) == count
        visited = np.empty(count if in_place else 0, dtype=np.bool_)
        for name, array in self._arrays():
            if len(array) != count:
                continue
            if in_place and array.flags.c_contiguous:      # (a reshape of any other would be a copy)
                visited[:] = False
                _permute_rows_in_place(array.reshape(count, -1), order, visited)
            else:
                setattr(self, name, np.ascontiguousarray(array[order]))

    def append(self, rows: dict[str, np.ndarray]) -> None:
        """New particles after the last row: `rows` gives each array's rows
        (an optional array kept empty stays empty, and needs none)."""
        count = self.count
        self.row_revision += 1
        for name, array in self._arrays():
            if len(array) == count:
                setattr(self, name, np.concatenate([array, np.asarray(rows[name], dtype=array.dtype)]))

    def mass_of(self, rows) -> float:
        """The mass [kg; kg/m in 2D] of the particles `rows` (indices or a
        mask), summed in double precision."""
        return float(self.mass[rows].astype(np.float64).sum())

    def keep(self, mask: np.ndarray) -> None:
        """Drop the particles where mask is False."""
        self.permute(np.flatnonzero(mask))

    def copy(self) -> "ParticleState":
        return ParticleState(**{name: array.copy() for name, array in self._arrays()})


@njit(cache=True)
def _permute_rows_in_place(rows, order, visited):
    """rows[i] <- rows[order[i]] for a permutation `order`, one cycle at a time
    (each cycle's first row is held aside while the others move up)."""
    held = np.empty(rows.shape[1], dtype=rows.dtype)
    for start in range(rows.shape[0]):
        if visited[start]:
            continue
        held[:] = rows[start]
        i = start
        while True:
            visited[i] = True
            source = order[i]
            if source == start:
                rows[i] = held
                break
            rows[i] = rows[source]
            i = source
