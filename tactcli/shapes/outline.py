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
from typing import Any, NamedTuple

import numpy as np

from tactcli import jit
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

    def _point(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`circle_point` on arrays of points (..., 2)."""
        p = np.asarray(points, dtype=np.float64)
        cx, cy = self.centre
        return circle_point.py_func(cx, cy, self.radius_mm, p[..., 0], p[..., 1])

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """`circle_point`'s signed distance alone (what a tap's footprint needs)."""
        p = np.asarray(points, dtype=np.float64)
        flat = np.ascontiguousarray(p.reshape(-1, 2))
        d = _circle_distances(flat, self.centre[0], self.centre[1], self.radius_mm)
        return np.asarray(d.reshape(p.shape[:-1]))

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = np.asarray(points, dtype=np.float64) - np.asarray(self.centre)
        phi = np.arctan2(d[..., 1], d[..., 0])
        near = np.asarray(self.centre) + self.radius_mm * np.stack(
            [np.cos(phi), np.sin(phi)], axis=-1
        )
        return near, np.asarray(self._point(points)[0])

    def boundary(self, n: int = 720) -> np.ndarray:
        phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        return np.asarray(
            np.asarray(self.centre) + self.radius_mm * np.column_stack([np.cos(phi), np.sin(phi)])
        )

    @property
    def perimeter_mm(self) -> float:
        return float(2 * np.pi * self.radius_mm)

    def arc_position(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(self._point(points)[2])

    def edge_point(self, angle_deg: float) -> np.ndarray:
        phi = np.radians(angle_deg - 90.0)
        return np.asarray(
            np.asarray(self.centre) + self.radius_mm * np.array([np.cos(phi), np.sin(phi)])
        )


VERTEX_TOL_MM = 1e-9  # nearer a vertex than this, a point takes its segment's angle


#: The largest coordinate an outline may have, mm (10 m: beyond any tabletop object).
MAX_COORD_MM = 10_000.0


# Per-point geometry, compiled (numba): written once for the outlines' own methods and
# the contour sweep's loop (explore/compiled.py), which calls it a point at a time. The
# functions are inlined into each caller: numba compiles a called function under its
# first caller's flags and keeps that copy for every later caller, so a shared copy
# would take the sweep's fast-math in one process and not in another.


@jit.njit(cache=True, inline="always")
def circle_point(cx: float, cy: float, r: float, x: Any, y: Any) -> tuple[Any, Any, Any]:
    """Edge angle (deg), signed distance (mm) and arc position (mm) of (x, y) about the
    circle of radius r at (cx, cy). Scalars compiled; arrays through `.py_func`."""
    dx, dy = x - cx, y - cy
    phi = np.arctan2(dy, dx)
    return (np.degrees(phi) + 90.0) % 360.0, np.hypot(dx, dy) - r, (phi % (2 * np.pi)) * r


@jit.njit(cache=True)
def _circle_distances(p: np.ndarray, cx: float, cy: float, r: float) -> np.ndarray:
    """`circle_point`'s signed distance of each point (n, 2)."""
    out = np.empty(p.shape[0])
    for i in range(p.shape[0]):
        out[i] = np.hypot(p[i, 0] - cx, p[i, 1] - cy) - r
    return out


class PolygonArrays(NamedTuple):
    """A polygon as the compiled geometry reads it, counter-clockwise: segment k runs
    from vertex k to vertex k + 1."""

    a: np.ndarray  # (m, 2) the vertices, the segments' starts
    seg: np.ndarray  # (m, 2) the segments, end less start
    len2: np.ndarray  # (m,) their squared lengths, floored at 1e-300
    angle: np.ndarray  # (m,) their edge angles, deg
    arc0: np.ndarray  # (m,) the arc length where each starts, mm
    length: np.ndarray  # (m,) their lengths, mm


@jit.njit(cache=True, inline="always")
def _segment_projection(
    x: float, y: float, a: np.ndarray, seg: np.ndarray, len2: np.ndarray, k: int
) -> tuple[float, float, float]:
    """The offset (dx, dy) of (x, y) from segment k's point nearest it, and that point's
    parameter t in [0, 1] along the segment."""
    t = min(max(((x - a[k, 0]) * seg[k, 0] + (y - a[k, 1]) * seg[k, 1]) / len2[k], 0.0), 1.0)
    return x - (a[k, 0] + t * seg[k, 0]), y - (a[k, 1] + t * seg[k, 1]), t


