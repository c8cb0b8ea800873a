"""Footprint geometry: hull, gaps and exact sweep distances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from laxray.geometry import (
    Footprint,
    box_vertices,
    boxes_vertices,
    convex_hull,
    gap,
    polygon_is_convex_ccw,
    sweep_distance,
)


def shapely_of(f: Footprint):
    if len(f.vertices) == 1:
        return Point(f.vertices[0]).buffer(f.radius, quad_segs=256)
    return Polygon(f.vertices)


def test_boxes_vertices_are_box_vertices_to_the_bit():
    rng = np.random.default_rng(5)
    centers = rng.uniform(-0.3, 0.6, (500, 2))
    yaws = rng.uniform(-4.0, 4.0, 500)
    many = boxes_vertices(centers, (0.14, 0.07), yaws)
    one = np.stack([box_vertices(tuple(c), (0.14, 0.07), y)
                    for c, y in zip(centers, yaws, strict=True)])
    assert many.shape == (500, 4, 2) and np.array_equal(many, one)


def test_box_vertices_ccw_and_rotated():
    v = box_vertices((1.0, 2.0), (0.2, 0.1), math.pi / 2)
    assert polygon_is_convex_ccw(v) is None
    # after a quarter turn the 0.2 side runs along y
    assert np.ptp(v[:, 0]) == pytest.approx(0.1)
    assert np.ptp(v[:, 1]) == pytest.approx(0.2)
    area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - v[:, 1] * np.roll(v[:, 0], -1))
    assert area == pytest.approx(0.02)


def test_convex_hull_drops_interior_points():
    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0.0]], dtype=float)
    h = convex_hull(pts)
    assert len(h) == 4
    assert polygon_is_convex_ccw(h) is None


@pytest.mark.parametrize(
    ("pts", "why"),
    [
        ([[0, 0], [1, 0]], "at least 3"),
        ([[0, 0], [1, 0], [0, 1], [1, 1]], "not convex"),
        ([[0, 0], [1, 0], [0.5, 0.2], [1, 1], [0, 1]], "not convex"),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], "repeated"),
    ],
)
def test_polygon_checks(pts, why):
    assert why in polygon_is_convex_ccw(np.array(pts, dtype=float))


def test_star_is_self_intersecting():
    t = np.arange(5) * 4 * np.pi / 5
    star = np.stack([np.cos(t), np.sin(t)], axis=1)
    assert "self-intersecting" in polygon_is_convex_ccw(star)


def test_sweep_box_box_exact():
    a = box_vertices((0, 0), (0.1, 0.1), 0.0)
    b = box_vertices((0.3, 0.0), (0.1, 0.1), 0.0)
    assert sweep_distance(a, 0.0, b, 0.0, 1.0, 0.0) == pytest.approx(0.2, abs=1e-8)
    assert sweep_distance(a, 0.0, b, 0.0, -1.0, 0.0) == math.inf


def test_sweep_circle_circle_and_box_corner():
    c0 = np.array([[0.0, 0.0]])
    assert sweep_distance(c0, 0.05, np.array([[0.3, 0.05]]), 0.05, 1.0, 0.0) == pytest.approx(
        0.3 - math.sqrt(0.1**2 - 0.05**2), abs=1e-8)
    a = box_vertices((0, 0), (0.1, 0.1), 0.0)
    # the box's corner (0.05, 0.05) meets a circle of radius 0.04 centred at (0.2, 0.08)
    expect = 0.2 - 0.05 - math.sqrt(0.04**2 - 0.03**2)
    assert sweep_distance(a, 0.0, np.array([[0.2, 0.08]]), 0.04, 1.0, 0.0) == pytest.approx(
        expect, abs=1e-8)


def test_grazing_and_touching():
    a = box_vertices((0, 0), (0.1, 0.1), 0.0)
    beside = box_vertices((0.3, 0.1), (0.1, 0.1), 0.0)  # shares the line y = 0.05
    assert sweep_distance(a, 0.0, beside, 0.0, 1.0, 0.0) == math.inf
    touching = box_vertices((0.1, 0.0), (0.1, 0.1), 0.0)
    assert sweep_distance(a, 0.0, touching, 0.0, 1.0, 0.0) == pytest.approx(0.0, abs=1e-8)
    assert sweep_distance(a, 0.0, touching, 0.0, -1.0, 0.0) == math.inf
    assert gap(a, 0.0, touching, 0.0) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("b, rb", [(box_vertices((0.2, 0.0), (0.1, 0.1), 0.3), 0.0),
                                    (np.array([[0.15, 0.0]]), 0.04)])
def test_touching_after_a_sweep_moves_apart_freely(b, rb):
    # a sweep stops where the shapes overlap by EPS; rounding leaves them a hair either side,
    # and moving apart from there must never count as running into the other shape
    a = box_vertices((0, 0), (0.1, 0.1), 0.0)
    s = sweep_distance(a, 0.0, b, rb, 1.0, 0.0)
    assert 0.0 < s < 0.1
    for extra in (-2e-9, -1e-9, 0.0, 1e-9, 2e-9):
        moved = a + np.array([s + extra, 0.0])
        assert sweep_distance(moved, 0.0, b, rb, -1.0, 0.0) == math.inf
        assert sweep_distance(moved, 0.0, b, rb, 0.0, -1.0) == math.inf  # grazing or away
        assert sweep_distance(moved, 0.0, b, rb, 1.0, 0.0) == pytest.approx(0.0, abs=1e-8)


shape_st = st.one_of(
    st.tuples(st.just("box"), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.01, 0.15),
              st.floats(0.01, 0.15), st.floats(0, math.pi)),
    st.tuples(st.just("cyl"), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.01, 0.08)),
)


def footprint_of(spec) -> Footprint:
    if spec[0] == "box":
        return Footprint(box_vertices((spec[1], spec[2]), (spec[3], spec[4]), spec[5]), 0.0)
    return Footprint(np.array([[spec[1], spec[2]]]), spec[3])


@example(("box", -0.0625, 0.0, 0.01, 0.012, 2.0),
         ("box", -0.0625, 0.0, 0.10343412743548401, 0.012, 2.0))
@given(shape_st, shape_st)
def test_gap_matches_shapely(sa, sb):
    a, b = footprint_of(sa), footprint_of(sb)
    ga, gb = shapely_of(a), shapely_of(b)
    g = a.gap(b)
    if g > 1e-4:
        assert ga.distance(gb) == pytest.approx(g, abs=1e-4)
    elif g < -1e-4:
        # grown by a nanometre: shapely's overlay of two boxes that share an edge exactly (one
        # inside the other, the same depth and yaw) can come out as points, not the area
        assert ga.buffer(1e-9).intersection(gb.buffer(1e-9)).area > 0


@given(shape_st, shape_st, st.floats(0, 2 * math.pi))
def test_sweep_is_first_contact(sa, sb, angle):
    a, b = footprint_of(sa), footprint_of(sb)
    if a.gap(b) <= 1e-6:
        return
    d = np.array([math.cos(angle), math.sin(angle)])
    s = a.sweep(b, d)
    if math.isfinite(s):
        # touching at s, clear just before
        assert a.translated(*(d * s)).gap(b) == pytest.approx(0.0, abs=1e-6)
        if s > 1e-5:
            assert a.translated(*(d * (s - 1e-5))).gap(b) > 0
    else:
        # never overlaps along the whole path: sample it
        for t in np.linspace(0, 1.0, 60):
            assert a.translated(*(d * t)).gap(b) > -1e-6


def test_footprint_area_and_bounds():
    c = Footprint(np.array([[0.1, 0.2]]), 0.05)
    assert c.area == pytest.approx(math.pi * 0.0025)
    assert c.bounds == pytest.approx((0.05, 0.15, 0.15, 0.25))
    b = Footprint(box_vertices((0, 0), (0.2, 0.1), 0.3), 0.0)
    assert b.area == pytest.approx(0.02)
