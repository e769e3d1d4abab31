"""Outlines: signed distance and the edge-angle convention."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tactcli.shapes import Circle, Polygon
from tactcli.shapes.library import load_shape


def test_circle_signed_distance_and_edge_angle() -> None:
    c = Circle(10.0)
    d = c.signed_distance(np.array([[0.0, 0.0], [12.0, 0.0], [0.0, -7.0]]))
    np.testing.assert_allclose(d, [-10.0, 2.0, -3.0])
    # At the rightmost point the edge runs up (+y): angle 90, object on the left.
    _, ang = c.nearest(np.array([[11.0, 0.0]]))
    assert ang[0] == pytest.approx(90.0)
    np.testing.assert_allclose(c.edge_point(90.0), [10.0, 0.0], atol=1e-12)


def test_polygon_matches_square_geometry_and_winding() -> None:
    sq = Polygon(np.array([[0, 0], [0, 10], [10, 10], [10, 0]], dtype=float))  # clockwise given
    d = sq.signed_distance(np.array([[5.0, 5.0], [12.0, 5.0], [5.0, -1.0], [13.0, 14.0]]))
    np.testing.assert_allclose(d, [-5.0, 2.0, 1.0, 5.0])
    _, ang = sq.nearest(np.array([[5.0, -0.5], [10.5, 5.0]]))
    np.testing.assert_allclose(ang, [0.0, 90.0])  # counter-clockwise travel


def test_polygon_approximates_circle() -> None:
    t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    poly = Polygon(10 * np.column_stack([np.cos(t), np.sin(t)]))
    pts = np.random.default_rng(0).uniform(-15, 15, (200, 2))
    np.testing.assert_allclose(
        poly.signed_distance(pts), Circle(10.0).signed_distance(pts), atol=2e-3
    )


def test_polygon_rejects_degenerate_input() -> None:
    with pytest.raises(ValueError):
        Polygon(np.array([[0.0, 0.0], [1.0, 1.0]]))


@pytest.mark.parametrize("name", ["tape-holder", "star", "square"])
def test_polygon_distances_equal_shapely(name: str) -> None:
    import shapely

    poly = load_shape(name)
    rng = np.random.default_rng(1)
    centre = poly.boundary(50)[7]
    pts = centre + rng.uniform(-12, 12, (3000, 2))  # a tap-sized cluster across the edge
    ref = shapely.distance(shapely.Polygon(poly.vertices).boundary, shapely.points(pts))
    inside = shapely.contains_xy(shapely.Polygon(poly.vertices), pts[:, 0], pts[:, 1])
    np.testing.assert_allclose(poly.signed_distance(pts), np.where(inside, -ref, ref), atol=1e-9)


def test_polygon_distances_equal_a_full_scan_for_a_ragged_outline() -> None:
    """A 997-vertex outline with radius noise (segments of very different lengths, runs
    that fold back), points from on the edge to far off it: the chunked search gives the
    minimum over every segment."""
    rng = np.random.default_rng(3)
    phi = np.sort(rng.uniform(0, 2 * np.pi, 997))
    r = 15 + 2 * np.sin(7 * phi) + rng.uniform(-0.8, 0.8, phi.size)
    poly = Polygon(np.column_stack([r * np.cos(phi), r * np.sin(phi)]))
    pts = np.vstack(
        [
            poly.boundary(40)[rng.integers(0, 40)] + rng.normal(0, 3, (900, 2)),
            rng.uniform(-40, 40, (300, 2)),
        ]
    )
    dist, _ = poly._project(pts)
    np.testing.assert_allclose(np.abs(poly.signed_distance(pts)), dist.min(axis=1), atol=1e-12)


def test_polygon_angle_turns_smoothly_round_a_corner() -> None:
    """Off a convex corner, and inside a concave one, the nearest outline point is the
    vertex: the edge angle is that of the distance field's level line there, so it
    runs from one side's angle to the other's instead of jumping."""
    sq = load_shape("square")  # corner (20, -20): bottom side at 0 deg, right side at 90
    pts = np.array([[20.0, -22.0], [21.0, -21.0], [22.0, -20.0], [10.0, -21.0]])
    _, ang = sq.nearest(pts)
    np.testing.assert_allclose(ang, [0.0, 45.0, 90.0, 0.0], atol=1e-9)
    # an L: the reflex vertex (2, 2) is nearest to points inside the notch's corner
    ell = Polygon(np.array([[0, 0], [4, 0], [4, 2], [2, 2], [2, 4], [0, 4]], dtype=float))
    near, ang = ell.nearest(np.array([[1.8, 1.8], [1.0, 1.0]]))
    np.testing.assert_allclose(near[0], [2.0, 2.0])
    np.testing.assert_allclose(ang[0], 135.0, atol=1e-9)  # level line at 45 deg to both sides
    assert ang[1] in (0.0, 270.0)  # nearest a side: that side's angle


def test_vertices_themselves_keep_a_side_angle() -> None:
    sq = load_shape("square")
    _, ang = sq.nearest(sq.vertices)
    for i, a in enumerate(ang):
        assert a in (sq._angle[i - 1], sq._angle[i])


# An outline as a drawing program saves it: a physical page size over a viewBox
# (1 user unit = 0.1 mm), editor namespaces and metadata, a layer group with a
# translate, a nested group that rotates and scales, and a path with an arc.
EDITOR_SVG = """<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<svg xmlns="http://www.w3.org/2000/svg"
     xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
     xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"
     width="80mm" height="80mm" viewBox="0 0 800 800" version="1.1">
  <sodipodi:namedview id="namedview1" inkscape:document-units="mm"/>
  <defs id="defs1"/>
  <metadata><title>tape holder</title></metadata>
  <g inkscape:label="Layer 1" inkscape:groupmode="layer" transform="translate(400,400)">
    <g transform="rotate(30) scale(2)">
      <path style="fill:none;stroke:#000000;stroke-width:0.5"
            d="M -100,-50 H 100 V 0 A 50,50 0 0 1 50,50 H -100 Z"/>
    </g>
  </g>