@jit.njit(cache=True, inline="always")
def _polygon_nearest(
    p: PolygonArrays, x: float, y: float
) -> tuple[int, float, float, bool, float, float]:
    """The first nearest segment k of (x, y), its parameter t there, the distance, whether
    (x, y) lies over the object (even-odd ray cast) and the nearest outline point."""
    a, seg = p.a, p.seg
    n = a.shape[0]
    best, k, t = np.inf, 0, 0.0
    inside = False
    for j in range(n):
        dx, dy, tj = _segment_projection(x, y, a, seg, p.len2, j)
        d = np.hypot(dx, dy)
        if d < best:
            best, k, t = d, j, tj
        ay, by = a[j, 1], a[(j + 1) % n, 1]
        if (ay > y) != (by > y) and x < a[j, 0] + (y - ay) * seg[j, 0] / seg[j, 1]:
            inside = not inside
    return k, t, best, inside, a[k, 0] + t * seg[k, 0], a[k, 1] + t * seg[k, 1]


@jit.njit(cache=True, inline="always")
def _off_vertex(t: float, d: float) -> bool:
    """The nearest outline point is a vertex and the point is not on it."""
    return (t <= 0.0 or t >= 1.0) and d > VERTEX_TOL_MM


@jit.njit(cache=True, inline="always")
def level_angle(ox: Any, oy: Any) -> Any:
    """The edge angle (deg) off a vertex: the distance field's level line, perpendicular
    to the outward vertex-to-point offset (ox, oy), so the angle turns smoothly round a
    corner instead of jumping. Scalars compiled; arrays through `.py_func`."""
    return (np.degrees(np.arctan2(oy, ox)) + 90.0) % 360.0


@jit.njit(cache=True, inline="always")
def polygon_point(p: PolygonArrays, x: float, y: float) -> tuple[float, float, float]:
    """Edge angle (deg), signed distance (mm) and arc position (mm) of (x, y): the
    segment's angle, or off a vertex (a convex corner, or inside a concave one) the
    `level_angle`."""
    k, t, d, inside, nx, ny = _polygon_nearest(p, x, y)
    angle = p.angle[k]
    if _off_vertex(t, d):
        ox, oy = x - nx, y - ny  # outline to point: outward if the point is off the object
        angle = level_angle(-ox, -oy) if inside else level_angle(ox, oy)
    return angle, -d if inside else d, p.arc0[k] + t * p.length[k]


