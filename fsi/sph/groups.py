"""The named groups the Numba kernels take, instead of long rows of
positional arrays and scalars: Numba passes a NamedTuple of arrays or of
scalars as one argument, and the kernel reads its fields by name.

A compile-time switch (a term that is off, the y axis of a 2D run) stays an
argument of its own, None where off: Numba compiles the kernel without the
branch only for an argument, not for a field.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fsi.config import DensityDiffusion, SPHParameters
from fsi.sph.kernels import CUBIC_SPLINE, KERNEL_IDS, kernel_value, normalisation
from fsi.sph.terms import diffusion

DIFFUSION_IDS = {
    DensityDiffusion.NONE: diffusion.NONE,
    DensityDiffusion.MOLTENI_COLAGROSSI: diffusion.MOLTENI_COLAGROSSI,
    DensityDiffusion.FOURTAKAS: diffusion.FOURTAKAS,
}


class ParticleArrays(NamedTuple):
    """A state's arrays as the kernels read them (fsi.sph.particles.ParticleState)."""

    position: np.ndarray        # (N, 3) float64 m
    velocity: np.ndarray        # (N, 3) float32 m/s
    density: np.ndarray         # (N,) float32 kg/m^3
    mass: np.ndarray            # (N,) float32 kg (per metre of depth in 2D)
    kind: np.ndarray            # (N,) ParticleKind codes
    group: np.ndarray           # (N,) the body or motion a boundary particle belongs to

    @classmethod
    def of(cls, state) -> "ParticleArrays":
        return cls(state.position, state.velocity, state.density, state.mass, state.kind, state.group)


class GridArrays(NamedTuple):
    """A neighbour grid (fsi.sph.neighbors.CellList) as the kernels read it;
    `order` may be another ordering of the same cells (a pair list's)."""

    cell_start: np.ndarray      # (cells + 1,) particles of cell c are order[cell_start[c]:cell_start[c + 1]]
    order: np.ndarray           # (N,) particle indices sorted by cell
    cell_of: np.ndarray         # (N,) linear cell index of each particle
    shape: np.ndarray           # (3,) cells per axis
    reach: int                  # cells searched on each side of a particle's own
    origin: np.ndarray          # (3,) m, the lower corner of cell (0, 0, 0)
    cell_size: float            # m
    wet: np.ndarray             # (cells,) bool, whether fluid is within reach of each cell

    @classmethod
    def of(cls, cells, order: np.ndarray | None = None) -> "GridArrays":
        return cls(cells.cell_start, cells.order if order is None else order, cells.cell_of, cells.shape,
                   cells.reach, cells.origin, cells.cell_size, cells.wet)


class ListedPairs(NamedTuple):
    """A pair list's rows (fsi.sph.pair_list.PairList) as the pair loop reads them."""

    partners: np.ndarray        # (P,) int32, the rows one after another, positions in the list's order
    row_start: np.ndarray       # (N + 1,) int64, row k is partners[row_start[k]:row_start[k] + counts[k]]
    counts: np.ndarray          # (N,) int32, the length of each row

    @classmethod
    def of(cls, pair_list) -> "ListedPairs":
        return cls(pair_list.partners, pair_list.row_start, pair_list.counts)


class GhostRows(NamedTuple):
    """The fluid around the fixed walls' mDBC ghost nodes
    (fsi.sph.ghost_list.GhostList) and which boundary rows the fit visits,
    as fsi.sph.terms.mdbc reads them."""

    partners: np.ndarray        # (P,) int32 fluid particle indices, the rows one after another
    row_start: np.ndarray       # (N + 1,) int64, row k is partners[row_start[k]:row_start[k] + counts[k]]
    counts: np.ndarray          # (N,) int32, each row's length; below 0 where the row is not listed
    fitted: np.ndarray          # (F,) int64, the listed rows with fluid in them: fitted from their rows
    dry: np.ndarray             # (D,) int64, the listed rows without: rho0 (and zero velocity) at once
    tested: np.ndarray          # (T,) int64, the other boundary rows with a ghost node: tested, then scanned


class RateArrays(NamedTuple):
    """The arrays of fsi.sph.rates.Rates that the pair loops write into."""

    acceleration: np.ndarray            # (N, 3) float32 m/s^2
    density_rate: np.ndarray            # (N,) float32 kg/m^3/s
    xsph_velocity: np.ndarray           # (N, 3) float32 m/s (the sum of Eq. 9 until finish_rates scales it)
    signal_speed: np.ndarray            # (N,) float32 m/s (max |mu| until finish_rates adds c)
    contact_acceleration: np.ndarray    # (N, 3) or (0, 3) float32 m/s^2

    @classmethod
    def of(cls, rates) -> "RateArrays":
        return cls(rates.acceleration, rates.density_rate, rates.xsph_velocity, rates.signal_speed,
                   rates.contact_acceleration)


class PairConstants(NamedTuple):
    """Scalars the pair loops need, derived once from SPHParameters."""

    h: float                        # m, smoothing length
    support: float                  # m, 2 h
    alpha_d: float                  # the kernel's normalisation
    kernel_id: int                  # fsi.sph.kernels.KERNEL_IDS
    eta2: float                     # m^2, 0.01 h^2 (seed Eq. 6)
    alpha_visc: float               # Monaghan alpha, fluid-fluid pairs
    alpha_visc_wall: float          # ... fluid-boundary pairs
    alpha_visc_contact: float       # ... body-wall and body-body pairs (DBC contact)
    laminar_nu: float               # m^2/s (0: off)
    xsph_eps: float                 # XSPH epsilon
    tensile_inverse_w_dp: float     # 1 / W(dp), 0 when the correction is off
    diffusion_id: int               # DIFFUSION_IDS
    delta_h_c0: float               # m^2/s, delta h c0 of the density diffusion
    rho0: float                     # kg/m^3
    tait_b: float                   # Pa
    gamma: float                    # Tait exponent
    c0: float                       # m/s
    gravity: tuple                  # (3,) m/s^2

    @classmethod
    def from_parameters(cls, p: SPHParameters) -> "PairConstants":
        h = p.smoothing_length_m
        alpha = normalisation(p.kernel, p.dim, h)
        kid = KERNEL_IDS[p.kernel]
        tensile = p.tensile_correction and kid == CUBIC_SPLINE
        w_dp = kernel_value(p.particle_spacing_m / h, alpha, kid)
        return cls(h=h, support=2.0 * h, alpha_d=alpha, kernel_id=kid, eta2=0.01 * h * h,
                   alpha_visc=p.artificial_viscosity_alpha,
                   alpha_visc_wall=p.artificial_viscosity_alpha * p.wall_viscosity_factor,
                   alpha_visc_contact=p.contact_viscosity_alpha, laminar_nu=p.laminar_viscosity_m2_s,
                   xsph_eps=p.xsph_epsilon,
                   tensile_inverse_w_dp=1.0 / w_dp if tensile else 0.0,
                   diffusion_id=DIFFUSION_IDS[p.density_diffusion],
                   delta_h_c0=p.density_diffusion_delta * h * p.sound_speed_m_s,
                   rho0=p.reference_density_kg_m3, tait_b=p.tait_b_pa, gamma=p.eos_gamma,
                   c0=p.sound_speed_m_s, gravity=tuple(float(g) for g in p.gravity_m_s2))
