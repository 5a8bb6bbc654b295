"""Contact detection with python-fcl on convex hulls.

Each body (in its body frame) and each static structure (in the world)
enters as convex parts: the hulls of its convex pieces
(fsi.build.geometry.convex_parts: the mesh, or its connected components when each
is convex); a concave piece enters as its hull, hollows filled. For a touching pair fcl's GJK/EPA gives the contact normal
n and the penetration depth d; fcl's mesh-mesh (BVH) depths are not usable
for penalty forces, since coplanar faces report the whole thickness.

The contact manifold is found by face clipping, as in Bullet's polyhedral
contact clipping: of the two faces most nearly facing each other across n
(a hull's face is the polygon of all its coplanar triangles), the one better
aligned with n is the reference face and the other the incident face; the
incident polygon is clipped by the planes through the reference polygon's
edges, and every clipped point below the reference plane is a contact point
with its own depth, the reference face's normal being the contact normal.
At most four points are kept (the deepest, then those spanning the largest
area), so that a face on a face always gets the same number of springs.
Clipping replaced a vertex test (hull corners of either body inside the
other's sides) that lost points whenever two equal faces were turned by a
hair against each other: the stack of three boxes then rocked on the points
left and fell after 3 s."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from fsi.adapters.contact_solve import cross, dot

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

    @property
    def pair(self) -> tuple[int, int]:
        """(first body, second body or -1 for static geometry)."""
        return self.first, -1 if self.second is None else self.second


@dataclass
class _Hull:
    obj: object                  # fcl.CollisionObject
    vertices: np.ndarray         # (V, 3) in the hull's own frame (body frame, or world for statics)
    normals: np.ndarray          # (F, 3) outward unit normals of the hull's planar faces, same frame
    offsets: np.ndarray          # (F,) n . x on each face
    polygons: list               # F arrays of vertex indices, each face's polygon in order around it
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
    points = np.asarray(hull.vertices)
    size = float(np.ptp(points, axis=0).max())
    normals, offsets, polygons = [], [], []
    for normal in np.asarray(hull.face_normals):
        if any(normal @ known > 1.0 - 1e-9 for known in normals):
            continue                                   # a triangle of a face already taken
        offset = float((points @ normal).max())
        on_face = np.flatnonzero(points @ normal > offset - 1e-9 * size)
        polygons.append(on_face[_around(points[on_face], normal)])
        normals.append(normal)
        offsets.append(offset)
    return _Hull(obj, points, np.array(normals), np.array(offsets), polygons, size)


def _around(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Order of coplanar points around their centre (counter-clockwise seen from +normal)."""
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    relative = points - points.mean(axis=0)
    return np.argsort(np.arctan2(relative @ v, relative @ u))


class MeshContacts:
    def __init__(self):
        self._bodies: list[list[_Hull] | None] = []     # each body's convex parts
        self._sizes: list[float] = []
        self._statics: list[_Hull] = []

    def add_body(self, parts: list[tuple[np.ndarray, np.ndarray]] | None) -> None:
        """A body's convex parts, (vertices, faces) each in its body frame;
        None for a body without geometry."""
        if not parts:
            self._bodies.append(None)
            self._sizes.append(1.0)
            return
        self._bodies.append([_hull(vertices, faces) for vertices, faces in parts])
        corners = np.concatenate([vertices for vertices, _ in parts])
        self._sizes.append(float(np.ptp(corners, axis=0).max()))

    def add_static(self, parts: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """A static structure's convex parts, (vertices, faces) each in the world."""
        for vertices, faces in parts:
            hull = _hull(vertices, faces)
            hull.world = hull.placed(np.zeros(3), np.eye(3))
            self._statics.append(hull)

    def size(self, body: int) -> float:
        """The body's largest extent [m] (1 for a body without geometry)."""
        return self._sizes[body]

    @property
    def possible(self) -> bool:
        """Whether any pair could ever touch."""
        meshes = sum(hulls is not None for hulls in self._bodies)
        return meshes >= 2 or (meshes >= 1 and len(self._statics) >= 1)

    def find(self, positions: list[np.ndarray], rotations: list[np.ndarray], skip=frozenset()) -> list[Contact]:
        """Every contact at these poses; bodies whose index is in `skip` take no part."""
        placed = []
        for index, (hulls, position, rotation) in enumerate(zip(self._bodies, positions, rotations)):
            if hulls is None or index in skip:
                placed.append(None)
                continue
            for hull in hulls:
                hull.obj.setTransform(fcl.Transform(rotation, position))
            placed.append([hull.placed(position, rotation) for hull in hulls])
        contacts: list[Contact] = []
        for i, hulls in enumerate(self._bodies):
            if placed[i] is None:
                continue
            for hull, hull_placed in zip(hulls, placed[i]):
                for static in self._statics:
                    contacts += self._pair(static, static.world, None, hull, hull_placed, i)
                for j in range(i + 1, len(self._bodies)):
                    if placed[j] is None:
                        continue
                    for other, other_placed in zip(self._bodies[j], placed[j]):
                        contacts += self._pair(hull, hull_placed, i, other, other_placed, j)
        return _merged(contacts, self._sizes)

    @staticmethod
    def _pair(one: _Hull, one_placed, one_index, two: _Hull, two_placed, two_index) -> list[Contact]:
        """Contacts pushing `two` along +n (fcl's normal points from one to two)."""
        request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=True)
        result = fcl.CollisionResult()
        if not fcl.collide(one.obj, two.obj, request, result) or not result.contacts:
            return []
        hit = result.contacts[0]
        normal = np.asarray(hit.normal, dtype=float)
        length = float(np.linalg.norm(normal))
        if not length > 0:
            return []                 # touching without overlap: fcl gives no direction, and no force is due
        normal /= length
        depth = float(max(hit.penetration_depth, 0.0))
        points, depths, contact_normal = _clipped_patch(one, one_placed, two, two_placed, normal)
        # no point of a face patch lies deeper than the penetration fcl found: one
        # that does comes from faces picked by a normal fcl could not fix (hulls
        # touching with no overlap, where its normal is arbitrary)
        plausible = depths <= 1.05 * depth + 1e-6 * max(one.size, two.size)
        points, depths = points[plausible], depths[plausible]
        if len(points) == 0:
            # edge across edge: no face patch, fcl's own point
            points = np.asarray(hit.pos, dtype=float)[None, :]
            depths, contact_normal = np.array([depth]), normal
        return [Contact(two_index, one_index, p, contact_normal, float(d)) for p, d in zip(points, depths)]


