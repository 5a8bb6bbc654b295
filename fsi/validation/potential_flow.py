"""Linear potential-flow modes of a closed rectangular tank of water, with or
without a box floating in it free in heave: the reference period for the
floating-body cases. Their tanks are small enough that the box's heave moves
the whole free surface (the rising block's 150 x 140 mm tank, the floating
box's 1.2 m flume), so that neither a hydrostatic spring with an open-water
added mass nor the tank's sloshing modes alone give the period.

Linear theory (e.g. Faltinsen & Timokha 2009, "Sloshing", Ch. 4), velocity
u = grad phi, x along the tank, y across it (3D only), z up from the floor:

    laplacian phi = 0                 in the water
    d phi / dn = 0                    on the walls, the floor and the box's sides
    d phi / dz = U                    on the box's bottom (U its heave velocity)
    d phi / dt = -g eta,  d eta / dt = d phi / dz     on the free surface
    m dU/dt = -rho d/dt (integral of phi over the bottom) - rho g A_wp Z

with eta the surface elevation, Z the box's heave and A_wp its waterplane
area. The last line is the linearised pressure p = -rho d phi / dt - rho g z
integrated over the bottom, its static part cancelling the weight.

Discretised with finite volumes on a tensor grid whose lines pass through
the box's faces (the water is the cells outside the box). The free-surface
values phi_s are the unknowns: the water's response to them and to U is one
sparse factorisation, after which the surface elevations and the heave obey
q'' = -K q, q = (eta, Z), whose eigenvalues are omega^2. In 2D the tank is
one cell across and every area and mass is per metre of width.

This is the small-amplitude limit: no viscosity, no flow separation, and the
box's top stays dry.

The same grid, with the box held under water, gives its impulsive added
mass (phi = 0 on the free surface: submerged_heave_added_mass_kg), and with
it an energy bound on how fast a light box can rise from rest
(rise_speed_bound_m_s), which holds at any amplitude.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fsi.config import ConfigError


@dataclass(frozen=True)
class Tank:
    """A closed rectangular tank of still water [m]; 3D when width_m is
    given, else a 2D section (per metre of width)."""
    length_m: float                     # along x
    water_depth_m: float                # the still level, with any box floating in it
    width_m: float | None = None        # along y, 3D only
    water_density_kg_m3: float = 1000.0
    gravity_m_s2: float = 9.81


@dataclass(frozen=True)
class FloatingBox:
    """A box floating at its hydrostatic draft (relative density x height),
    free in heave [m]. width_m is given in 3D only."""
    length_m: float                     # along x
    height_m: float                     # along z
    relative_density: float             # box density / water density
    width_m: float | None = None        # along y, 3D only
    centre_x_m: float | None = None     # None: the tank's centre
    centre_y_m: float | None = None     # None: the tank's centre (3D)

    @property
    def draft_m(self) -> float:
        return self.relative_density * self.height_m


@dataclass(frozen=True)
class TankModes:
    """Natural modes, slowest first. heave_response[j] is mode j's share of
    the box's motion after a release from a small heave offset (the water
    level set by the volume the box leaves); the shares sum to 1. Without a
    box the modes are the tank's sloshing and heave_response is zero."""
    periods_s: np.ndarray
    heave_response: np.ndarray
    cells: int

    def heave_period_s(self) -> float:
        """The period of the mode that a heave release excites most."""
        return float(self.periods_s[int(np.argmax(np.abs(self.heave_response)))])


def sloshing_periods_s(tank: Tank, count: int = 4) -> np.ndarray:
    """The slowest `count` analytic sloshing periods of the tank without a
    box: omega^2 = g k tanh(k H), k = pi sqrt((m / L)^2 + (n / W)^2), m, n >= 0
    not both zero (n = 0 only in 2D)."""
    across = range(count + 1) if tank.width_m is not None else range(1)
    wavenumbers = np.array([math.pi * math.hypot(m / tank.length_m, n / tank.width_m if n else 0.0)
                            for m in range(count + 1) for n in across if m or n])
    omega = np.sqrt(tank.gravity_m_s2 * wavenumbers * np.tanh(wavenumbers * tank.water_depth_m))
    return np.sort(2 * np.pi / omega)[::-1][:count]


