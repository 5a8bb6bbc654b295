"""HDF5 output (h5py): one file per run, and an XDMF file beside it that
ParaView opens directly.

Layout of RUN.h5
  /                 attrs: case, dim, per_unit_depth, version_fsi/numpy/numba/h5py,
                    parameters (JSON of SPHParameters), config (JSON of the
                    scenario's config, scenarios only), seed, status ("running",
                    "completed", "blow-up: ..."), steps, sim_time_s, removed_fluid
                    (left the domain), excluded_fluid (left the density band)
  /frames/NNNNNN    one group per output frame, attrs time_s, step, removed_fluid;
                    datasets (N = particles in that frame, gzip-compressed, chunked):
      position (N,3) m, velocity (N,3) m/s, density (N,) kg/m^3, pressure (N,) Pa,
      mass (N,) kg (per metre of depth in 2D; rho0 dp^dim on the lattice, the
      water's share beside a 2D solid: fsi.build.fluid_fitting.water_shares_2d),
      kind (N,) int8 (fsi.sph.particles.ParticleKind: 0 fluid, 1 fixed wall,
      2 moving wall, 3 body), group (N,) int32 (body or motion index, -1 none),
      identity (N,) int32 (index at t = 0: follow a particle across frames)
  /bodies           every coupling step (every time step), B = free bodies, attrs names (JSON):
      time_s (T,), position_m (T,B,3) centre of mass, orientation_wxyz (T,B,4)
      body -> world, linear_velocity_m_s (T,B,3), angular_velocity_rad_s (T,B,3),
      fluid_force_n (T,B,3), fluid_torque_nm (T,B,3) about the centre of mass,
      contact_force_n (T,B,3), contact_torque_nm (T,B,3) (the DBC contact part
      from walls and other bodies), rig_force_n (T,B,3) (springs and dampers,
      fsi.bodies.restraint; only where a body has a rig); world frame, per
      metre of depth in 2D
  /series/NAME      one group per instrument (fsi.run.measurements): time_s (T,) and
                    one dataset per quantity, time along the first axis

Series are buffered in memory and appended (resizable datasets) at every
frame, every checkpoint and at the end; every write is followed by a flush,
so a run that stops early, even by SIGKILL, keeps all it wrote up to its
last frame (the XDMF index lists exactly the frames flushed). A run
continued from a checkpoint reopens the file and drops what was written
after the checkpoint (`RunWriter.resume`).
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
from enum import Enum
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import h5py
import numpy as np

from fsi.config import ConfigError
from fsi.sph.terms.eos import pressure


def _versions() -> dict:
    result = {}
    for package in ("fsi", "numpy", "numba", "h5py"):
        try:
            result[package] = version(package)
        except PackageNotFoundError:
            result[package] = "unknown"
    return result


def jsonable(value):
    """A value as JSON can hold it: enums by value, dataclasses as dicts,
    numpy scalars and arrays as numbers and lists, and a float that is not
    finite as None (JSON has no NaN)."""
    if isinstance(value, Enum):
        return value.value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: jsonable(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, np.integer)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_text(value, indent: int | None = None) -> str:
    """The one JSON writer of run results, configs and tables."""
    return json.dumps(jsonable(value), indent=indent)


def parameters_json(parameters) -> str:
    """A frozen dataclass (parameters, a scenario config) as JSON."""
    return json_text(parameters)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write a file whole or not at all: a partial file beside it, then a
    rename (a kill mid-write leaves the previous version, never half of one)."""
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    partial.write_text(text)
    os.replace(partial, path)


def write_rows_csv(path: str | Path, rows: list[dict]) -> None:
    """Rows of dicts as CSV (the union of their keys, in order of appearance), atomically."""
    import csv
    import io
    columns: list[str] = []
    for row in rows:
        columns.extend(k for k in row if k not in columns)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=columns)
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(path, text.getvalue())


_COMPRESSION = dict(compression="gzip", compression_opts=4, shuffle=True)

#: per-frame particle datasets: (name, XDMF attribute type or None for the geometry)
FRAME_FIELDS = (("position", None), ("velocity", "Vector"), ("density", "Scalar"), ("pressure", "Scalar"),
                ("mass", "Scalar"), ("kind", "Scalar"), ("group", "Scalar"), ("identity", "Scalar"))


