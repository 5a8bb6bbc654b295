"""Geometry with trimesh: meshes in, particles and mass properties out.

A 2D run (x-z plane) takes a body as a prism along y, cut at y = 0: its
particles are the lattice points of that section, and its mass properties
are the prism's divided by its depth, so per metre of depth. The helpers
`box_prism` and `cylinder_prism` make such prisms; they are deep compared to
their section so that the closest surface point of a section point is never
on an end cap.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fsi.bodies.types import MassProperties
from fsi.config import ConfigError

try:
    import trimesh
except ImportError as error:      # pragma: no cover - trimesh is a hard dependency
    raise ImportError("fsi.build.geometry needs trimesh: pip install trimesh") from error


def load_mesh(path) -> "trimesh.Trimesh":
    """An STL/OBJ/PLY... file as one triangle mesh; a clear error for a missing,
    unreadable or empty file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"mesh file {str(path)!r} does not exist")
    try:
        loaded = trimesh.load(path, force="mesh")
    except Exception as error:     # trimesh raises many types for bad files
        raise ConfigError(f"mesh file {str(path)!r} could not be read: {error}") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ConfigError(f"mesh file {str(path)!r} holds no triangles")
    return loaded


def _prism_depth(*section_sizes: float) -> float:
    return 4.0 * max(section_sizes)


def box_mesh(extents_m, centre_m=(0.0, 0.0, 0.0)) -> "trimesh.Trimesh":
    """A 3D box of the given extents (x, y, z) centred at centre_m."""
    _positive(**{f"extent {axis}": float(extent) for axis, extent in zip("xyz", extents_m)})
    mesh = trimesh.creation.box(extents=tuple(float(extent) for extent in extents_m))
    mesh.apply_translation(np.asarray(centre_m, dtype=float))
    return mesh


def box_prism(width_m: float, height_m: float, centre_m=(0.0, 0.0, 0.0)) -> "trimesh.Trimesh":
    """A rectangle of width (x) by height (z) as a 2D body: a prism along y."""
    _positive(width=width_m, height=height_m)
    return box_mesh((width_m, _prism_depth(width_m, height_m), height_m), centre_m)


def polygon_prism(vertices_xz, centre_offset_m=(0.0, 0.0, 0.0)) -> "trimesh.Trimesh":
    """A simple polygon in the x-z plane (vertices (x, z) in order, convex or
    not: a car's side profile, a breakwater's section) as a 2D body or
    structure: a prism along y, moved by centre_offset_m."""
    return polygons_prism([vertices_xz], centre_offset_m)


def polygons_prism(polygons_xz, centre_offset_m=(0.0, 0.0, 0.0)) -> "trimesh.Trimesh":
    """Several disjoint polygons in the x-z plane (a layer of armour blocks)
    as one 2D structure: prisms along y of one common depth."""
    from shapely.geometry import Polygon
    shapes = [Polygon(np.asarray(vertices, dtype=float)) for vertices in polygons_xz]
    for shape, vertices in zip(shapes, polygons_xz):
        if not shape.is_valid or shape.area <= 0:
            raise ConfigError(f"polygon {np.asarray(vertices).tolist()} is not a simple polygon with an area")
    bounds = np.array([shape.bounds for shape in shapes])
    depth = _prism_depth(bounds[:, 2].max() - bounds[:, 0].min(), bounds[:, 3].max() - bounds[:, 1].min())
    prisms = [trimesh.creation.extrude_polygon(shape, depth) for shape in shapes]
    mesh = trimesh.util.concatenate(prisms) if len(prisms) > 1 else prisms[0]
    # extruded along z; turn so that the polygons' second coordinate is z and the depth runs along y
    mesh.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1.0, 0.0, 0.0]))
    mesh.apply_translation(np.array([0.0, 0.5 * depth, 0.0]) + np.asarray(centre_offset_m, dtype=float))
    return mesh