def tank_modes(tank: Tank, grid_spacing_m: float, box: FloatingBox | None = None) -> TankModes:
    """The linear modes of the tank, with `box` floating in it, on a grid of
    about grid_spacing_m."""
    import scipy.sparse.linalg as sparse_linalg

    _check(tank, box, grid_spacing_m)
    grid = _Grid(tank, box, grid_spacing_m)
    laplacian, surface_conductance = grid.laplacian()
    factor = sparse_linalg.splu(laplacian)
    surfaces = len(grid.surface_cells)
    wanted = np.concatenate([grid.surface_cells, grid.bottom_cells])

    # phi in the cells for unit phi_s at each surface cell, and for U = 1
    response = np.empty((len(wanted), surfaces + 1))
    chunk = 256
    for start in range(0, surfaces, chunk):
        stop = min(start + chunk, surfaces)
        source = np.zeros((grid.cells, stop - start))
        source[grid.surface_cells[start:stop], np.arange(stop - start)] = -surface_conductance[start:stop]
        response[:, start:stop] = factor.solve(source)[wanted]
    inflow = np.zeros(grid.cells)
    inflow[grid.bottom_cells] = -grid.bottom_area
    response[:, surfaces] = factor.solve(inflow)[wanted]
    at_surface, at_bottom = response[:surfaces], response[surfaces:]

    # surface velocity d phi / dz = (phi_s - phi_top) / half_top = C phi_s + e U
    surface_map = (np.eye(surfaces) - at_surface[:, :surfaces]) / grid.half_top
    gravity, density = tank.gravity_m_s2, tank.water_density_kg_m3
    if box is None:
        omega2 = np.linalg.eigvals(gravity * surface_map).real
        omega2 = np.sort(omega2[omega2 > 1e-9 * np.abs(omega2).max()])
        return TankModes(periods_s=2 * np.pi / np.sqrt(omega2), heave_response=np.zeros(len(omega2)),
                         cells=grid.cells)
    surface_from_heave = -at_surface[:, surfaces] / grid.half_top
    # integral of phi over the bottom = P phi_s + Q U: phi at the face is the
    # cell's value plus U times the half cell below it
    bottom_from_surface = grid.bottom_area @ at_bottom[:, :surfaces]
    bottom_from_heave = grid.bottom_area @ at_bottom[:, surfaces] + grid.half_below * grid.bottom_area.sum()
    waterplane = grid.bottom_area.sum()
    mass = density * box.relative_density * box.height_m * waterplane
    stiffness = density * gravity * waterplane
    inertia = mass + density * bottom_from_heave
    # Z'' = (rho g P eta - k Z) / (m + rho Q) = -K_Z q,  eta'' = -g C eta + e Z''
    coupling = np.zeros((surfaces + 1, surfaces + 1))
    coupling[surfaces, :surfaces] = -density * gravity * bottom_from_surface / inertia
    coupling[surfaces, surfaces] = stiffness / inertia
    coupling[:surfaces, :surfaces] = gravity * surface_map
    coupling[:surfaces] += np.outer(surface_from_heave, coupling[surfaces])
    omega2, vectors = np.linalg.eig(coupling)
    omega2, vectors = omega2.real, vectors.real
    # release from Z = 1 at rest, the surface lowered evenly by the volume
    # the box leaves, so that the water keeps the still level's volume
    start = np.full(surfaces + 1, -waterplane / grid.surface_area.sum())
    start[surfaces] = 1.0
    share = np.linalg.lstsq(vectors, start, rcond=1e-8)[0] * vectors[surfaces]
    moving = omega2 > 1e-9 * np.abs(omega2).max()     # not the volume-changing null mode
    order = np.argsort(omega2[moving])
    return TankModes(periods_s=(2 * np.pi / np.sqrt(omega2[moving]))[order],
                     heave_response=share[moving][order], cells=grid.cells)


