"""How the pair loop's work is split between threads: runs of the cell
order holding equal work, and the pairs that cross from one run into the
next (fsi.sph.rates.FluidRates._passes)."""
from __future__ import annotations

import numpy as np
from numba import njit

from fsi.sph.particles import ParticleKind

FLUID = int(ParticleKind.FLUID)


@njit(cache=True)
def fill_tasks(order, kind, cell_start, cell_of, wet, shape, reach, inside, crossing):
    """FluidRates._passes' two passes of tasks (chunks and chunks - 1 rows of
    first, end, partner_from, partner_end); returns whether the crossing
    tasks write disjoint rows, so that they can run at once."""
    chunks = inside.shape[0]
    bounds = np.empty(chunks + 1, dtype=np.int64)
    work_balanced_bounds(order, kind, cell_of, wet, bounds)
    for t in range(chunks):
        inside[t, 0] = bounds[t]
        inside[t, 1] = bounds[t + 1]
        inside[t, 2] = 0
        inside[t, 3] = bounds[t + 1]
    # the later neighbours of a particle lie before the cell `span` after its own
    span = reach + shape[0] * ((reach if shape[1] > 1 else 0) + shape[1] * reach)
    last_cell = cell_start.shape[0] - 1
    disjoint = True
    for t in range(chunks - 1):
        end = bounds[t + 1]
        cell_after = np.int64(cell_of[order[end]])
        cell_before = np.int64(cell_of[order[end - 1]])
        crossing[t, 0] = max(cell_start[max(cell_after - span, 0)], bounds[t])      # the run's tail
        crossing[t, 1] = end
        crossing[t, 2] = end
        crossing[t, 3] = cell_start[min(cell_before + span + 1, last_cell)]
        if t > 0 and crossing[t - 1, 3] > crossing[t, 0]:
            disjoint = False
    return disjoint


@njit(cache=True)
def work_balanced_bounds(order, kind, cell_of, wet, bounds):
    """bounds (chunks + 1): runs of the cell order holding equal work, each
    at least one particle long (equal particle counts where there is no
    fluid). A fluid particle counts 2, a boundary particle in a wet cell 1
    (its pairs are with fluid only, about half its neighbours), a dry one 0.
    In the 3D bench dam breaks, on 2 threads, the slower run took 1.06x
    (small) and 1.00x (medium) the mean; fluid alone left the run with the
    floor at 1.13x and 1.04x, and wet walls counted as fluid gave 1.17x and
    1.04x the other way."""
    n = order.shape[0]
    chunks = bounds.shape[0] - 1
    total = 0
    for k in range(n):
        total += _work(order[k], kind, cell_of, wet)
    bounds[0] = 0
    seen = 0
    t = 1
    for k in range(n):
        seen += _work(order[k], kind, cell_of, wet)
        while t < chunks and (seen * chunks >= total * t if total > 0 else (k + 1) * chunks >= n * t):
            bounds[t] = k + 1
            t += 1
    bounds[chunks] = n
    for t in range(1, chunks):           # no empty run
        bounds[t] = min(max(bounds[t], bounds[t - 1] + 1), n - (chunks - t))


@njit(cache=True, inline="always")
def _work(a, kind, cell_of, wet):
    """work_balanced_bounds' weight of particle a."""
    if kind[a] == FLUID:
        return 2
    return 1 if wet[cell_of[a]] else 0