def cylinder_prism(diameter_m: float, centre_m=(0.0, 0.0, 0.0), sections: int = 256) -> "trimesh.Trimesh":
    """A circle of the given diameter in the x-z plane as a 2D body: a cylinder along y."""
    _positive(diameter=diameter_m)
    mesh = trimesh.creation.cylinder(radius=0.5 * diameter_m, height=_prism_depth(diameter_m), sections=sections)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1.0, 0.0, 0.0]))
    mesh.apply_translation(np.asarray(centre_m, dtype=float))
    return mesh


def convex_parts(mesh) -> tuple[list, str]:
    """The convex pieces a contact model can collide exactly, and what they
    are: the mesh itself if it is convex; its connected components if it is
    made of several and each is convex (a structure or a body built of boxes,
    a layer of armour blocks); none for a concave piece, which a backend must
    hull or decompose."""
    if mesh.is_convex:
        return [mesh], "convex hull"
    components = mesh.split(only_watertight=False)
    if len(components) > 1 and all(component.is_convex for component in components):
        return list(components), f"{len(components)} convex parts (its connected components)"
    return [], "concave"


#: offset curves keep their corners sharp up to this ratio (shapely's mitre limit)
MITRE_LIMIT = 10.0


def _positive(**values: float) -> None:
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{name} must be positive, got {value!r}")


def require_volume(mesh, what: str = "mesh") -> None:
    """A mesh that must enclose a volume: watertight, consistently wound, positive volume."""
    if not mesh.is_watertight:
        raise ConfigError(f"{what} is not watertight (it has holes or open edges), so it encloses no volume; "
                          "repair it (e.g. trimesh.repair.fill_holes) or close it in the CAD tool")
    if not mesh.is_winding_consistent or mesh.volume <= 0:
        raise ConfigError(f"{what} has inconsistent or inverted face winding (volume {mesh.volume:.3g}); "
                          "fix its normals (trimesh.repair.fix_normals)")


def section_depth_2d(mesh, what: str = "mesh") -> float:
    """Depth along y of a mesh used as a 2D body; checks it is a prism along y
    that crosses y = 0 and is deep enough for its section."""
    (x0, y0, z0), (x1, y1, z1) = mesh.bounds
    depth = y1 - y0
    if not (y0 < 0.0 < y1):
        raise ConfigError(f"{what} does not cross the plane y = 0 that a 2D run lives in")
    if depth < 2.0 * max(x1 - x0, z1 - z0):
        raise ConfigError(f"{what} is {depth:.3g} m deep along y but {max(x1 - x0, z1 - z0):.3g} m across: "
                          "a 2D body is a prism along y at least twice as deep as it is wide "
                          "(use fsi.build.geometry.box_prism / cylinder_prism)")
    section = mesh.section(plane_origin=[0.0, 0.0, 0.0], plane_normal=[0.0, 1.0, 0.0])
    area = section.to_2D()[0].area if section is not None else 0.0
    if not math.isclose(area * depth, mesh.volume, rel_tol=0.01):
        raise ConfigError(f"{what} is not a prism along y: section area x depth = {area * depth:.4g} m^3 "
                          f"but volume = {mesh.volume:.4g} m^3")
    return depth


def mass_properties(mesh, dim: int, density_kg_m3: float | None = None, mass_kg: float | None = None,
                    what: str = "body") -> MassProperties:
    """Mass, centre of mass and inertia about it (world axes) of a solid of
    uniform density; give the density or the total mass. In 2D per metre of depth."""
    if (density_kg_m3 is None) == (mass_kg is None):
        raise ConfigError(f"{what}: give exactly one of density_kg_m3 and mass_kg")
    require_volume(mesh, what)
    depth = section_depth_2d(mesh, what) if dim == 2 else 1.0
    volume = mesh.volume / depth
    if density_kg_m3 is None:
        _positive(mass_kg=mass_kg)
        density_kg_m3 = mass_kg / volume
    _positive(density_kg_m3=density_kg_m3)
    properties = mesh.mass_properties      # for unit density
    centre = np.array(properties["center_mass"], dtype=float)
    inertia = np.array(properties["inertia"], dtype=float) * density_kg_m3 / depth
    if dim == 2:
        centre[1] = 0.0
        inertia[0, 1] = inertia[1, 0] = inertia[1, 2] = inertia[2, 1] = 0.0
    return MassProperties(mass_kg=density_kg_m3 * volume, centre_of_mass_m=centre, inertia_kg_m2=inertia)


