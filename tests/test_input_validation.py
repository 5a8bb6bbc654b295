"""Bad input is refused before any compute, with one message that names the
bad value (or what is wrong with it) and says what to do."""
import numpy as np
import pytest
import trimesh

from fsi.build.case import CaseBuilder
from fsi.cli import main
from fsi.config import ConfigError, DomainBounds, GuardLimits, RunControl, SPHParameters
from fsi.build.geometry import box_prism, load_mesh, mass_properties
from fsi.build.preflight import check_case, check_memory
from fsi.system import Simulation


def tank(dp=0.02, c0=20.0, **changes):
    p = SPHParameters(dim=2, particle_spacing_m=dp, sound_speed_m_s=c0, **changes)
    return CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0, 0.2)).add_tank((0, 0, 0), (1.0, 0, 0.4))


PARAMETER_CASES = [
    (dict(particle_spacing_m=0.0), "particle_spacing_m must be positive"),
    (dict(particle_spacing_m=-0.01), "particle_spacing_m must be positive"),
    (dict(particle_spacing_m=float("nan")), "particle_spacing_m must be positive"),
    (dict(sound_speed_m_s=0.0), "sound_speed_m_s must be positive"),
    (dict(reference_density_kg_m3=-1000.0), "reference_density_kg_m3 must be positive"),
    (dict(cfl_number=0.0), "cfl_number must lie in (0, 1]"),
    (dict(cfl_number=1.5), "cfl_number must lie in (0, 1]"),
    (dict(dim=4), "dim must be 2 or 3"),
    (dict(gravity_m_s2=(0.0, -9.81, 0.0)), "gravity y must be 0"),
    (dict(smoothing_ratio=5.0), "outside [1, 3]"),
    (dict(kernel="gaussian"), "kernel must be one of 'cubic', 'wendland', got 'gaussian'"),
    (dict(integrator="rk4"), "integrator must be one of 'verlet', 'symplectic', got 'rk4'"),
    (dict(wall_treatment="ghost"), "wall_treatment must be one of 'dbc', 'mdbc', got 'ghost'"),
]


@pytest.mark.parametrize("changes, message", PARAMETER_CASES)
def test_bad_parameters(changes, message):
    options = dict(dim=2, particle_spacing_m=0.01, sound_speed_m_s=20.0)
    options.update(changes)
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        SPHParameters(**options)


def test_a_body_of_non_positive_density_or_mass():
    mesh = box_prism(0.1, 0.1)
    with pytest.raises(ConfigError, match="density"):
        mass_properties(mesh, 2, density_kg_m3=-5.0, mass_kg=None, what="body 'b'")
    with pytest.raises(ConfigError, match="mass"):
        mass_properties(mesh, 2, density_kg_m3=None, mass_kg=0.0, what="body 'b'")


def test_a_mesh_that_is_not_watertight_where_a_volume_is_needed():
    open_box = trimesh.creation.box(extents=(0.1, 0.4, 0.1))
    open_box.update_faces(np.arange(len(open_box.faces)) > 1)     # drop two triangles: a hole
    with pytest.raises(ConfigError, match="watertight"):
        tank().add_body("leaky", open_box, density_kg_m3=500.0)


def test_a_missing_an_unreadable_and_an_empty_mesh_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_mesh(tmp_path / "car.stl")
    (tmp_path / "bad.stl").write_bytes(b"\x00garbage that is no mesh")
    with pytest.raises(ConfigError, match="bad.stl"):
        load_mesh(tmp_path / "bad.stl")
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(ConfigError, match="empty.obj"):
        load_mesh(tmp_path / "empty.obj")


def test_fluid_outside_the_domain():
    case = tank().build("t")
    case.domain = DomainBounds((-0.1, -1, -0.1), (0.3, 1, 1.0))
    with pytest.raises(ConfigError, match="start outside the domain"):
        Simulation(case)


def test_a_body_overlapping_a_wall_and_two_bodies_overlapping():
    builder = tank()
    builder.add_body("sunk", box_prism(0.1, 0.1, (0.7, 0, 0.02)), density_kg_m3=500.0)   # through the floor
    with pytest.raises(ConfigError, match="body 'sunk' overlaps a wall"):
        Simulation(builder.build("t"))
    builder = tank()
    builder.add_body("a", box_prism(0.1, 0.1, (0.6, 0, 0.1)), density_kg_m3=500.0)
    builder.add_body("b", box_prism(0.1, 0.1, (0.65, 0, 0.1)), density_kg_m3=500.0)
    with pytest.raises(ConfigError, match="body 'a' overlaps body 'b'"):
        Simulation(builder.build("t"))


def test_touching_bodies_are_not_overlapping():
    builder = tank()
    builder.add_body("a", box_prism(0.1, 0.1, (0.6, 0, 0.05)), density_kg_m3=500.0)      # resting on the floor
    builder.add_body("b", box_prism(0.1, 0.1, (0.7, 0, 0.05)), density_kg_m3=500.0)      # and on a
    check_case(builder.build("t"))


