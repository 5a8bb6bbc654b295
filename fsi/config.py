"""Frozen parameter sets of a simulation.

Units are SI throughout and are named in each field's comment. A 2D run lives
in the x-z plane (y = 0) with gravity along -z, as in DualSPHysics; its masses,
forces and energies are per metre of depth in y.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np


class KernelName(str, Enum):
    CUBIC_SPLINE = "cubic"
    WENDLAND_C2 = "wendland"


class IntegratorName(str, Enum):
    VERLET = "verlet"
    SYMPLECTIC = "symplectic"


class DensityDiffusion(str, Enum):
    NONE = "none"
    MOLTENI_COLAGROSSI = "molteni"   # Molteni & Colagrossi (2009)
    FOURTAKAS = "fourtakas"          # Fourtakas et al. (2019): hydrostatic part removed


class WallTreatment(str, Enum):
    DBC = "dbc"        # Dynamic Boundary Conditions, Crespo et al. (2007)
    MDBC = "mdbc"      # modified DBC, English et al. (2021): density from a ghost node


class MdbcSlip(str, Enum):
    """The velocity mDBC gives a fixed wall particle (DualSPHysics's SlipMode)."""
    ZERO = "zero"              # its own, zero: DBC's velocity
    FREE_SLIP = "free_slip"    # the fluid's at its ghost node with the normal part reversed
    NO_SLIP = "no_slip"        # the fluid's at its ghost node reversed: zero on the wall surface


class ConfigError(ValueError):
    """A parameter that cannot give a meaningful simulation."""


class ThinWallWarning(UserWarning):
    """Walls thinner than the wall treatment was shown to hold with."""


def named_choice(field_name: str, value, choices: type[Enum]):
    """The member of `choices` that `value` names, or a ConfigError listing them."""
    try:
        return choices(value)
    except ValueError:
        names = ", ".join(repr(member.value) for member in choices)
        raise ConfigError(f"{field_name} must be one of {names}, got {value!r}") from None


def require_positive(config, who: str, *names: str) -> None:
    """A ConfigError naming the first of the config's fields `names` that is
    not a positive number (a scenario's lengths, times, counts)."""
    for name in names:
        value = getattr(config, name)
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and value > 0):
            raise ConfigError(f"{who}: {name} must be positive, got {value!r}")


def default_smoothing_ratio(dim: int) -> float:
    """h / dp as DualSPHysics sets it with coefh = 1: sqrt(dim)."""
    return math.sqrt(dim)


def dam_break_sound_speed(water_height_m: float, gravity_m_s2: float = 9.81,
                          factor: float = 10.0) -> float:
    """c0 [m/s] = factor x the dam-break front speed sqrt(2 g H): the
    weakly compressible limit keeps density variations near 1 % when the
    speed of sound is at least ten times the largest flow speed (seed Sec. 2.4)."""
    return factor * math.sqrt(2.0 * gravity_m_s2 * water_height_m)


#: the largest shifting coefficient A accepted (Skillen et al. 2013 give 1 to 6)
MAX_SHIFTING_COEFFICIENT = 6.0

#: the largest density-diffusion delta the Verlet scheme runs stably (measured)
VERLET_MAX_DIFFUSION_DELTA = 0.1