def _clipped_patch(one: _Hull, one_placed, two: _Hull, two_placed, normal: np.ndarray):
    """Contact points (world), their depths (m) and the normal pushing `two`
    away from `one`, from clipping the incident face by the reference face's
    side planes."""
    face_one = int(np.argmax(one_placed[1] @ normal))
    face_two = int(np.argmax(two_placed[1] @ -normal))
    if one_placed[1][face_one] @ normal >= two_placed[1][face_two] @ -normal - 1e-6:
        reference, reference_placed, face, sign = one, one_placed, face_one, 1.0
        incident_polygon = two_placed[0][two.polygons[face_two]]
    else:
        reference, reference_placed, face, sign = two, two_placed, face_two, -1.0
        incident_polygon = one_placed[0][one.polygons[face_one]]
    vertices, normals, offsets = reference_placed
    face_normal = normals[face]
    corners = vertices[reference.polygons[face]]
    patch = clip_to_face(np.ascontiguousarray(incident_polygon, dtype=float),
                         np.ascontiguousarray(corners, dtype=float), np.ascontiguousarray(face_normal, dtype=float))
    if len(patch) == 0:
        return patch, np.zeros(0), face_normal
    depths = offsets[face] - patch @ face_normal
    below = depths > 0
    patch, depths = patch[below], depths[below]
    keep = _four_points(patch, depths)
    # midway between the two surfaces
    return patch[keep] + 0.5 * depths[keep, None] * face_normal, depths[keep], sign * face_normal


@njit(cache=True)
def clip_to_face(polygon, corners, face_normal):
    """The part of a polygon (P, 3), its points in order, inside the side
    planes of the reference face `corners` (K, 3), in order around its
    outward `face_normal` (Sutherland-Hodgman, one side plane at a time)."""
    patch = polygon
    count = corners.shape[0]
    for k in range(count):
        side = cross(corners[(k + 1) % count] - corners[k], face_normal)       # outward
        side /= np.sqrt(dot(side, side))
        patch = _clip(patch, side, dot(side, corners[k]))
        if patch.shape[0] == 0:
            break
    return patch


@njit(cache=True)
def _clip(polygon, normal, offset):
    """The part of a polygon (ordered points) with normal . x <= offset."""
    count = polygon.shape[0]
    kept = np.empty((2 * count, 3))
    found = 0
    for k in range(count):
        here, there = polygon[k], polygon[(k + 1) % count]
        a = dot(normal, here) - offset
        b = dot(normal, there) - offset
        if a <= 0:
            kept[found] = here
            found += 1
        if (a < 0 < b) or (b < 0 < a):
            kept[found] = here + (a / (a - b)) * (there - here)
            found += 1
    return kept[:found].copy()


def _four_points(points: np.ndarray, depths: np.ndarray) -> np.ndarray:
    """Indices of at most four points spanning the patch: the deepest, the one
    farthest from it, and the two farthest from that line on either side."""
    if len(points) <= 4:
        return np.arange(len(points))
    first = int(np.argmax(depths))
    second = int(np.argmax(np.linalg.norm(points - points[first], axis=1)))
    across = np.cross(points[second] - points[first], points - points[first])
    side = across @ across[int(np.argmax(np.linalg.norm(across, axis=1)))]
    return np.array(sorted({first, second, int(np.argmax(side)), int(np.argmin(side))}))


def _merged(contacts: list[Contact], sizes: list[float]) -> list[Contact]:
    """One contact per place and pair of bodies: where two convex parts of a
    body share a corner (a wall standing on a base), both report it, and the
    twin rows would leave the contact solve without a unique answer."""
    kept: list[Contact] = []
    for contact in sorted(contacts, key=lambda c: -c.depth):
        radius = 1e-3 * sizes[contact.first]
        if not any(other.pair == contact.pair and np.linalg.norm(other.point - contact.point) <= radius for other in kept):
            kept.append(contact)
    return kept

