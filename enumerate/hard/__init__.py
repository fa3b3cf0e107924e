"""The hard-disk limit: mechanically stable packings as vertices of the constraint polytope.

Model (gamma -> 0): N disks in a cell with plane walls (the model's: ``x = 0`` and
``x = width``, a floor at ``y = 0``) and gravity along ``-y``. A configuration is feasible when
every constraint ``g >= 0`` holds: pair ``(i, j)``: ``|r_i - r_j| - (d_i + d_j) / 2``; each wall
of the cell, a centre's distance to it less the radius; an artificial ceiling
``ceiling - y_i - d_i / 2`` that keeps upward edges finite (:mod:`._constraints`).

A *vertex* is a feasible configuration where exactly ``2N`` constraints are active with a
non-singular Jacobian; it is MS (a strict local minimum of ``H = sum m_i y_i``) when every
contact force is positive (:mod:`._vertex`). An *edge* is the curve on which ``2N - 1`` of the
active constraints stay active, traced until another closes (:mod:`._tracer`). A *walk* is a
breadth-first search over vertices along all edges (:mod:`._walk`), from seeds found by
sequential deposition of hard disks (:mod:`._seeds`), vertices identified up to swaps of equal
disks and the mirror image (:mod:`._symmetry`).

Decisions:

* Forces within ``FORCE_TOL`` (relative to the largest) of zero make a vertex *marginal*: it is
  counted separately and never MS (a disk on the floor at a wall carries zero wall force). The
  exploration carries marginal vertices to the soft scene all the same: there the soft disks
  decide (the ``explore`` command).
* A vertex with an active ceiling is of kind ``"ceiling"``, never MS, and is walked like any other.
* The ceiling defaults to the sum of the diameters plus one: above any stack of the disks.
* With ``mirror=True`` (the default) a configuration and its mirror image are one state; swaps of
  equal disks are always one state.
* An edge ending where a further constraint is within ``GAP_TOL`` of closing ends at a
  *degenerate* vertex; it is recorded as a dead end and not walked on. An edge along which the
  Jacobian loses rank, or whose continuation fails, is recorded as a failed trace.
"""

from ._constraints import GAP_TOL, RANK_TOL, constraint_labels, constraints, default_ceiling
from ._seeds import deposit_hard, seed_from_packing, seed_vertex
from ._symmetry import MATCH_TOL, VertexKeys
from ._tracer import Trace, trace_edge
from ._vertex import (FORCE_TOL, VERTEX_KINDS, Vertex, classify_vertex, vertex_forces,
                      vertex_from_positions)
from ._trace_batch import TraceBatch, TraceJobs, trace_batch, trace_jobs
from ._walk import DeadEnd, Edge, Walk, Walker, walk

__all__ = ["Vertex", "Edge", "Trace", "DeadEnd", "Walk", "Walker", "walk", "trace_edge",
           "seed_vertex", "deposit_hard", "seed_from_packing", "vertex_from_positions",
           "vertex_forces", "classify_vertex", "constraints", "constraint_labels",
           "default_ceiling", "VertexKeys", "GAP_TOL", "RANK_TOL", "FORCE_TOL", "MATCH_TOL",
           "VERTEX_KINDS", "TraceBatch", "TraceJobs", "trace_batch", "trace_jobs"]