def test_a_speed_of_sound_too_low_for_the_water():
    with pytest.raises(ConfigError, match=r"speed of sound 3 m/s is too low for 0.2 m of water.*>= 14"):
        Simulation(tank(c0=3.0).build("t"))


def test_a_body_launched_faster_than_a_tenth_of_the_sound_speed():
    builder = tank()
    builder.add_body("bullet", box_prism(0.1, 0.1, (0.7, 0, 0.3)), density_kg_m3=500.0, velocity_m_s=(3.0, 0, 0))
    with pytest.raises(ConfigError, match="below 10 x the 3 m/s of body 'bullet'"):
        Simulation(builder.build("t"))


def test_2d_and_3d_settings_that_contradict_each_other():
    case = tank().build("t")
    case.state.position[0, 1] = 0.05
    with pytest.raises(ConfigError, match="is 2D .* y != 0"):
        check_case(case)
    case = tank().build("t")
    case.state.velocity[3, 1] = 0.1
    with pytest.raises(ConfigError, match="is 2D .* have a y velocity"):
        check_case(case)
    p = SPHParameters(dim=3, particle_spacing_m=0.02, sound_speed_m_s=20.0)
    flat = CaseBuilder(p).add_fluid_block((0, 0, 0), (0.4, 0.02, 0.2)).build("flat")
    with pytest.raises(ConfigError, match="one particle thick in y"):
        check_case(flat)


def test_a_scene_too_large_for_the_memory():
    case = tank().build("t")
    with pytest.raises(ConfigError, match=r"particles and needs about .* GiB.*coarser dp"):
        check_memory(case, memory_bytes=1000)


def test_a_box_thinner_than_a_spacing_or_with_a_corner_not_a_number():
    """A box of any size holds the particles that fit (tests/test_case_builder.py);
    one that holds none, or whose corner is not a number, is refused."""
    with pytest.raises(ConfigError, match="thinner than dp"):
        tank(dp=0.03).add_fluid_block((0, 0, 0), (0.029, 0, 0.1))
    with pytest.raises(ConfigError, match="not a finite number"):
        tank(dp=0.03).add_fluid_block((0, 0, 0), (0.1, 0, float("inf")))


def test_guard_and_run_settings():
    with pytest.raises(ConfigError, match="density_band"):
        GuardLimits(density_band=(1.1, 1.3))
    with pytest.raises(ConfigError, match="end_time_s must be positive"):
        RunControl(end_time_s=-1.0)


@pytest.mark.parametrize("arguments, message", [
    (["validate", "no_such_case"], "unknown validation case 'no_such_case'"),
    (["validate", "dambreak2d", "--dp", "0"], "--dp must be positive"),
    (["validate", "floating_box2d", "--adapter", "bullet3"], "bullet3"),
    (["run", "dambreak2d", "--dim", "3"], "--dim applies to scenarios"),
    (["validate", "dambreak2d", "--alpha", "-0.1"], "artificial_viscosity_alpha must be >= 0"),
])
def test_command_line_names_and_values(arguments, message, capsys):
    assert main(arguments) == 2
    error = capsys.readouterr().err
    assert message in error and "Traceback" not in error


@pytest.mark.parametrize("name, dp, own_alpha", [("lobovsky2d", 0.01, 0.1), ("dambreak3d", 0.05, None)])
def test_a_scheme_option_overrides_the_cases_own_value(name, dp, own_alpha):
    """fsi validate --alpha (like --kernel) replaces what the case sets itself."""
    from fsi.validation import get_case
    assert get_case(name, artificial_viscosity_alpha=0.02).build(dp).parameters.artificial_viscosity_alpha == 0.02
    default = get_case(name).build(dp).parameters.artificial_viscosity_alpha
    assert default != 0.02 and (own_alpha is None or default == own_alpha)


def test_lobovsky_runs_free_slip_walls_unless_told_otherwise():
    """Its scheme default (fsi/validation/lobovsky2d.py), which --mdbc-slip
    replaces like any scheme option; DBC walls ignore it."""
    from fsi.config import MdbcSlip
    from fsi.validation import get_case
    assert get_case("lobovsky2d").build(0.01).parameters.mdbc_slip == MdbcSlip.FREE_SLIP
    assert get_case("lobovsky2d", mdbc_slip="zero").build(0.01).parameters.mdbc_slip == MdbcSlip.ZERO
    assert get_case("lobovsky2d", wall_treatment="dbc").build(0.01).parameters.wall_treatment == "dbc"
    import argparse
    from fsi.cli import _scheme_options
    assert _scheme_options(argparse.Namespace(mdbc_slip="zero")) == {"mdbc_slip": "zero"}
