"""Evidence of a torus: Poincaré points that lie on invariant curves and turn around them.

Quasi-periodic motion on a two-torus cuts the stroboscopic section in one closed curve
(around a P1 orbit) or in m closed curves visited in turn (around a Pm orbit: the paper's
two closed curves at Omega = 1.3 are a torus around period 2).  So every m-th point,
``points[j::m]``, lies on one curve.  The curves of this model are far from ellipses
(cusped, folded, a hundred times longer than high), so the test asks only what such a
curve is, in coordinates scaled to unit spread:

* **one-dimensional:** around every point its three nearest neighbours lie along a line
  (the spread across the local principal direction over the spread along it, median
  over the points: the model's chaos reads 0.33-0.44 and its tori 0.02-0.08 at 500
  points per curve, 0.06-0.14 at 50; few neighbours, so that a folded curve sampled
  by few points still reads as a curve);
* **connected:** one piece, not several: the longest edge of the points' minimum
  spanning tree is a few nearest-neighbour spacings, not the gap between two curves;
* **turned around, not drifted along:** the map carries a point a fair part of the way
  round the curve (by the rotation number), so successive points are many nearest-
  neighbour spacings apart; a transient creeping along a curve towards an orbit moves by
  about one spacing per period.

``curve_measures`` gives the three numbers; ``MAX_THICKNESS``, ``MAX_GAP`` and
``MIN_TURN`` decide.
Checked on the model's tori at Omega 1.3, zeta 0.040-0.045 and Omega 1.28, zeta 0.035
(two curves each), its chaotic points, and synthetic curves, bands and clouds
(tests/test_analysis.py).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree

MAX_THICKNESS = 0.2  # median local spread across / along below which points form a curve
MAX_GAP = 25.0  # longest spanning-tree edge, in nearest-neighbour spacings
MIN_TURN = 3.0  # median step between successive points, in nearest-neighbour spacings
MAX_CURVES = 4  # the torus around a P1 .. P4 orbit
MIN_POINTS = 24  # per curve
NEIGHBOURS = 3


def curve_measures(points: np.ndarray) -> tuple[float, float, float]:
    """(median local thickness, longest spanning-tree edge and median step between
    successive points, both over the median nearest-neighbour distance) of points in the
    plane, in the order the map visits them, scaled to unit spread; (inf, inf, 0) if they
    are too few, not finite, or degenerate (on a line, or a few points repeated: a long
    period)."""
    degenerate = float("inf"), float("inf"), 0.0
    p = np.asarray(points, float)
    if len(p) < MIN_POINTS or not np.all(np.isfinite(p)):
        return degenerate
    spread = p.std(axis=0)
    if not np.all(spread > 0):
        return degenerate
    p = (p - p.mean(axis=0)) / spread
    dist = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    order = np.argsort(dist, axis=1)
    nearest = dist[np.arange(len(p)), order[:, 1]]
    spacing = float(np.median(nearest))
    if not spacing > 1e-9:
        return degenerate
    near = order[:, : NEIGHBOURS + 1]  # each point and its neighbours
    local = p[near] - p[near].mean(axis=1, keepdims=True)
    eig = np.linalg.eigvalsh(np.einsum("kni,knj->kij", local, local))  # ascending
    thickness = float(np.median(np.sqrt(np.maximum(eig[:, 0], 0.0) / eig[:, 1])))
    gap = float(minimum_spanning_tree(dist).max())
    step = float(np.median(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    return thickness, gap / spacing, step / spacing


def is_invariant_curve(points: np.ndarray) -> bool:
    """Whether the points lie on one curve and turn around it (the module's docstring)."""
    thickness, gap, turn = curve_measures(points)
    return thickness < MAX_THICKNESS and gap < MAX_GAP and turn > MIN_TURN


def invariant_curves(x: np.ndarray, x_dot: np.ndarray, max_curves: int = MAX_CURVES) -> int:
    """The number m <= max_curves of invariant curves that the section points visit in
    turn (every m-th point on one curve), or 0 if they do not lie on such curves."""
    points = np.column_stack([x, x_dot])
    for m in range(1, max_curves + 1):
        if len(points) < m * MIN_POINTS:
            break
        if all(is_invariant_curve(points[j::m]) for j in range(m)):
            return m
    return 0
