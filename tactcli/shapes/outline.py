"""2-D object outlines with signed distance and local edge angle.

Conventions, used everywhere in tactcli (docs/conventions.md):
- Coordinates are world x-y in mm, seen from above.
- The signed distance is negative over the object and positive off it.
- An edge angle names the direction of the edge tangent, in degrees
  counter-clockwise from +x, with the object on the left. The outward normal is
  then the edge angle minus 90 degrees, and moving along the edge angle travels
  counter-clockwise round a convex object.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numba as nb
import numpy as np

from tactcli.angles import wrap_deg


class Outline(ABC):
    """A closed object outline."""

    @abstractmethod
    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (mm) of points (..., 2) to the outline; negative inside."""

    @abstractmethod
    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest outline points (..., 2) and the edge angle there (..., ) in degrees."""

    @abstractmethod
    def boundary(self, n: int = 720) -> np.ndarray:
        """Points along the outline (n, 2), counter-clockwise."""

    @property
    @abstractmethod
    def perimeter_mm(self) -> float:
        """Length of the outline."""

    @abstractmethod
    def arc_position(self, points: np.ndarray) -> np.ndarray:
        """Arc length (mm, counter-clockwise from a fixed start) of each point's nearest
        outline point."""

    def edge_point(self, angle_deg: float) -> np.ndarray:
        """A point of the outline whose edge angle is `angle_deg` (for tapping grids)."""
        pts = self.boundary(4096)
        _, ang = self.nearest(pts)
        diff = np.abs(wrap_deg(ang - angle_deg))
        return np.asarray(pts[int(np.argmin(diff))])


@dataclass(frozen=True)
class Circle(Outline):
    """A circular object; the paper's data come from one."""

    radius_mm: float
    centre: tuple[float, float] = (0.0, 0.0)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        d = np.asarray(points, dtype=np.float64) - np.asarray(self.centre)
        return np.asarray(np.hypot(d[..., 0], d[..., 1]) - self.radius_mm)

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = np.asarray(points, dtype=np.float64) - np.asarray(self.centre)
        phi = np.arctan2(d[..., 1], d[..., 0])
        near = np.asarray(self.centre) + self.radius_mm * np.stack(
            [np.cos(phi), np.sin(phi)], axis=-1
        )
        return near, (np.degrees(phi) + 90.0) % 360.0

    def boundary(self, n: int = 720) -> np.ndarray:
        phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        return np.asarray(self.centre) + self.radius_mm * np.column_stack(
            [np.cos(phi), np.sin(phi)]
        )

    @property
    def perimeter_mm(self) -> float:
        return float(2 * np.pi * self.radius_mm)

    def arc_position(self, points: np.ndarray) -> np.ndarray:
        d = np.asarray(points, dtype=np.float64) - np.asarray(self.centre)
        phi = np.arctan2(d[..., 1], d[..., 0]) % (2 * np.pi)
        return np.asarray(phi * self.radius_mm)

    def edge_point(self, angle_deg: float) -> np.ndarray:
        phi = np.radians(angle_deg - 90.0)
        return np.asarray(self.centre) + self.radius_mm * np.array([np.cos(phi), np.sin(phi)])


VERTEX_TOL_MM = 1e-9  # nearer a vertex than this, a point takes its segment's angle


#: The largest coordinate an outline may have, mm (10 m: beyond any tabletop object).
MAX_COORD_MM = 10_000.0


