"""What the exploration runs outside the client: its deposition seeds, and its Dask tasks
(plain, picklable arguments; each a pure function of them)."""

from __future__ import annotations

import numpy as np

from mspackings.enumerate import Scene
from mspackings.enumerate.hard import deposit_hard, trace_batch, vertex_from_positions
from mspackings.stability import escape_moves, saddles_of, soften, stiffness_threshold

from ._batch import classify_packing

__all__ = ["default_seeds", "DEFAULT_SEEDS", "trace_task", "carry_task",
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


# --- tasks (plain arguments, run on workers) ---------------------------------------------

def trace_task(scene: dict, ceiling: float, mirror: bool, jobs):
    """The :class:`~mspackings.enumerate.hard.TraceBatch` of a
    :class:`~mspackings.enumerate.hard.TraceJobs`: each end keyed where it is found, not on
    the client."""
    return trace_batch(Scene.from_dict(scene), ceiling, mirror, jobs)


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
