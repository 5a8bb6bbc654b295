"""The instruments read what the particles say: the free surface, the load on
a structure, tracers that follow their particle, gaps between bodies."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import RunControl, SPHParameters
from fsi.build.geometry import box_prism
from fsi.run.measurements import BodyGaps, StructureLoad, SurfaceGauges, Tracers
from fsi.sph.neighbors import CellList
from fsi.system import Simulation

RHO, G = 1000.0, 9.81


def _cells(simulation):
    return CellList.build(simulation.state.position, simulation.parameters.support_radius_m)


def test_gauges_find_the_still_water_surface_and_a_dry_line_reads_nan():
    dp, depth = 0.01, 0.2
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.5, 0, depth)).add_tank((0, 0, 0), (0.8, 0, 0.5)).build("t")
    simulation = Simulation(case)
    gauges = SurfaceGauges("g", [[0.1, 0.0], [0.25, 0.0], [0.7, 0.0]], 0.0, 0.45)
    row = gauges.sample(simulation, _cells(simulation))
    # the wet fraction reaches one half where the kernel's support is half in the water: at the surface
    np.testing.assert_allclose(row["elevation_m"][:2], depth, atol=0.25 * dp)
    assert np.isnan(row["elevation_m"][2]) and row["depth_m"][2] == 0.0
    headline = gauges.headline({k: v[None] for k, v in row.items()})
    assert headline["g_max_depth_m"] == pytest.approx(depth, abs=0.25 * dp)


def test_gauges_read_a_stirred_surface_at_its_mean_level():
    """The top layer moved up and down by up to 0.2 dp (zero mean): the
    gauges' mean reads the still level within 0.02 dp. The highest particle
    near a line + dp/2, which floating_box2d read before, was 0.06-0.14 dp
    high on such surfaces."""
    dp, depth = 0.01, 0.2
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.5, 0, depth)).add_tank((0, 0, 0), (0.5, 0, 0.5)).build("t")
    state = case.state
    top = state.fluid & (state.position[:, 2] > depth - dp)
    stir = np.random.default_rng(1).uniform(-0.2, 0.2, top.sum()) * dp
    state.position[top, 2] += stir - stir.mean()
    simulation = Simulation(case)
    lines = np.arange(0.1, 0.4, dp)
    gauges = SurfaceGauges("g", np.stack([lines, np.zeros_like(lines)], axis=1), 0.0, 0.45)
    elevation = gauges.sample(simulation, _cells(simulation))["elevation_m"]
    assert np.mean(elevation) == pytest.approx(depth, abs=0.02 * dp)


def test_the_load_on_a_wall_of_still_water_is_hydrostatic():
    """A named block closing a tank of still water takes rho g H^2 / 2 per metre
    (DBC walls read the pressure a fraction of dp off: a few per cent)."""
    dp, depth = 0.005, 0.1
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=15.0)
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.2, 0, depth)).add_tank((0, 0, 0), (0.3, 0, 0.15))
    builder.add_boundary_block((0.2, 0, 0), (0.2 + 4 * dp, 0, 0.15), name="gate")
    simulation = Simulation(builder.build("gate"))
    load = StructureLoad("gate_load", "gate", moment_point_m=(0.2, 0.0, 0.0))
    simulation.run(RunControl(end_time_s=0.1))
    row = load.sample(simulation, _cells(simulation))
    expected = 0.5 * RHO * G * depth ** 2
    assert row["force_n"][0] == pytest.approx(expected, rel=0.08)
    # the resultant acts at a third of the depth: about the base, r x F has y component +F H / 3
    assert row["moment_nm"][1] == pytest.approx(expected * depth / 3, rel=0.15)


def test_an_unknown_structure_is_named_in_the_error():
    p = SPHParameters(dim=2, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.2, 0, 0.1)).add_tank((0, 0, 0), (0.2, 0, 0.2)).build("t")
    simulation = Simulation(case)
    with pytest.raises(KeyError, match="no structure named 'pier'"):
        StructureLoad("load", "pier").sample(simulation, _cells(simulation))


def test_tracers_follow_their_particle_through_reordering():
    """Particles are reordered every 20 steps; a tracer that followed a row
    instead of its particle would jump by up to the column's size."""
    dp = 0.01
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.2, 0, 0.2)).add_tank((0, 0, 0), (0.6, 0, 0.4)).build("db")
    tracers = Tracers.in_box("t", case, (0.0, -1, 0.0), (0.2, 1, 0.2), 15, seed=3)
    simulation = Simulation(case)
    start = tracers.sample(simulation, None)["position_m"]
    positions = [start]
    for _ in range(100):
        dt = simulation.step()
        positions.append(tracers.sample(simulation, None)["position_m"])
    path = np.array(positions)
    jumps = np.linalg.norm(np.diff(path, axis=0), axis=2)
    speed_bound = 2.0 * np.sqrt(2 * G * 0.2)
    assert jumps.max() < speed_bound * dt * 1.5 + 1e-9
    assert np.all(np.linalg.norm(path[-1] - path[0], axis=1) > 0)        # they did move


