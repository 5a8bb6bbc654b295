"""Building a case: fluid blocks, tanks and walls of boundary particles on
a lattice of spacing dp, with a hydrostatic initial density.

Lattice convention: a surface at coordinate s has boundary particles at
s - (k + 1/2) dp outside it and fluid particles at s + (k + 1/2) dp inside it,
so the effective DBC wall, halfway between the two, lies on s. Boxes of any
size are filled with the particles that fit (fsi.build.boxes), one convention
for fluid blocks, tanks and boundary blocks.
2D cases live in the x-z plane (all y = 0) and ignore the y extents.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from fsi.bodies.types import BodyState, DegreesOfFreedom, MassProperties, RigidBodySpec
from fsi.build.boxes import WHOLE_TOLERANCE, FluidBlock, cells_that_fit, filled_box, lattice
from fsi.build.ghosts import SolidOccupancy, tank_ghosts_with_crest, unburied_box_ghosts, unburied_ghosts
from fsi.config import ConfigError, DomainBounds, SPHParameters, WallTreatment
from fsi.sph.guards import Container, points_in_walls
from fsi.bodies.motion import PrescribedMotion
from fsi.sph.particles import NO_GROUP, ParticleKind, ParticleState
from fsi.sph.periodic import AXIS_NAMES, PeriodicAxis
from fsi.build.open_boundaries import INLET, OUTLET, initial_buffer_points, make_open_boundary
from fsi.sph.terms.damping import DampingZone
from fsi.sph.terms.eos import density_from_pressure


class _Chunk(NamedTuple):
    """Particles the builder has laid out, of one kind and group."""

    points: np.ndarray                     # (M, 3) [m]
    kind: int                              # ParticleKind
    group: int
    ghost: np.ndarray | None = None        # (M, 3) mDBC ghost offsets [m]; fluid has none
    volume: float | np.ndarray | None = None   # [m^dim] each particle stands for; None: dp^dim
    box: tuple | None = None               # (lower, upper) [m] of a boundary block, whose ghosts mirror through its faces
    faces: tuple | None = None             # the block's faces its ghosts mirror through ("+x", ...); None: all


@dataclass
class Case:
    """Everything a Simulation needs to start."""

    name: str
    parameters: SPHParameters
    state: ParticleState
    domain: DomainBounds
    motions: dict[int, PrescribedMotion] = field(default_factory=dict)
    bodies: list[RigidBodySpec] = field(default_factory=list)     # free body i owns particle group i
    statics: list[tuple[str, object]] = field(default_factory=list)   # (name, trimesh) for contact
    #: named fixed or moving solids: the identities (ParticleState.identity) of their particles,
    #: for the load on a structure
    structures: dict[str, np.ndarray] = field(default_factory=dict)
    #: open-topped tanks (fsi.sph.guards.Container): fluid found inside their walls has leaked
    containers: list = field(default_factory=list)
    #: the fluid blocks as asked and as filled (FluidBlock)
    fluid_blocks: list = field(default_factory=list)
    #: passive absorption: the fluid's velocity is reduced in each (fsi.sph.terms.damping.DampingZone)
    damping_zones: list = field(default_factory=list)
    #: periodic boundaries (fsi.sph.periodic.PeriodicAxis), at most one per axis x, y
    periodic: list = field(default_factory=list)
    #: inlet and outlet buffer zones (fsi.sph.open_boundary.OpenBoundary); buffer particles of zone i have group i
    open_boundaries: list = field(default_factory=list)

    @property
    def fluid_count(self) -> int:
        return int(np.count_nonzero(self.state.fluid))

    @property
    def fluid_mass_kg(self) -> float:
        """[kg; kg/m in 2D] the water the fluid particles stand for."""
        return float(self.state.mass[self.state.fluid].sum())

    @property
    def fluid_volume_m3(self) -> float:
        """[m^3; m^2 in 2D] the fluid's mass over the reference density."""
        return self.fluid_mass_kg / self.parameters.reference_density_kg_m3