def submerged_heave_added_mass_kg(tank: Tank, box: FloatingBox, bottom_height_m: float,
                                  grid_spacing_m: float) -> float:
    """The heave added mass [kg; kg per metre of width in 2D] of `box` held
    under water with its bottom bottom_height_m above the floor, in the
    impulsive limit: phi = 0 on the free surface, d phi / dn the box's normal
    velocity on its faces and 0 on the walls and floor. (The box's density
    plays no part.)

    This is the least kinetic energy that the water can carry while the box
    heaves at unit speed: of all incompressible flows that meet the box, the
    walls and the floor, whatever the free surface does, the potential flow
    with phi = 0 there has the least (Kelvin's minimum-energy theorem, Lamb,
    "Hydrodynamics", art. 45, with the free surface's normal velocity left
    free). rise_speed_bound_m_s builds on that.

    The water's kinetic energy, 2 KE = rho integral |grad phi|^2, is summed
    over the grid's faces, plus the half cells between the box's faces and
    the cells' centres, where the water moves with the box."""
    import scipy.sparse as sparse
    import scipy.sparse.linalg as sparse_linalg

    _check(tank, box, grid_spacing_m, floating=False)
    if not (0.0 < bottom_height_m and bottom_height_m + box.height_m < tank.water_depth_m):
        raise ConfigError(f"a submerged box's bottom must lie above the floor and its top under the surface: "
                          f"bottom {bottom_height_m:g} m, height {box.height_m:g} m, "
                          f"water depth {tank.water_depth_m:g} m")
    grid = _Grid(tank, box, grid_spacing_m, submerged_bottom_m=bottom_height_m)
    laplacian, _ = grid.laplacian()
    # unit heave speed: the water leaves the cells under the bottom and enters those over the top
    inflow = np.zeros(grid.cells)
    inflow[grid.bottom_cells] -= grid.bottom_area
    inflow[grid.top_cells] += grid.top_area
    operator = (-laplacian).tocsr()                    # symmetric positive definite with the surface's phi = 0
    phi, status = sparse_linalg.cg(operator, -inflow, rtol=1e-10, maxiter=50 * grid.cells,
                                   M=sparse.diags(1.0 / operator.diagonal()))
    if status != 0:
        raise RuntimeError(f"the added mass's solve did not converge (cg status {status})")
    face_layers = grid.half_below * grid.bottom_area.sum() + grid.half_above * grid.top_area.sum()
    return float(tank.water_density_kg_m3 * (phi @ (operator @ phi) + face_layers))


def rise_speed_bound_m_s(tank: Tank, box: FloatingBox, start_bottom_m: float, bottom_heights_m,
                         grid_spacing_m: float) -> np.ndarray:
    """The fastest [m/s] that a light box (relative density < 1) released at
    rest with its bottom start_bottom_m above the floor can be rising when
    its bottom reaches each of bottom_heights_m, while its top stays under
    water. bottom_heights_m below the start read 0.

    Energy: while the box is submerged the water's level does not move, so
    rising by dz releases (rho_w - rho_b) g V dz of potential energy. It goes
    into the box's kinetic energy (m U^2 / 2 at least: any sway or roll only
    adds), the water's (at least M(z) U^2 / 2, with M the impulsive added
    mass, submerged_heave_added_mass_kg), the free surface's waves (>= 0) and
    viscous dissipation (>= 0). So

        U(z)^2 <= 2 (rho_w - rho_b) g V (z - z0) / (m + M(z)).

    A run or an experiment of this set-up that rises faster has taken energy
    from elsewhere. The bound holds for the box centred where `box` puts it,
    level."""
    if not 0.0 < box.relative_density < 1.0:
        raise ConfigError(f"relative_density = {box.relative_density} does not rise (it must lie in (0, 1))")
    heights = np.atleast_1d(np.asarray(bottom_heights_m, dtype=float))
    volume = box.length_m * box.height_m * (1.0 if box.width_m is None else box.width_m)
    mass = box.relative_density * tank.water_density_kg_m3 * volume
    lift = (1.0 - box.relative_density) * tank.water_density_kg_m3 * tank.gravity_m_s2 * volume
    bound = np.zeros(len(heights))
    for k, bottom in enumerate(heights):
        if bottom > start_bottom_m:
            added = submerged_heave_added_mass_kg(tank, box, float(bottom), grid_spacing_m)
            bound[k] = math.sqrt(2.0 * lift * (bottom - start_bottom_m) / (mass + added))
    return bound