def lattice_points(lower, upper, spacing, dim: int, origin=None) -> np.ndarray:
    """(M, 3) lattice points origin + (k + 1/2) spacing inside the box [lower,
    upper] (y = 0 in 2D); spacing [m] one number or one per axis. origin None:
    the lattice centred in the box, so that opposite faces are inset alike
    (spacing/2 where an extent is a whole number of spacings, up to a spacing
    otherwise)."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    spacing = np.broadcast_to(np.asarray(spacing, dtype=float), (3,))
    if origin is None:
        extent = upper - lower
        origin = lower + 0.5 * (extent - np.floor(extent / spacing + 1e-9) * spacing)
    else:
        origin = np.asarray(origin, dtype=float)
    axes = []
    for d in range(3):
        if dim == 2 and d == 1:
            axes.append(np.zeros(1))
            continue
        first = math.floor((lower[d] - origin[d]) / spacing[d]) - 1
        last = math.ceil((upper[d] - origin[d]) / spacing[d]) + 1
        values = origin[d] + (np.arange(first, last) + 0.5) * spacing[d]
        axes.append(values[(values >= lower[d]) & (values <= upper[d])])
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def solid_lattice(mesh, dp: float) -> tuple[np.ndarray, np.ndarray]:
    """3D: the lattice a solid's particles lie on, fitted to its bounding box:
    along each axis n = extent / dp rounded (at least 1) cells of extent / n,
    so that the cells tile the box: a box's particles lie half a cell inside
    each face, and its fluid's first layer half a cell outside
    (`fluid_fitted_to_solids_3d`).
    Returns (origin: the box's lower corner, spacing (3,) [m]).

    Why not a lattice of spacing dp: where an extent is not a whole number of
    dp its particles' hull is smaller than the body (the rising block's
    49 x 48 x 24 mm at dp = 3.06 mm: 85 % of its volume)."""
    lower, upper = mesh.bounds
    extent = upper - lower
    cells = np.maximum(1, np.floor(extent / dp + 0.5))
    return np.asarray(lower, dtype=float), extent / cells


def solid_particle_volume(mesh, dp: float, dim: int) -> float:
    """[m^dim] the volume (area in 2D) one of a solid's particles stands
    for: dp^2 along the 2D outline's curves, its lattice cell in 3D."""
    return dp ** 2 if dim == 2 else float(np.prod(solid_lattice(mesh, dp)[1]))


def signed_distance(mesh, points: np.ndarray) -> np.ndarray:
    """Distance [m] from each point to the surface, positive inside."""
    if len(points) == 0:
        return np.zeros(0)
    return trimesh.proximity.signed_distance(mesh, points)


def section_polygon(mesh, what: str = "mesh"):
    """The y = 0 section of a 2D body's prism as a shapely polygon in (x, z)."""
    import shapely
    section_depth_2d(mesh, what)
    section = mesh.section(plane_origin=[0.0, 0.0, 0.0], plane_normal=[0.0, 1.0, 0.0])
    polygon = shapely.Polygon()
    for curve in section.discrete:
        # nested closed curves alternate between outline and hole
        polygon = polygon.symmetric_difference(shapely.Polygon(curve[:, [0, 2]]))
    return polygon