class CaseBuilder:
    def __init__(self, parameters: SPHParameters):
        self.parameters = parameters
        self._chunks: list[_Chunk] = []
        self._fluid_blocks: list[FluidBlock] = []
        self._motions: dict[int, PrescribedMotion] = {}
        self._bodies: list[RigidBodySpec] = []
        self._statics: list[tuple[str, object]] = []
        self._damping_zones: list[DampingZone] = []
        self._periodic: list[PeriodicAxis] = []
        self._open_boundaries = []
        self._wall_slabs: list[tuple[str, np.ndarray, np.ndarray]] = []     # name, lower, upper corner [m]
        self._containers: list[Container] = []
        self._solids: list[tuple[object, int]] = []     # (mesh, its chunk): solids that fluid must not overlap
        self._structure_chunks: dict[str, list[int]] = {}   # name -> indices into _chunks
        self._resting: list[int] = []           # bodies that must start on a floor, clear of every solid

    @property
    def dp(self) -> float:
        return self.parameters.particle_spacing_m

    def _box(self, lower, upper):
        lower = np.array(lower, dtype=float)
        upper = np.array(upper, dtype=float)
        if lower.shape != (3,) or upper.shape != (3,):
            raise ConfigError("box corners have three components (x, y, z); use y = 0 in 2D")
        if self.parameters.dim == 2:
            lower[1] = upper[1] = 0.0
        checked = [0, 2] if self.parameters.dim == 2 else [0, 1, 2]
        for d in checked:
            if not (math.isfinite(lower[d]) and math.isfinite(upper[d])):
                raise ConfigError(f"box {lower.tolist()} - {upper.tolist()} has a corner that is not a finite number")
            if cells_that_fit(upper[d] - lower[d], self.dp) < 1:
                raise ConfigError(f"box {lower.tolist()} - {upper.tolist()} is thinner than dp = {self.dp} along axis {d}")
        return lower, upper

    def add_fluid_block(self, lower, upper) -> "CaseBuilder":
        """Fluid filling the box [lower, upper] with the particles that fit
        (fsi.build.boxes); `fluid_blocks` of the built case says what
        was filled."""
        lower, upper = self._box(lower, upper)
        points = lattice(lower, upper, self.dp, self.parameters.dim)
        self._chunks.append(_Chunk(points, ParticleKind.FLUID, NO_GROUP))
        self._fluid_blocks.append(FluidBlock(lower, upper, filled_box(lower, upper, self.dp, self.parameters.dim),
                                             len(points)))
        return self

    def add_tank(self, inner_lower, inner_upper, layers: int | None = None) -> "CaseBuilder":
        """Floor and side walls around the open-topped box [inner_lower,
        inner_upper]; where an extent is not a whole number of dp, the walls
        stand on the faces of the box that the lattice from inner_lower fills
        (fsi.build.boxes)."""
        inner_lower, inner_upper = self._box(inner_lower, inner_upper)
        inner_upper = filled_box(inner_lower, inner_upper, self.dp, self.parameters.dim)
        layers = layers if layers is not None else self.parameters.wall_layers
        thickness = layers * self.dp
        outer_lower = inner_lower - thickness
        outer_upper = inner_upper + thickness
        outer_upper[2] = inner_upper[2]
        if self.parameters.dim == 2:
            outer_lower[1] = outer_upper[1] = 0.0
        points = lattice(outer_lower, outer_upper, self.dp, self.parameters.dim)
        axes = [0, 2] if self.parameters.dim == 2 else [0, 1, 2]
        inside = np.ones(len(points), dtype=bool)
        for d in axes:
            inside &= (points[:, d] > inner_lower[d]) & (points[:, d] < inner_upper[d])
        wall = points[~inside]
        # the nearest point of the fluid box is the wall surface (the corner point
        # for corner particles); the ghost node is the mirror image through it
        surface = np.clip(wall, inner_lower, inner_upper)
        ghost = 2.0 * (surface - wall)
        # plain DBC where three walls meet (3D): with ghost nodes mirrored through
        # the vertex, the fluid particle in each bottom corner of the rising-block
        # tank sank into the floor at t = 0.09 s; with DBC there none leaks
        ghost[np.count_nonzero(ghost, axis=1) == 3] = 0.0
        ghost = tank_ghosts_with_crest(wall, ghost, inner_upper[2], self.dp)
        self._chunks.append(_Chunk(wall, ParticleKind.FIXED_BOUNDARY, NO_GROUP, ghost))
        self._containers.append(Container(inner_lower.copy(), inner_upper.copy(), thickness))
        # the same walls as convex slabs, for the rigid-body backends' contact
        slabs = [(outer_lower, np.array([outer_upper[0], outer_upper[1], inner_lower[2]]))]
        for d in axes[:-1]:
            low_side, high_side = outer_upper.copy(), outer_lower.copy()
            low_side[d] = inner_lower[d]
            high_side[d] = inner_upper[d]
            slabs += [(outer_lower, low_side), (high_side, outer_upper)]
        self._wall_slabs += [(f"tank slab {len(self._wall_slabs) + k}", low.copy(), high.copy())
                             for k, (low, high) in enumerate(slabs)]
        return self

    def _slab_mesh(self, lower, upper):
        import trimesh
        from fsi.build.geometry import box_prism
        centre = 0.5 * (np.asarray(lower) + np.asarray(upper))
        size = np.asarray(upper) - np.asarray(lower)
        if self.parameters.dim == 2:
            return box_prism(size[0], size[2], (centre[0], 0.0, centre[2]))
        return trimesh.creation.box(extents=size, transform=trimesh.transformations.translation_matrix(centre))

    def _name_structure(self, name: str | None) -> None:
        """The chunk just added belongs to the structure `name` (None:
        anonymous); solids given the same name form one structure (the posts
        and rail of a balustrade), whose load is their sum."""
        if name is not None:
            self._structure_chunks.setdefault(name, []).append(len(self._chunks) - 1)

    def add_boundary_block(self, lower, upper, motion: PrescribedMotion | None = None,
                           name: str | None = None, wet_faces: tuple[str, ...] | None = None) -> int:
        """A solid block of boundary particles; with a motion law it moves
        (a gate, a paddle). A named block's load can be measured
        (fsi.run.measurements.StructureLoad). wet_faces (mDBC): the faces the
        water meets, as "+x", "-x", "+z", "-z" (and "+y", "-y" in 3D); each
        particle's ghost node mirrors through the nearest of them. None: all
        faces, right for a block in the water; a thin paddle or wall with
        water on one side needs its wet face named, or the layers nearer its
        dry face mirror into the air, get no pressure, and let the water in
        (measured: a 3-layer flap in 1 m of water leaked in 0.13 s). Returns
        its group index."""
        lower, upper = self._box(lower, upper)
        faces = _face_names(wet_faces, self.parameters.dim)
        upper = filled_box(lower, upper, self.dp, self.parameters.dim)     # its ghost nodes mirror through the filled faces
        group = len(self._motions) if motion is not None else NO_GROUP
        kind = ParticleKind.MOVING_BOUNDARY if motion is not None else ParticleKind.FIXED_BOUNDARY
        if motion is not None:
            self._motions[group] = motion
        points = lattice(lower, upper, self.dp, self.parameters.dim)
        # its ghost nodes are placed at build, through its faces (_place_ghost_nodes)
        self._chunks.append(_Chunk(points, kind, group, box=(lower, upper), faces=faces))
        self._name_structure(name)
        if motion is None:        # a fixed floor or wall is contact geometry too (a backend's statics do not move)
            self._wall_slabs.append((name or f"block {len(self._wall_slabs)}", lower.copy(), upper.copy()))
            # and fluid found inside it has leaked (fsi.sph.guards)
            self._containers.append(Container(lower.copy(), upper.copy(), 0.0, solid=True))
        return group

    def add_damping_zone(self, start_m, end_m, overlimit_m: float = 0.0,
                         reduction_per_s: float = 10.0) -> "CaseBuilder":
        """A damping zone (fsi.sph.terms.damping): the fluid's velocity is
        reduced from nothing at the plane through start_m to its fullest at
        the plane through end_m (normal from start to end), and fully for
        overlimit_m [m] past it; reduction_per_s [1/s] the largest rate. The
        end of a wave flume, so that waves are absorbed rather than reflected."""
        self._damping_zones.append(DampingZone(tuple(start_m), tuple(end_m), overlimit_m, reduction_per_s))
        return self

    def add_periodic(self, axis: str, lower_m: float, upper_m: float) -> "CaseBuilder":
        """Make the case periodic along `axis` ("x", or "y" in 3D) over
        [lower_m, upper_m) [m] (fsi.sph.periodic): fluid leaving one face
        comes back through the other, and neighbours are found across the
        seam. The period is a whole number of dp, nothing solid lies outside
        the interval along the axis (build floors and walls along it with
        add_boundary_block over [lower_m, upper_m)), and no body comes within
        the kernel support of a face: each refused when the case is run."""
        if axis not in AXIS_NAMES:
            raise ConfigError(f"a periodic axis is 'x' or 'y', got {axis!r}")
        self._periodic.append(PeriodicAxis(AXIS_NAMES[axis], float(lower_m), float(upper_m)))
        return self

    def add_inlet(self, lower, upper, flow: str = "+x", velocity_m_s=0.0, depth_m=None) -> "CaseBuilder":
        """An inlet buffer zone (fsi.sph.open_boundary) filling the box
        [lower, upper], at least a kernel support thick along `flow` ("+x",
        "-x"; "+y", "-y" in 3D), its open plane the box's downstream face.
        velocity_m_s [m/s] along `flow`: a number, a function of t [s] or a
        Hydrograph (fsi.sph.hydrograph; its depth column, where it has one,
        is the depth unless depth_m is given). depth_m [m] above the box's
        floor (its lower z): a number, a function of t, a Hydrograph, or
        None for the level of the fluid next to the plane. Build the floor
        (and side walls) under and beside the box with add_boundary_block."""
        from fsi.sph.hydrograph import Hydrograph
        if depth_m is None and isinstance(velocity_m_s, Hydrograph) and velocity_m_s.depth_m is not None:
            depth_m = velocity_m_s
        name = f"inlet {len(self._open_boundaries)}"
        self._open_boundaries.append(make_open_boundary(INLET, lower, upper, flow, velocity_m_s, depth_m,
                                                        self.parameters, name))
        return self

    def add_outlet(self, lower, upper, flow: str = "+x", depth_m=None, non_reflecting=None) -> "CaseBuilder":
        """An outlet buffer zone filling the box [lower, upper], its open
        plane the box's upstream face: fluid that crosses it becomes buffer,
        moves with the velocity extrapolated from the fluid and leaves the
        run past the box's far face. Its density is hydrostatic below
        depth_m (a level to hold, as for add_inlet) or, with None, below the
        fluid's level at its plane. non_reflecting=(U0, h0) [m/s, m], the
        base flow: the velocity follows that level by the shallow-water
        characteristic entering the outlet, u = U0 + 2 (sqrt(g h) -
        sqrt(g h0)), so that a long wave (a flood) leaves without reflection
        and the level is the upstream end's to set."""
        name = f"outlet {len(self._open_boundaries)}"
        self._open_boundaries.append(make_open_boundary(OUTLET, lower, upper, flow, None, depth_m,
                                                        self.parameters, name, riemann_base=non_reflecting))
        return self

    def add_structure(self, mesh, motion: PrescribedMotion | None = None, layers: int | None = None,
                      name: str | None = None) -> int:
        """A fixed (or, with a motion law, moving) solid from a trimesh mesh:
        boundary particles `layers` deep inside its surface (default: a kernel
        support). Fluid overlapping it is removed at build, and the fluid's
        first layers around it follow it (`_fit_fluid_to_solids`). Returns
        its motion group (NO_GROUP when fixed)."""
        from fsi.build.solids import solid_particle_volume, solid_particles
        points, ghost = solid_particles(mesh, self.dp, self.parameters.dim,
                                        layers if layers is not None else self.parameters.wall_layers,
                                        what=name or "structure")
        group = NO_GROUP
        kind = ParticleKind.FIXED_BOUNDARY
        if motion is not None:
            group, kind = len(self._motions), ParticleKind.MOVING_BOUNDARY
            self._motions[group] = motion
        self._solids.append((mesh, len(self._chunks)))
        self._chunks.append(_Chunk(points, kind, group, ghost,
                                   solid_particle_volume(mesh, self.dp, self.parameters.dim)))
        self._name_structure(name)
        self._statics.append((name or f"structure {len(self._statics)}", mesh))
        return group

    def add_body(self, name: str, mesh, density_kg_m3: float | None = None, mass_kg: float | None = None,
                 velocity_m_s=(0.0, 0.0, 0.0), angular_velocity_rad_s=(0.0, 0.0, 0.0),
                 dofs: DegreesOfFreedom | None = None, layers: int | None = None, filled: bool = False,
                 friction: float = 0.5, restitution: float = 0.0, asleep_until_wet: bool = False,
                 mass: MassProperties | None = None, flooding=None, contact_by_particles: bool = True,
                 held_until_s: float = 0.0, rig=None) -> int:
        """A free rigid body moved by the fluid, from a closed trimesh mesh where
        it stands at t = 0: mass properties from trimesh for the given density
        or mass (per metre of depth in 2D), or `mass` as given (a car's from
        its specification: fsi.build.vehicles), boundary particles a kernel
        support deep (or `filled`). In 2D the body is kept in the x-z plane
        whatever `dofs` says. asleep_until_wet, held_until_s, flooding,
        contact_by_particles, rig (fsi.bodies.restraint.BodyRig): see
        RigidBodySpec. Returns the body index."""
        from fsi.build.geometry import mass_properties
        from fsi.build.solids import solid_particle_volume, solid_particles
        dim = self.parameters.dim
        if any(spec.name == name for spec in self._bodies):
            raise ConfigError(f"two bodies are named {name!r}")
        if mass is None:
            mass = mass_properties(mesh, dim, density_kg_m3, mass_kg, what=f"body {name!r}")
        elif density_kg_m3 is not None or mass_kg is not None:
            raise ConfigError(f"body {name!r}: give its mass properties or a density or a mass, not both")
        dofs = dofs or DegreesOfFreedom()
        if rig is not None and hasattr(rig, "check_against_gravity"):
            rig.check_against_gravity(self.parameters.gravity_m_s2, f"body {name!r}")
        if dim == 2:
            dofs = dofs.restricted_to_plane()
            velocity_m_s = (velocity_m_s[0], 0.0, velocity_m_s[2])
            angular_velocity_rad_s = (0.0, angular_velocity_rad_s[1], 0.0)
        layers = None if filled else (layers if layers is not None else self.parameters.wall_layers)
        points, ghost = solid_particles(mesh, self.dp, dim, layers, what=f"body {name!r}")
        index = len(self._bodies)
        self._bodies.append(RigidBodySpec(
            name=name, mass=mass, dofs=dofs, geometry=mesh, friction=friction, restitution=restitution,
            asleep_until_wet=asleep_until_wet, held_until_s=held_until_s, flooding=flooding,
            contact_by_particles=contact_by_particles, rig=rig,
            initial_state=BodyState(mass.centre_of_mass_m, linear_velocity_m_s=velocity_m_s,
                                    angular_velocity_rad_s=angular_velocity_rad_s)))
        self._solids.append((mesh, len(self._chunks)))
        self._chunks.append(_Chunk(points, ParticleKind.BODY_BOUNDARY, index, ghost,
                                   solid_particle_volume(mesh, self.dp, dim)))
        return index

    def must_rest_on_floor(self, body: int) -> None:
        """Check at build that the body (a parked car) starts standing on a
        floor, within dp of the boundary particles under it, and overlaps no
        other solid: each a ConfigError naming the body."""
        self._resting.append(body)

    def _check_resting_bodies(self) -> None:
        from scipy.spatial import cKDTree

        from fsi.build.geometry import inside_mesh
        chunk_of_body = {chunk.group: i for i, chunk in enumerate(self._chunks)
                         if chunk.kind == ParticleKind.BODY_BOUNDARY}
        names = {i: name for name, chunks in self._structure_chunks.items() for i in chunks}
        walls = np.concatenate([c.points for c in self._chunks if c.kind == ParticleKind.FIXED_BOUNDARY]
                               or [np.zeros((0, 3))])
        for body in self._resting:
            spec = self._bodies[body]
            own = self._chunks[chunk_of_body[body]].points
            for i, chunk in enumerate(self._chunks):
                if chunk.kind in (ParticleKind.FLUID, ParticleKind.BUFFER) or i == chunk_of_body[body]:
                    continue
                inside = inside_mesh(spec.geometry, chunk.points)
                if inside.any():
                    other = (f"body {self._bodies[chunk.group].name!r}" if chunk.kind == ParticleKind.BODY_BOUNDARY
                             else names.get(i, "a wall"))
                    raise ConfigError(f"body {spec.name!r} overlaps {other} at the start (at "
                                      f"{np.round(chunk.points[np.argmax(inside)], 4).tolist()} m): move it clear")
            lowest = own[:, 2].min()
            bottom = own[own[:, 2] <= lowest + 0.5 * self.dp]
            below = walls[(walls[:, 2] < lowest) & (walls[:, 2] >= lowest - 1.5 * self.dp)]
            if len(below) == 0 or cKDTree(below[:, :2]).query(bottom[:, :2], k=1)[0].min() > self.dp:
                raise ConfigError(f"body {spec.name!r} starts in the air: nothing solid lies within dp under its "
                                  f"lowest particles (z = {lowest:.4g} m); stand it on a floor")

    def _fit_fluid_to_solids(self) -> dict[int, np.ndarray]:
        """The fluid's first layers around each solid follow it
        (`fluid_fitted_to_solids_2d`: on curves along its outline;
        `fluid_fitted_to_solids_3d`: on its own lattice), instead of the
        lattice points closer than dp/2 to it being dropped. Returns, by chunk
        index, the water (M,) m^dim each particle of the fitted fluid chunk
        stands for; other chunks' particles stand for their `_Chunk.volume`."""
        # all the fluid at once: a solid between two fluid blocks gets its layers once
        fluid_chunks = [i for i, chunk in enumerate(self._chunks) if chunk.kind == ParticleKind.FLUID]
        if not self._solids or not fluid_chunks:
            return {}
        from fsi.build.fluid_fitting import fluid_fitted_to_solids_2d, fluid_fitted_to_solids_3d
        fluid = np.concatenate([self._chunks[i].points for i in fluid_chunks])
        walls = [i for i, chunk in enumerate(self._chunks) if chunk.kind != ParticleKind.FLUID]
        wall_points = np.concatenate([self._chunks[i].points for i in walls])
        meshes = [mesh for mesh, _ in self._solids]
        layers = self.parameters.wall_layers
        if self.parameters.dim == 2:
            fitted, shares = fluid_fitted_to_solids_2d(fluid, meshes, wall_points, self.dp, layers)
        else:
            solid_of_chunk = {chunk: j for j, (_, chunk) in enumerate(self._solids)}
            wall_solid = np.concatenate([np.full(len(self._chunks[i].points), solid_of_chunk.get(i, -1))
                                         for i in walls])
            fitted, shares = fluid_fitted_to_solids_3d(fluid, meshes, wall_points, wall_solid, self.dp, layers)
        for i in fluid_chunks:
            self._chunks[i] = _Chunk(fitted if i == fluid_chunks[0] else np.zeros((0, 3)), ParticleKind.FLUID,
                                     NO_GROUP)
        return {fluid_chunks[0]: shares}

    def _hydrostatic_pressure(self, points: np.ndarray, kind: int) -> np.ndarray:
        """p = rho0 |g| (surface - z) under each fluid block's surface; a
        boundary particle counts as under a block when it lies within one
        kernel support of the block's footprint (the wall it holds up)."""
        g = abs(self.parameters.gravity_m_s2[2])
        rho0 = self.parameters.reference_density_kg_m3
        reach = 0.0 if kind == ParticleKind.FLUID else self.parameters.support_radius_m
        pressure = np.zeros(len(points))
        horizontal = [0] if self.parameters.dim == 2 else [0, 1]
        for block in self._fluid_blocks:
            under = np.ones(len(points), dtype=bool)
            for d in horizontal:
                under &= (points[:, d] >= block.lower_m[d] - reach) & (points[:, d] <= block.filled_upper_m[d] + reach)
            depth = np.clip(block.filled_upper_m[2] - points[:, 2], 0.0, None)
            pressure = np.where(under, np.maximum(pressure, rho0 * g * depth), pressure)
        return pressure

    def _keep_fluid_out_of_tank_walls(self) -> None:
        """Drop fluid closer than dp/2 to a tank's inner face or past it: a
        block whose upper face is a tank's but whose lattice is not (a block
        from x = 0.46 m to a tank's 1.0 m at dp = 0.03 m) would put a particle
        up to dp/2 past the face its walls stand on (fsi.build.boxes). Blocks and
        tanks of whole-dp extents on one lattice lose nothing."""
        if not self._containers:
            return
        margin = -0.5 * self.dp * (1 - WHOLE_TOLERANCE)      # negative: within dp/2 inside a face counts
        for i, chunk in enumerate(self._chunks):
            if chunk.kind == ParticleKind.FLUID and len(chunk.points):
                in_walls = points_in_walls(chunk.points, self._containers, margin, self.parameters.dim)
                if in_walls.any():
                    self._chunks[i] = chunk._replace(points=chunk.points[~in_walls])

    def _place_ghost_nodes(self) -> None:
        """mDBC's ghost nodes where water can be (fsi.build.ghosts): a block
        mirrors through its edges and its nearest faces that are not across
        a periodic axis (there the seam is inside the wall) and whose ghost
        node is not inside another fixed solid (a block's face on a floor);
        any other wall particle whose ghost node is inside another solid
        keeps plain DBC."""
        if self.parameters.wall_treatment != WallTreatment.MDBC:
            return
        periodic = {a.axis for a in self._periodic}
        fixed = [i for i, chunk in enumerate(self._chunks) if chunk.kind == ParticleKind.FIXED_BOUNDARY]
        occupancy = SolidOccupancy([self._chunks[i].points for i in fixed], self.dp)
        for i, chunk in enumerate(self._chunks):
            if chunk.kind not in (ParticleKind.FIXED_BOUNDARY, ParticleKind.MOVING_BOUNDARY):
                continue
            if chunk.box is None and chunk.ghost is None:
                continue
            solid = fixed.index(i) if i in fixed else -1
            if chunk.box is not None:
                ghost = unburied_box_ghosts(chunk.points, *chunk.box, self.parameters.dim, occupancy, solid, self.dp,
                                            skip=periodic, faces=chunk.faces)
            else:
                ghost = unburied_ghosts(chunk.ghost, chunk.points, occupancy, solid)
            self._chunks[i] = chunk._replace(ghost=ghost)

    def _fill_open_boundaries(self) -> None:
        """Each open boundary's buffer below its level at t = 0, once (a
        second build does not fill it again)."""
        if not self._open_boundaries or any(chunk.kind == ParticleKind.BUFFER for chunk in self._chunks):
            return
        fluid = [chunk.points for chunk in self._chunks if chunk.kind == ParticleKind.FLUID]
        fluid = np.concatenate(fluid) if fluid else np.zeros((0, 3))
        for index, boundary in enumerate(self._open_boundaries):
            # without a depth, to the fluid's level beside it (nothing where no fluid reaches it yet)
            self._chunks.append(_Chunk(initial_buffer_points(boundary, fluid, self.parameters),
                                       ParticleKind.BUFFER, index))

    def build(self, name: str, domain: DomainBounds | None = None, hydrostatic: bool = True) -> Case:
        p = self.parameters
        self._check_resting_bodies()
        self._keep_fluid_out_of_tank_walls()
        self._place_ghost_nodes()
        water_shares = self._fit_fluid_to_solids()
        if not any(chunk.kind == ParticleKind.FLUID and len(chunk.points) for chunk in self._chunks):
            raise ConfigError(f"case {name!r} has no fluid particles")
        self._fill_open_boundaries()
        positions, kinds, groups, densities, ghosts, masses = [], [], [], [], [], []
        starts = np.cumsum([0] + [len(chunk.points) for chunk in self._chunks])
        structures = {name: np.concatenate([np.arange(starts[i], starts[i + 1]) for i in chunks])
                      for name, chunks in self._structure_chunks.items()}
        mdbc = p.wall_treatment == WallTreatment.MDBC
        for i, (points, kind, group, ghost, volume, _, _) in enumerate(self._chunks):
            volume = water_shares.get(i, volume)
            masses.append(np.full(len(points), p.particle_mass_kg) if volume is None
                          else np.broadcast_to(p.reference_density_kg_m3 * volume, (len(points),)))
            if mdbc:                                   # plain DBC walls keep no ghost nodes
                ghosts.append(np.zeros_like(points) if ghost is None else ghost)
            positions.append(points)
            kinds.append(np.full(len(points), kind, dtype=np.int8))
            groups.append(np.full(len(points), group, dtype=np.int32))
            if hydrostatic:
                pressure = self._hydrostatic_pressure(points, kind)
                densities.append(density_from_pressure(pressure, p.reference_density_kg_m3, p.tait_b_pa, p.eos_gamma))
            else:
                densities.append(np.full(len(points), p.reference_density_kg_m3))
        position = np.concatenate(positions)
        state = ParticleState.from_arrays(position, np.zeros_like(position), np.concatenate(densities),
                                          np.concatenate(masses), np.concatenate(kinds), np.concatenate(groups),
                                          np.concatenate(ghosts) if mdbc else np.zeros((0, 3)),
                                          reference_positions=bool(self._bodies or self._motions))
        if domain is None:
            domain = default_domain(position, p.support_radius_m)
        # the tanks' walls as meshes only where a rigid-body backend will need
        # them for contact (free bodies): a fluid-only case never loads trimesh
        slabs = [(slab, self._slab_mesh(low, high)) for slab, low, high in self._wall_slabs] if self._bodies else []
        return Case(name=name, parameters=p, state=state, domain=domain, motions=dict(self._motions),
                    bodies=list(self._bodies), statics=list(self._statics) + slabs, structures=structures,
                    containers=list(self._containers), fluid_blocks=list(self._fluid_blocks),
                    damping_zones=list(self._damping_zones), periodic=list(self._periodic),
                    open_boundaries=list(self._open_boundaries))


_AXES = {"x": 0, "y": 1, "z": 2}


def _face_names(wet_faces, dim: int) -> tuple | None:
    """("+x", ...) checked, as ((axis, side), ...) with side -1 (lower) or +1 (upper)."""
    if wet_faces is None:
        return None
    allowed = ("+x", "-x", "+z", "-z") if dim == 2 else ("+x", "-x", "+y", "-y", "+z", "-z")
    names = (wet_faces,) if isinstance(wet_faces, str) else tuple(wet_faces)
    wrong = [name for name in names if name not in allowed]
    if wrong or not names:
        raise ConfigError(f"wet_faces names faces of the block among {', '.join(allowed)}; got {wet_faces!r}")
    return tuple((_AXES[name[1]], 1 if name[0] == "+" else -1) for name in names)


def default_domain(position: np.ndarray, margin: float) -> DomainBounds:
    """Bounding box of the particles grown by `margin`, with room above for
    splashes equal to the box height."""
    lower = position.min(axis=0) - margin
    upper = position.max(axis=0) + margin
    upper[2] += upper[2] - lower[2]
    return DomainBounds(tuple(lower), tuple(upper))
