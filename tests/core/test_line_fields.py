"""Fields evaluated along wheel lines (compiled 1-D kernels) agree with the 2-D point-by-point paths.

Wheels and stations sit on lines ``y = const``; the plate's bicubic fields are reduced once per line
to a 1-D Hermite field along x and evaluated there (:func:`core.bridge.hermite.line_values`,
:func:`core.bridge.hermite.line_window_average`). These tests pin that fast path to the general one it
replaces: the same sums regrouped, so agreement to round-off, and the same off-deck rules.
"""
import numpy as np
import pytest

from core import Station, presets
from core.vehicles import contact
from core.bridge import hermite
from core.responses.influence import influence_surface

LENGTH, N_EL = 12.0, 48


@pytest.fixture(scope="module")
def slab():
    return presets.paper_slab(n_modes=6, nx=24, ny=16).build()


def _points_with_edges():
    """Points along x: interior, exactly on nodes, on and just beyond the ends, off the deck."""
    le = LENGTH / N_EL
    return np.r_[np.linspace(0.0, LENGTH, 301), le * np.arange(N_EL + 1), 0.0, LENGTH, -1e-10, LENGTH + 1e-10,
                 -0.5, LENGTH + 0.5]


@pytest.mark.parametrize("order", [0, 1])
def test_line_values_match_the_basis(order):
    rng = np.random.default_rng(3)
    coef = rng.normal(size=(hermite.n_dofs(N_EL), 3))
    x = _points_with_edges()
    out = np.empty((x.size, 3))
    hermite.line_values(coef, LENGTH, N_EL, x, order, 1e-9 * LENGTH, out)
    on = (x >= -1e-9 * LENGTH) & (x <= LENGTH * (1 + 1e-9))
    dofs, vals = hermite.basis(np.clip(x[on], 0.0, LENGTH), LENGTH, N_EL, order)
    expected = np.einsum("pa,paj->pj", vals, coef[dofs])
    np.testing.assert_allclose(out[on], expected, rtol=0, atol=1e-13 * np.abs(expected).max())
    assert np.all(out[~on] == 0.0)


def test_window_average_is_the_integral_over_the_window():
    rng = np.random.default_rng(4)
    coef = rng.normal(size=(hermite.n_dofs(N_EL), 2))
    cumulative = hermite.cumulative_integrals(coef, LENGTH, N_EL)
    a = 0.37  # not a multiple of the element length: windows end inside elements
    x = _points_with_edges()
    out = np.empty((x.size, 2))
    hermite.line_window_average(coef, cumulative, LENGTH, N_EL, x, a, 1e-9 * LENGTH, out)
    # brute force: midpoint rule over the window, the part beyond the ends counting as zero
    n = 4000
    for p in (0, 37, 150, 301, 310, x.size - 5, x.size - 4):
        u = x[p] + ((np.arange(n) + 0.5) / n - 0.5) * a
        inside = (u >= 0.0) & (u <= LENGTH)
        vals = np.zeros((n, 2))
        dofs, basis = hermite.basis(u[inside], LENGTH, N_EL, 0)
        vals[inside] = np.einsum("pa,paj->pj", basis, coef[dofs])
        np.testing.assert_allclose(out[p], vals.mean(axis=0), rtol=1e-6, atol=1e-9)
    assert np.all(out[-2:] == 0.0)  # off the deck


def test_plate_fields_along_lines_match_point_by_point(slab):
    x = np.r_[_points_with_edges()[:-2] * slab.length_m / LENGTH, -0.3, slab.length_m + 0.3, np.nan]
    station = Station("S", 6.0, 2.0)
    for response in ("deflection", "strain"):
        surface = influence_surface(slab, station, response)
        field = surface._field
        for y0 in (0.0, 1.3, 2.0, slab.width_m, slab.width_m + 1e-10, -0.2, slab.width_m + 0.2):
            y = np.full(x.size, y0)
            got = surface(x, y)
            if response == "deflection":
                ref = field._at_points(x, y)
            else:  # the general exact patch average, point by point
                inner = field.inner
                ref = np.empty(x.size)
                contact.plate_patch_average(inner._blocks, inner.nx, inner.ny, inner.length, inner.width, x, y,
                                            field.patch.length_m, field.patch.width_m, ref)
                ref[np.isnan(x)] = 0.0  # the line path counts NaN as off the deck, as on_deck does
            scale = np.abs(ref).max() or 1.0
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * scale, err_msg=f"{response} y = {y0}")
            assert got[-1] == 0.0 and np.all(got[-3:-1] == 0.0)


def test_points_on_several_lines_and_scattered_points(slab):
    surface = influence_surface(slab, Station("S", 3.2, 4.0), "strain")
    rng = np.random.default_rng(5)
    x = rng.uniform(0, slab.length_m, 200)
    lines = np.array([1.0, 2.5, 6.0])
    y = lines[rng.integers(0, 3, 200)]
    together = surface(x, y)
    one_by_one = np.empty(200)
    for y0 in lines:
        rows = y == y0
        one_by_one[rows] = surface(x[rows], y[rows])
    np.testing.assert_array_equal(together, one_by_one)
    scattered_y = rng.uniform(0, slab.width_m, 200)  # > 16 lines: the point-by-point path
    scattered = surface(x, scattered_y)
    fine = np.array([float(surface(xi, yi)) for xi, yi in zip(x[:20], scattered_y[:20])])
    np.testing.assert_allclose(scattered[:20], fine, rtol=1e-12, atol=1e-13 * np.abs(fine).max())


def test_mode_shapes_along_lines_match_the_tensor_product(slab):
    x = np.linspace(0.0, slab.length_m, 97)
    for y0 in (0.0, 2.0, slab.width_m):
        y = np.full(x.size, y0)
        phi, slope = slab.shapes_and_slopes(x, y)
        np.testing.assert_allclose(phi, slab.shapes(x, y), rtol=0, atol=1e-13 * np.abs(phi).max())
        np.testing.assert_allclose(slope, slab.shapes(x, y, dx_order=1), rtol=0, atol=1e-12 * np.abs(slope).max())
    with pytest.raises(ValueError):
        slab.shapes_and_slopes(np.array([slab.length_m + 1.0]), np.array([2.0]))
