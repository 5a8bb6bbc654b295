"""Geometry from trimesh: mass properties against closed forms, particles,
and clear errors for meshes that cannot be used."""
import math

import numpy as np
import pytest
import shapely
import trimesh

from fsi.build.case import CaseBuilder
from fsi.config import ConfigError, SPHParameters
from fsi.sph.particles import ParticleKind
from fsi.build.geometry import box_mesh, box_prism, cylinder_prism, load_mesh, mass_properties, section_polygon
from fsi.build.solids import fluid_inside, overlapping, solid_particles


def test_box_mass_properties():
    a, b, c, rho = 0.4, 0.2, 0.1, 700.0
    mesh = trimesh.creation.box(extents=(a, b, c))
    mesh.apply_translation((1.0, 2.0, 3.0))
    props = mass_properties(mesh, 3, density_kg_m3=rho)
    m = rho * a * b * c
    assert props.mass_kg == pytest.approx(m, rel=1e-12)
    np.testing.assert_allclose(props.centre_of_mass_m, (1.0, 2.0, 3.0), atol=1e-12)
    np.testing.assert_allclose(props.inertia_kg_m2, np.diag([m * (b * b + c * c), m * (a * a + c * c),
                                                             m * (a * a + b * b)]) / 12, rtol=1e-12, atol=1e-15)


def test_sphere_mass_properties_converge_to_the_closed_form():
    r = 0.3
    mesh = trimesh.creation.icosphere(subdivisions=5, radius=r)
    props = mass_properties(mesh, 3, mass_kg=10.0)
    assert props.mass_kg == 10.0
    np.testing.assert_allclose(np.diag(props.inertia_kg_m2), 0.4 * 10.0 * r * r, rtol=2e-3)


def test_cylinder_mass_properties():
    r, length, rho = 0.1, 0.5, 1200.0
    mesh = trimesh.creation.cylinder(radius=r, height=length, sections=512)   # axis z
    props = mass_properties(mesh, 3, density_kg_m3=rho)
    m = rho * math.pi * r * r * length
    assert props.mass_kg == pytest.approx(m, rel=1e-4)
    np.testing.assert_allclose(np.diag(props.inertia_kg_m2),
                               [m * (3 * r * r + length ** 2) / 12] * 2 + [0.5 * m * r * r], rtol=1e-4)


def test_2d_properties_are_per_metre_of_depth():
    box = mass_properties(box_prism(0.2, 0.1, (0.5, 0.0, 0.3)), 2, density_kg_m3=500.0)
    assert box.mass_kg == pytest.approx(500.0 * 0.02, rel=1e-12)
    assert box.inertia_kg_m2[1, 1] == pytest.approx(box.mass_kg * (0.04 + 0.01) / 12, rel=1e-12)
    disc = mass_properties(cylinder_prism(0.11), 2, density_kg_m3=1000.0)
    assert disc.mass_kg == pytest.approx(1000.0 * math.pi * 0.055 ** 2, rel=1e-3)
    assert disc.inertia_kg_m2[1, 1] == pytest.approx(0.5 * disc.mass_kg * 0.055 ** 2, rel=1e-3)


def test_a_mesh_with_a_hole_is_refused_where_a_volume_is_needed():
    mesh = trimesh.creation.box(extents=(1, 1, 1))
    mesh.update_faces(np.arange(len(mesh.faces)) != 0)
    with pytest.raises(ConfigError, match="not watertight"):
        mass_properties(mesh, 3, density_kg_m3=1000.0)
    with pytest.raises(ConfigError, match="not watertight"):
        solid_particles(mesh, 0.1, 3, 2)


def test_2d_needs_a_prism_along_y():
    with pytest.raises(ConfigError, match="prism"):
        mass_properties(trimesh.creation.icosphere(radius=0.1), 2, density_kg_m3=1000.0)
    with pytest.raises(ConfigError, match="give exactly one"):
        mass_properties(box_prism(0.1, 0.1), 2)


def test_mesh_files_round_trip_and_bad_files_are_named(tmp_path):
    path = tmp_path / "box.stl"
    trimesh.creation.box(extents=(0.3, 0.2, 0.1)).export(path)
    assert mass_properties(load_mesh(path), 3, density_kg_m3=1000.0).mass_kg == pytest.approx(6.0, rel=1e-6)  # STL is float32
    with pytest.raises(ConfigError, match="does not exist"):
        load_mesh(tmp_path / "missing.stl")
    (tmp_path / "empty.stl").write_text("")
    with pytest.raises(ConfigError, match="empty.stl"):
        load_mesh(tmp_path / "empty.stl")


