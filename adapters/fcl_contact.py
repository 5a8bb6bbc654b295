"""Contact detection with python-fcl on convex hulls.

Each body's mesh (in its body frame) and each static mesh (in the world)
enters as its convex hull (split concave statics into convex parts, one
add_static each). For a touching pair fcl's GJK/EPA gives the contact normal
n and the penetration depth d; fcl's mesh-mesh (BVH) depths are not usable
for penalty forces, since coplanar faces report the whole thickness. The
contact manifold (several points, so that a box rests on a face instead of
rocking on one point) is then the hull vertices of either body that lie in
the penetration slab of depth d across n and inside the other hull's
sides, each with its own depth, one per place (coincident corners merged)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

try:
    import fcl
except ImportError as error:     # pragma: no cover - python-fcl is a dependency
    raise ImportError("the built-in backend's contact needs python-fcl: pip install python-fcl") from error


@dataclass(frozen=True)
class Contact:
    """first: body index pushed along +normal; second: body index pushed
    along -normal, or None for static geometry. point (3,) m, world;
    normal (3,) unit, world; depth m (>= 0)."""

    first: int
    second: int | None
    point: np.ndarray
    normal: np.ndarray
    depth: float


@dataclass
class _Hull:
    obj: object                  # fcl.CollisionObject
    vertices: np.ndarray         # (V, 3) in the hull's own frame (body frame, or world for statics)
    normals: np.ndarray          # (F, 3) outward face normals, same frame
    offsets: np.ndarray          # (F,) n . x on each face
    size: float
    world: tuple | None = None   # statics: (vertices, normals, offsets) in the world, computed once

    def placed(self, position, rotation):
        return (self.vertices @ rotation.T + position, self.normals @ rotation.T,
                self.offsets + self.normals @ rotation.T @ position)


def _hull(vertices: np.ndarray, faces: np.ndarray) -> _Hull:
    import trimesh
    hull = trimesh.Trimesh(vertices, faces, process=True).convex_hull
    flat = np.hstack([np.full((len(hull.faces), 1), 3), hull.faces]).ravel()
    obj = fcl.CollisionObject(fcl.Convex(hull.vertices, len(hull.faces), flat), fcl.Transform())
    normals = np.asarray(hull.face_normals)
    offsets = np.einsum("ij,ij->i", normals, hull.vertices[hull.faces[:, 0]])
    return _Hull(obj, np.asarray(hull.vertices), normals, offsets, float(np.ptp(hull.vertices, axis=0).max()))


class MeshContacts:
    def __init__(self):
        self._bodies: list[_Hull | None] = []
        self._statics: list[_Hull] = []

    def add_body(self, vertices_body: np.ndarray | None, faces: np.ndarray | None) -> None:
        """A body's mesh in its body frame; None for a body without geometry."""
        self._bodies.append(None if vertices_body is None else _hull(vertices_body, faces))

    def add_static(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        hull = _hull(vertices, faces)
        hull.world = hull.placed(np.zeros(3), np.eye(3))
        self._statics.append(hull)

    def size(self, body: int) -> float:
        hull = self._bodies[body]
        return hull.size if hull is not None else 1.0

    @property
    def possible(self) -> bool:
        """Whether any pair could ever touch."""
        meshes = sum(hull is not None for hull in self._bodies)
        return meshes >= 2 or (meshes >= 1 and len(self._statics) >= 1)

    def find(self, positions: list[np.ndarray], rotations: list[np.ndarray], skip=frozenset()) -> list[Contact]:
        """Every contact at these poses; bodies whose index is in `skip` take no part."""
        placed = []
        for index, (hull, position, rotation) in enumerate(zip(self._bodies, positions, rotations)):
            if hull is None or index in skip:
                placed.append(None)
                continue
            hull.obj.setTransform(fcl.Transform(rotation, position))
            placed.append(hull.placed(position, rotation))
        contacts: list[Contact] = []
        for i, hull in enumerate(self._bodies):
            if placed[i] is None:
                continue
            for static in self._statics:
                contacts += self._pair(static, static.world, None, hull, placed[i], i)
            for j in range(i + 1, len(self._bodies)):
                if placed[j] is not None:
                    contacts += self._pair(hull, placed[i], i, self._bodies[j], placed[j], j)
        return contacts

    @staticmethod
    def _pair(one: _Hull, one_placed, one_index, two: _Hull, two_placed, two_index) -> list[Contact]:
        """Contacts pushing `two` along +n (fcl's normal points from one to two)."""
        request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=True)
        result = fcl.CollisionResult()
        if not fcl.collide(one.obj, two.obj, request, result) or not result.contacts:
            return []
        hit = result.contacts[0]
        normal = np.asarray(hit.normal, dtype=float)
        normal /= np.linalg.norm(normal)
        depth = float(max(hit.penetration_depth, 0.0))
        tolerance = 1e-6 * max(one.size, two.size) + 1e-3 * depth
        points, depths = [], []
        # vertices of `two` in the slab, inside the sides of `one`, and the reverse
        for (vertices, _, _), (_, other_normals, other_offsets), sign in (
                (two_placed, one_placed, 1.0), (one_placed, two_placed, -1.0)):
            along = sign * (vertices @ normal)
            extreme = along.min()
            in_slab = along <= extreme + depth + tolerance
            sides = np.abs(other_normals @ normal) < 0.9
            inside = np.all(other_offsets[sides] - vertices @ other_normals[sides].T >= -tolerance, axis=1)
            keep = in_slab & inside
            points.append(vertices[keep])
            depths.append(depth - (along[keep] - extreme))
        points = np.concatenate(points)
        depths = np.concatenate(depths)
        keep = depths > 0
        if not keep.any():
            points, depths = np.asarray(hit.pos, dtype=float)[None, :], np.array([depth])
        else:
            points, depths = _merge(points[keep], depths[keep], 0.01 * min(one.size, two.size) + 2.0 * depth)
        return [Contact(two_index, one_index, p, normal, float(d)) for p, d in zip(points, depths)]


def _merge(points: np.ndarray, depths: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """One contact per place: the corners of two equal faces come from both
    bodies' vertex lists and would count twice."""
    kept_points, kept_depths = [], []
    for point, depth in sorted(zip(points, depths), key=lambda item: -item[1]):
        if all(np.linalg.norm(point - other) > radius for other in kept_points):
            kept_points.append(point)
            kept_depths.append(depth)
    return np.array(kept_points), np.array(kept_depths)
