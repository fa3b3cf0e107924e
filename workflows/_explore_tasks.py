"""What the exploration runs outside the client: its deposition seeds, and its Dask tasks
(plain, picklable arguments; each a pure function of them)."""

from __future__ import annotations

import numpy as np

from mspackings.enumerate import Scene
from mspackings.enumerate.hard import VertexKeys, deposit_hard, trace_edge, vertex_from_positions
from mspackings.stability import escape_moves, saddles_of, soften, stiffness_threshold

from ._batch import classify_packing

__all__ = ["default_seeds", "DEFAULT_SEEDS", "trace_jobs", "trace_task", "carry_task",
           "saddle_task",
           "escape_task", "gamma_star_task"]

#: Deposition seeds of a new walk (drop orders, see :func:`default_seeds`).
DEFAULT_SEEDS = 4


def default_seeds(scene: Scene, count: int = DEFAULT_SEEDS, ceiling: float | None = None):
    """Vertices by sequential hard-disk deposition in ``count`` drop orders, and the landings
    that were degenerate.

    The orders are: by index, reversed, the large disks first, the small disks first, then
    rotations of the index order; the drop positions follow a golden-ratio sequence shifted per
    seed. Seeds that coincide are merged by the walk.

    Returns
    -------
    vertices : list of Vertex
    degenerate : list of ndarray
        (n, 2) positions of landings where more than ``2n`` constraints closed at once.
    """
    n = scene.n
    species = scene.species
    orders = [list(range(n)), list(range(n))[::-1],
              sorted(range(n), key=lambda i: (-species[i], i)),
              sorted(range(n), key=lambda i: (species[i], i))]
    orders += [list(np.roll(np.arange(n), k)) for k in range(1, max(1, count))]
    out, degenerate = [], []
    low, high, _ = scene.cell.centre_range(0.5)
    for s, order in enumerate(orders[:count]):
        x = [low + (high - low) * ((k + 1 + 0.37 * s) * 0.6180339887498949 % 1.0)
             for k in range(n)]
        try:
            positions, active = deposit_hard(scene, x=x, order=order, ceiling=ceiling)
        except RuntimeError:  # the deposition did not settle: no seed
            continue
        vertex = vertex_from_positions(scene, positions, active, ceiling)
        if vertex is None:
            degenerate.append(positions)
        else:
            out.append(vertex)
    return out, degenerate


def trace_jobs(walker, start: int, chunk: int):
    """The next trace task's jobs: ``[(vertex id, Vertex, drops)]`` for the vertices from
    ``start`` on, until they hold ``chunk`` untraced edges or the found vertices run out; and
    the id after the last."""
    jobs, count = [], 0
    while start < len(walker.vertices) and count < chunk:
        drops = walker.pending(start)
        jobs.append((start, walker.vertices[start], drops))
        count += len(drops)
        start += 1
    return jobs, start


# --- tasks (plain arguments, run on workers) ---------------------------------------------

def trace_task(scene: dict, ceiling: float, mirror: bool, jobs) -> list:
    """[(vertex id, {drop: Trace}, {drop: key of the trace's end vertex})] for jobs [(vertex
    id, Vertex, drops)]: each end keyed where it is found, not on the client."""
    scene_obj = Scene.from_dict(scene)
    keys = VertexKeys(scene_obj, ceiling, mirror)
    out = []
    for vid, vertex, drops in jobs:
        traces = {k: trace_edge(scene_obj, vertex, k, ceiling) for k in drops}
        out.append((vid, traces, {k: keys(t.vertex) for k, t in traces.items()
                                  if t.status == "vertex"}))
    return out


def carry_task(scene: dict, mirror: bool, jobs) -> list:
    """[(id, converged, stable, positions, rattlers, eigenvalues, key)] of softened packings;
    jobs [(id, positions, active or None, forces or None)]."""
    scene_obj = Scene.from_dict(scene)
    out = []
    for vid, positions, active, forces in jobs:
        relaxed = soften(scene_obj, positions, active, forces)
        out.append((vid, relaxed.converged, *_classified(scene_obj, relaxed, mirror)))
    return out


def saddle_task(scene: dict, mirror: bool, jobs) -> list:
    """[(state, [(saddle energy, saddle positions, [(converged, stable, positions, rattlers,
    eigenvalues, key) of each side])])] for jobs [(state, positions)]."""
    scene_obj = Scene.from_dict(scene)
    return [(state, [(s.energy, s.positions, [(r.converged, *_classified(scene_obj, r, mirror))
                                 for r in s.sides])
                     for s in saddles_of(scene_obj, positions)])
            for state, positions in jobs]


def escape_task(scene: dict, mirror: bool, jobs) -> list:
    """[(state, [(converged, stable, positions, rattlers, eigenvalues, key), ...])]."""
    scene_obj = Scene.from_dict(scene)
    return [(state, [(r.converged, *_classified(scene_obj, r, mirror))
                     for r in escape_moves(scene_obj, positions)])
            for state, positions in jobs]


def gamma_star_task(scene: dict, jobs) -> list:
    """[(state, gamma*)]; NaN where the path was lost on the way down."""
    scene_obj = Scene.from_dict(scene)
    return [(state, stiffness_threshold(scene_obj, positions).gamma_star)
            for state, positions in jobs]


def _classified(scene_obj, relaxed, mirror):
    """(stable, positions, rattlers, eigenvalues, key); not stable when not converged."""
    if not relaxed.converged:
        n = scene_obj.n
        return False, relaxed.positions, np.zeros(n, bool), np.full(2 * n, np.nan), ""
    stable, rattlers, eigenvalues, key = classify_packing(scene_obj, relaxed.positions, mirror)
    return stable, relaxed.positions, rattlers, eigenvalues, key