def test_body_particles_lie_inside_in_whole_layers_with_ghosts_on_the_surface():
    dp = 0.01
    points, ghost = solid_particles(box_prism(0.2, 0.1, (0.5, 0.0, 0.3)), dp, 2, layers=3)
    inset = np.minimum.reduce([points[:, 0] - 0.4, 0.6 - points[:, 0], points[:, 2] - 0.25, 0.35 - points[:, 2]])
    assert inset.min() == pytest.approx(0.5 * dp) and inset.max() == pytest.approx(2.5 * dp)
    assert len(points) == 20 * 10 - 14 * 4                       # the lattice minus its core
    np.testing.assert_allclose(np.linalg.norm(ghost, axis=1), 2 * inset, atol=1e-12)
    ring, _ = solid_particles(cylinder_prism(0.1, (0.0, 0.0, 0.0)), dp, 2, layers=1)
    np.testing.assert_allclose(np.hypot(ring[:, 0], ring[:, 2]), 0.05 - 0.5 * dp, rtol=1e-3)
    spacing = np.linalg.norm(np.diff(ring, axis=0), axis=1)
    assert spacing.max() == pytest.approx(dp, rel=0.05)


@pytest.mark.parametrize("dp", [0.004, 0.00306])
def test_a_3d_box_of_fractional_dp_sides_gets_particles_filling_it_about_its_centre_of_mass(dp):
    """The Qiu rising block, 49 x 48 x 24 mm: 12.25 dp along x at dp = 4 mm.
    Its particles lie on a lattice fitted to it (12 cells of 49/12 mm along
    x), half a cell inside each face and symmetric about its centre. A
    lattice of spacing dp from the lower corner put them 0.5 mm off in x, and
    the block tilted 20 degrees as it rose; one centred in the box left them
    up to a spacing inside its faces, and at dp = 3.06 mm their hull (span
    plus a spacing) was 85 % of the block."""
    centre = np.array([0.076, 0.07, 0.016])
    size = np.array([0.049, 0.048, 0.024])
    points, _ = solid_particles(box_mesh(size, centre), dp, 3, layers=None)
    cells = np.floor(size / dp + 0.5)
    spacing = size / cells
    np.testing.assert_allclose(points.mean(axis=0), centre, atol=1e-12)
    np.testing.assert_allclose(points.min(axis=0) - (centre - 0.5 * size), 0.5 * spacing, atol=1e-12)
    np.testing.assert_allclose((centre + 0.5 * size) - points.max(axis=0), 0.5 * spacing, atol=1e-12)
    assert len(points) == np.prod(cells)
    assert np.all(np.abs(spacing / dp - 1.0) < 0.05)


def test_fluid_fills_a_closed_mesh_and_avoids_solids():
    dp = 0.05
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.5)
    fluid = fluid_inside(sphere, dp, 3)
    assert len(fluid) * dp ** 3 == pytest.approx(4 / 3 * math.pi * 0.125, rel=0.03)
    parameters = SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=10.0)
    builder = CaseBuilder(parameters)
    builder.add_fluid_block((0, 0, 0), (0.4, 0, 0.3))
    builder.add_tank((0, 0, 0), (0.4, 0, 0.4))
    disc = cylinder_prism(0.1, (0.2, 0.0, 0.15))
    builder.add_body("disc", disc, density_kg_m3=800.0)
    case = builder.build("disc")
    fluid = case.state.position[case.state.fluid]
    assert not overlapping(disc, fluid, 0.45 * 0.01, dim=2).any()
    removed = 40 * 30 - len(fluid)
    assert removed * 1e-4 == pytest.approx(math.pi * 0.05 ** 2, rel=0.2)


def _tank_around(*meshes, level=0.4):
    """A 2D tank 0.4 m wide filled to `level` with the meshes in it, at dp = 1 cm."""
    builder = CaseBuilder(SPHParameters(dim=2, particle_spacing_m=0.01, sound_speed_m_s=10.0))
    builder.add_fluid_block((0, 0, 0), (0.4, 0, level))
    builder.add_tank((0, 0, 0), (0.4, 0, level + 0.1))
    for i, mesh in enumerate(meshes):
        builder.add_body(f"body{i}", mesh, density_kg_m3=800.0)
    return builder.build("fitted")


def _fluid_around(*meshes, level=0.4):
    """The fluid positions (M, 3) of `_tank_around`."""
    case = _tank_around(*meshes, level=level)
    return case.state.position[case.state.fluid]


def _closest_pair(points) -> float:
    """The least distance between two of the 2D points (x, z)."""
    from scipy.spatial import cKDTree
    return float(cKDTree(points[:, [0, 2]]).query(points[:, [0, 2]], k=2)[0][:, 1].min())


