"""The contact model summed sample by sample in numpy: the plain reference that the
compiled tap (`contact.py`) is held to in the tests and `benchmarks/bench_simulator.py`,
as `evaluate/reference.py` is for the Monte Carlo.

`ReferenceTapSimulator` is `TapSimulator` with today's compiled steps replaced by their
definitions: every sample's indentation of every touching skin point times the taxel
weights (one matrix product a tap), the force crossing in numpy, and a polygon's signed
distance from the chunk search with shapely's inside test: the previous `TapSimulator`.
"""

from __future__ import annotations

import numpy as np

from tactcli.sensor import fingertip
from tactcli.sensor.simulator import RunEffects, TapSimulator, place
from tactcli.shapes.outline import Outline, Polygon


def signed_distance(outline: Outline, pts: np.ndarray) -> np.ndarray:
    """Signed distances of points (..., 2): a polygon's from the exact chunk search
    (`_cluster_nearest`, held to a scan of every segment in tests/test_shapes.py) and
    shapely's inside test, a circle's from its own formula."""
    if not isinstance(outline, Polygon):
        return np.asarray(outline.signed_distance(pts))
    import shapely

    from tactcli.shapes.outline import _cluster_nearest

    flat = np.ascontiguousarray(np.asarray(pts, dtype=np.float64).reshape(-1, 2))
    a = outline.arrays
    d = _cluster_nearest(flat, a.a, a.seg, a.len2, outline._chunks, 64)[0]
    inside = shapely.contains_xy(shapely.Polygon(outline.vertices), flat[:, 0], flat[:, 1])
    return np.asarray(np.where(inside, -d, d).reshape(np.shape(pts)[:-1]))


class ReferenceTapSimulator(TapSimulator):
    """The contact model by its definition, sample by sample (slow; for the tests)."""

    def signed_distances(
        self, outline: Outline, xy: np.ndarray, run: RunEffects, yaw_deg: np.ndarray | None
    ) -> np.ndarray:
        pts = place(xy, self.footprint, np.asarray(run.object_offset_mm), yaw_deg)
        return signed_distance(outline, pts)

    def force_depth(self, load: np.ndarray, inside: np.ndarray) -> np.ndarray:
        c = self.cfg
        out = np.full(len(load), c.max_depth_mm)
        order = self._height_order
        h = self.height[order]
        w = np.where(inside[:, order], load[:, order] * self.area[order], 0.0)  # (n, G)
        cw = np.cumsum(w, axis=1)
        cwh = np.cumsum(w * h, axis=1)
        # force at each breakpoint delta = h[j + 1]: sum over u <= j of w_u (h[j + 1] - h_u)
        f_at = cw * np.append(h[1:], h[-1] + 1e6) - cwh
        j = np.sum(f_at < self.target_force, axis=1)
        rows = np.flatnonzero(j < len(h))
        jj = j[rows]
        hit = cw[rows, jj] > 0
        rows, jj = rows[hit], jj[hit]
        out[rows] = np.minimum((self.target_force + cwh[rows, jj]) / cw[rows, jj], c.max_depth_mm)
        return out

    def stress(self, load: np.ndarray, inside: np.ndarray, depth_mm: np.ndarray) -> np.ndarray:
        c = self.cfg
        out = np.zeros((len(load), c.n_samples, fingertip.N_TAXELS))
        prof = self.profile[self.active_samples]
        for i in range(len(load)):
            touching = np.flatnonzero(inside[i] & (self.height < depth_mm[i]))
            if touching.size == 0:
                continue
            indent = np.maximum(depth_mm[i] * prof[:, None] - self.height[touching][None], 0.0)
            wk = self.weights[touching] * load[i, touching, None]
            out[i, self.active_samples] = indent @ wk
        return out
