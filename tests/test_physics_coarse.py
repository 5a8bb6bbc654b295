"""Coarse physical checks. The tolerances are the acceptance figures of the
validation cases, at resolutions where the errors measured are well inside
them (front error about 0.02 at a/10; pressure error about 0.01 at H/15)."""
import math


from fsi.validation.dambreak2d import DamBreak2D
from fsi.validation.hydrostatic import Hydrostatic, HydrostaticConfig

A = 0.05715


def test_coarse_dam_break_front_follows_martin_moyce():
    end = 3.4 / math.sqrt(2 * 9.81 / A)           # the last Table 2 point
    result = DamBreak2D().run(dp=A / 10, end_time_s=end)
    assert result.status == "completed"
    assert result.metrics["front_error"] < 0.10
    assert result.removed_fluid == 0


def test_coarse_still_water_is_hydrostatic_and_does_not_leak():
    case = Hydrostatic(HydrostaticConfig(dim=2, end_time_s=1.5, judge_window_s=0.5))
    result = case.run(dp=1.0 / 15)
    assert result.status == "completed"
    assert result.metrics["pressure_error"] < 0.02
    assert result.metrics["leaked"] == 0
    # spurious currents stay far below the gravity-wave speed sqrt(g H) = 3.1 m/s
    assert result.metrics["max_speed_m_s"] < 0.05


def test_coarse_still_water_3d():
    """3D at H/10 holds the water and stays still, but its pressure carries a
    standing acoustic oscillation of a few per cent by layer (measured 0.028 at
    0.5 s, 0.034 at 1.5 s, 0.038 at 5 s) that artificial viscosity, Shepard and
    diffusion do not damp at this resolution: bounded here at 0.05, not the 2D
    figure of 0.02."""
    case = Hydrostatic(HydrostaticConfig(dim=3, depth_m=0.5, tank_width_m=0.5, end_time_s=0.5, judge_window_s=0.2))
    result = case.run(dp=0.05)
    assert result.status == "completed"
    assert result.metrics["pressure_error"] < 0.05
    assert result.metrics["leaked"] == 0
    assert result.metrics["max_speed_m_s"] < 0.05