@jit.njit(cache=True)
def _polygon_points(
    p: PolygonArrays, pts: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For points (n, 2): the nearest segment's angle, the arc position, the nearest
    outline point, and the outward offset where that is a vertex (NaN elsewhere)."""
    n = pts.shape[0]
    angle, arc, near = np.empty(n), np.empty(n), np.empty((n, 2))
    off = np.full((n, 2), np.nan)
    for i in range(n):
        x, y = pts[i, 0], pts[i, 1]
        k, t, d, inside, near[i, 0], near[i, 1] = _polygon_nearest(p, x, y)
        angle[i], arc[i] = p.angle[k], p.arc0[k] + t * p.length[k]
        if _off_vertex(t, d):
            s = -1.0 if inside else 1.0
            off[i, 0], off[i, 1] = s * (x - near[i, 0]), s * (y - near[i, 1])
    return angle, arc, near, off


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
        length = np.sqrt(self._len2)
        arc0 = np.concatenate([[0.0], np.cumsum(length)[:-1]])
        self.arrays = PolygonArrays(self._a, self._seg, self._len2, self._angle, arc0, length)
        self._grid: SegmentGrid | None = None

    def _project(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances (n, m) and segment parameters t (n, m) for flat points p (n, 2), every
        point against every segment in numpy: the plain scan that the tests and
        benchmarks/bench_simulator.py hold the compiled geometry to."""
        a, seg, len2 = self._a, self._seg, self._len2
        rel = p[:, None, :] - a[None, :, :]
        t = np.clip(np.sum(rel * seg[None], axis=2) / len2[None], 0.0, 1.0)
        closest = a[None] + t[..., None] * seg[None]
        return np.hypot(p[:, None, 0] - closest[..., 0], p[:, None, 1] - closest[..., 1]), t

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact distances to the outline, negative over the object (compiled), as the tap
        simulator needs them a footprint at a time: points within `GRID_MARGIN_MM` of the
        outline's box look up their cell's candidate segments (`SegmentGrid`), the rest
        search the segment chunks (`_cluster_signed_distances`)."""
        pts = np.asarray(points, dtype=np.float64)
        flat = np.ascontiguousarray(pts.reshape(-1, 2))
        g = self.grid()
        d, missed = _grid_signed_distances(
            flat, self.arrays, g.offsets, g.segments, g.x0, g.y0, g.cell, g.nx, g.ny
        )
        if missed.any():
            far = np.flatnonzero(missed)
            d[far] = _cluster_signed_distances(
                np.ascontiguousarray(flat[far]), self.arrays, self._chunks, 64
            )
        return np.asarray(d.reshape(pts.shape[:-1]))

    def grid(self) -> SegmentGrid:
        """The outline's `SegmentGrid`, built on first use."""
        if self._grid is None:
            lo = self.vertices.min(axis=0) - GRID_MARGIN_MM
            n = np.ceil((self.vertices.max(axis=0) + GRID_MARGIN_MM - lo) / GRID_CELL_MM)
            nx, ny = int(n[0]), int(n[1])
            if nx * ny > GRID_MAX_CELLS:  # an outline metres across: every point searches
                nx = ny = 0
            offsets, segments = _grid_candidates(
                self.arrays, self._chunks, float(lo[0]), float(lo[1]), GRID_CELL_MM, nx, ny
            )
            self._grid = SegmentGrid(
                offsets, segments, float(lo[0]), float(lo[1]), GRID_CELL_MM, nx, ny
            )
        return self._grid

    def _points(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`polygon_point` on points (..., 2): edge angles, arc positions, nearest points.
        The level angles off vertices run in numpy (`level_angle.py_func`), as every
        vectorised angle does."""
        pts = np.asarray(points, dtype=np.float64)
        flat = np.ascontiguousarray(pts.reshape(-1, 2))
        angle, arc, near, off = _polygon_points(self.arrays, flat)
        corner = ~np.isnan(off[:, 0])
        angle[corner] = level_angle.py_func(off[corner, 0], off[corner, 1])
        shape = pts.shape[:-1]
        return angle.reshape(shape), arc.reshape(shape), near.reshape(pts.shape)

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest outline points and the edge angle there (`polygon_point`: off a vertex,
        the angle of the distance field's level line)."""
        angle, _, near = self._points(points)
        return near, angle

    @property
    def perimeter_mm(self) -> float:
        return float(np.sqrt(self._len2).sum())

    def arc_position(self, points: np.ndarray) -> np.ndarray:
        return self._points(points)[1]

    def boundary(self, n: int = 720) -> np.ndarray:
        lengths = np.sqrt(self._len2)
        s = np.linspace(0.0, lengths.sum(), n, endpoint=False)
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lengths) - 1)
        t = (s - cum[k]) / lengths[k]
        return np.asarray(self._a[k] + t[:, None] * self._seg[k])


#: The candidate grid of a polygon: its cells' size and how far beyond the outline's box
#: it reaches (a tap's footprint lies within 10 mm of the fingertip, and a contour is
#: abandoned 10 mm off the edge); points beyond search the chunks instead.
GRID_CELL_MM = 0.5
GRID_MARGIN_MM = 25.0
GRID_MAX_CELLS = 4_000_000  # 0.5 m square with its margin; larger outlines go without


class SegmentGrid(NamedTuple):
    """Square cells over an outline, each with the segments that can be nearest to a
    point in it: every segment within d(c) + 2 r of the cell's centre c, r its half
    diagonal (any point of the cell is within d(c) + r of the outline, and a segment
    farther than that from all of it is farther than d(c) + 2 r from c)."""

    offsets: np.ndarray  # (nx * ny + 1,) where each cell's candidates start in `segments`
    segments: np.ndarray  # (total,) int32 segment indices
    x0: float  # the grid's lower-left corner, mm
    y0: float
    cell: float  # the cells' side, mm
    nx: int
    ny: int


