"""Surfaces: values against geometry, gradients and Hessians against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import finemotion as fm

H = 1e-6


def fd_gradient(surface, x):
    return np.stack(
        [(surface.value(x + H * e) - surface.value(x - H * e)) / (2 * H) for e in np.eye(3)],
        axis=1,
    )


def fd_hessian(surface, x):
    return np.stack(
        [(surface.gradient(x + H * e) - surface.gradient(x - H * e)) / (2 * H) for e in np.eye(3)],
        axis=2,
    )


def wavy(x):
    return x[2] - 0.05 * np.sin(3 * x[0]) * np.cos(2 * x[1])


def wavy_gradient(x):
    return np.array(
        [
            -0.15 * np.cos(3 * x[0]) * np.cos(2 * x[1]),
            0.1 * np.sin(3 * x[0]) * np.sin(2 * x[1]),
            1.0,
        ]
    )


def wavy_hessian(x):
    s3, c3, s2, c2 = np.sin(3 * x[0]), np.cos(3 * x[0]), np.sin(2 * x[1]), np.cos(2 * x[1])
    return np.array(
        [[0.45 * s3 * c2, 0.3 * c3 * s2, 0.0], [0.3 * c3 * s2, 0.2 * s3 * c2, 0.0], [0, 0, 0]]
    )


def exact_surfaces():
    return {
        "plane": fm.PlaneSurface([1.2, 0.0, 0.0], [-2.0, 0.0, 0.0]),
        "tilted_plane": fm.PlaneSurface([0.3, -0.1, 0.2], [0.3, 0.4, -1.0]),
        "sphere": fm.SphereSurface([0.4, 0.1, 0.0], 0.25),
        "cylinder": fm.CylinderSurface([0.5, 0.0, 0.0], [0.1, 0.2, 1.0], 0.08),
        "wavy_analytic": fm.ImplicitSurface(wavy, gradient=wavy_gradient, hessian=wavy_hessian),
        "line": fm.IntersectionSurface(
            fm.PlaneSurface([1.0, 0, 0], [-1, 0, 0]), fm.SphereSurface([0, 0, 0], 0.5)
        ),
    }


SURFACES = exact_surfaces()
points = st.tuples(*[st.floats(-1.5, 1.5) for _ in range(3)]).map(np.array)


@pytest.mark.parametrize("name", sorted(SURFACES))
@settings(max_examples=50, deadline=None)
@given(x=points)
def test_gradient_and_hessian_by_finite_differences(name, x):
    surface = SURFACES[name]
    if name in {"sphere", "line"} and np.linalg.norm(x - np.array([0.4, 0.1, 0.0])) < 0.05:
        return
    if name == "line" and np.linalg.norm(x) < 0.05:
        return
    if name == "cylinder":
        a = np.array([0.1, 0.2, 1.0]) / np.linalg.norm([0.1, 0.2, 1.0])
        d = x - np.array([0.5, 0.0, 0.0])
        if np.linalg.norm(d - a * a.dot(d)) < 0.05:
            return
    G, Hs = surface.gradient(x), surface.hessian(x)
    m = surface.dim
    assert G.shape == (m, 3)
    assert Hs.shape == (m, 3, 3)
    np.testing.assert_allclose(G, fd_gradient(surface, x), atol=1e-8)
    np.testing.assert_allclose(Hs, fd_hessian(surface, x), atol=2e-7)
    np.testing.assert_allclose(Hs, np.swapaxes(Hs, 1, 2), atol=1e-12)


def test_signed_distances_are_exact(rng):
    plane, sphere, cylinder = SURFACES["plane"], SURFACES["sphere"], SURFACES["cylinder"]
    axis = np.array([0.1, 0.2, 1.0]) / np.linalg.norm([0.1, 0.2, 1.0])
    for _ in range(50):
        x = rng.uniform(-1, 1, 3)
        # Free space on the robot's side of the mirror at x = 1.2: positive there.
        assert plane.value(x)[0] == pytest.approx(1.2 - x[0])
        assert sphere.clearance(x)[0] == pytest.approx(np.linalg.norm(x - [0.4, 0.1, 0.0]) - 0.25)
        d = x - np.array([0.5, 0.0, 0.0])
        expected = np.linalg.norm(np.cross(d, axis)) - 0.08
        assert cylinder.clearance(x)[0] == pytest.approx(expected)
        assert cylinder.value(x)[0] == pytest.approx(expected)
    assert sphere.value([0.4, 0.1, 0.1])[0] < 0.0  # inside the ball
    assert sphere.value([0.4, 0.1, 0.3])[0] > 0.0


def test_plane_normal_is_normalized():
    plane = fm.PlaneSurface([0, 0, 0], [0, 0, 5.0])
    np.testing.assert_array_equal(plane.normal, [0.0, 0.0, 1.0])
    assert plane.value([0.0, 0.0, 0.3])[0] == pytest.approx(0.3)


def test_implicit_surface_by_central_differences_warns_once_and_is_accurate(rng):
    with pytest.warns(fm.NumericalDerivativeWarning, match="gradient and hessian") as record:
        numeric = fm.ImplicitSurface(wavy, name="wavy panel")
    assert len(record) == 1
    with pytest.warns(fm.NumericalDerivativeWarning, match="hessian"):
        half = fm.ImplicitSurface(wavy, gradient=wavy_gradient)
    for _ in range(20):
        x = rng.uniform(-1, 1, 3)
        np.testing.assert_allclose(numeric.gradient(x)[0], wavy_gradient(x), atol=1e-9)
        np.testing.assert_allclose(numeric.hessian(x)[0], wavy_hessian(x), atol=1e-6)
        np.testing.assert_allclose(half.hessian(x)[0], wavy_hessian(x), atol=1e-9)
    # First-order clearance: Theta / |grad Theta|.
    x = np.array([0.1, 0.2, 0.3])
    assert numeric.clearance(x)[0] == pytest.approx(wavy(x) / np.linalg.norm(wavy_gradient(x)))


def test_intersection_stacks_its_members():
    a = fm.PlaneSurface([0, 0, 0], [1, 0, 0])
    b = fm.PlaneSurface([0, 0, 0.5], [0, 0, 1])
    c = fm.SphereSurface([0, 0, 0], 1.0)
    point = fm.IntersectionSurface(a, b, fm.PlaneSurface([0, 0, 0], [0, 1, 0]))
    assert point.dim == 3
    line = fm.IntersectionSurface(a, b)
    x = np.array([0.2, 0.3, 0.9])
    np.testing.assert_allclose(line.value(x), [0.2, 0.4])
    np.testing.assert_allclose(line.gradient(x), [[1, 0, 0], [0, 0, 1]])
    mixed = fm.IntersectionSurface(a, c)
    np.testing.assert_allclose(mixed.clearance(x), [0.2, np.linalg.norm(x) - 1.0])


def test_surface_errors():
    with pytest.raises(fm.ConfigError, match="normal must be a non-zero vector"):
        fm.PlaneSurface([0, 0, 0], [0, 0, 0])
    with pytest.raises(fm.InvalidArrayError, match="point must be finite"):
        fm.PlaneSurface([np.nan, 0, 0], [0, 0, 1])
    with pytest.raises(fm.ConfigError, match="radius must be finite and > 0"):
        fm.SphereSurface([0, 0, 0], 0.0)
    with pytest.raises(fm.ConfigError, match="radius must be finite and > 0"):
        fm.CylinderSurface([0, 0, 0], [0, 0, 1], -1.0)
    with pytest.raises(fm.ConfigError, match="axis must be a non-zero vector"):
        fm.CylinderSurface([0, 0, 0], [0, 0, 0], 1.0)
    with pytest.raises(fm.InvalidArrayError, match=r"center must have shape \(3,\)"):
        fm.SphereSurface([0, 0], 1.0)
    with pytest.raises(fm.ConfigError, match="2 or 3 surfaces"):
        fm.IntersectionSurface(fm.PlaneSurface([0, 0, 0], [0, 0, 1]))
    planes = [fm.PlaneSurface([0, 0, 0], n) for n in np.eye(3)]
    with pytest.raises(fm.ConfigError, match="at most 3"):
        fm.IntersectionSurface(fm.IntersectionSurface(*planes[:2]), *planes[1:])
    with pytest.raises(fm.ConfigError, match="must be Surface objects"):
        fm.IntersectionSurface(planes[0], "plane")
    with pytest.raises(fm.ConfigError, match="fn must be callable"):
        fm.ImplicitSurface(3.0, gradient=wavy_gradient, hessian=wavy_hessian)
    bad = fm.ImplicitSurface(wavy, gradient=lambda x: np.zeros(2), hessian=wavy_hessian)
    with pytest.raises(fm.ConfigError, match=r"gradient must return shape \(3,\)"):
        bad.gradient([0, 0, 0])
    with pytest.raises(fm.SurfaceSingularityError, match="centre") as info:
        fm.SphereSurface([0, 0, 0], 1.0).gradient([0, 0, 0])
    np.testing.assert_array_equal(info.value.x, [0, 0, 0])
    with pytest.raises(fm.SurfaceSingularityError, match="axis"):
        fm.CylinderSurface([0, 0, 0], [0, 0, 1], 1.0).value([0, 0, 4.0])
    with pytest.raises(fm.InvalidArrayError, match="x must be finite"):
        planes[0].value([np.inf, 0, 0])


def test_project_onto_growth_surface(rng):
    for surface in (SURFACES["tilted_plane"], SURFACES["sphere"], SURFACES["cylinder"]):
        for _ in range(5):
            x = rng.uniform(-0.5, 0.5, 3) + np.array([0.5, 0, 0])
            p = fm.project_onto_surface(surface, 0.01, x)
            assert surface.value(p)[0] == pytest.approx(0.01, abs=1e-13)
            # The step is along the normal: x - p is parallel to the gradient.
            g = surface.gradient(p)[0]
            d = x - p
            assert np.linalg.norm(np.cross(d, g)) < 1e-9 * max(1.0, np.linalg.norm(d))


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_evaluate_rate_is_the_hessian_along_the_velocity(name, rng):
    surface = SURFACES[name]
    for _ in range(10):
        x = rng.uniform(-1, 1, 3) + np.array([0.0, 0.0, 0.9])
        xdot = rng.standard_normal(3)
        value, gradient, hessian = surface.evaluate(x)
        v2, g2, rate = surface.evaluate_rate(x, xdot)
        np.testing.assert_allclose(v2, value, atol=1e-15)
        np.testing.assert_allclose(g2, gradient, atol=1e-15)
        np.testing.assert_allclose(rate, hessian @ xdot, atol=1e-12)
