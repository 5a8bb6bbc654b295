"""The fluid fitted round solids at build: the lattice's fluid particles
that overlap a solid removed, those of the first layers round it moved onto
curves offset from its surface, and each particle's share of water there
(so that the water's mass is right beside a solid)."""
from __future__ import annotations

import math

import numpy as np

from fsi.config import ConfigError

from fsi.build.geometry import distance_outside_signed, inside_mesh, section_polygon
from fsi.build.geometry import MITRE_LIMIT
from fsi.build.solids import lattice_points, offset_curve_points, overlapping, solid_lattice

#: lattice cells sampled at once by water_shares_2d (2,000 x 400 samples: about 40 MB)
SHARE_CELLS_PER_BATCH = 2000
#: samples taken at once by water_shares_3d (about 25 MB of positions)
SHARE_SAMPLES_PER_BATCH = 1_000_000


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
    fitted = [offset_curve_points(outline, dp, layers, outward=True) for outline in outlines]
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
        outside = distance_outside_signed(mesh, points, reach)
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
        distance[j, ~own] = np.clip(distance_outside_signed(mesh, candidates[~own], reach), 0.0, None)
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
        keep &= distance_outside_signed(mesh, fluid, reach) > reach
    if len(fitted):
        keep[keep] = cKDTree(fitted).query(fluid[keep])[0] >= 0.6 * dp
    points = np.concatenate([fluid[keep], fitted])
    return points, water_shares_3d(points, fluid, solids, dp, within_m=(layers + 1.5) * dp)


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
    depth = np.stack([-distance_outside_signed(mesh, cells, reach) for mesh in solids])   # + inside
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
            water[tested] &= ~inside_mesh(mesh, samples[tested])
        counts += np.bincount(tree.query(samples[water], workers=-1)[1], minlength=len(points))
    shares[near] = counts[near] * (dp / samples_per_dp) ** 3
    return shares