def solid_particles(mesh, dp: float, dim: int, layers: int | None,
                    what: str = "body") -> tuple[np.ndarray, np.ndarray]:
    """Boundary particles of a solid, `layers` dp deep inside its surface (the
    whole solid when layers is None), and each one's ghost offset (to its
    mirror image through the nearest surface point, for mDBC).

    2D: on curves offset (k + 1/2) dp inside the section outline, spaced dp
    along each curve, so a curved body's particle surface lies where its
    outline is (a lattice would put some particles almost on the outline and
    so make the body look bigger). For a rectangle of whole-dp sides this is
    the lattice. 3D: the points inside the mesh of the lattice fitted to its
    bounding box (`solid_lattice`); the fluid's first layers around it
    continue that lattice (`fluid_fitted_to_solids_3d`).
    Returns (points (M, 3), ghost_offsets (M, 3))."""
    require_volume(mesh, what)
    if dim == 2:
        outline = section_polygon(mesh, what)
        points = _offset_curve_points(outline, dp, layers)
        if len(points) == 0:
            raise ConfigError(f"{what} is thinner than dp = {dp} m: no particle fits inside it")
        closest = _closest_on_outline(outline, points)
        return points, 2.0 * (closest - points)
    lower, upper = mesh.bounds
    origin, spacing = solid_lattice(mesh, dp)
    candidates = lattice_points(lower, upper, spacing, dim, origin)
    inside = candidates[mesh.contains(candidates)] if len(candidates) else candidates
    if len(inside) == 0:
        raise ConfigError(f"{what} is thinner than dp = {dp} m: no lattice point lies inside it")
    closest, distance, _ = trimesh.proximity.closest_point(mesh, inside)
    keep = np.ones(len(inside), dtype=bool) if layers is None else distance < layers * dp
    points = inside[keep]
    return points, 2.0 * (closest[keep] - points)


def _offset_curve_points(polygon, dp: float, layers: int | None, outward: bool = False) -> np.ndarray:
    """Points spaced dp along the curves (k + 1/2) dp inside the outline
    (outside it when outward), k < layers (all that fit when None)."""
    import shapely
    rows = []
    k = 0
    side = 1.0 if outward else -1.0
    while layers is None or k < layers:
        offset = polygon.buffer(side * (k + 0.5) * dp, join_style="mitre", mitre_limit=MITRE_LIMIT)
        if offset.is_empty:
            break
        for part in getattr(offset, "geoms", [offset]):
            for ring in [part.exterior, *part.interiors]:
                count = int(round(ring.length / dp))
                if count < 1:
                    continue
                where = shapely.line_interpolate_point(ring, np.arange(count) * ring.length / count)
                xz = shapely.get_coordinates(where)
                rows.append(np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]]))
        k += 1
    return np.concatenate(rows) if rows else np.zeros((0, 3))


def fluid_fitted_to_solids_2d(fluid: np.ndarray, solids: list, walls: np.ndarray, dp: float,
                              layers: int) -> tuple[np.ndarray, np.ndarray]:
    """2D: the fluid lattice points `fluid` (M, 3) with the first `layers`
    layers around each solid put on curves (k + 1/2) dp outside its outline,
    as the solid's own particles lie on curves inside it.

    Why: a solid's particles follow its outline wherever it lies, the fluid
    starts on a lattice, and a lattice point closer than dp/2 to the outline
    has to go. Where the outline falls between lattice lines the first fluid
    layer then stands up to 1.45 dp off it instead of dp/2; the gap holds
    (DBC and mDBC alike) and the solid acts larger by it: a fixed 10 x 10 dp
    box submerged dp/2 off the lattice felt 1.18-1.25 rho g V with DBC and
    1.13-1.18 with mDBC. With the fitted layers it feels 0.98-1.02 rho g V,
    as on the lattice (docs/validation.md).

    The lattice points within `layers` dp of a solid (the same mitred offset)
    give way to the fitted points; a fitted point is kept where the fluid was
    (inside the cell of a lattice point given: not above the free surface,
    not through a tank wall), where this solid is the nearest one, and no
    closer than 3/4 dp to the `walls` particles (M', 3) or 0.6 dp to another
    fitted point. The mismatch of the two arrangements lies `layers` dp out,
    inside the fluid.

    Returns the new fluid points (M'', 3) and the water area each one stands
    for (M'',) m^2 (per metre of depth), which sets its mass: dp^2 on the
    lattice, its share of the water (`water_shares_2d`) within 1.5 dp of the
    band. Why: where a face parallel to the lattice lines misses them by a
    fraction of dp, the band's `layers` layers of fitted points fill a
    fraction more or less than `layers` spacings of water. At dp^2 each, the
    water under a box held at its floating draft weighed that fraction of a
    layer too much or too little, and the box felt 0.959 (bottom dp/4 below
    a lattice line) or 1.039 (dp/4 above) of rho g B draft; with the shares
    0.996 and 0.998."""
    import shapely
    from scipy.spatial import cKDTree
    if not solids or len(fluid) == 0:
        return fluid, np.full(len(fluid), dp * dp)
    outlines = [section_polygon(mesh) for mesh in solids]
    band = layers * dp
    keep = np.ones(len(fluid), dtype=bool)
    for outline in outlines:
        grown = outline.buffer(band, join_style="mitre", mitre_limit=MITRE_LIMIT)
        keep &= ~shapely.contains_xy(grown, fluid[:, 0], fluid[:, 2])
    fitted = [_offset_curve_points(outline, dp, layers, outward=True) for outline in outlines]
    candidates = np.concatenate(fitted)
    owner = np.concatenate([np.full(len(points), j) for j, points in enumerate(fitted)])
    xz = shapely.points(candidates[:, 0], candidates[:, 2])
    distance = np.stack([shapely.distance(outline, xz) for outline in outlines])
    accept = (np.argmin(distance, axis=0) == owner) & (distance.min(axis=0) >= 0.45 * dp)
    accept &= _in_fluid_cells(candidates, fluid, dp, axes=(0, 2))
    if len(walls):
        accept &= cKDTree(walls).query(candidates)[0] >= 0.75 * dp
    candidates = candidates[accept]
    points = np.concatenate([fluid[keep], candidates[~_crowded(candidates, 0.6 * dp)]])
    return points, water_shares_2d(points, fluid, outlines, dp, within_m=(layers + 1.5) * dp)