class RunWriter:
    """Writes one run: particle frames, body series, instrument series, and
    the XDMF index of the frames (rewritten with each frame)."""

    def __init__(self, path: str | Path, case, config=None, seed: int | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.xdmf_path = self.path.with_suffix(".xdmf")
        self.file = h5py.File(self.path, "w")
        self.file.attrs["case"] = case.name
        self.file.attrs["parameters"] = parameters_json(case.parameters)
        if config is not None:
            self.file.attrs["config"] = parameters_json(config)
        if seed is not None:
            self.file.attrs["seed"] = seed
        self.file.attrs["dim"] = case.parameters.dim
        self.file.attrs["per_unit_depth"] = case.parameters.dim == 2
        # what the fluid particles stand for at the start (CaseBuilder fills boxes with the particles that fit)
        self.file.attrs["fluid_particles"] = case.fluid_count
        self.file.attrs["fluid_mass_kg"] = case.fluid_mass_kg
        self.file.attrs["fluid_volume_m3"] = case.fluid_volume_m3
        for package, number in _versions().items():
            self.file.attrs[f"version_{package}"] = number
        self.file.attrs["status"] = "running"
        self.frames = self.file.create_group("frames")
        self.series = self.file.create_group("series")
        self.body_names = [spec.name for spec in case.bodies]
        self._frame_index = 0
        self._buffers: dict[str, dict[str, list]] = {}
        self.file.flush()

    @classmethod
    def resume(cls, path: str | Path, case, time_s: float) -> "RunWriter":
        """Reopen a run file to continue it from a checkpoint at time_s: the
        frames and series rows written after that time (by the run that
        was killed) are dropped, so the continued run appends without gaps
        or repeats."""
        writer = cls.__new__(cls)
        writer.path = Path(path)
        writer.xdmf_path = writer.path.with_suffix(".xdmf")
        if not writer.path.exists():
            from fsi.config import ConfigError
            raise ConfigError(f"{writer.path} is missing: a checkpoint continues the run file it was written with")
        writer.file = h5py.File(writer.path, "a")
        writer.file.attrs["status"] = "running"
        writer.frames = writer.file.require_group("frames")
        writer.series = writer.file.require_group("series")
        writer.body_names = [spec.name for spec in case.bodies]
        later = [key for key in writer.frames if writer.frames[key].attrs["time_s"] > time_s + 1e-12]
        for key in later:
            del writer.frames[key]
        kept = sorted(writer.frames)
        if kept != [f"{i:06d}" for i in range(len(kept))]:
            raise ValueError(f"{writer.path}: frames are not numbered 0..{len(kept) - 1}; the file was not "
                             "written by fsi's RunWriter")
        writer._frame_index = len(kept)
        groups = [writer.series[name] for name in writer.series]
        if "bodies" in writer.file:
            groups.append(writer.file["bodies"])
        for group in groups:
            if "time_s" not in group:
                continue
            rows = int(np.searchsorted(group["time_s"][...], time_s + 1e-12, side="right"))
            for dataset in group.values():
                if dataset.maxshape[0] is None:
                    dataset.resize(rows, axis=0)
                else:
                    raise ValueError(f"{writer.path}: series {group.name} cannot be continued (not resizable)")
        writer._buffers = {}
        writer.file.flush()
        writer._write_xdmf()
        return writer

    # -- particles -------------------------------------------------------------
    def write_frame(self, simulation) -> None:
        state = simulation.state
        p = simulation.parameters
        group = self.frames.create_group(f"{self._frame_index:06d}")
        group.attrs["time_s"] = simulation.time_s
        group.attrs["step"] = simulation.step_count
        group.attrs["removed_fluid"] = simulation.removed_fluid
        group.attrs["excluded_fluid"] = simulation.excluded_fluid
        group.attrs["leaked_fluid"] = simulation.leaked_fluid
        data = {"position": state.position, "velocity": state.velocity, "density": state.density,
                "pressure": pressure(state.density, p.reference_density_kg_m3, p.tait_b_pa, p.eos_gamma),
                "mass": state.mass, "kind": state.kind, "group": state.group, "identity": state.identity}
        for name, _ in FRAME_FIELDS:
            group.create_dataset(name, data=data[name], **_COMPRESSION)
        self._frame_index += 1
        self.flush_series()
        self._write_xdmf()

    # -- time series -----------------------------------------------------------
    def append_series(self, name: str, row: dict[str, np.ndarray | float]) -> None:
        """One row of the series NAME (a dict with time_s and the quantities);
        written at the next frame, flush_series() or close()."""
        buffer = self._buffers.setdefault(name, {})
        for key, value in row.items():
            buffer.setdefault(key, []).append(np.asarray(value, dtype=float))

    def write_series(self, name: str, columns: dict[str, np.ndarray]) -> None:
        """A whole series at once (validation cases); replaces one of that name."""
        if name in self.series:
            del self.series[name]
        for key, values in columns.items():
            self._buffers.setdefault(name, {}).setdefault(key, []).extend(np.asarray(v, dtype=float) for v in values)
        self.flush_series()

    def flush_series(self) -> None:
        for name, columns in self._buffers.items():
            if not columns or not next(iter(columns.values())):
                continue
            group = self.file.require_group(name) if name.startswith("/") else self.series.require_group(name)
            if name == "/bodies":
                group.attrs["names"] = json.dumps(self.body_names)
            for key, rows in columns.items():
                block = np.stack(rows)
                if key not in group:
                    group.create_dataset(key, data=block, maxshape=(None,) + block.shape[1:],
                                         chunks=(max(1, min(1024, len(block))),) + block.shape[1:], **_COMPRESSION)
                else:
                    dataset = group[key]
                    dataset.resize(dataset.shape[0] + len(block), axis=0)
                    dataset[-len(block):] = block
                rows.clear()
        self.file.flush()

    def close(self, summary) -> None:
        self.flush_series()
        self.file.attrs["status"] = summary.status if summary.blow_up is None else f"blow-up: {summary.blow_up}"
        self.file.attrs["steps"] = summary.steps
        self.file.attrs["sim_time_s"] = summary.sim_time_s
        self.file.attrs["removed_fluid"] = summary.removed_fluid
        self.file.attrs["excluded_fluid"] = summary.excluded_fluid
        self.file.attrs["leaked_fluid"] = summary.leaked_fluid
        self.file.close()

    # -- XDMF ------------------------------------------------------------------
    def _write_xdmf(self) -> None:
        """The frames as a temporal collection of point clouds (XDMF 3), each
        attribute a reference into the HDF5 file; written to a temporary name
        and renamed, so the file on disk is always complete."""
        write_text_atomic(self.xdmf_path, xdmf_for(self.file, self.path.name))


def _xdmf_type(dtype: np.dtype) -> tuple[str, int]:
    """XDMF NumberType and Precision of a numpy dtype (one-byte integers are Char)."""
    if dtype.kind == "f":
        return "Float", dtype.itemsize
    if dtype.itemsize == 1:
        return ("Char" if dtype.kind == "i" else "UChar"), 1
    return ("Int" if dtype.kind == "i" else "UInt"), dtype.itemsize


def xdmf_for(h5: h5py.File, h5_name: str) -> str:
    """XDMF text indexing every frame of an open run file."""
    grids = []
    for key in sorted(h5["frames"]):
        frame = h5["frames"][key]
        n = frame["position"].shape[0]
        items = []
        for name, attribute_type in FRAME_FIELDS:
            dataset = frame[name]
            number_type, precision = _xdmf_type(dataset.dtype)
            dims = " ".join(str(d) for d in dataset.shape)
            item = (f'<DataItem Dimensions="{dims}" NumberType="{number_type}" Precision="{precision}" '
                    f'Format="HDF">{h5_name}:/frames/{key}/{name}</DataItem>')
            if attribute_type is None:
                items.insert(0, f'<Geometry GeometryType="XYZ">{item}</Geometry>')
            else:
                items.append(f'<Attribute Name="{name}" AttributeType="{attribute_type}" Center="Node">'
                             f'{item}</Attribute>')
        grids.append(f'   <Grid Name="frame {key}" GridType="Uniform">\n'
                     f'    <Time Value="{float(frame.attrs["time_s"])!r}"/>\n'
                     f'    <Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1"/>\n'
                     + "".join(f"    {item}\n" for item in items) + "   </Grid>\n")
    return ('<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n <Domain>\n'
            '  <Grid Name="particles" GridType="Collection" CollectionType="Temporal">\n'
            + "".join(grids) + "  </Grid>\n </Domain>\n</Xdmf>\n")


def open_run(path: str | Path) -> h5py.File:
    """Open a run file (or the one run .h5 in a run directory, its checkpoint aside) read-only."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"no run at {path}: no such directory or file")
    if path.is_dir():
        files = sorted(p for p in path.glob("*.h5") if p.name != "checkpoint.h5")     # fsi.run.checkpoint's file
        if not files:
            raise ConfigError(f"{path} is not a run directory: it holds no run file (NAME.h5)")
        if len(files) > 1:
            raise ConfigError(f"{path} holds {len(files)} run files ({', '.join(p.name for p in files)}); "
                              "name the one to open")
        path = files[0]
    try:
        return h5py.File(path, "r")
    except OSError as error:
        raise ConfigError(f"{path} is not a readable HDF5 run file: {error}") from None
