"""Tests of cbh_exu.geometry against closed forms (ellipse/circle/arc/triangle geometry)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from cbh_exu.geometry import (
    CenterCurve,
    Discretization,
    circle,
    discretize,
    element_length_ratio,
    ellipse,
    ellipse_trim,
    make_curve,
    polyline,
    triangle,
)

N_VALUES = (2, 4, 8, 16, 32)
# (depth, height): depth / half-height from 0.5 to 2
ELLIPSES = ((0.15, 0.3), (0.075, 0.3), (0.3, 0.3), (0.1, 0.25), (0.2, 0.3))


def chords(disc: Discretization) -> np.ndarray:
    return np.hypot(*np.diff(disc.nodes, axis=0).T)


def rot(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def dist_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.hypot(*(p - (a + t[:, None] * ab)).T)


# ---------------------------------------------------------------------------------- curves
def test_ellipse_closed_form_points_and_length() -> None:
    d, h = 0.2, 0.3
    c = ellipse(d, h)
    phi = np.linspace(0, np.pi, 7)
    expected = np.stack([-d * np.sin(phi), h / 2 * (1 - np.cos(phi))], axis=-1)
    assert np.allclose(c.point(phi / np.pi), expected, atol=1e-15)
    assert c.point(np.zeros((3, 4))).shape == (3, 4, 2)
    assert np.array_equal(c.start, [0.0, 0.0])
    assert np.allclose(c.end, [0.0, h], atol=1e-15, rtol=0)
    # semicircle arc length
    assert circle(0.15).length == pytest.approx(np.pi * 0.15, rel=1e-12)
    # start tangent points -x (bulge backward), end tangent +x
    eps = 1e-6
    assert (c.point(eps) - c.start)[0] < 0 and abs((c.point(eps) - c.start)[1]) < 1e-6
    assert (c.end - c.point(1 - eps))[0] > 0
    assert c.sample(11).shape == (11, 2)
    with pytest.raises(ValueError, match="s must"):
        c.point(1.5)


def test_ellipse_trim_is_circular_arc_closed_form() -> None:
    # quarter circle of radius 1 centred at (1, 0) from (0, 0) to (1, 1), clockwise
    c = ellipse_trim(np.pi / 2, 1.0, 1.0)
    pts = c.sample(101)
    assert np.allclose(np.hypot(pts[:, 0] - 1.0, pts[:, 1]), 1.0, atol=1e-13)
    assert np.allclose(c.end, [1.0, 1.0], atol=1e-13)
    assert c.length == pytest.approx(np.pi / 2)
    # semicircle case equals circle(0.15)
    s = np.linspace(0, 1, 9)
    assert np.allclose(ellipse_trim(np.pi * 0.15, 0.0, 0.3).point(s), circle(0.15).point(s),
                       atol=1e-13)


def test_triangle_apex_closed_form() -> None:
    c = triangle(0.5, 0.0, 0.3)  # legs 0.25, half chord 0.15 -> apex (-0.2, 0.15)
    assert np.allclose(c.point(0.5), [-0.2, 0.15], atol=1e-15)
    assert c.length == pytest.approx(0.5, rel=1e-15)
    assert np.allclose(c.end, [0.0, 0.3], atol=1e-15)


def test_polyline_translated_to_origin() -> None:
    pts = np.array([[1.0, 2.0], [1.0, 2.0], [4.0, 6.0], [4.0, 7.0]])  # repeated point dropped
    c = polyline(pts)
    assert np.array_equal(c.start, [0.0, 0.0])
    assert np.allclose(c.end, [3.0, 5.0])
    assert c.length == pytest.approx(6.0)
    assert np.allclose(c.point(5.0 / 6.0), [3.0, 4.0])


def test_make_curve_dispatch() -> None:
    s = np.linspace(0, 1, 5)
    r = 0.15
    phi = np.pi * s
    assert np.allclose(make_curve("circle", radius=r).point(s),
                       np.stack([-r * np.sin(phi), r * (1 - np.cos(phi))], axis=-1))
    assert make_curve("ellipse", depth=0.1, height=0.3).end[1] == pytest.approx(0.3)
    assert make_curve("triangle", total_length=0.5, end_x=0, end_z=0.3).length == 0.5
    assert make_curve("ellipse_trim", total_length=0.5, end_x=0, end_z=0.3).length == 0.5
    assert make_curve("polyline", points=[[0, 0], [0, 1]]).length == 1.0
    assert isinstance(make_curve("Ellipse", depth=1, height=1), CenterCurve)


# ---------------------------------------------------------------------------------- discretize
@pytest.mark.parametrize("depth,height", ELLIPSES)
@pytest.mark.parametrize("n", N_VALUES)
def test_ellipse_equal_chords_on_curve(depth: float, height: float, n: int) -> None:
    disc = discretize(ellipse(depth, height), n, require_even=True)
    assert disc.n_elements == n and disc.nodes.shape == (n + 1, 2)
    assert np.allclose(chords(disc), disc.element_length, rtol=1e-9, atol=0)
    assert np.array_equal(disc.nodes[0], [0.0, 0.0])
    assert np.allclose(disc.nodes[-1], [0.0, height], rtol=0, atol=1e-12)
    b = height / 2
    x, z = disc.nodes.T
    assert np.allclose((x / depth) ** 2 + ((z - b) / b) ** 2, 1.0, rtol=0, atol=1e-9)
    assert np.all(x[1:-1] < 0)  # bulges backward
    # mirror symmetry about z = h/2: node k <-> node N-k; middle node at (-depth, h/2)
    assert np.allclose(x, x[::-1], atol=1e-10)
    assert np.allclose(z + z[::-1], height, atol=1e-10)
    assert np.allclose(disc.nodes[n // 2], [-depth, b], atol=1e-10)
    # chords shorter than the arc, longer than the straight chord / N
    assert height / n < disc.element_length < ellipse(depth, height).length / n
    # clockwise: all inner turning angles negative
    assert np.all(disc.turning_angles[1:] < 0)
    assert disc.turning_angles.sum() == pytest.approx(disc.element_angles[-1], abs=1e-14)


def test_ellipse_n2_and_n1_closed_form() -> None:
    d, h = 0.12, 0.3
    assert discretize(ellipse(d, h), 2).element_length == pytest.approx(np.hypot(d, h / 2),
                                                                        rel=1e-13)
    one = discretize(ellipse(d, h), 1)
    assert one.element_length == pytest.approx(h, rel=1e-13)
    assert one.turning_angles[0] == pytest.approx(np.pi / 2, abs=1e-13)


@pytest.mark.parametrize("n", (1, 2, 3, 4, 8, 16, 32))
def test_circle_closed_form(n: int) -> None:
    r = 0.15
    disc = discretize(circle(r), n)
    # equal chords on a circle subtend equal angles pi/N
    assert disc.element_length == pytest.approx(2 * r * np.sin(np.pi / (2 * n)), rel=1e-12)
    phi = np.arange(n + 1) * np.pi / n
    expected = np.stack([-r * np.sin(phi), r * (1 - np.cos(phi))], axis=-1)
    assert np.allclose(disc.nodes, expected, rtol=0, atol=1e-12)
    # start tangent is -x (angle pi); first chord is rotated clockwise (toward +z) by pi/(2N)
    assert disc.turning_angles[0] == pytest.approx(np.pi - np.pi / (2 * n), abs=1e-12)
    assert np.allclose(disc.turning_angles[1:], -np.pi / n, rtol=0, atol=1e-12)
    # last chord is rotated by pi/(2N) from the end tangent +x (towards +z)
    assert disc.element_angles[-1] == pytest.approx(np.pi / (2 * n), abs=1e-12)


@pytest.mark.parametrize("n", N_VALUES)
def test_scaling_scales_length_only(n: int) -> None:
    d, h = 0.1, 0.3
    base = discretize(ellipse(d, h), n)
    for eps in (0.01, 0.37, 3.0):
        scaled = discretize(ellipse(eps * d, eps * h), n)
        assert scaled.element_length == pytest.approx(eps * base.element_length, rel=1e-9)
        assert np.allclose(scaled.turning_angles, base.turning_angles, rtol=0, atol=1e-9)
        assert np.allclose(scaled.nodes, eps * base.nodes, rtol=0, atol=1e-9 * eps)


@pytest.mark.parametrize("offset", (0.3, -0.7, 2.5))
def test_offset_rotates_rigidly_about_foot(offset: float) -> None:
    curve = ellipse(0.15, 0.3)
    base = discretize(curve, 8)
    rotated = discretize(curve, 8, offset_angle=offset)
    assert rotated.offset_angle == offset
    assert np.allclose(rotated.nodes, base.nodes @ rot(offset).T, rtol=0, atol=1e-12)
    assert np.allclose(rotated.nodes[-1], rot(offset) @ np.array([0.0, 0.3]), atol=1e-12)
    assert rotated.element_length == pytest.approx(base.element_length, rel=1e-14)
    assert rotated.turning_angles[0] == pytest.approx(base.turning_angles[0] + offset)
    assert np.allclose(rotated.turning_angles[1:], base.turning_angles[1:], atol=1e-14)
    assert np.allclose(rotated.element_angles, base.element_angles + offset, atol=1e-14)
    # element angles are the actual chord directions and the sum of the turning angles
    d = np.diff(rotated.nodes, axis=0)
    ang = rotated.element_angles
    assert np.allclose(np.cos(ang), d[:, 0] / rotated.element_length, atol=1e-9)
    assert np.allclose(np.sin(ang), d[:, 1] / rotated.element_length, atol=1e-9)
    assert np.cumsum(rotated.turning_angles)[-1] == pytest.approx(ang[-1], abs=1e-14)


@pytest.mark.parametrize("n", N_VALUES)
def test_ellipse_trim_equal_turning(n: int) -> None:
    # quarter circle radius 1 about (1, 0): theta = pi/2, start heading pi/2
    disc = discretize(ellipse_trim(np.pi / 2, 1.0, 1.0), n)
    assert np.allclose(chords(disc), disc.element_length, rtol=1e-9, atol=0)
    assert disc.element_length == pytest.approx(2 * np.sin(np.pi / (4 * n)), rel=1e-12)
    assert np.allclose(disc.nodes[-1], [1.0, 1.0], rtol=0, atol=1e-12)
    assert np.allclose(np.hypot(disc.nodes[:, 0] - 1, disc.nodes[:, 1]), 1.0, atol=1e-12)
    assert np.allclose(disc.turning_angles[1:], -np.pi / (2 * n), rtol=0, atol=1e-9)
    assert disc.turning_angles[0] == pytest.approx(np.pi / 2 - np.pi / (4 * n), abs=1e-12)


def test_ellipse_trim_general_arc() -> None:
    total, ex, ez = 0.45, 0.05, 0.3
    chord = np.hypot(ex, ez)
    theta = brentq(lambda t: np.sin(t / 2) / (t / 2) - chord / total, 1e-9, 2 * np.pi - 1e-9)
    radius = total / theta
    for n in (3, 6, 10):
        disc = discretize(ellipse_trim(total, ex, ez), n)
        assert np.allclose(chords(disc), disc.element_length, rtol=1e-9, atol=0)
        assert disc.element_length == pytest.approx(2 * radius * np.sin(theta / (2 * n)),
                                                    rel=1e-9)
        assert np.allclose(disc.turning_angles[1:], -theta / n, atol=1e-9)
        assert np.allclose(disc.nodes[-1], [ex, ez], atol=1e-12)
        # bulges left of the chord (like the ellipse): cross(chord, node) > 0
        cross = ex * disc.nodes[1:-1, 1] - ez * disc.nodes[1:-1, 0]
        assert np.all(cross > 0)


def test_ellipse_trim_straight_limit() -> None:
    delta = 1e-12
    disc = discretize(ellipse_trim(0.3 * (1 + delta), 0.0, 0.3), 4)
    assert np.allclose(chords(disc), disc.element_length, rtol=1e-9, atol=0)
    assert disc.element_length == pytest.approx(0.075, rel=1e-9)
    # sin(t/2)/(t/2) ~ 1 - t^2/24 -> theta ~ sqrt(24 delta); sagitta ~ L theta / 8 to the -x side
    theta = np.sqrt(24 * delta)
    assert disc.nodes[2, 0] == pytest.approx(-0.3 * theta / 8, rel=1e-3)
    assert np.allclose(disc.turning_angles[1:], -theta / 4, rtol=1e-3)


@pytest.mark.parametrize("n", (2, 3, 4, 5, 7, 8, 16, 32))
def test_triangle_nodes_on_legs(n: int) -> None:
    total, end = 0.5, np.array([0.0, 0.3])
    apex = np.array([-0.2, 0.15])
    disc = discretize(triangle(total, *end), n)
    assert np.allclose(chords(disc), disc.element_length, rtol=1e-9, atol=0)
    assert np.allclose(disc.nodes[-1], end, rtol=0, atol=1e-12)
    on_leg = np.minimum(dist_to_segment(disc.nodes, np.zeros(2), apex),
                        dist_to_segment(disc.nodes, apex, end))
    assert np.all(on_leg < 1e-12)
    leg1, leg2 = np.arctan2(0.15, -0.2), np.arctan2(0.15, 0.2)
    assert disc.turning_angles[0] == pytest.approx(leg1, abs=1e-12)
    assert disc.element_angles[-1] == pytest.approx(leg2, abs=1e-12)
    inner = disc.turning_angles[1:]
    nonzero = np.flatnonzero(np.abs(inner) > 1e-9)
    assert nonzero.size <= 2 and np.all(inner[nonzero] < 0)
    if nonzero.size == 2:
        assert nonzero[1] - nonzero[0] == 1
    assert inner.sum() == pytest.approx(leg2 - leg1, abs=1e-12)
    if n % 2 == 0:  # by symmetry the apex is a node and l = total / N
        assert disc.element_length == pytest.approx(total / n, rel=1e-12)
        assert np.allclose(disc.nodes[n // 2], apex, atol=1e-12)
    else:
        assert disc.element_length < total / n


@pytest.mark.parametrize("n", (2, 4, 8))
def test_polyline_reproduces_circle(n: int) -> None:
    r = 0.15
    phi = np.linspace(0, np.pi, 4001)
    pts = np.stack([-r * np.sin(phi), r * (1 - np.cos(phi))], axis=-1) + [0.5, -1.0]
    disc = discretize(polyline(pts), n)
    assert np.allclose(chords(disc), disc.element_length, rtol=1e-9, atol=0)
    assert disc.element_length == pytest.approx(2 * r * np.sin(np.pi / (2 * n)), rel=1e-4)
    assert np.allclose(disc.nodes[-1], [0.0, 2 * r], atol=1e-12)
    assert np.allclose(disc.turning_angles[1:], -np.pi / n, atol=1e-3)


def test_polyline_straight_and_zigzag() -> None:
    straight = discretize(polyline(np.array([[0.0, 0.0], [0.3, 0.4]])), 5)
    assert straight.element_length == pytest.approx(0.1, rel=1e-12)
    assert np.allclose(straight.turning_angles, [np.arctan2(0.4, 0.3), 0, 0, 0, 0], atol=1e-12)
    # unit-square "U": three legs of length 1, N = 3 -> nodes at the corners, l = 1
    u = discretize(polyline(np.array([[0, 0], [-1, 0], [-1, 1], [0, 1]])), 3)
    assert u.element_length == pytest.approx(1.0, rel=1e-12)
    assert np.allclose(u.nodes, [[0, 0], [-1, 0], [-1, 1], [0, 1]], atol=1e-12)
    assert np.allclose(u.turning_angles, [np.pi, -np.pi / 2, -np.pi / 2], atol=1e-12)
    # non-monotone distance from the start: take the first crossing along the curve
    hook = discretize(polyline(np.array([[0, 0], [-2, 0], [-2, 1], [0, 1]])), 2)
    assert np.allclose(chords(hook), hook.element_length, rtol=1e-9)
    assert hook.nodes[1][0] < -1.0


def test_element_length_ratio() -> None:
    assert element_length_ratio(circle(0.15), circle(0.3), 8) == pytest.approx(2.0, rel=1e-12)
    assert element_length_ratio(circle(0.15), ellipse(0.15, 0.3), 6) == pytest.approx(1.0)
    xi = element_length_ratio(circle(0.15), ellipse(0.075, 0.3), 2)
    assert xi == pytest.approx(np.hypot(0.075, 0.15) / np.hypot(0.15, 0.15), rel=1e-12)


# ---------------------------------------------------------------------------------- errors
def test_validation_errors() -> None:
    with pytest.raises(ValueError, match="n_elements must be even"):
        discretize(ellipse(0.15, 0.3), 3, require_even=True)
    discretize(ellipse(0.15, 0.3), 3)  # odd allowed without require_even
    with pytest.raises(ValueError, match="n_elements"):
        discretize(circle(0.15), 0)
    with pytest.raises(ValueError, match="n_elements"):
        discretize(circle(0.15), 2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="offset_angle"):
        discretize(circle(0.15), 2, offset_angle=np.nan)
    with pytest.raises(ValueError, match="depth"):
        ellipse(-0.1, 0.3)
    with pytest.raises(ValueError, match="height"):
        ellipse(0.1, 0.0)
    with pytest.raises(ValueError, match="height"):
        ellipse(0.1, np.inf)
    with pytest.raises(ValueError, match="radius"):
        circle(0.0)
    with pytest.raises(ValueError, match="total_length"):
        ellipse_trim(0.3, 0.0, 0.3)
    with pytest.raises(ValueError, match="total_length"):
        triangle(0.2, 0.0, 0.3)
    with pytest.raises(ValueError, match="end_x"):
        triangle(0.5, np.nan, 0.3)
    with pytest.raises(ValueError, match="end_x, end_z"):
        ellipse_trim(0.5, 0.0, 0.0)
    with pytest.raises(ValueError, match="points"):
        polyline(np.array([[0.0, 0.0]]))
    with pytest.raises(ValueError, match="points"):
        polyline(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(ValueError, match="points"):
        polyline(np.array([[0.0, 0.0], [np.nan, 1.0]]))
    # folds back: the first chord crossing jumps, no equal-chord solution exists for N = 2
    hairpin = polyline(np.array([[0, 0], [-2, 0], [-2, 0.1], [-0.2, 0.1], [-0.2, 3]]))
    with pytest.raises(ValueError, match="n_elements=2"):
        discretize(hairpin, 2)
    with pytest.raises(TypeError, match="curve"):
        discretize(np.zeros((3, 2)), 2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="shape must be one of.*ellipse_trim"):
        make_curve("hexagon", depth=1.0)
    with pytest.raises(ValueError, match="radius"):
        make_curve("circle", depth=1.0)