def _check(tank: Tank, box: FloatingBox | None, grid_spacing_m: float, floating: bool = True) -> None:
    if not grid_spacing_m > 0.0:
        raise ConfigError(f"grid_spacing_m must be > 0, got {grid_spacing_m!r}")
    if not (tank.length_m > 0.0 and tank.water_depth_m > 0.0 and (tank.width_m is None or tank.width_m > 0.0)):
        raise ConfigError("the tank's length, width and water depth must be > 0")
    if box is None:
        return
    if (tank.width_m is None) != (box.width_m is None):
        raise ConfigError("a 3D tank and its box both need width_m; a 2D section neither")
    if floating and not 0.0 < box.relative_density < 1.0:
        raise ConfigError(f"relative_density = {box.relative_density} does not float a box (it must lie in (0, 1))")
    (x0, x1), (y0, y1) = _box_span(tank, box)
    across = 1.0 if tank.width_m is None else tank.width_m
    if not (0.0 < x0 and x1 < tank.length_m and (tank.width_m is None or (0.0 < y0 and y1 < across))):
        raise ConfigError("the box must lie inside the tank, clear of its walls")
    if floating and box.draft_m >= tank.water_depth_m:
        raise ConfigError(f"the box's draft {box.draft_m:g} m reaches the floor "
                          f"(water depth {tank.water_depth_m:g} m)")


def _box_span(tank: Tank, box: FloatingBox):
    centre_x = 0.5 * tank.length_m if box.centre_x_m is None else box.centre_x_m
    x = (centre_x - 0.5 * box.length_m, centre_x + 0.5 * box.length_m)
    if tank.width_m is None:
        return x, (0.0, 1.0)
    centre_y = 0.5 * tank.width_m if box.centre_y_m is None else box.centre_y_m
    return x, (centre_y - 0.5 * box.width_m, centre_y + 0.5 * box.width_m)


def _grid_lines(breaks, spacing):
    lines = [breaks[0]]
    for start, end in zip(breaks[:-1], breaks[1:]):
        count = max(1, int(round((end - start) / spacing)))
        lines.extend(np.linspace(start, end, count + 1)[1:])
    return np.array(lines)


