"""The list of the fluid around the fixed walls' mDBC ghost nodes
(fsi.sph.ghost_list): the fit over it finds what the scan of the nodes'
cells finds, and it is built anew whenever it could miss a particle."""
import numpy as np
import pytest

from fsi.build.case import CaseBuilder
from fsi.config import SPHParameters
from fsi.sph.particles import ParticleKind
from fsi.sph.terms.mdbc import apply_mdbc
from fsi.system import Simulation


def _sloshing_tank(dim):
    p = SPHParameters(dim=dim, particle_spacing_m=0.04, sound_speed_m_s=20.0, wall_treatment="mdbc",
                      mdbc_slip="no_slip")
    y = 0.32 if dim == 3 else 0.0
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.32, y, 0.4)).add_tank((0, 0, 0), (0.8, y, 0.6))
    simulation = Simulation(builder.build("collapse"))
    for _ in range(40):                      # the column falls and runs along the floor
        simulation.step()
    return simulation


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("slip", ["zero", "free_slip", "no_slip"])
def test_the_fit_over_the_list_finds_what_the_scan_finds(dim, slip):
    simulation = _sloshing_tank(dim)
    state, cells = simulation.state, simulation.cells
    constants = simulation.fluid_rates.constants
    density, velocity = state.density.copy(), state.velocity.copy()
    apply_mdbc(state, cells, constants, dim, slip, None)
    scanned = state.density.copy(), state.velocity.copy()
    state.density[:], state.velocity[:] = density, velocity
    apply_mdbc(state, cells, constants, dim, slip, simulation.ghost_list.update(state, cells))
    wet = scanned[0] > constants.rho0 + 1e-3
    assert wet.sum() > 20                    # the walls under the water took the fluid's density
    np.testing.assert_allclose(state.density, scanned[0], rtol=1e-6)
    np.testing.assert_allclose(state.velocity, scanned[1], atol=1e-6)


def test_a_floating_bodys_particles_are_fitted_from_their_cells_beside_the_listed_walls():
    """The list holds fixed walls alone: a body's particles with ghost nodes
    are the rows the fit tests and scans each step, as without a list."""
    import trimesh
    p = SPHParameters(dim=3, particle_spacing_m=0.04, sound_speed_m_s=20.0, wall_treatment="mdbc",
                      mdbc_slip="free_slip")
    box = trimesh.creation.box(extents=(0.16, 0.16, 0.12))
    box.apply_translation((0.4, 0.16, 0.34))
    builder = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.8, 0.32, 0.36)).add_tank((0, 0, 0), (0.8, 0.32, 0.6))
    builder.add_body("floater", box, density_kg_m3=500.0)
    simulation = Simulation(builder.build("floater"))
    for _ in range(10):
        simulation.step()
    state, cells, constants = simulation.state, simulation.cells, simulation.fluid_rates.constants
    rows = simulation.ghost_list.update(state, cells)
    body = np.flatnonzero(state.kind == ParticleKind.BODY_BOUNDARY)
    assert len(rows.tested) and set(rows.tested) <= set(body)          # the body's rows, none of the walls'
    density, velocity = state.density.copy(), state.velocity.copy()
    apply_mdbc(state, cells, constants, 3, "free_slip", None)
    scanned = state.density.copy(), state.velocity.copy()
    state.density[:], state.velocity[:] = density, velocity
    state.density[body] = constants.rho0              # so that a body left unfitted would show
    apply_mdbc(state, cells, constants, 3, "free_slip", rows)
    assert (scanned[0][body] > constants.rho0 + 1e-3).sum() > 5       # the wet part of the body was fitted
    np.testing.assert_allclose(state.density, scanned[0], rtol=1e-6)
    np.testing.assert_allclose(state.velocity, scanned[1], atol=1e-6)


def test_the_list_is_built_anew_after_a_resort_and_after_the_fluid_moved_the_skin():
    simulation = _sloshing_tank(2)
    state, cells, ghost_list = simulation.state, simulation.cells, simulation.ghost_list
    ghost_list.update(state, cells)
    assert not ghost_list.stale(state)
    fluid = np.flatnonzero(state.fluid)
    state.position[fluid[0], 0] += 0.9 * ghost_list.skin_m
    assert not ghost_list.stale(state)
    state.position[fluid[0], 0] += 0.2 * ghost_list.skin_m
    assert ghost_list.stale(state)
    ghost_list.update(state, cells)
    state.permute(np.arange(state.count)[::-1].copy())
    assert ghost_list.stale(state)