@jit.njit(cache=True)
def _grid_candidates(
    p: PolygonArrays, chunks: np.ndarray, x0: float, y0: float, h: float, nx: int, ny: int
) -> tuple[np.ndarray, np.ndarray]:
    """Each cell's candidate segments (`SegmentGrid`), as CSR arrays."""
    a, seg, len2 = p.a, p.seg, p.len2
    m, m_c = a.shape[0], chunks.shape[0]
    r = 0.5 * h * np.sqrt(2.0)
    counts = np.zeros(nx * ny + 1, np.int64)
    reach_of = np.empty(nx * ny)
    lb = np.empty(m_c)
    seed = 0
    for pass_ in range(2):
        if pass_ == 1:
            for c in range(nx * ny):
                counts[c + 1] += counts[c]
            out = np.empty(counts[-1], np.int32)
            fill = counts[:-1].copy()
        for iy in range(ny):
            for ix in range(nx):
                c = iy * nx + ix
                x, y = x0 + (ix + 0.5) * h, y0 + (iy + 0.5) * h
                for j in range(m_c):
                    lb[j] = (
                        np.sqrt((x - chunks[j, 0]) ** 2 + (y - chunks[j, 1]) ** 2) - chunks[j, 2]
                    )
                if pass_ == 0:  # the centre's distance, from a close first bound
                    dx, dy, _ = _segment_projection(x, y, a, seg, len2, seed)
                    d = np.sqrt(dx * dx + dy * dy)
                    for j in range(m_c):
                        if lb[j] <= d:
                            for k in range(j * CHUNK, min((j + 1) * CHUNK, m)):
                                dx, dy, _ = _segment_projection(x, y, a, seg, len2, k)
                                dk = np.sqrt(dx * dx + dy * dy)
                                if dk < d:
                                    d, seed = dk, k
                    reach_of[c] = d + 2.0 * r + 1e-9
                reach = reach_of[c]
                for j in range(m_c):
                    if lb[j] <= reach:
                        for k in range(j * CHUNK, min((j + 1) * CHUNK, m)):
                            dx, dy, _ = _segment_projection(x, y, a, seg, len2, k)
                            if dx * dx + dy * dy <= reach * reach:
                                if pass_ == 0:
                                    counts[c + 1] += 1
                                else:
                                    out[fill[c]] = k
                                    fill[c] += 1
    return counts, out