def _in_fluid_cells(points: np.ndarray, fluid: np.ndarray, dp: float, axes) -> np.ndarray:
    """Mask of the points inside the dp-cell of one of the lattice points
    `fluid`, a hair's breadth to either side along each of `axes`: a point on
    a face between two fluid cells is in, one on the free surface or a tank
    wall's face is not."""
    from scipy.spatial import cKDTree
    cells = cKDTree(fluid)
    inside = np.ones(len(points), dtype=bool)
    for axis in axes:
        for side in (-1.0, 1.0):
            nudged = points.copy()
            nudged[:, axis] += side * 1e-6 * dp
            inside &= cells.query(nudged, p=np.inf)[0] <= 0.5 * dp * (1.0 + 1e-9)
    return inside


def _crowded(points: np.ndarray, distance_m: float) -> np.ndarray:
    """Mask of the points that give way: of two closer than distance_m, the
    later one (unless the earlier has given way already)."""
    from scipy.spatial import cKDTree
    crowded = np.zeros(len(points), dtype=bool)
    for a, b in sorted(cKDTree(points).query_pairs(distance_m)):
        if not crowded[a]:
            crowded[b] = True
    return crowded


#: lattice cells sampled at once by water_shares_2d (2,000 x 400 samples: about 40 MB)
SHARE_CELLS_PER_BATCH = 2000
#: samples taken at once by water_shares_3d (about 25 MB of positions)
SHARE_SAMPLES_PER_BATCH = 1_000_000