@dataclass(frozen=True)
class SPHParameters:
    """Numerical scheme of the weakly compressible SPH solver."""

    dim: int                          # 2 (x-z plane) or 3
    particle_spacing_m: float         # dp [m]
    sound_speed_m_s: float            # c0 [m/s], speed of sound at rest density
    reference_density_kg_m3: float = 1000.0   # rho0 [kg/m^3]
    smoothing_ratio: float | None = None      # h / dp [-]; default sqrt(dim)
    kernel: KernelName = KernelName.CUBIC_SPLINE
    tensile_correction: bool = True   # Monaghan (2000), cubic spline only
    eos_gamma: float = 7.0            # Tait exponent [-] (seed Eq. 8)
    artificial_viscosity_alpha: float = 0.1   # alpha [-] (seed Eq. 6)
    wall_viscosity_factor: float = 1.0        # alpha multiplier on fluid-wall pairs (DualSPHysics ViscoBoundFactor)
    # alpha [-] on body-wall and body-body particle pairs: DBC contact is a
    # spring (density rises on approach, falls back on parting) and needs a
    # dashpot for a body to come to rest
    contact_viscosity_alpha: float = 1.0
    laminar_viscosity_m2_s: float = 0.0       # nu0 [m^2/s] of fsi.sph.terms.laminar (water 1e-6); 0 = off
    xsph_epsilon: float = 0.5         # [-] (seed Eq. 9); 0 switches XSPH off
    shepard_every_steps: int = 30     # M (seed Eqs. 10-11); 0 switches it off
    density_diffusion: DensityDiffusion = DensityDiffusion.NONE
    density_diffusion_delta: float = 0.1      # delta [-] of the diffusion term
    # A [-] of Fickian particle shifting (fsi.sph.terms.shifting; Lind et al. 2012),
    # about 2 where used; 0 switches it off
    shifting_coefficient: float = 0.0
    # div r [-] below which a fluid particle counts as free surface and is not
    # shifted; None: DualSPHysics's 1.5 in 2D, 2.75 in 3D
    shifting_free_surface_divergence: float | None = None
    wall_treatment: WallTreatment = WallTreatment.DBC
    mdbc_slip: MdbcSlip = MdbcSlip.ZERO       # fixed walls' velocity under mDBC (fsi.sph.terms.mdbc); DBC ignores it
    # mDBC: fluid driven into a wall loses its approach (fsi.sph.terms.no_penetration); DBC ignores it
    mdbc_no_penetration: bool = True
    # layers of boundary particles [-] in tanks' walls, structures and hollow bodies (boundary
    # blocks are filled); None: a full kernel support (full_support_wall_layers), which DBC needs;
    # mDBC's walls hold with one fewer at the default h (mdbc_wall_layers, measured)
    wall_layer_count: int | None = None
    integrator: IntegratorName = IntegratorName.VERLET
    verlet_euler_every_steps: int = 40        # Euler corrective step period
    cfl_number: float = 0.2           # [-] (Monaghan & Kos 1999)
    gravity_m_s2: tuple[float, float, float] = (0.0, 0.0, -9.81)
    fixed_time_step_s: float | None = None    # bypasses the CFL choice (tests)

    def __post_init__(self):
        def need(ok: bool, message: str):
            if not ok:
                raise ConfigError(message)

        for name, choices in (("kernel", KernelName), ("integrator", IntegratorName),
                              ("density_diffusion", DensityDiffusion), ("wall_treatment", WallTreatment),
                              ("mdbc_slip", MdbcSlip)):
            object.__setattr__(self, name, named_choice(name, getattr(self, name), choices))
        object.__setattr__(self, "gravity_m_s2", tuple(float(g) for g in self.gravity_m_s2))
        need(self.dim in (2, 3), f"dim must be 2 or 3, got {self.dim!r}")
        need(math.isfinite(self.particle_spacing_m) and self.particle_spacing_m > 0,
             f"particle_spacing_m must be positive, got {self.particle_spacing_m!r}")
        need(math.isfinite(self.sound_speed_m_s) and self.sound_speed_m_s > 0,
             f"sound_speed_m_s must be positive, got {self.sound_speed_m_s!r}")
        need(self.reference_density_kg_m3 > 0, "reference_density_kg_m3 must be positive")
        if self.smoothing_ratio is not None:
            need(1.0 <= self.smoothing_ratio <= 3.0,
                 f"smoothing_ratio h/dp = {self.smoothing_ratio} is outside [1, 3]")
        need(self.eos_gamma >= 1.0, "eos_gamma must be >= 1")
        need(self.artificial_viscosity_alpha >= 0, "artificial_viscosity_alpha must be >= 0")
        need(self.contact_viscosity_alpha >= 0, "contact_viscosity_alpha must be >= 0")
        need(self.laminar_viscosity_m2_s >= 0, "laminar_viscosity_m2_s must be >= 0 (0 = off)")
        need(0 <= self.xsph_epsilon <= 1, "xsph_epsilon must lie in [0, 1]")
        need(self.shepard_every_steps >= 0, "shepard_every_steps must be >= 0 (0 = off)")
        need(self.density_diffusion_delta >= 0, "density_diffusion_delta must be >= 0")
        # leapfrog is unstable for a diffusion term at any step; at delta <= 0.1
        # the Euler steps and the Shepard filter hold the growth, above it not:
        # the 2D dam break blew up at delta = 0.15 (t = 0.3-0.5 s) and 0.2
        # (0.01 s), and ran with the symplectic scheme up to delta = 1
        need(self.integrator != IntegratorName.VERLET or self.density_diffusion == DensityDiffusion.NONE
             or self.density_diffusion_delta <= VERLET_MAX_DIFFUSION_DELTA,
             f"density_diffusion_delta = {self.density_diffusion_delta:g} is unstable with the Verlet scheme "
             f"(leapfrog amplifies a diffusion term; at most {VERLET_MAX_DIFFUSION_DELTA:g} is held in check): "
             f"use integrator='symplectic', or delta <= {VERLET_MAX_DIFFUSION_DELTA:g}")
        need(math.isfinite(self.shifting_coefficient) and 0.0 <= self.shifting_coefficient <= MAX_SHIFTING_COEFFICIENT,
             f"shifting_coefficient A must lie in [0, {MAX_SHIFTING_COEFFICIENT:g}] (0 = off; Skillen et al. "
             f"2013 use 1 to 6), got {self.shifting_coefficient!r}")
        if self.shifting_free_surface_divergence is not None:
            need(0.0 < self.shifting_free_surface_divergence < self.dim,
                 f"shifting_free_surface_divergence must lie in (0, {self.dim}) (div r is {self.dim} inside "
                 f"the fluid in {self.dim}D), got {self.shifting_free_surface_divergence!r}")
        if self.wall_layer_count is not None:
            need(isinstance(self.wall_layer_count, (int, np.integer)) and not isinstance(self.wall_layer_count, bool)
                 and self.wall_layer_count >= 1,
                 f"wall_layer_count must be a whole number of layers, at least 1 (None: a full kernel support, "
                 f"{self.full_support_wall_layers}), got {self.wall_layer_count!r}")
            object.__setattr__(self, "wall_layer_count", int(self.wall_layer_count))
            self._warn_of_thin_walls()
        need(self.verlet_euler_every_steps >= 0, "verlet_euler_every_steps must be >= 0")
        need(0 < self.cfl_number <= 1, f"cfl_number must lie in (0, 1], got {self.cfl_number}")
        need(len(self.gravity_m_s2) == 3, "gravity_m_s2 has three components (x, y, z)")
        if self.dim == 2:
            need(self.gravity_m_s2[1] == 0.0, "a 2D run lies in the x-z plane: gravity y must be 0")
        if self.fixed_time_step_s is not None:
            need(self.fixed_time_step_s > 0, "fixed_time_step_s must be positive")

    @property
    def smoothing_length_m(self) -> float:
        """h [m]; the kernels reach 2h."""
        ratio = self.smoothing_ratio if self.smoothing_ratio is not None else default_smoothing_ratio(self.dim)
        return ratio * self.particle_spacing_m

    @property
    def support_radius_m(self) -> float:
        return 2.0 * self.smoothing_length_m

    @property
    def tait_b_pa(self) -> float:
        """B = c0^2 rho0 / gamma [Pa] (seed Eq. 8)."""
        return self.sound_speed_m_s ** 2 * self.reference_density_kg_m3 / self.eos_gamma

    @property
    def particle_mass_kg(self) -> float:
        """rho0 dp^dim [kg] (per metre of depth in 2D): a lattice particle's.
        The fluid fitted around a solid carries its share of the water instead
        (fsi.build.fluid_fitting.water_shares_2d, water_shares_3d), and a 3D solid's
        particles their cell of its fitted lattice (fsi.build.solids.solid_lattice),
        so ParticleState.mass varies."""
        return self.reference_density_kg_m3 * self.particle_spacing_m ** self.dim

    @property
    def full_support_wall_layers(self) -> int:
        """Boundary layers needed so that a fluid particle at the wall sees a
        full kernel support of wall (DBC leaks otherwise): ceil(2h / dp)."""
        return int(math.ceil(self.support_radius_m / self.particle_spacing_m - 1e-9))

    @property
    def wall_layers(self) -> int:
        """Layers of boundary particles the builder lays: wall_layer_count,
        or a full kernel support."""
        return self.wall_layer_count if self.wall_layer_count is not None else self.full_support_wall_layers

    @property
    def mdbc_wall_layers(self) -> int:
        """Boundary layers within the support of a fluid particle resting one
        spacing from the first layer, floor(2h / dp): at the default h, 2
        layers in 2D and 3 in 3D. mDBC walls that thin held still water in
        both (hydrostatic2d, hydrostatic3d) and, in 3D, a dam break against
        a box; a 2D dam break is not measured (docs/validation.md)."""
        return int(math.floor(self.support_radius_m / self.particle_spacing_m + 1e-9))

    def _warn_of_thin_walls(self) -> None:
        """Walls thinner than the wall treatment was shown to hold with. DBC
        needs a kernel support (a dam break against a box at dp 0.05 m put 3
        particles into two-layer walls by 1.5 s). mDBC walls thinner than
        mdbc_wall_layers kept a dam break out, but still water settled past
        their surface (hydrostatic3d with two layers: 420 particles, a
        pressure error of 0.033; hydrostatic2d with one, 42 in 2 s)."""
        count = self.wall_layer_count
        if self.wall_treatment == WallTreatment.DBC and count < self.full_support_wall_layers:
            warnings.warn(f"wall_layer_count = {count} with DBC walls: a fluid particle at a wall sees less than "
                          f"a kernel support of wall ({self.full_support_wall_layers} layers) and can be pressed "
                          f"through it; DBC walls need the full support, mDBC's (--wall mdbc) hold with "
                          f"{self.mdbc_wall_layers}", ThinWallWarning, stacklevel=4)
        elif self.wall_treatment == WallTreatment.MDBC and count < self.mdbc_wall_layers:
            warnings.warn(f"wall_layer_count = {count} with mDBC walls: fewer layers than a fluid particle's "
                          f"support reaches ({self.mdbc_wall_layers}); a dam break stayed out of such walls, "
                          "but still water settled past their surface, its pressure 3-4 % of rho0 g H off",
                          ThinWallWarning, stacklevel=4)

    def with_changes(self, **changes) -> "SPHParameters":
        return replace(self, **changes)