@jit.njit(cache=True)
def _grid_signed_distances(
    pts: np.ndarray,
    p: PolygonArrays,
    offsets: np.ndarray,
    segments: np.ndarray,
    x0: float,
    y0: float,
    h: float,
    nx: int,
    ny: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Signed distances of points (n, 2) from their cells' candidates, and which points
    lay outside the grid (their distance left to the caller)."""
    n = pts.shape[0]
    out = np.zeros(n)
    missed = np.zeros(n, np.bool_)
    a, seg, len2 = p.a, p.seg, p.len2  # once: each take counts a reference
    for i in range(n):
        x, y = pts[i, 0], pts[i, 1]
        fx, fy = (x - x0) / h, (y - y0) / h
        if not (0.0 <= fx < nx and 0.0 <= fy < ny):
            missed[i] = True
            continue
        c = int(fy) * nx + int(fx)
        d2, k, t = np.inf, 0, 0.0
        for q in range(offsets[c], offsets[c + 1]):
            s = segments[q]
            dx, dy, ts = _segment_projection(x, y, a, seg, len2, s)
            dd = float(dx * dx + dy * dy)
            if dd < d2:
                d2, k, t = dd, s, ts
        d = np.sqrt(d2)
        if d > 0.0 and _over_object(a, seg, len2, x, y, k, t):
            d = -d
        out[i] = d
    return out, missed


CHUNK = 4  # consecutive segments per bounding circle in `_cluster_nearest`


def segment_chunks(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Bounding circles (k, 3: centre x, y, radius) of runs of CHUNK consecutive
    segments a -> b (the runs `_chunk_nearest` scans): a chunk's segments lie inside
    its circle, so a point's distance to any of them is at least |p - centre| - radius."""
    m = len(a)
    out = np.empty(((m + CHUNK - 1) // CHUNK, 3))
    for j, s in enumerate(range(0, m, CHUNK)):
        ends = np.vstack([a[s : s + CHUNK], b[s : s + CHUNK]])
        c = 0.5 * (ends.min(axis=0) + ends.max(axis=0))
        out[j, :2] = c
        out[j, 2] = np.sqrt(np.max(np.sum((ends - c) ** 2, axis=1)))
    return out


@jit.njit(cache=True, inline="always")  # a call would count references on every array
def _chunk_nearest(
    x: float,
    y: float,
    a: np.ndarray,
    seg: np.ndarray,
    len2: np.ndarray,
    j: int,
    d2: float,
    k: int,
    t: float,
) -> tuple[float, int, float]:
    """The nearer of (d2, segment k at parameter t) and chunk j's nearest segment to (x, y):
    squared distance, segment and parameter."""
    for s in range(j * CHUNK, min((j + 1) * CHUNK, a.shape[0])):
        dx, dy, ts = _segment_projection(x, y, a, seg, len2, s)
        dd = float(dx * dx + dy * dy)
        if dd < d2:
            d2, k, t = dd, s, ts
    return d2, k, t


@jit.njit(cache=True)
def _cluster_nearest(
    p: np.ndarray,
    a: np.ndarray,
    seg: np.ndarray,
    len2: np.ndarray,
    chunks: np.ndarray,
    block: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance of each point (n, 2) to the nearest segment, exactly, with that segment
    and the parameter of the nearest point along it.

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
    seg_of = np.zeros(n, np.int64)
    t_of = np.zeros(n)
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
        d2, kc, tc = np.inf, 0, 0.0  # the block centre's own distance, from its nearest chunks
        for j in order:
            if lb[j] ** 2 > d2:
                break
            d2, kc, tc = _chunk_nearest(cx, cy, a, seg, len2, j, d2, kc, tc)
        reach = np.sqrt(d2) + 2.0 * rho + 1e-9
        keep = order[: np.searchsorted(lb[order], reach, side="right")]
        for i in range(s, e):
            x, y = p[i, 0], p[i, 1]
            r_i = np.sqrt((x - cx) ** 2 + (y - cy) ** 2)
            d2, d, k, t = np.inf, np.inf, 0, 0.0
            for j in keep:
                if lb[j] - r_i > d + 1e-9:
                    break  # every later chunk is at least this far (sorted bounds)
                dj = np.sqrt((x - chunks[j, 0]) ** 2 + (y - chunks[j, 1]) ** 2)
                if dj - chunks[j, 2] <= d + 1e-9:
                    d2, k, t = _chunk_nearest(x, y, a, seg, len2, j, d2, k, t)
                    d = np.sqrt(d2)
            out[i], seg_of[i], t_of[i] = d, k, t
    return out, seg_of, t_of


@jit.njit(cache=True)
def _even_odd(a: np.ndarray, seg: np.ndarray, x: float, y: float) -> bool:
    """Whether (x, y) lies over the object by the even-odd ray cast of every segment (as
    `_polygon_nearest` casts it)."""
    n = a.shape[0]
    inside = False
    for j in range(n):
        ay, by = a[j, 1], a[(j + 1) % n, 1]
        if (ay > y) != (by > y) and x < a[j, 0] + (y - ay) * seg[j, 0] / seg[j, 1]:
            inside = not inside
    return inside


# Inlined, and given arrays rather than a PolygonArrays: numba counts a reference on each
# array a tuple of them brings into a function, once per point.
@jit.njit(cache=True, inline="always")
def _over_object(
    a: np.ndarray,
    seg: np.ndarray,
    len2: np.ndarray,
    x: float,
    y: float,
    k: int,
    t: float,
) -> bool:
    """Whether (x, y) lies over the object, from its nearest outline point (segment k at
    parameter t): the side of that segment, or at a vertex the vertex's kind (the points
    nearest a convex vertex lie off the object, those nearest a concave one over it).
    The straight line to a nearest point crosses no edge, so the local test is exact; a
    vertex whose kind cannot be told (a zero-length or straight joint) takes the
    even-odd ray cast of the whole outline. `a`, `seg`, `len2` are a `PolygonArrays`'
    own."""
    m = a.shape[0]
    if 0.0 < t < 1.0:
        left: float = seg[k, 0] * (y - a[k, 1]) - seg[k, 1] * (x - a[k, 0])
        return left > 0.0
    v = k if t <= 0.0 else (k + 1 if k + 1 < m else 0)
    before = v - 1 if v > 0 else m - 1  # the segment that ends at vertex v
    turn: float = seg[before, 0] * seg[v, 1] - seg[before, 1] * seg[v, 0]
    scale = np.sqrt(len2[before] * len2[v])
    if abs(turn) > 1e-12 * scale and scale > 1e-24:
        return turn < 0.0
    return _even_odd(a, seg, x, y)


@jit.njit(cache=True)
def _cluster_signed_distances(
    pts: np.ndarray, p: PolygonArrays, chunks: np.ndarray, block: int
) -> np.ndarray:
    """Signed distances of points (n, 2), negative over the object (`_cluster_nearest`,
    signed by `_over_object`)."""
    a, seg, len2 = p.a, p.seg, p.len2
    d, k, t = _cluster_nearest(pts, a, seg, len2, chunks, block)
    for i in range(pts.shape[0]):
        if d[i] > 0.0 and _over_object(a, seg, len2, pts[i, 0], pts[i, 1], k[i], t[i]):
            d[i] = -d[i]
    return d