class Polygon(Outline):
    """A simple polygon given by its vertices (any winding; stored counter-clockwise)."""

    def __init__(self, vertices: np.ndarray) -> None:
        v = np.asarray(vertices, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
            raise ValueError("a polygon needs at least 3 vertices given as (x, y) pairs")
        if not np.all(np.isfinite(v)) or np.abs(v).max() > MAX_COORD_MM:
            raise ValueError(f"vertices must be finite numbers within +-{MAX_COORD_MM:g} mm")
        if np.allclose(v[0], v[-1]):
            v = v[:-1]
        x, y = v[:, 0], v[:, 1]
        area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
        if abs(area2) < 1e-12:
            raise ValueError("the polygon has zero area")
        self.vertices = v if area2 > 0 else v[::-1].copy()
        self._a = self.vertices
        self._b = np.roll(self.vertices, -1, axis=0)
        self._seg = self._b - self._a
        self._len2 = np.maximum(np.sum(self._seg * self._seg, axis=1), 1e-300)
        self._angle = np.degrees(np.arctan2(self._seg[:, 1], self._seg[:, 0])) % 360.0
        self._chunks = segment_chunks(self._a, self._b)
        self._shape: object = None  # a prepared shapely polygon, built on first use

    def _project(
        self, p: np.ndarray, segments: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distances (n, m) and segment parameters t (n, m) for flat points p (n, 2)."""
        a, seg, len2 = self._a, self._seg, self._len2
        if segments is not None:
            a, seg, len2 = a[segments], seg[segments], len2[segments]
        rel = p[:, None, :] - a[None, :, :]
        t = np.clip(np.sum(rel * seg[None], axis=2) / len2[None], 0.0, 1.0)
        closest = a[None] + t[..., None] * seg[None]
        return np.hypot(p[:, None, 0] - closest[..., 0], p[:, None, 1] - closest[..., 1]), t

    def _distance(self, flat: np.ndarray) -> np.ndarray:
        """Exact unsigned distances to the outline (compiled; see `_cluster_distances`)."""
        return _cluster_distances(
            np.ascontiguousarray(flat), self._a, self._seg, self._len2, self._chunks, 64
        )

    def _inside(self, flat: np.ndarray) -> np.ndarray:
        """Whether each point (n, 2) lies over the object (a prepared shapely polygon)."""
        import shapely

        if self._shape is None:
            self._shape = shapely.Polygon(self.vertices)
            shapely.prepare(self._shape)
        return np.asarray(shapely.contains_xy(self._shape, flat[:, 0], flat[:, 1]))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        d = self._distance(flat)
        return np.asarray(np.where(self._inside(flat), -d, d).reshape(pts.shape[:-1]))

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest outline points and the edge angle there. A point whose nearest outline
        point is a vertex (off a convex corner, or inside a concave one) takes the angle of
        the distance field's level line through it, perpendicular to the vertex-to-point
        direction: the angle turns smoothly round a corner instead of jumping at it."""
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        dist, t = self._project(flat)
        k = np.argmin(dist, axis=1)
        tk = t[np.arange(len(flat)), k]
        near = self._a[k] + tk[:, None] * self._seg[k]
        angle = self._angle[k]
        d = dist[np.arange(len(flat)), k]
        corner = ((tk <= 0.0) | (tk >= 1.0)) & (d > VERTEX_TOL_MM)
        if corner.any():
            off = flat[corner] - near[corner]  # outline to point: outward if the point is off
            off[self._inside(flat[corner])] *= -1.0
            angle[corner] = (np.degrees(np.arctan2(off[:, 1], off[:, 0])) + 90.0) % 360.0
        return near.reshape(pts.shape), angle.reshape(pts.shape[:-1])

    @property
    def perimeter_mm(self) -> float:
        return float(np.sqrt(self._len2).sum())

    def arc_position(self, points: np.ndarray) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        lengths = np.sqrt(self._len2)
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        out = np.empty(len(flat))
        for s in range(0, len(flat), 1024):
            dist, t = self._project(flat[s : s + 1024])
            k = np.argmin(dist, axis=1)
            out[s : s + 1024] = cum[k] + t[np.arange(len(k)), k] * lengths[k]
        return np.asarray(out.reshape(pts.shape[:-1]))

    def boundary(self, n: int = 720) -> np.ndarray:
        lengths = np.sqrt(self._len2)
        s = np.linspace(0.0, lengths.sum(), n, endpoint=False)
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lengths) - 1)
        t = (s - cum[k]) / lengths[k]
        return np.asarray(self._a[k] + t[:, None] * self._seg[k])


CHUNK = 4  # consecutive segments per bounding circle in `_cluster_distances`


