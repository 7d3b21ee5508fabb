"""Exact convex polygon distance (d_min of eq. 37) against shapely, witness points, ḋ_min kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from runtime.errors import GeometryError
from runtime.geometry.distance2d import distance_rate, polygon_distance, polygon_distance_checked
from runtime.geometry.polygon2d import as_ccw, rectangle, world_vertices

coord = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


@st.composite
def convex_polygons(draw) -> np.ndarray:
    pts = draw(st.lists(st.tuples(coord, coord), min_size=3, max_size=10))
    hull = shapely.MultiPoint(pts).convex_hull
    assume(hull.geom_type == "Polygon" and hull.area > 1e-2)
    v = np.asarray(hull.exterior.coords)[:-1]
    assume(len(v) <= 8)
    # Drop near-duplicate consecutive vertices (edges of length ~0 carry no geometry).
    assume(np.min(np.linalg.norm(v - np.roll(v, -1, axis=0), axis=1)) > 1e-6)
    return as_ccw(v)


@st.composite
def posed_pairs(draw) -> tuple[np.ndarray, np.ndarray]:
    a, b = draw(convex_polygons()), draw(convex_polygons())
    pa = (draw(coord), draw(coord))
    pb = (draw(st.floats(-8, 8)), draw(st.floats(-8, 8)))
    return (
        world_vertices(a, pa, draw(st.floats(-math.pi, math.pi))),
        world_vertices(b, pb, draw(st.floats(-math.pi, math.pi))),
    )


def _check_against_shapely(a: np.ndarray, b: np.ndarray) -> None:
    res = polygon_distance(a, b)
    sa, sb = shapely.Polygon(a), shapely.Polygon(b)
    ref = sa.distance(sb)
    scale = 1.0 + np.abs(np.concatenate((a, b))).max()
    assert res.distance == pytest.approx(ref, abs=1e-10 * scale)
    if ref > 1e-9 * scale:
        assert not res.overlapping
        assert np.linalg.norm(res.point_b - res.point_a) == pytest.approx(res.distance, rel=1e-9, abs=1e-12)
        assert sa.exterior.distance(shapely.Point(res.point_a)) < 1e-9 * scale
        assert sb.exterior.distance(shapely.Point(res.point_b)) < 1e-9 * scale
    elif sa.intersects(sb) and ref == 0.0 and sa.intersection(sb).area > 1e-9:
        assert res.overlapping and res.distance == 0.0
        np.testing.assert_array_equal(res.point_a, 0.0)


@settings(max_examples=300, deadline=None)
@given(posed_pairs())
def test_distance_matches_shapely(pair: tuple[np.ndarray, np.ndarray]) -> None:
    _check_against_shapely(*pair)


@settings(max_examples=150, deadline=None)
@given(posed_pairs())
def test_distance_is_symmetric(pair: tuple[np.ndarray, np.ndarray]) -> None:
    a, b = pair
    ab, ba = polygon_distance(a, b), polygon_distance(b, a)
    assert ab.distance == pytest.approx(ba.distance, rel=1e-12, abs=1e-12)
    assert ab.overlapping == ba.overlapping
    if not ab.overlapping:
        # Witness pairs may differ (parallel edges), but each lies on the right polygon at distance d.
        assert shapely.Polygon(a).exterior.distance(shapely.Point(ba.point_b)) < 1e-9
        assert shapely.Polygon(b).exterior.distance(shapely.Point(ba.point_a)) < 1e-9
        # atol: touching polygons (d = 0, not overlapping) get witnesses 1e-16 apart, where rtol alone fails
        gap = np.linalg.norm(ba.point_b - ba.point_a)
        np.testing.assert_allclose(gap, ab.distance, rtol=1e-9, atol=1e-12)


@settings(max_examples=150, deadline=None)
@given(convex_polygons(), st.floats(0.05, 0.95), coord, coord, st.floats(-math.pi, math.pi))
def test_containment_is_overlap(outer: np.ndarray, shrink: float, x: float, y: float, th: float) -> None:
    """A polygon strictly inside another: boundaries never meet, still an overlap (distance 0)."""
    c = np.asarray(shapely.Polygon(outer).centroid.coords[0])
    inner = c + shrink * (outer - c)
    for a, b in ((outer, inner), (inner, outer)):
        res = polygon_distance(world_vertices(a - c, (x, y), th), world_vertices(b - c, (x, y), th))
        assert res.overlapping and res.distance == 0.0


def test_crossing_rectangles_without_vertex_inside_overlap() -> None:
    """A '+' of two thin bars: no vertex of either lies in the other, the edges cross."""
    bar = rectangle(4.0, 0.5)
    res = polygon_distance(world_vertices(bar, (0, 0), 0.0), world_vertices(bar, (0, 0), math.pi / 2))
    assert res.overlapping and res.distance == 0.0


@pytest.mark.parametrize(
    ("pos_b", "heading_b", "expected", "wa", "wb"),
    [
        ((3.5, 0.0), 0.0, 0.5, None, None),  # parallel faces, gap 0.5 m
        ((3.0, 0.0), 0.0, 0.0, None, None),  # faces touching
        ((4.0, 3.0), 0.0, math.hypot(1.0, 1.0), (1.5, 1.0), (2.5, 2.0)),  # corner to corner
        ((1.5 + 0.2 + math.sqrt(2), 0.0), math.pi / 4, 0.2, (1.5, 0.0), (1.7, 0.0)),  # vertex to face
    ],
)
def test_known_configurations(pos_b, heading_b, expected, wa, wb) -> None:
    box = rectangle(3.0, 2.0)
    sq = rectangle(2.0, 2.0)
    b = world_vertices(sq if heading_b else box, pos_b, heading_b)
    res = polygon_distance(world_vertices(box, (0, 0), 0.0), b)
    assert res.distance == pytest.approx(expected, abs=1e-12)
    assert res.overlapping == (expected == 0.0)
    if wa is not None:
        np.testing.assert_allclose(res.point_a, wa, atol=1e-12)
        np.testing.assert_allclose(res.point_b, wb, atol=1e-12)


def test_checked_wrapper_accepts_clockwise_and_rejects_bad_input() -> None:
    box = world_vertices(rectangle(3.0, 2.0), (0, 0), 0.3)
    other = world_vertices(rectangle(1.0, 1.0), (4, 1), 0.2)
    ref = polygon_distance(box, other)
    assert polygon_distance_checked(box[::-1], other[::-1].tolist()).distance == pytest.approx(ref.distance)
    with pytest.raises(GeometryError):
        polygon_distance_checked(box[:2], other)
    with pytest.raises(GeometryError):
        polygon_distance_checked(np.full((4, 2), np.nan), other)


def test_distance_rate_matches_finite_difference_of_rigid_motion() -> None:
    rng = np.random.default_rng(11)
    box, other = rectangle(3.0, 2.0), as_ccw(rng.normal(size=(3, 2)) + [[0, 0], [2, 0], [0, 2]])
    checked = 0
    while checked < 100:
        pa, pb = rng.uniform(-2, 2, 2), rng.uniform(-8, 8, 2)
        tha, thb = rng.uniform(-np.pi, np.pi, 2)
        va, vb = rng.normal(size=2), rng.normal(size=2)
        wa, wb = rng.normal(size=2)

        def dist(t: float, pa=pa, pb=pb, tha=tha, thb=thb, va=va, vb=vb, wa=wa, wb=wb) -> float:
            return polygon_distance(
                world_vertices(box, pa + t * va, tha + t * wa),
                world_vertices(other, pb + t * vb, thb + t * wb),
            ).distance

        res = polygon_distance(world_vertices(box, pa, tha), world_vertices(other, pb, thb))
        if res.overlapping or res.distance < 0.05:
            continue
        h = 1e-6
        fd = (dist(h) - dist(-h)) / (2 * h)
        fwd, bwd = (dist(h) - dist(0)) / h, (dist(0) - dist(-h)) / h
        if abs(fwd - bwd) > 1e-3:
            continue  # the witness feature switches within ±h: ḋ is one-sided there
        assert distance_rate(res, pa, va, wa, pb, vb, wb) == pytest.approx(fd, rel=1e-5, abs=1e-6)
        checked += 1


def test_distance_rate_is_zero_when_overlapping() -> None:
    box = rectangle(3.0, 2.0)
    res = polygon_distance(world_vertices(box, (0, 0), 0.0), world_vertices(box, (1, 0), 0.2))
    assert res.overlapping
    assert distance_rate(res, (0, 0), (1, 0), 1.0, (1, 0), (-1, 0), 0.0) == 0.0
