"""mDBC ghost nodes of a case's solids (English et al. 2021, fsi.sph.terms.mdbc):
each boundary particle's mirror image through the surface the water meets.

A ghost node stands where the fluid's density is read for its wall particle,
so it must lie where fluid can be. A block standing on a tank's floor has its
lower face on the floor: mirrored through that face, the ghost nodes of its
bottom rows lie inside the floor, read no fluid, and those particles keep rho0
beside a front face under impact pressure. Measured on a 3D dam break against
a box (CaseDambreak's geometry, dp 0.03 m, free slip): fluid squeezed through
the box's front face at exactly the columns whose second particle from the
front mirrored into the floor, sank through the box and leaked into the floor
under it. So a ghost node found inside another fixed solid is buried: a
block's particle then mirrors through its nearest face whose ghost is not, and
any other wall particle (a tank's floor under the block) keeps plain DBC.
"""
from __future__ import annotations

import numpy as np

#: a ghost node closer than this (in dp) to a particle of another fixed solid
#: is inside that solid: inside a solid on the lattice it is about 0 dp from
#: one, on a solid's own lattice (a mesh's, fitted to its bounding box) up to
#: sqrt(3)/2 dp; a ghost in water is at least 1 dp from the walls that bound
#: it, and water fits no gap narrower than 1 dp
BURIED_WITHIN_DP = 0.75


def box_face_offsets(points: np.ndarray, lower, upper, dim: int, skip=(), faces=None) -> tuple[np.ndarray, np.ndarray]:
    """The offsets (M, F, 3) [m] from each particle of a solid box to its
    mirror image through each of its F faces (of `faces`, ((axis, side),
    ...), or all, across the axes not in `skip`), nearest face first, and
    those faces' distances (M, F) [m]."""
    axes = [d for d in ([0, 2] if dim == 2 else [0, 1, 2]) if d not in skip]
    offsets, distances = [], []
    for d in axes:
        for side, face in ((-1, lower[d]), (1, upper[d])):
            if faces is not None and (d, side) not in faces:
                continue
            offset = np.zeros_like(points)
            offset[:, d] = 2.0 * (face - points[:, d])
            offsets.append(offset)
            distances.append(np.abs(points[:, d] - face))
    if not offsets:
        return np.zeros((len(points), 0, 3)), np.zeros((len(points), 0))
    offsets = np.stack(offsets, axis=1)
    distances = np.stack(distances, axis=1)
    # stable: of faces at the same distance, the first in x, y, z order
    order = np.argsort(distances, axis=1, kind="stable")
    return np.take_along_axis(offsets, order[:, :, None], axis=1), np.take_along_axis(distances, order, axis=1)


class SolidOccupancy:
    """The fixed boundary particles of a case, labelled by the solid (chunk)
    each belongs to: `buried(points, solid)` says which points lie inside a
    solid other than `solid`."""

    def __init__(self, solids: list[np.ndarray], dp: float):
        from scipy.spatial import cKDTree       # scipy comes with trimesh's mass properties (pyproject)
        labels = [np.full(len(points), index) for index, points in enumerate(solids)]
        points = np.concatenate(solids) if solids else np.zeros((0, 3))
        self.labels = np.concatenate(labels) if labels else np.zeros(0, dtype=int)
        self.tree = cKDTree(points) if len(points) else None
        self.radius = BURIED_WITHIN_DP * dp

    def buried(self, points: np.ndarray, solid: int) -> np.ndarray:
        if self.tree is None or not len(points):
            return np.zeros(len(points), dtype=bool)
        # the two nearest: a point beside its own solid still finds another solid's particle second
        distance, index = self.tree.query(points, k=2, distance_upper_bound=self.radius)
        found = np.isfinite(distance)
        other = np.zeros_like(found)
        other[found] = self.labels[index[found]] != solid
        return other.any(axis=1)