def test_body_gaps_see_two_boxes_touch():
    dp = 0.01
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=20.0)
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.1, 0, 0.1)).add_tank((0, 0, 0), (0.8, 0, 0.3))
    builder.add_body("a", box_prism(0.1, 0.1, (0.3, 0, 0.06)), density_kg_m3=500)
    builder.add_body("b", box_prism(0.1, 0.1, (0.4 + 0.5 * dp, 0, 0.06)), density_kg_m3=500)
    simulation = Simulation(builder.build("two"))
    gaps = BodyGaps("gaps")
    row = gaps.sample(simulation, None)
    assert row["body_gap_m"][0, 1] == pytest.approx(0.5 * dp, abs=1e-9)
    # one dp above the floor; b's particles sit half a spacing off the floor's columns, which the
    # nearest-pair estimate sees as a diagonal: within a tenth of dp
    assert row["wall_gap_m"] == pytest.approx([dp, dp], abs=0.1 * dp)
    series = {"time_s": np.array([0.0]), "body_gap_m": row["body_gap_m"][None], "wall_gap_m": row["wall_gap_m"][None]}
    assert gaps.contacts(series) == [(0, 1, 0.0)]


def test_floor_clearance_reads_how_far_above_the_floor_the_water_runs():
    """Still 3D water on a floor: its lowest particles rest dp/2 above the
    floor's surface; lifted by 2 dp, the clearance reads 2.5 dp; a window
    with no water reads NaN, and the headline is the median after after_s."""
    from fsi.run.measurements import FloorClearance
    dp = 0.02
    p = SPHParameters(dim=3, particle_spacing_m=dp, sound_speed_m_s=20.0)
    case = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.3, 0.2, 0.1)).add_tank((0, 0, 0), (0.6, 0.2, 0.3)).build("f")
    simulation = Simulation(case)
    sheet = FloorClearance("sheet", (0.05, 0.05, -0.5 * dp), (0.25, 0.15, 0.3), floor_z_m=0.0, after_s=0.5)
    dry = FloorClearance("dry", (0.4, 0.05, -0.5 * dp), (0.55, 0.15, 0.3), floor_z_m=0.0)
    resting = sheet.sample(simulation, _cells(simulation))["clearance_m"]
    np.testing.assert_allclose(resting, 0.5 * dp, atol=1e-6)
    assert np.isnan(dry.sample(simulation, _cells(simulation))["clearance_m"][0])
    simulation.state.position[simulation.state.fluid, 2] += 2.0 * dp
    lifted = sheet.sample(simulation, _cells(simulation))["clearance_m"]
    np.testing.assert_allclose(lifted, 2.5 * dp, atol=1e-6)
    series = {"time_s": np.array([0.0, 1.0, 2.0]), "clearance_m": np.stack([resting, lifted, lifted])}
    headline = sheet.headline(series)
    assert headline["sheet_median_m"] == pytest.approx(2.5 * dp) and headline["sheet_median_dp"] == pytest.approx(2.5)