class _Grid:
    """The water's cells on a tensor grid through the box's faces: their
    numbering, the free-surface cells (top layer, outside the box), the
    cells under the box's bottom and, for a box held under water
    (submerged_bottom_m), the cells over its top."""

    def __init__(self, tank: Tank, box: FloatingBox | None, spacing: float, submerged_bottom_m: float | None = None):
        depth = tank.water_depth_m
        x_breaks, y_breaks, z_breaks = [0.0, tank.length_m], [0.0, tank.width_m or 1.0], [0.0, depth]
        if box is not None:
            (x0, x1), (y0, y1) = _box_span(tank, box)
            x_breaks = [0.0, x0, x1, tank.length_m]
            y_breaks = [0.0, y0, y1, tank.width_m] if tank.width_m is not None else y_breaks
            # floating at its draft, or submerged with its bottom at submerged_bottom_m
            box_bottom = depth - box.draft_m if submerged_bottom_m is None else submerged_bottom_m
            box_top = depth if submerged_bottom_m is None else submerged_bottom_m + box.height_m
            z_breaks = [0.0, box_bottom, depth] if submerged_bottom_m is None else [0.0, box_bottom, box_top, depth]
        lines = [_grid_lines(x_breaks, spacing),
                 _grid_lines(y_breaks, spacing) if tank.width_m is not None else np.array(y_breaks),
                 _grid_lines(z_breaks, spacing)]
        self.spacings = [np.diff(line) for line in lines]
        x, y, z = np.meshgrid(*[0.5 * (line[1:] + line[:-1]) for line in lines], indexing="ij")
        self.dx, self.dy, self.dz = np.meshgrid(*self.spacings, indexing="ij")
        in_box = np.zeros(x.shape, bool)
        if box is not None:
            in_box = (x > x0) & (x < x1) & (y > y0) & (y < y1) & (z > box_bottom) & (z < box_top)
        self.index = np.full(x.shape, -1)
        self.cells = int((~in_box).sum())
        self.index[~in_box] = np.arange(self.cells)
        top = self.index[:, :, -1]
        self.surface_cells = top[top >= 0]
        self.surface_area = (self.dx * self.dy)[:, :, -1][top >= 0]
        self.half_top = 0.5 * self.spacings[2][-1]
        if box is not None:
            below = int(np.searchsorted(lines[2], box_bottom)) - 1
            footprint = in_box[:, :, below + 1]
            self.bottom_cells = self.index[:, :, below][footprint]
            self.bottom_area = (self.dx * self.dy)[:, :, below][footprint]
            self.half_below = 0.5 * self.spacings[2][below]
            # a submerged box's top: the cells over it (none for a floating box)
            above = int(np.searchsorted(lines[2], box_top))
            self.top_cells = self.index[:, :, above][footprint] if above < len(lines[2]) - 1 else np.zeros(0, int)
            self.top_area = (self.dx * self.dy)[:, :, above][footprint] if len(self.top_cells) else np.zeros(0)
            self.half_above = 0.5 * self.spacings[2][above] if len(self.top_cells) else 0.0
        else:
            self.bottom_cells, self.bottom_area, self.half_below = np.zeros(0, int), np.zeros(0), 0.0
            self.top_cells, self.top_area, self.half_above = np.zeros(0, int), np.zeros(0), 0.0

    def laplacian(self):
        """The finite-volume Laplacian (flux (phi_b - phi_a) A / distance
        through every face between two water cells; walls, floor and the
        box's sides carry none), with phi_s = 0 on the free surface; and the
        surface faces' conductances A / half_top."""
        import scipy.sparse as sparse

        rows, columns, values = [], [], []
        for axis, area in ((0, self.dy * self.dz), (1, self.dx * self.dz), (2, self.dx * self.dy)):
            lower, upper = [slice(None)] * 3, [slice(None)] * 3
            lower[axis], upper[axis] = slice(0, -1), slice(1, None)
            a, b = self.index[tuple(lower)], self.index[tuple(upper)]
            shape = [1, 1, 1]
            shape[axis] = -1
            distance = (0.5 * (self.spacings[axis][:-1] + self.spacings[axis][1:])).reshape(shape)
            conductance = np.broadcast_to(area[tuple(lower)] / distance, a.shape)
            both = (a >= 0) & (b >= 0)
            a, b, conductance = a[both], b[both], conductance[both]
            rows += [a, b, a, b]
            columns += [b, a, a, b]
            values += [conductance, conductance, -conductance, -conductance]
        surface_conductance = self.surface_area / self.half_top
        rows.append(self.surface_cells)
        columns.append(self.surface_cells)
        values.append(-surface_conductance)
        laplacian = sparse.csc_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(columns))),
                                      shape=(self.cells, self.cells))
        return laplacian, surface_conductance
