"""Outlines: signed distance and the edge-angle convention."""

from __future__ import annotations

import numpy as np
import pytest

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