def segment_chunks(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Bounding circles (k, 3: centre x, y, radius) of runs of CHUNK consecutive
    segments a -> b (the runs `_chunk_distance2` scans): a chunk's segments lie inside
    its circle, so a point's distance to any of them is at least |p - centre| - radius."""
    m = len(a)
    out = np.empty(((m + CHUNK - 1) // CHUNK, 3))
    for j, s in enumerate(range(0, m, CHUNK)):
        ends = np.vstack([a[s : s + CHUNK], b[s : s + CHUNK]])
        c = 0.5 * (ends.min(axis=0) + ends.max(axis=0))
        out[j, :2] = c
        out[j, 2] = np.sqrt(np.max(np.sum((ends - c) ** 2, axis=1)))
    return out


@nb.njit(cache=True, inline="always")
def _segment_distance2(
    x: float, y: float, a: np.ndarray, seg: np.ndarray, len2: np.ndarray, k: int
) -> float:
    """Squared distance of (x, y) to segment k."""
    t = min(max(((x - a[k, 0]) * seg[k, 0] + (y - a[k, 1]) * seg[k, 1]) / len2[k], 0.0), 1.0)
    dx, dy = x - (a[k, 0] + t * seg[k, 0]), y - (a[k, 1] + t * seg[k, 1])
    return float(dx * dx + dy * dy)


@nb.njit(cache=True)
def _chunk_distance2(
    x: float, y: float, a: np.ndarray, seg: np.ndarray, len2: np.ndarray, j: int, d2: float
) -> float:
    """min(d2, squared distance of (x, y) to the segments of chunk j)."""
    for k in range(j * CHUNK, min((j + 1) * CHUNK, a.shape[0])):
        d2 = min(d2, _segment_distance2(x, y, a, seg, len2, k))
    return d2


@nb.njit(cache=True)
def _cluster_distances(
    p: np.ndarray,
    a: np.ndarray,
    seg: np.ndarray,
    len2: np.ndarray,
    chunks: np.ndarray,
    block: int,
) -> np.ndarray:
    """Distance of each point (n, 2) to the nearest segment, exactly.

    Points come in spatial clusters (a tap's footprint) and segments in runs along the
    outline (`segment_chunks`). Each block of points keeps the chunks that can hold its
    points' nearest segments: every point of a block of radius rho about centre c is
    within d(c) + rho of the outline, and a chunk whose circle is farther than that from
    all of them is skipped (triangle inequality). Each point then measures the kept
    chunks nearest first and stops once a chunk's bound exceeds its best so far, so the
    result is the same minimum over segments as a full scan.
    """
    n, m_c = p.shape[0], chunks.shape[0]
    out = np.empty(n)
    lb = np.empty(m_c)
    for s in range(0, n, block):
        e = min(s + block, n)
        lo_x, hi_x = p[s:e, 0].min(), p[s:e, 0].max()
        lo_y, hi_y = p[s:e, 1].min(), p[s:e, 1].max()
        cx, cy = 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)
        rho = 0.0
        for i in range(s, e):
            rho = max(rho, np.sqrt((p[i, 0] - cx) ** 2 + (p[i, 1] - cy) ** 2))
        for j in range(m_c):
            dj = np.sqrt((cx - chunks[j, 0]) ** 2 + (cy - chunks[j, 1]) ** 2)
            lb[j] = max(dj - chunks[j, 2], 0.0)
        order = np.argsort(lb)
        d2 = np.inf  # the block centre's own distance, from its nearest chunks
        for j in order:
            if lb[j] ** 2 > d2:
                break
            d2 = _chunk_distance2(cx, cy, a, seg, len2, j, d2)
        reach = np.sqrt(d2) + 2.0 * rho + 1e-9
        keep = order[: np.searchsorted(lb[order], reach, side="right")]
        for i in range(s, e):
            x, y = p[i, 0], p[i, 1]
            r_i = np.sqrt((x - cx) ** 2 + (y - cy) ** 2)
            d2, d = np.inf, np.inf
            for j in keep:
                if lb[j] - r_i > d + 1e-9:
                    break  # every later chunk is at least this far (sorted bounds)
                dj = np.sqrt((x - chunks[j, 0]) ** 2 + (y - chunks[j, 1]) ** 2)
                if dj - chunks[j, 2] <= d + 1e-9:
                    d2 = _chunk_distance2(x, y, a, seg, len2, j, d2)
                    d = np.sqrt(d2)
            out[i] = d
    return out
