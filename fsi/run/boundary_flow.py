"""What crossed a case's open boundaries (fsi.sph.open_boundary), as an
instrument of the runner: a series "open_boundaries" in the run's HDF5
file and the balance in its summary.

The fluid's mass at any time is its start, plus what the inlets turned into
fluid, minus what the outlets took, minus the fluid the guards removed (left
the domain, or excluded for density). mass_balance_kg is what that sum
misses; it is zero to round-off unless a particle was lost unaccounted for.
"""
from __future__ import annotations


def ledger_row(simulation) -> dict:
    """What has crossed so far [kg; kg/m in 2D] and the fluid's mass now:
    mass_in_kg, mass_out_kg, fluid_mass_kg, lost_mass_kg (the fluid the guards
    removed, all of it at the case's particle mass), and the counts
    particles_in, particles_out, left_run, fluid_particles."""
    state, ledger = simulation.state, simulation.open_boundaries.ledger
    fluid = state.fluid
    return {"mass_in_kg": ledger.mass_in_kg, "mass_out_kg": ledger.mass_out_kg,
            "fluid_mass_kg": state.mass_of(fluid),
            "lost_mass_kg": (simulation.removed_fluid + simulation.excluded_fluid)
            * simulation.parameters.particle_mass_kg,
            "particles_in": ledger.particles_in, "particles_out": ledger.particles_out,
            "left_run": ledger.left_run, "fluid_particles": int(fluid.sum())}


class OpenBoundaryFlow:
    """Measurement (fsi.run.measurements.Measurement) of a simulation with
    open boundaries. Columns (one row a sample): mass_in_kg, mass_out_kg,
    fluid_mass_kg, mass_balance_kg [kg; kg/m in 2D], particles_in,
    particles_out, left_run, fluid_particles [-]."""

    name = "open_boundaries"

    def __init__(self, simulation):
        state = simulation.state
        self.start_mass_kg = state.mass_of(state.fluid)
        self.start_particles = int(state.fluid.sum())

    def sample(self, simulation, cells=None) -> dict:
        row = ledger_row(simulation)
        row["mass_balance_kg"] = (self.start_mass_kg + row["mass_in_kg"] - row["mass_out_kg"]
                                  - row.pop("lost_mass_kg") - row["fluid_mass_kg"])
        return row

    def headline(self, series: dict) -> dict:
        """The run summary's "open_boundaries": the last sample's totals and
        mass_balance_error, |mass_balance_kg| over the larger of the mass in,
        the mass out and the fluid's mass at the start."""
        last = {name: float(values[-1]) for name, values in series.items()}
        throughput = max(last["mass_in_kg"], last["mass_out_kg"], self.start_mass_kg)
        return {
            "mass_in_kg": last["mass_in_kg"], "mass_out_kg": last["mass_out_kg"],
            "fluid_mass_start_kg": self.start_mass_kg, "fluid_mass_end_kg": last["fluid_mass_kg"],
            "mass_balance_kg": last["mass_balance_kg"],
            "mass_balance_error": abs(last["mass_balance_kg"]) / throughput,
            "particles_in": int(last["particles_in"]), "particles_out": int(last["particles_out"]),
            "left_run": int(last["left_run"])}