@dataclass(frozen=True)
class GuardLimits:
    """What counts as a blown-up run."""

    density_band: tuple[float, float] = (0.7, 1.3)   # rho / rho0 [-] for fluid
    min_time_step_s: float = 1e-9                    # dt below this stops the run
    #: fraction [-] of the initial fluid particles that may be excluded, as
    #: DualSPHysics's RhopOut does, for leaving the density band (stray
    #: particles in splashes and squeezed gaps); beyond it, or when 0, a
    #: particle out of the band stops the run
    excluded_fluid_fraction: float = 0.0

    def __post_init__(self):
        low, high = self.density_band
        if not (0 < low < 1 < high):
            raise ConfigError(f"density_band must satisfy 0 < low < 1 < high, got {self.density_band}")
        if not self.min_time_step_s > 0:
            raise ConfigError("min_time_step_s must be positive")
        if not 0.0 <= self.excluded_fluid_fraction < 1.0:
            raise ConfigError(f"excluded_fluid_fraction must be in [0, 1), got {self.excluded_fluid_fraction}")


@dataclass(frozen=True)
class DomainBounds:
    """Axis-aligned box [m] outside which fluid particles are removed (and counted)."""

    lower_m: tuple[float, float, float]
    upper_m: tuple[float, float, float]

    def __post_init__(self):
        if len(self.lower_m) != 3 or len(self.upper_m) != 3:
            raise ConfigError("domain bounds have three components (x, y, z)")
        if any(lo > hi for lo, hi in zip(self.lower_m, self.upper_m)):
            raise ConfigError(f"domain lower bound {self.lower_m} exceeds upper bound {self.upper_m}")

    def outside(self, position_m: np.ndarray) -> np.ndarray:
        """Mask of the points (N, 3) outside the box."""
        return np.any((position_m < np.asarray(self.lower_m)) | (position_m > np.asarray(self.upper_m)), axis=1)


@dataclass(frozen=True)
class RunControl:
    """How long to run and what to write."""

    end_time_s: float
    output_interval_s: float | None = None      # particle frames; None writes none
    progress_bar: bool = False
    # the guards' limits are the Simulation's (Simulation(case, guards=GuardLimits(...))), not a run's

    def __post_init__(self):
        if not (math.isfinite(self.end_time_s) and self.end_time_s > 0):
            raise ConfigError(f"end_time_s must be positive, got {self.end_time_s!r}")
        if self.output_interval_s is not None and not self.output_interval_s > 0:
            raise ConfigError("output_interval_s must be positive")