@pytest.mark.parametrize("side, centre", [(0.1, (0.205, 0.205)), (0.105, (0.2, 0.2)), (0.1, (0.2025, 0.2075))])
def test_2d_fluid_meets_a_solid_at_half_a_spacing_wherever_its_outline_lies(side, centre):
    """The first fluid layer lies dp/2 off the outline, as the solid's own
    particles lie dp/2 inside it, and the fluid's volume is what the tank
    holds less the solid's (on the lattice alone the first layer stood up
    to 1.45 dp off, and the fluid was short by that gap)."""
    dp = 0.01
    mesh = box_prism(side, side, (centre[0], 0.0, centre[1]))
    fluid = _fluid_around(mesh)
    outline = section_polygon(mesh)
    points = shapely.points(fluid[:, 0], fluid[:, 2])
    first = shapely.distance(outline, points) < dp
    first_curve = outline.buffer(0.5 * dp, join_style="mitre").exterior     # corners kept square
    assert shapely.distance(first_curve, points[first]).max() < 1e-9
    assert first.sum() == pytest.approx(4 * (side + dp) / dp, abs=4)
    assert len(fluid) * dp * dp == pytest.approx(0.4 * 0.4 - side * side, abs=20 * dp * dp)
    assert _closest_pair(fluid) >= 0.5 * dp


def _turned_box():
    box = box_prism(0.1, 0.06, (0.2, 0.0, 0.2))
    box.apply_transform(trimesh.transformations.rotation_matrix(0.5, [0, 1, 0], [0.2, 0.0, 0.2]))
    return box


@pytest.mark.parametrize("solid, level", [
    (lambda: box_prism(0.1, 0.1, (0.205, 0.0, 0.205)), 0.4),       # dp/2 off the lattice
    (lambda: box_prism(0.105, 0.105, (0.2, 0.0, 0.2)), 0.4),       # sides of 10.5 dp
    (lambda: box_prism(0.105, 0.1, (0.2, 0.0, 0.3)), 0.3),         # through the surface, bottom dp/4 off
    (lambda: cylinder_prism(0.1, (0.2, 0.0, 0.2)), 0.4),
    (_turned_box, 0.4)], ids=["box_off_lattice", "box_of_10.5_dp", "box_through_surface", "cylinder", "turned_box"])
def test_2d_fluid_near_a_solid_weighs_the_water_it_fills(solid, level):
    """The fitted fluid's masses add up to rho0 times the water less the
    solid, to a hair, wherever the points lie; the lattice away from it keeps
    rho0 dp^2. At rho0 dp^2 each, the 10.5 dp box's fluid weighed 16 of them
    too much, and the box through the surface 2.5 (its water a layer short
    or long by a quarter under it)."""
    dp, rho0 = 0.01, 1000.0
    mesh = solid()
    case = _tank_around(mesh, level=level)
    state = case.state
    mass = state.mass[state.fluid].astype(float)
    below = shapely.box(0.0, 0.0, 0.4, level)
    water = 0.4 * level - section_polygon(mesh).intersection(below).area
    assert mass.sum() / rho0 == pytest.approx(water, abs=0.05 * dp * dp)
    position = state.position[state.fluid]
    far = shapely.distance(section_polygon(mesh), shapely.points(position[:, 0], position[:, 2])) > 6 * dp
    np.testing.assert_allclose(mass[far], rho0 * dp * dp, rtol=1e-6)
    assert 0.5 * rho0 * dp * dp < mass.min() and mass.max() < 1.6 * rho0 * dp * dp


def test_2d_fluid_fitted_to_a_floating_body_stays_below_the_free_surface():
    dp = 0.01
    box = box_prism(0.105, 0.1, (0.2, 0.0, 0.3))          # top 5 cm above the 0.3 m level
    fluid = _fluid_around(box, level=0.3)
    assert fluid[:, 2].max() < 0.3
    assert not overlapping(box, fluid, 0.45 * dp, dim=2).any()
    under = fluid[(np.abs(fluid[:, 0] - 0.2) < 0.04) & (fluid[:, 2] < 0.25)]
    assert 0.25 - under[:, 2].max() == pytest.approx(0.5 * dp, abs=1e-9)


def test_2d_fluid_between_two_solids_closer_than_its_layers_is_not_crowded():
    """Two boxes 1.5 dp apart: both fit their first layer dp/2 off, so the
    two layers in the gap would be dp/2 apart; one of them gives way."""
    dp = 0.01
    boxes = [box_prism(0.1, 0.1, (0.1425, 0.0, 0.2)), box_prism(0.1, 0.1, (0.2575, 0.0, 0.2))]
    fluid = _fluid_around(*boxes)
    assert not any(overlapping(box, fluid, 0.45 * dp, dim=2).any() for box in boxes)
    assert _closest_pair(fluid) >= 0.6 * dp
    # the water less the boxes, less at most one column along the gap and on
    # through the fitted layers (3 dp) beyond each of its ends
    column = 0.1 + 2 * 4 * dp
    assert 0.4 * 0.4 - 2 * 0.01 - column * dp <= len(fluid) * dp * dp <= 0.4 * 0.4 - 2 * 0.01