def water_shares_2d(points: np.ndarray, lattice: np.ndarray, outlines: list, dp: float,
                    within_m: float, samples_per_dp: int = 20) -> np.ndarray:
    """(M,) m^2: the water area each of the 2D fluid `points` (M, 3) stands
    for. A point within `within_m` of an outline gets its Voronoi cell among
    the points, clipped to the water: the cells of the `lattice` points
    (L, 3), which tile the water as laid out, less the solids' `outlines`.
    The others keep dp^2, their lattice cell. The shares of the points near
    the solids thus add up to the water there, however the points lie.

    The cells are measured by sampling the water `samples_per_dp` times per
    spacing along each axis and giving each sample to its nearest point
    (to 1/400 of a cell at the default; polygon overlays of the lattice's
    cocircular Voronoi cells proved fragile)."""
    import shapely
    from scipy.spatial import cKDTree
    shares = np.full(len(points), dp * dp)
    solid = shapely.union_all(outlines)
    # mitred, as the fitted band is: its corners reach further out
    near = shapely.contains_xy(solid.buffer(within_m, join_style="mitre", mitre_limit=MITRE_LIMIT),
                               points[:, 0], points[:, 2])
    if not near.any():
        return shares
    # two spacings beyond the points that get a share: their cells are whole
    sampled = solid.buffer(within_m + 2 * dp, join_style="mitre", mitre_limit=MITRE_LIMIT)
    cells = lattice[shapely.contains_xy(sampled, lattice[:, 0], lattice[:, 2])][:, [0, 2]]
    # a cell counted once where two fluid blocks overlap
    _, first = np.unique(np.round(cells / dp * 1e6).astype(np.int64), axis=0, return_index=True)
    cells = cells[np.sort(first)]
    offsets = ((np.arange(samples_per_dp) + 0.5) / samples_per_dp - 0.5) * dp
    grid = np.stack(np.meshgrid(offsets, offsets), axis=-1).reshape(-1, 2)
    tree = cKDTree(points[:, [0, 2]])
    counts = np.zeros(len(points), dtype=np.int64)
    for start in range(0, len(cells), SHARE_CELLS_PER_BATCH):      # memory bounded for scenes of many solids
        samples = (cells[start:start + SHARE_CELLS_PER_BATCH, None, :] + grid[None, :, :]).reshape(-1, 2)
        samples = samples[~shapely.contains_xy(solid, samples[:, 0], samples[:, 1])]
        counts += np.bincount(tree.query(samples)[1], minlength=len(points))
    shares[near] = counts[near] * (dp / samples_per_dp) ** 2
    return shares


def fluid_fitted_to_solids_3d(fluid: np.ndarray, solids: list, walls: np.ndarray, wall_solid: np.ndarray,
                              dp: float, layers: int) -> tuple[np.ndarray, np.ndarray]:
    """3D: the fluid lattice points `fluid` (M, 3) with those within `layers`
    dp of a solid (meshes `solids`) replaced by that solid's own lattice
    (`solid_lattice`) continued outside it, so that its first fluid layer
    lies one of its cells off its particles wherever it stands.

    Why: with the fluid's lattice points cut at 0.45 dp, a solid whose faces
    miss the fluid's lattice had its first fluid layer up to 1.45 dp off
    them, and the gap held. A box held still under water felt 1.12 rho g V
    dp/2 off the lattice in x and y, and 1.44 at 10.5 x 10.5 x 6.5 dp;
    fitted, 0.99 and 1.01.

    A fitted point is kept where it lies outside its solid and within
    (layers - 1/2) dp of it, where the fluid was (inside the cell of a
    lattice point given: not above the free surface, not through a tank
    wall), where this solid is the nearest, no closer than 3/4 dp to a
    particle of the `walls` (M', 3) other than its own solid's (`wall_solid`
    (M',): the index into `solids` of each wall particle's solid, -1 for
    none) and no closer than 0.6 dp to a fitted point kept before it. The
    lattice points give way within that reach, and beyond it where a fitted
    point is closer than 0.6 dp: on a face the two arrangements then meet
    about a spacing apart, and at edges and corners, where the reach is
    rounded and the fitted layers are not, the lattice fills the rest.

    Returns the new fluid points (M'', 3) and the water volume each stands
    for (M'',) m^3 (`water_shares_3d`: dp^3 on the lattice, its share of the
    water within 1.5 dp of the band): where the two lattices meet, and where
    a face misses the fluid's lattice by a fraction of dp, the points at
    rho0 dp^3 each would weigh more or less than the water they fill, as in
    2D (`fluid_fitted_to_solids_2d`)."""
    from scipy.spatial import cKDTree
    volume = dp ** 3
    if not solids or len(fluid) == 0:
        return fluid, np.full(len(fluid), volume)
    reach = (layers - 0.5) * dp + 1e-6 * dp        # the fitted layers' outer limit
    candidates, owner, own_distance = [], [], []
    for j, mesh in enumerate(solids):
        origin, spacing = solid_lattice(mesh, dp)
        lower, upper = mesh.bounds
        points = lattice_points(lower - reach, upper + reach, spacing, 3, origin)
        outside = _distance_outside_signed(mesh, points, reach)
        within = (outside > 0.0) & (outside <= reach)
        candidates.append(points[within])
        owner.append(np.full(np.count_nonzero(within), j))
        own_distance.append(outside[within])
    candidates, owner, own_distance = np.concatenate(candidates), np.concatenate(owner), np.concatenate(own_distance)
    # (solids, candidates): each candidate's distance to every solid; to its own, as measured above
    distance = np.empty((len(solids), len(candidates)))
    for j, mesh in enumerate(solids):
        own = owner == j
        distance[j, own] = own_distance[own]
        distance[j, ~own] = np.clip(_distance_outside_signed(mesh, candidates[~own], reach), 0.0, None)
    accept = (np.argmin(distance, axis=0) == owner) & _in_fluid_cells(candidates, fluid, dp, axes=(0, 1, 2))
    if len(walls):
        near_walls = cKDTree(walls).query_ball_point(candidates, 0.75 * dp)
        accept &= np.array([all(wall_solid[k] == j for k in near) for near, j in zip(near_walls, owner)],
                           dtype=bool)
    candidates = candidates[accept]
    fitted = candidates[~_crowded(candidates, 0.6 * dp)]
    # the lattice gives way inside the fitted layers' reach, and beyond it
    # wherever a fitted point is closer than 0.6 dp: at a solid's edges and
    # corners the reach is rounded where the fitted layers are not
    keep = np.ones(len(fluid), dtype=bool)
    for mesh in solids:
        keep &= _distance_outside_signed(mesh, fluid, reach) > reach
    if len(fitted):
        keep[keep] = cKDTree(fitted).query(fluid[keep])[0] >= 0.6 * dp
    points = np.concatenate([fluid[keep], fitted])
    return points, water_shares_3d(points, fluid, solids, dp, within_m=(layers + 1.5) * dp)


