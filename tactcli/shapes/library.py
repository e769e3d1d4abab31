"""Built-in object outlines and loaders for user outlines (JSON, CSV, SVG).

The built-ins are centred at the origin, sizes in mm:
- `circle`: the paper's object, radius 22.9 mm, so that one 2 mm step along it
  turns the edge by one 5 deg class;
- `circle-2cm`, `circle-4cm`: the paper's real-time objects (diameters);
- `tape-holder`: an irregular outline with convex and concave parts, like the
  paper's sellotape holder (r = 20 + 4 cos p - 3.5 cos 2p + 1.5 sin 3p mm; convex
  radii of curvature from 12 mm, a concave part of radius 11 mm and more);
- `square` (40 mm side) and `star` (five points, radii 25 and 12 mm): corners.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tactcli import paper
from tactcli.errors import UsageError
from tactcli.shapes.outline import Circle, Outline, Polygon
from tactcli.shapes.svg import outline_vertices


def _tape_holder(n: int = 720) -> Polygon:
    p = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 20 + 4 * np.cos(p) - 3.5 * np.cos(2 * p) + 1.5 * np.sin(3 * p)
    return Polygon(np.column_stack([r * np.cos(p), r * np.sin(p)]))


def _star(points: int = 5, outer: float = 25.0, inner: float = 12.0) -> Polygon:
    a = np.pi / 2 + np.arange(2 * points) * np.pi / points
    r = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return Polygon(np.column_stack([r * np.cos(a), r * np.sin(a)]))


def _square(side: float = 40.0) -> Polygon:
    h = side / 2
    return Polygon(np.array([[-h, -h], [h, -h], [h, h], [-h, h]]))


BUILT_IN: dict[str, Callable[[], Outline]] = {
    "circle": lambda: Circle(paper.CIRCLE_RADIUS_MM),
    "circle-2cm": lambda: Circle(10.0),
    "circle-4cm": lambda: Circle(20.0),
    "tape-holder": _tape_holder,
    "square": _square,
    "star": _star,
}


def _vertices_from_json(text: str) -> np.ndarray:
    data = json.loads(text)
    if isinstance(data, dict):
        data = data.get("vertices", data.get("points"))
    return np.asarray(data, dtype=np.float64)


def _vertices_from_csv(text: str) -> np.ndarray:
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].startswith("#")]
    try:
        float(rows[0][0])
    except (ValueError, IndexError):
        rows = rows[1:]  # a header line
    return np.asarray([[float(r[0]), float(r[1])] for r in rows], dtype=np.float64)


#: The smallest outline a contour can be followed around: a few 2 mm steps (eq. 10).
MIN_EXTENT_MM = 5.0


def load_shape(name: str) -> Outline:
    """A built-in shape by name, or a polygon file (.json, .csv) or SVG path (.svg)."""
    if name in BUILT_IN:
        return BUILT_IN[name]()
    path = Path(name)
    if not path.exists():
        raise UsageError(
            f"unknown shape '{name}': give one of {', '.join(BUILT_IN)} or a .json, .csv or "
            ".svg file"
        )
    if not path.is_file():
        raise UsageError(f"the shape {path} is a folder; give a .json, .csv or .svg file")
    try:
        text = path.read_text()
        suffix = path.suffix.lower()
        if suffix == ".json":
            v = _vertices_from_json(text)
        elif suffix == ".csv":
            v = _vertices_from_csv(text)
        elif suffix == ".svg":
            v = outline_vertices(text)
        else:
            raise ValueError("the file must end in .json, .csv or .svg")
        poly = Polygon(v)
    except (OSError, UnicodeDecodeError) as e:
        raise UsageError(f"cannot read the shape {path} ({e}); give a readable text file") from e
    except (ValueError, TypeError, KeyError, IndexError, SyntaxError) as e:
        # SyntaxError: XML that does not parse; defusedxml's refusals are ValueErrors
        raise UsageError(
            f"cannot read the shape {path}: {e}; give vertices in mm as JSON "
            '{"vertices": [[x, y], ...]}, CSV lines x,y, or an SVG path'
        ) from e
    import shapely

    if not shapely.Polygon(poly.vertices).is_valid:
        raise UsageError(f"the shape {path} crosses itself; give a simple closed outline")
    extent = float(np.ptp(poly.vertices, axis=0).max())
    if extent < MIN_EXTENT_MM:
        raise UsageError(
            f"the shape {path} spans {extent:.3g} mm; the fingertip (~14 mm across, stepping "
            f"2 mm) follows outlines of at least {MIN_EXTENT_MM:g} mm: give vertices in mm"
        )
    return poly
