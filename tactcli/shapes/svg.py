"""An object's outline from an SVG drawing, in mm, through svgelements.

The first closed shape in the document (a <path>, <circle>, <ellipse>, <rect> or
<polygon>), with every transform on the way to it applied (nested groups, the viewBox)
and its curves and arcs sampled every SAMPLE_MM. Lengths come out in mm: a document
that gives its size in physical units (width="60mm" with a viewBox, as drawing programs
write it) is drawn to that size; in one without (bare user units or px) a user unit is
taken as 1 mm. The XML is read with defusedxml first, so entity expansion and external
references are refused before svgelements sees the text.
"""

from __future__ import annotations

import io

import numpy as np
import svgelements as se
from defusedxml import ElementTree as ET

#: Spacing of the points sampled along a curve or an arc (mm).
SAMPLE_MM = 0.25
#: At most this many points on one curve or arc.
MAX_POINTS_PER_SEGMENT = 2000
#: svgelements' pixels per inch: 25.4 makes one px (and one bare user unit) 1 mm.
PPI_MM = 25.4


def outline_vertices(text: str) -> np.ndarray:
    """Vertices (n, 2), in mm, of the first closed shape in an SVG document."""
    root = ET.fromstring(text)  # refuses entities and external references (ValueError)
    if root.tag.rsplit("}", 1)[-1] != "svg":
        raise ValueError("the file is XML but not SVG (its root is not <svg>)")
    doc = se.SVG.parse(io.StringIO(text), reify=True, ppi=PPI_MM, on_error="raise")
    for el in doc.elements():
        if not isinstance(el, se.Shape) or isinstance(el, se.SimpleLine | se.Polyline):
            continue
        path = se.Path(el).reify()  # every transform applied to the points
        if not len(path):
            continue
        for sub in path.as_subpaths():
            v = _sample(se.Path(sub))
            if len(v) >= 3:
                return v
    raise ValueError(
        "the SVG has no closed shape (a <path>, <circle>, <ellipse>, <rect> or <polygon>)"
    )


def _sample(path: se.Path) -> np.ndarray:
    """Points along one subpath: each line's end, curves and arcs every SAMPLE_MM."""
    pts: list[tuple[float, float]] = []
    for seg in path:
        if isinstance(seg, se.Move):
            pts.append((float(seg.end.x), float(seg.end.y)))
        elif isinstance(seg, se.Line | se.Close):
            if seg.end is not None:
                pts.append((float(seg.end.x), float(seg.end.y)))
        else:  # Bézier curves and arcs
            n = int(np.clip(np.ceil(seg.length() / SAMPLE_MM), 4, MAX_POINTS_PER_SEGMENT))
            for t in np.linspace(0.0, 1.0, n + 1)[1:]:
                p = seg.point(float(t))
                pts.append((float(p.x), float(p.y)))
    v = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if len(v) > 1 and np.allclose(v[0], v[-1]):
        v = v[:-1]  # the closing point repeats the first
    keep = np.ones(len(v), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(v, axis=0)) > 1e-9, axis=1)  # drop repeated points
    return v[keep]