def unburied_box_ghosts(points, lower, upper, dim, occupancy: SolidOccupancy, solid: int, dp: float, skip=(),
                        faces=None) -> np.ndarray:
    """A block's ghost offsets (M, 3) [m]: a particle as near two faces as
    it is to one (an edge of the block, and every particle of a block two
    particles thick) mirrors through the edge, as a tank's edge particles do,
    so that its normal points out of both faces (the no-penetration
    correction reads it: with the x face's normal alone, fluid came in
    through a 2-particle box's y face at dp 0.05 m); any other particle, or
    one whose edge ghost is buried, through its nearest face whose ghost
    node is not inside another solid; none (plain DBC, zero) where every
    face's is."""
    offsets, distances = box_face_offsets(points, lower, upper, dim, skip, faces)
    candidates = [offsets[:, f] for f in range(offsets.shape[1])]
    if offsets.shape[1] >= 2:
        tie = 1e-6 * dp
        edge = np.abs(distances[:, 1] - distances[:, 0]) < tie
        if offsets.shape[1] >= 3:
            edge &= ~(np.abs(distances[:, 2] - distances[:, 0]) < tie)     # a vertex keeps its nearest face
        # two faces of one axis tie only on a block one particle thick: no edge there
        edge &= np.count_nonzero(offsets[:, 0] + offsets[:, 1], axis=1) == 2
        through_edge = np.where(edge[:, None], offsets[:, 0] + offsets[:, 1], np.nan)
        candidates.insert(0, through_edge)
    chosen = np.zeros_like(points)
    pending = np.ones(len(points), dtype=bool)
    for candidate in candidates:
        rows = np.flatnonzero(pending & np.all(np.isfinite(candidate), axis=1))
        if not len(rows):
            continue
        clear = ~occupancy.buried(points[rows] + candidate[rows], solid)
        chosen[rows[clear]] = candidate[rows[clear]]
        pending[rows[clear]] = False
        if not pending.any():
            break
    return chosen


def unburied_ghosts(ghost: np.ndarray, points: np.ndarray, occupancy: SolidOccupancy, solid: int) -> np.ndarray:
    """Any other wall's ghost offsets (M, 3) [m] with those whose node lies
    inside another solid set to zero (plain DBC)."""
    has_ghost = np.any(ghost != 0.0, axis=1)
    buried = np.zeros(len(points), dtype=bool)
    buried[has_ghost] = occupancy.buried(points[has_ghost] + ghost[has_ghost], solid)
    if not buried.any():
        return ghost
    ghost = ghost.copy()
    ghost[buried] = 0.0
    return ghost


def tank_ghosts_with_crest(wall: np.ndarray, ghost: np.ndarray, crest: float, dp: float) -> np.ndarray:
    """A tank's ghost offsets (M, 3) [m] with its walls' crest as a face:
    water that overtops a wall rests on the crest, and with every particle
    mirrored into the tank nothing there read it (measured: dambreak_box3d,
    free slip, 10 particles sank into the far wall's crest at t 0.99-1.03 s,
    every one of that run's leaks). A wall particle nearer the crest (height
    `crest` [m]) than the tank's inner surface mirrors up through it; one as
    near both, off a single inner face, mirrors through the edge they make,
    as a tank's corner particles do; a particle on the tank's vertical edge
    keeps its corner ghost."""
    to_crest = crest - wall[:, 2]
    to_inside = 0.5 * np.linalg.norm(ghost, axis=1)
    tie = 1e-6 * dp
    has_ghost = to_inside > 0.0
    up = np.zeros_like(ghost)
    up[:, 2] = 2.0 * to_crest
    ghost = ghost.copy()
    nearer_crest = has_ghost & (to_crest < to_inside - tie)
    ghost[nearer_crest] = up[nearer_crest]
    edge = has_ghost & (np.abs(to_crest - to_inside) <= tie) & (np.count_nonzero(ghost, axis=1) == 1)
    ghost[edge] += up[edge]
    return ghost