</svg>
"""


def test_an_editor_style_svg_is_read_to_its_size_in_mm(tmp_path: Path) -> None:
    (tmp_path / "holder.svg").write_text(EDITOR_SVG)
    shape = load_shape(str(tmp_path / "holder.svg"))
    # In user units: sides 200, 50, a quarter circle of radius 50, 150 and 100; scaled
    # by 2, then 0.1 mm a user unit.
    want = (200 + 50 + np.pi * 50 / 2 + 150 + 100) * 2 * 0.1
    assert shape.perimeter_mm == pytest.approx(want, rel=1e-3)
    # The transforms place it: its first corner, (-100, -50) rotated 30 degrees and
    # scaled by 2 about the layer's origin (400, 400), in mm.
    a = np.radians(30)
    corner = (np.array([400, 400]) + 2 * np.array(
        [-100 * np.cos(a) + 50 * np.sin(a), -100 * np.sin(a) - 50 * np.cos(a)]
    )) * 0.1  # fmt: skip
    assert np.min(np.hypot(*(shape.vertices - corner).T)) < 1e-4


@pytest.mark.parametrize(
    ("body", "perimeter"),
    [
        ('<g transform="scale(0.1)"><circle cx="0" cy="0" r="180"/></g>', 2 * np.pi * 18),
        ('<rect x="0" y="0" width="30" height="10"/>', 80.0),
        ('<polygon points="0,0 30,0 0,30"/>', 60 + 30 * np.sqrt(2)),
        ('<path d="M0 0 A 5 5 0 0 1 10 0 Z"/>', np.pi * 5 + 10),
        ('<g transform="matrix(2,0,0,2,5,5)"><ellipse cx="0" cy="0" rx="10" ry="10"/></g>',
         2 * np.pi * 20),
    ],
)  # fmt: skip
def test_svg_transforms_arcs_and_basic_shapes(tmp_path: Path, body: str, perimeter: float) -> None:
    (tmp_path / "s.svg").write_text(f'<svg xmlns="http://www.w3.org/2000/svg">{body}</svg>')
    assert load_shape(str(tmp_path / "s.svg")).perimeter_mm == pytest.approx(perimeter, rel=2e-3)


def _radial_polygon(seed: int, n: int) -> Polygon:
    """A random star-shaped outline: convex and concave vertices, segments of any length."""
    rng = np.random.default_rng(seed)
    phi = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(5.0, 25.0, n)
    return Polygon(np.column_stack([r * np.cos(phi), r * np.sin(phi)]))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(3, 40))
def test_polygon_point_geometry_against_independent_references(seed: int, n: int) -> None:
    """The compiled per-point geometry (shapes.outline.polygon_point, which the sweep's loop
    and the outlines' methods share) against shapely and the plain numpy scan: distance,
    side, nearest point, arc position and edge angle."""
    import shapely

    from tactcli.shapes.outline import polygon_point

    poly = _radial_polygon(seed, n)
    rng = np.random.default_rng(seed + 1)
    pts = poly.boundary(60) + rng.normal(0.0, 4.0, (60, 2))
    got = np.array([polygon_point(poly.arrays, x, y) for x, y in pts])
    angle, sd, arc = got.T
    shp = shapely.Polygon(poly.vertices)
    dist, t = poly._project(pts)
    np.testing.assert_allclose(np.abs(sd), dist.min(axis=1), atol=1e-12)
    off = np.abs(sd) > 1e-6
    inside = shapely.contains_xy(shp, pts[:, 0], pts[:, 1])
    np.testing.assert_array_equal((sd < 0)[off], inside[off])
    near, angle_v = poly.nearest(pts)
    # the vectorised method reads the same (its level angles by numpy's arctan2)
    np.testing.assert_allclose((angle_v - angle + 180) % 360 - 180, 0.0, atol=1e-9)
    np.testing.assert_allclose(np.hypot(*(pts - near).T), np.abs(sd), atol=1e-12)
    np.testing.assert_allclose(shapely.distance(shp.boundary, shapely.points(near)), 0, atol=1e-9)
    # the arc position is the arc length along the outline to the nearest point
    ref_arc = shapely.line_locate_point(shapely.LinearRing(poly.vertices), shapely.points(near))
    gap = (arc - ref_arc + 0.5 * poly.perimeter_mm) % poly.perimeter_mm - 0.5 * poly.perimeter_mm
    np.testing.assert_allclose(gap, 0.0, atol=1e-9)
    # the edge angle: the segment's direction, or off a vertex the level line's, whose
    # outward normal (angle - 90 deg) points from the outline to the point outside
    k = dist.argmin(axis=1)
    tk = t[np.arange(len(pts)), k]
    mid = (tk > 0) & (tk < 1)
    seg = poly.vertices[(k + 1) % len(poly.vertices)] - poly.vertices[k]
    seg_angle = np.degrees(np.arctan2(seg[:, 1], seg[:, 0]))
    np.testing.assert_allclose(((angle - seg_angle + 180) % 360 - 180)[mid], 0.0, atol=1e-9)
    corner = ~mid & off
    normal = np.radians(angle - 90.0)
    out = np.where(inside, -1.0, 1.0)[:, None] * (pts - near) / np.abs(sd)[:, None]
    cos = np.sum(np.column_stack([np.cos(normal), np.sin(normal)]) * out, axis=1)
    np.testing.assert_allclose(cos[corner], 1.0, atol=1e-9)


def test_the_candidate_grid_gives_the_full_scans_distances_inside_and_beyond_it() -> None:
    """Points in the grid (every cell's candidates) and beyond its margin (the chunk
    search) get the minimum over every segment and shapely's side; an outline too large
    for a grid searches every point."""
    import shapely

    from tactcli.shapes import outline as ol

    poly = load_shape("tape-holder")
    rng = np.random.default_rng(5)
    near = poly.boundary(60)[:, None, :] + rng.uniform(-9, 9, (60, 40, 2))
    far = rng.uniform(-80, 80, (400, 2))
    pts = np.vstack([near.reshape(-1, 2), far])
    g = poly.grid()
    inside_grid = (pts[:, 0] - g.x0 < g.nx * g.cell) & (pts[:, 1] - g.y0 < g.ny * g.cell)
    assert inside_grid.sum() > 2000 and (~inside_grid).sum() > 50
    ref = poly._project(pts)[0].min(axis=1)
    over = shapely.contains_xy(shapely.Polygon(poly.vertices), pts[:, 0], pts[:, 1])
    np.testing.assert_allclose(poly.signed_distance(pts), np.where(over, -ref, ref), atol=1e-12)
    huge = Polygon(poly.vertices * 40.0)  # 1.6 m across: no grid
    assert huge.grid().nx == 0
    big = pts * 40.0
    ref = huge._project(big)[0].min(axis=1)
    over = shapely.contains_xy(shapely.Polygon(huge.vertices), big[:, 0], big[:, 1])
    np.testing.assert_allclose(huge.signed_distance(big), np.where(over, -ref, ref), atol=1e-9)
    assert ol.GRID_MAX_CELLS >= 1_000_000