def _distance_outside_signed(mesh, points: np.ndarray, reach_m: float) -> np.ndarray:
    """Signed distance [m] of each point from the solid's surface, positive
    outside; +inf beyond reach_m of its bounding box (not computed there)."""
    result = np.full(len(points), np.inf)
    lower, upper = mesh.bounds
    near = np.flatnonzero(np.all((points >= lower - reach_m) & (points <= upper + reach_m), axis=1))
    result[near] = -signed_distance(mesh, points[near])
    return result


def _inside(mesh, points: np.ndarray) -> np.ndarray:
    """Mask of the points inside the closed mesh: by the faces' planes of its
    convex parts (`convex_parts`: a box, a cylinder, a structure of boxes),
    by ray tests where it is concave (slow: about 30,000 points a second);
    only points within its bounding box are tested."""
    result = np.zeros(len(points), dtype=bool)
    lower, upper = mesh.bounds
    box = np.flatnonzero(np.all((points >= lower) & (points <= upper), axis=1))
    if len(box) == 0:
        return result
    parts, _ = convex_parts(mesh)
    if not parts:
        result[box] = mesh.contains(points[box])
        return result
    for part in parts:
        normals = part.face_normals
        planes = np.unique(np.round(np.column_stack(
            [normals, np.einsum("ij,ij->i", normals, part.triangles[:, 0])]), 12), axis=0)
        for start in range(0, len(box), 100_000):
            chunk = box[start:start + 100_000]
            result[chunk] |= np.all(points[chunk] @ planes[:, :3].T <= planes[:, 3], axis=1)
    return result