def _tank_around_3d(*meshes, level=0.3, dp=0.02):
    """A 3D tank 0.3 m square filled to `level` with the meshes in it as bodies."""
    builder = CaseBuilder(SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=10.0))
    builder.add_fluid_block((0, 0, 0), (0.3, 0.3, level))
    builder.add_tank((0, 0, 0), (0.3, 0.3, level + 0.1))
    for i, mesh in enumerate(meshes):
        builder.add_body(f"body{i}", mesh, density_kg_m3=800.0)
    return builder.build("fitted3d")


def _turned_box_3d():
    box = box_mesh((0.1, 0.08, 0.06), (0.15, 0.15, 0.15))
    box.apply_transform(trimesh.transformations.rotation_matrix(0.5, [1, 1, 0], [0.15, 0.15, 0.15]))
    return box


def _sphere_3d():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    sphere.apply_translation([0.155, 0.145, 0.15])
    return sphere


@pytest.mark.parametrize("size, centre", [((0.1, 0.1, 0.06), (0.155, 0.155, 0.15)),     # dp/4 off the lattice
                                          ((0.07, 0.09, 0.05), (0.15, 0.15, 0.15))],    # 3.5 x 4.5 x 2.5 dp
                         ids=["box_off_lattice", "box_of_half_dp_sides"])
def test_3d_fluid_meets_a_solid_a_cell_off_its_particles_wherever_it_lies(size, centre):
    """The first fluid layer lies one cell of the solid's fitted lattice off
    its particles, as on the fluid's lattice. With the lattice cut at
    0.45 dp the box of 3.5 x 4.5 x 2.5 dp had fluid 2 dp off it."""
    from scipy.spatial import cKDTree
    dp = 0.02
    case = _tank_around_3d(box_mesh(size, centre))
    state = case.state
    fluid = state.position[state.fluid]
    body = state.position[state.kind == ParticleKind.BODY_BOUNDARY]
    spacing = np.asarray(size) / np.floor(np.asarray(size) / dp + 0.5)
    outer = np.any(np.abs(body - centre) > 0.5 * np.asarray(size) - 0.5 * spacing - 1e-9, axis=1)
    gap = cKDTree(fluid).query(body[outer])[0]
    assert gap.max() <= spacing.max() * (1 + 1e-9)
    assert gap.min() >= spacing.min() * (1 - 1e-9)
    assert cKDTree(fluid).query(fluid, k=2)[0][:, 1].min() >= 0.6 * dp
    assert not overlapping(box_mesh(size, centre), fluid, 0.0).any()


@pytest.mark.parametrize("solid, level", [
    (lambda: box_mesh((0.1, 0.1, 0.06), (0.155, 0.155, 0.15)), 0.3),      # dp/4 off the lattice
    (lambda: box_mesh((0.07, 0.09, 0.05), (0.15, 0.15, 0.15)), 0.3),      # sides of 3.5, 4.5, 2.5 dp
    (lambda: box_mesh((0.1, 0.1, 0.1), (0.15, 0.15, 0.245)), 0.24),       # through the surface, bottom dp/4 off
    (_sphere_3d, 0.3),
    (_turned_box_3d, 0.3)], ids=["box_off_lattice", "box_of_half_dp_sides", "box_through_surface", "sphere",
                                 "turned_box"])
def test_3d_fluid_near_a_solid_weighs_the_water_it_fills(solid, level):
    """As in 2D: the masses add up to rho0 times the water less the solid
    under the level, the lattice away from the solid keeps rho0 dp^3."""
    dp, rho0 = 0.02, 1000.0
    mesh = solid()
    state = _tank_around_3d(mesh, level=level).state
    mass = state.mass[state.fluid].astype(float)
    submerged = mesh.slice_plane([0.0, 0.0, level], [0.0, 0.0, -1.0], cap=True).volume
    assert mass.sum() / rho0 == pytest.approx(0.3 * 0.3 * level - submerged, abs=0.05 * dp ** 3)
    position = state.position[state.fluid]
    far = ~overlapping(mesh, position, 6 * dp)
    np.testing.assert_allclose(mass[far], rho0 * dp ** 3, rtol=1e-6)
    assert 0.4 * rho0 * dp ** 3 < mass.min() and mass.max() < 1.7 * rho0 * dp ** 3
    assert not overlapping(mesh, position, 0.0).any()