def water_shares_3d(points: np.ndarray, lattice: np.ndarray, solids: list, dp: float,
                    within_m: float, samples_per_dp: int = 8) -> np.ndarray:
    """(M,) m^3: the water volume each of the 3D fluid `points` (M, 3) stands
    for; as `water_shares_2d`, with the solids as meshes and the cells
    sampled samples_per_dp^3 times (512 at the default: a share to about
    1/100 of a cell where a Voronoi face crosses it). Only the samples of
    cells that a solid's surface may cross are tested against it."""
    from scipy.spatial import cKDTree
    shares = np.full(len(points), dp ** 3)
    near = np.zeros(len(points), dtype=bool)
    for mesh in solids:
        near |= overlapping(mesh, points, within_m)
    if not near.any():
        return shares
    # the cells within reach of the points that get a share, a spacing beyond
    # them (their Voronoi cells end about dp/2 out), each cell once where two
    # fluid blocks overlap
    _, first = np.unique(np.round(lattice / dp * 1e6).astype(np.int64), axis=0, return_index=True)
    cells = lattice[np.sort(first)]
    reach = within_m + dp
    depth = np.stack([-_distance_outside_signed(mesh, cells, reach) for mesh in solids])   # + inside
    half_diagonal = 0.5 * math.sqrt(3.0) * dp
    cells_reached = (depth > -reach).any(axis=0) & ~(depth > half_diagonal).any(axis=0)
    crossed = np.abs(depth[:, cells_reached]) <= half_diagonal        # (solids, cells): may cross
    cells = cells[cells_reached]
    offsets = ((np.arange(samples_per_dp) + 0.5) / samples_per_dp - 0.5) * dp
    grid = np.stack(np.meshgrid(offsets, offsets, offsets), axis=-1).reshape(-1, 3)
    tree = cKDTree(points)
    counts = np.zeros(len(points), dtype=np.int64)
    batch = max(1, SHARE_SAMPLES_PER_BATCH // len(grid))
    for start in range(0, len(cells), batch):       # memory bounded for scenes of many solids
        part = slice(start, start + batch)
        samples = (cells[part, None, :] + grid[None, :, :]).reshape(-1, 3)
        water = np.ones(len(samples), dtype=bool)
        for j, mesh in enumerate(solids):
            tested = np.repeat(crossed[j, part], len(grid))
            water[tested] &= ~_inside(mesh, samples[tested])
        counts += np.bincount(tree.query(samples[water], workers=-1)[1], minlength=len(points))
    shares[near] = counts[near] * (dp / samples_per_dp) ** 3
    return shares


def _closest_on_outline(polygon, points: np.ndarray) -> np.ndarray:
    import shapely
    lines = shapely.shortest_line(shapely.points(points[:, 0], points[:, 2]), polygon.boundary)
    ends = shapely.get_coordinates(shapely.get_point(lines, 1))
    return np.column_stack([ends[:, 0], np.zeros(len(ends)), ends[:, 1]])


def fluid_inside(mesh, dp: float, dim: int, origin=None, what: str = "fluid volume") -> np.ndarray:
    """Fluid particles filling a closed mesh: the lattice points inside it."""
    require_volume(mesh, what)
    if dim == 2:
        section_depth_2d(mesh, what)
    lower, upper = mesh.bounds
    candidates = lattice_points(lower, upper, dp, dim, origin)
    points = candidates[mesh.contains(candidates)]
    if len(points) == 0:
        raise ConfigError(f"{what} is thinner than dp = {dp} m: no lattice point lies inside it")
    return points


def overlapping(mesh, points: np.ndarray, clearance_m: float, dim: int = 3) -> np.ndarray:
    """Mask of the points inside the solid or closer than `clearance_m` to it
    (fluid there would sit on the solid's particles)."""
    if dim == 3:
        return _distance_outside_signed(mesh, points, clearance_m) < clearance_m
    import shapely
    result = np.zeros(len(points), dtype=bool)
    lower, upper = mesh.bounds
    near = np.flatnonzero(np.all((points >= lower - clearance_m) & (points <= upper + clearance_m), axis=1))
    if len(near) == 0:
        return result
    polygon = section_polygon(mesh)
    x, z = points[near][:, 0], points[near][:, 2]
    # strictly inside, or within the clearance of the outline (distance is 0 inside)
    result[near] = shapely.contains_xy(polygon, x, z) | (shapely.distance(polygon, shapely.points(x, z)) < clearance_m)
    return result
