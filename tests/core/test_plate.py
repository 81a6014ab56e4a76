"""Tests of the Bogner–Fox–Schmit plate model and of the 1-D Hermite utilities under it.

The reference for the slab (simply supported at x = 0, a; free at the long edges) is a closed-form
Levy solution written here and itself checked against Leissa's published square-plate values.

Note: ``tests/core`` deliberately has no ``__init__.py``. Under pytest's default ``prepend``
import mode a ``tests/core/__init__.py`` would make this module ``core.test_plate`` and shadow
the project's ``core`` package.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.optimize import brentq

from core.bridge import hermite
from core.bridge.plate_fe import PlateFE
from core.bridge.plate import PlateModel, PlateSpec

SEED = dict(
    length_m=12.0,
    width_m=8.0,
    thickness_m=0.3,
    density_kg_m3=2300.0,
    elastic_modulus_pa=2.1e11,
    poisson_ratio=0.15,
    damping_ratio=0.02,
)


@functools.lru_cache(maxsize=None)
def seed_model(nx: int, ny: int, n_modes: int = 6, supports: str = "ss-free") -> PlateModel:
    return PlateSpec(**SEED, n_modes=n_modes, nx=nx, ny=ny, supports=supports).build()


def frequency_parameter(model: PlateModel) -> np.ndarray:
    """Ω = ω a² √(ρh / D) of a model's modes."""
    s = model.spec
    return model.omegas * s.length_m**2 * np.sqrt(s.mass_per_area / s.flexural_rigidity)


# =============================================================================================
# Closed-form Levy solution: SS at x = 0, a; free at y = ±b/2
# =============================================================================================
#
# w = Y(y) sin(k x), k = mπ/a, λ⁴ = ω² ρh / D. The plate equation gives (s² − k²)² = λ⁴, so
# Y is built from cosh/sinh(s1 y), s1 = √(λ² + k²), and cos/sin(√z y) with z = λ² − k².
# Writing the second pair as C(y) = cos(√z y) and S(y) = sin(√z y)/√z — both entire functions of
# z, equal to cosh(√−z y) and sinh(√−z y)/√−z for λ < k and to 1 and y at λ = k — covers both
# branches with one smooth determinant: no branch switch at λ = k, no spurious root there (the
# plain sin(s2 y) basis vanishes identically as s2 → 0), and no poles (tan is never formed).
#
# Free edge y = c = b/2: M_y ∝ Y'' − ν k² Y = 0 and V_y ∝ Y''' − (2 − ν) k² Y' = 0. With
# P = λ² + (1 − ν) k², Q = λ² − (1 − ν) k², t = tanh(s1 c), and the hyperbolic part scaled by
# 1/cosh(s1 c) to avoid overflow, the 2×2 systems in (A, B) are
#   symmetric,     Y = A cosh(s1 y) + B C(y):  [[P, −Q C(c)], [s1 Q t, z S(c) P]]
#   antisymmetric, Y = A sinh(s1 y) + B S(y):  [[P t, −Q S(c)], [s1 Q, −P C(c)]]


def _entire_cs(z: np.ndarray, y: float) -> tuple[np.ndarray, np.ndarray]:
    """C = cos(√z y) and S = sin(√z y)/√z for either sign of z (S → y as z → 0)."""
    z = np.asarray(z, dtype=float)
    r = np.sqrt(np.abs(z))
    ry = r * y
    pos = z > 0
    c = np.where(pos, np.cos(ry), np.cosh(ry))
    small = ry < 1e-8
    s = np.where(small, y, np.where(pos, np.sin(ry), np.sinh(ry)) / np.where(small, 1.0, r))
    return c, s


def _levy_system(lam, k: float, c: float, nu: float, symmetric: bool) -> np.ndarray:
    """The 2×2 free-edge matrices at dimensionless λ (shape (..., 2, 2))."""
    lam = np.asarray(lam, dtype=float)
    z = lam**2 - k**2
    s1 = np.sqrt(lam**2 + k**2)
    p = lam**2 + (1.0 - nu) * k**2
    q = lam**2 - (1.0 - nu) * k**2
    cc, ss = _entire_cs(z, c)
    t = np.tanh(s1 * c)
    a = np.empty(lam.shape + (2, 2))
    if symmetric:
        a[..., 0, 0], a[..., 0, 1], a[..., 1, 0], a[..., 1, 1] = p, -q * cc, s1 * q * t, z * ss * p
    else:
        a[..., 0, 0], a[..., 0, 1], a[..., 1, 0], a[..., 1, 1] = p * t, -q * ss, s1 * q, -p * cc
    return a


def _levy_det(lam, k, c, nu, symmetric):
    a = _levy_system(lam, k, c, nu, symmetric)
    return a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]


def _mode_is_trivial(lam, k, c, nu, symmetric) -> bool:
    """True if the null vector of the 2×2 system gives Y ≡ 0 (a determinant root without a mode)."""
    a = _levy_system(lam, k, c, nu, symmetric)
    coef = np.linalg.svd(a)[2][-1]
    y = np.linspace(-c, c, 201)
    z = lam**2 - k**2
    s1 = np.sqrt(lam**2 + k**2)
    cc, ss = _entire_cs(np.full_like(y, z), np.abs(y))
    if symmetric:
        f1, f2 = np.cosh(s1 * y) / np.cosh(s1 * c), cc
    else:
        f1, f2 = np.sinh(s1 * y) / np.cosh(s1 * c), np.sign(y) * ss
    big = np.abs(coef[0]) * np.abs(f1).max() + np.abs(coef[1]) * np.abs(f2).max()
    return np.abs(coef[0] * f1 + coef[1] * f2).max() < 1e-6 * big


def levy_frequency_parameters(aspect: float, nu: float, omega_max: float, n_scan: int = 4000) -> np.ndarray:
    """Sorted Ω = ω a² √(ρh/D) ≤ ``omega_max`` of the SS–free–SS–free plate, b/a = ``aspect``.

    Works with a = 1 (so λ is the dimensionless λa and Ω = λ²). For each m the determinant is
    scanned on a fine λ grid for sign changes, which brentq then refines. Real roots lie near
    λ ≈ k or above (the free edges only soften the beam-like mode slightly), so the scan starts
    at 0.2 k, safely above λ = 0 where both basis pairs coincide and the determinant vanishes
    trivially.
    """
    c = 0.5 * aspect
    lam_max = np.sqrt(omega_max)
    found = []
    m = 1
    while 0.2 * m * np.pi < lam_max:
        k = m * np.pi
        grid = np.linspace(0.2 * k, lam_max * 1.001, n_scan)
        for symmetric in (True, False):
            f = _levy_det(grid, k, c, nu, symmetric)
            for i in np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0):
                lam = brentq(lambda v: float(_levy_det(v, k, c, nu, symmetric)), grid[i], grid[i + 1],
                             xtol=1e-14, rtol=1e-15)
                if lam**2 <= omega_max and not _mode_is_trivial(lam, k, c, nu, symmetric):
                    found.append(lam**2)
        m += 1
    return np.sort(np.array(found))


def navier_frequencies_hz(spec: PlateSpec, n: int) -> np.ndarray:
    """Lowest ``n`` frequencies (Hz) of the all-round simply supported plate."""
    a, b = spec.length_m, spec.width_m
    m = np.arange(1, 2 * n + 2)
    lam = np.pi**2 * ((m[:, None] / a) ** 2 + (m[None, :] / b) ** 2)
    omega = np.sort(lam.ravel())[:n] * np.sqrt(spec.flexural_rigidity / spec.mass_per_area)
    return omega / (2.0 * np.pi)


@functools.lru_cache(maxsize=None)
def seed_levy() -> np.ndarray:
    return levy_frequency_parameters(SEED["width_m"] / SEED["length_m"], SEED["poisson_ratio"], 120.0)


# ----------------------------------------------------------------------------- Levy checks


def test_levy_square_plate_matches_leissa():
    # Leissa (1973), J. Sound Vib. 31(3), SS–F–SS–F square plate, ν = 0.3.
    expected = np.array([9.631, 16.135, 36.726, 38.945, 46.738, 70.740])
    omega = levy_frequency_parameters(1.0, 0.3, 80.0)
    np.testing.assert_allclose(omega[:6], expected, rtol=1e-3)


def test_levy_seed_slab_values():
    omega = seed_levy()
    np.testing.assert_allclose(omega[:4], [9.798, 23.313, 39.312, 57.418], rtol=1e-3)
    spec = PlateSpec(**SEED, n_modes=4, nx=4, ny=4)
    hz = omega[:4] / (2 * np.pi * spec.length_m**2) * np.sqrt(spec.flexural_rigidity / spec.mass_per_area)
    np.testing.assert_allclose(hz, [9.063, 21.566, 36.367, 53.115], rtol=1e-3)


def test_levy_determinant_is_smooth_across_lambda_equals_k():
    # The entire-function basis must not jump (or vanish identically) at λ = k.
    k, c, nu = np.pi, 1 / 3, 0.15
    eps = 1e-7
    for symmetric in (True, False):
        lo, mid, hi = _levy_det(np.array([k - eps, k, k + eps]), k, c, nu, symmetric)
        assert abs(mid) > 1e-3
        assert abs(lo - mid) < 1e-4 * abs(mid) and abs(hi - mid) < 1e-4 * abs(mid)


# =============================================================================================
# 1-D Hermite utilities
# =============================================================================================


def test_element_matrices_match_gauss_quadrature():
    le = 0.7
    g, w = np.polynomial.legendre.leggauss(6)
    xi, w = 0.5 * (g + 1.0), 0.5 * le * w
    n0, n1, n2 = (hermite.shape_functions(xi, le, o) for o in range(3))
    quad = lambda a, b: np.einsum("q,qi,qj->ij", w, a, b)  # noqa: E731
    np.testing.assert_allclose(hermite.element_mass(le), quad(n0, n0), atol=1e-14)
    np.testing.assert_allclose(hermite.element_slope(le), quad(n1, n1), atol=1e-13)
    np.testing.assert_allclose(hermite.element_curvature(le), quad(n2, n2), atol=1e-12)
    np.testing.assert_allclose(hermite.element_coupling(le), quad(n2, n0), atol=1e-13)


def _cubic_dofs(coef, length, n_el):
    """Nodal (value, slope) DOFs of the cubic with power-series coefficients ``coef``."""
    p = np.polynomial.Polynomial(coef)
    nodes = np.linspace(0.0, length, n_el + 1)
    u = np.empty(hermite.n_dofs(n_el))
    u[0::2], u[1::2] = p(nodes), p.deriv()(nodes)
    return p, u


@pytest.mark.parametrize("side", ["right", "left", "average"])
def test_basis_reproduces_cubics_exactly(side):
    length, n_el = 3.0, 7
    p, u = _cubic_dofs([0.3, -1.2, 0.8, -0.25], length, n_el)
    # Random points plus every node (where the element choice matters for the "side" logic).
    x = np.concatenate([np.random.default_rng(1).uniform(0, length, 200), np.linspace(0, length, n_el + 1)])
    for order in range(4):
        dofs, vals = hermite.basis(x, length, n_el, order, side=side)
        assert dofs.shape == vals.shape == (x.size, 8 if side == "average" else 4)
        np.testing.assert_allclose((vals * u[dofs]).sum(axis=1), p.deriv(order)(x), atol=1e-11)


def test_global_matrices_integrate_cubics_exactly():
    length, n_el = 2.5, 5
    f, u = _cubic_dofs([1.0, 0.5, -0.7, 0.2], length, n_el)
    g, v = _cubic_dofs([-0.4, 1.1, 0.3, -0.15], length, n_el)
    mats = hermite.matrices(length, n_el)
    integral = lambda p: float(p.integ()(length) - p.integ()(0.0))  # noqa: E731
    np.testing.assert_allclose(u @ mats.mass @ v, integral(f * g), rtol=1e-12)
    np.testing.assert_allclose(u @ mats.slope @ v, integral(f.deriv() * g.deriv()), rtol=1e-12)
    np.testing.assert_allclose(u @ mats.curvature @ v, integral(f.deriv(2) * g.deriv(2)), rtol=1e-12)
    np.testing.assert_allclose(u @ mats.coupling @ v, integral(f.deriv(2) * g), rtol=1e-12)


def test_second_derivative_at_interior_node_is_mean_of_one_sided_limits():
    length, n_el = 4.0, 4
    u = np.random.default_rng(2).standard_normal(hermite.n_dofs(n_el))  # not a cubic: u'' jumps
    ev = lambda x, side: (lambda d, v: (v * u[d]).sum(axis=1))(*hermite.basis(x, length, n_el, 2, side))  # noqa: E731
    nodes = np.array([1.0, 2.0, 3.0])
    # Exact one-sided limits from the element shape functions at ξ = 1 (element before) and
    # ξ = 0 (element after).
    n_end, n_start = hermite.shape_functions(np.ones(1), 1.0, 2)[0], hermite.shape_functions(np.zeros(1), 1.0, 2)[0]
    left_limit = np.array([n_end @ u[2 * j - 2 : 2 * j + 2] for j in (1, 2, 3)])
    right_limit = np.array([n_start @ u[2 * j : 2 * j + 4] for j in (1, 2, 3)])
    assert np.all(np.abs(left_limit - right_limit) > 1e-3)  # a genuine jump
    # Just off the node (beyond the snap tolerance) each side is the ordinary value.
    np.testing.assert_allclose(ev(nodes - 1e-7, "average"), left_limit, atol=1e-5)
    np.testing.assert_allclose(ev(nodes + 1e-7, "average"), right_limit, atol=1e-5)
    np.testing.assert_allclose(ev(nodes, "left"), left_limit, atol=1e-9)
    np.testing.assert_allclose(ev(nodes, "right"), right_limit, atol=1e-9)
    np.testing.assert_allclose(ev(nodes, "average"), 0.5 * (left_limit + right_limit), atol=1e-9)
    # A node computed with round-off still counts as the node.
    np.testing.assert_allclose(ev(np.array([0.1 * 3 * 10 / 3]), "average"), ev(np.array([1.0]), "average"))
    # End nodes have one element only.
    np.testing.assert_allclose(ev(np.array([0.0, 4.0]), "average"), ev(np.array([1e-13, 4.0 - 1e-13]), "right"), atol=1e-9)


def test_basis_rejects_points_off_the_grid():
    with pytest.raises(ValueError):
        hermite.basis(np.array([0.5, 3.01]), 3.0, 3)
    with pytest.raises(ValueError):
        hermite.basis(np.array([np.nan]), 3.0, 3)


# =============================================================================================
# Plate frequencies
# =============================================================================================


def test_seed_slab_matches_levy_closed_form():
    omega_fe = frequency_parameter(seed_model(48, 32))[:4]
    rel = omega_fe / seed_levy()[:4] - 1.0
    assert np.all(np.abs(rel) < 1e-2)
    # BFS is far better than the 1 % requirement: 1e-8 .. 2e-7 at this mesh, ~3e-6 at 24×16.
    assert np.all(np.abs(rel) < 1e-5), rel
    np.testing.assert_allclose(seed_model(48, 32).frequencies_hz[:4], [9.063, 21.566, 36.367, 53.115], rtol=1e-3)
    rel_coarse = frequency_parameter(seed_model(24, 16))[:4] / seed_levy()[:4] - 1.0
    assert np.all(np.abs(rel_coarse) < 5e-3)


def test_mesh_convergence_rate_is_h4():
    # For a C¹-conforming element with complete cubics (p = 3) and a 4th-order operator (m = 2),
    # the eigenvalue error is O(h^{2(p+1-m)}) = O(h⁴), and so is the relative frequency error.
    # Rayleigh–Ritz with consistent mass also makes every FE frequency an upper bound.
    meshes = [(6, 4), (12, 8), (24, 16)]
    h = np.array([12.0 / nx for nx, _ in meshes])
    err = np.array([frequency_parameter(seed_model(nx, ny))[:2] / seed_levy()[:2] - 1.0 for nx, ny in meshes])
    assert np.all(err > 0.0)
    for mode in range(2):
        slope = np.polyfit(np.log(h), np.log(err[:, mode]), 1)[0]
        # Observed ≈ 4.0 for both modes; 3.7 leaves room for the pre-asymptotic coarsest mesh.
        assert 3.7 <= slope <= 4.3, (mode, slope)


def test_ss_all_matches_navier():
    model = seed_model(24, 16, supports="ss-all")
    exact = navier_frequencies_hz(model.spec, 6)
    rel = model.frequencies_hz / exact - 1.0
    assert np.all(rel > 0.0) and np.all(rel < 1e-4), rel


def test_frequencies_ascending_and_damping():
    model = seed_model(48, 32)
    assert np.all(np.diff(model.frequencies_hz) > 0)
    np.testing.assert_array_equal(model.damping_ratios, np.full(6, 0.02))
    assert model.n_modes == 6 and model.length_m == 12.0 and model.width_m == 8.0


# =============================================================================================
# Mode shapes
# =============================================================================================


def _free_modes(model: PlateModel) -> np.ndarray:
    return model.coefficients.reshape(model.n_modes, -1)[:, model.fe.free].T


def test_modes_are_mass_normalised_and_constrained_dofs_zero():
    for model in (seed_model(48, 32), seed_model(12, 8, supports="ss-all")):
        phi = _free_modes(model)
        np.testing.assert_allclose(phi.T @ (model.fe.M @ phi), np.eye(model.n_modes), atol=1e-10)
        full = model.coefficients.reshape(model.n_modes, -1)
        constrained = np.setdiff1d(np.arange(full.shape[1]), model.fe.free)
        assert np.all(full[:, constrained] == 0.0)
        # Simply supported edges: zero deflection along x = 0, L.
        y = np.linspace(0, 8, 9)
        assert np.abs(model.shapes(np.zeros(9), y)).max() < 1e-12
        assert np.abs(model.shapes(np.full(9, 12.0), y)).max() < 1e-12


def test_mass_normalisation_matches_continuum_integral():
    # Independent of the FE matrices: ∫ ρh φ_j φ_k dA by 2-D Gauss quadrature of the evaluated
    # shapes over every element (exact for the bicubic field with 4×4 points).
    model = seed_model(12, 8)
    g, w = np.polynomial.legendre.leggauss(4)
    ex, ey = model.spec.element_size_m
    xs = (np.arange(12)[:, None] + 0.5 * (g + 1)).ravel() * ex
    ys = (np.arange(8)[:, None] + 0.5 * (g + 1)).ravel() * ey
    wx, wy = np.tile(0.5 * ex * w, 12), np.tile(0.5 * ey * w, 8)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    phi = model.shapes(X.ravel(), Y.ravel())
    gram = model.spec.mass_per_area * phi.T @ (np.outer(wx, wy).ravel()[:, None] * phi)
    np.testing.assert_allclose(gram, np.eye(model.n_modes), atol=1e-10)


def test_shapes_at_nodes_equal_nodal_deflections():
    model = seed_model(12, 8)
    X, Y = np.meshgrid(np.linspace(0, 12, 13), np.linspace(0, 8, 9), indexing="ij")
    phi = model.shapes(X.ravel(), Y.ravel())
    expected = model.nodal_deflections().reshape(model.n_modes, -1).T
    np.testing.assert_allclose(phi, expected, atol=1e-14)
    np.testing.assert_array_equal(model.nodal_deflections(), model.coefficients[:, ::2, ::2])


def test_shapes_between_nodes_match_fine_mesh():
    coarse, fine = seed_model(12, 8), seed_model(48, 32)
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 12, 500), rng.uniform(0, 8, 500)
    a, b = coarse.shapes(x, y)[:, :4], fine.shapes(x, y)[:, :4]
    b = b * np.sign(np.sum(a * b, axis=0))  # sign conventions may differ between meshes
    rel = np.abs(a - b).max(axis=0) / np.abs(b).max(axis=0)
    assert np.all(rel < 1e-3), rel  # observed 7e-6 .. 2e-4


def test_slope_matches_finite_difference():
    model = seed_model(12, 8)
    rng = np.random.default_rng(4)
    x, y, step = rng.uniform(0.01, 11.99, 300), rng.uniform(0, 8, 300), 1e-5
    fd = (model.shapes(x + step, y) - model.shapes(x - step, y)) / (2 * step)
    slope = model.shapes(x, y, dx_order=1)
    np.testing.assert_allclose(slope, fd, atol=1e-7 * np.abs(slope).max())


def test_curvature_and_strain_match_finite_difference():
    model = seed_model(12, 8)
    rng = np.random.default_rng(5)
    # Inside elements (away from the x-boundaries, where the curvature jumps).
    x = (rng.integers(0, 12, 300) + rng.uniform(0.05, 0.95, 300)) * 1.0
    y, step = rng.uniform(0, 8, 300), 1e-5
    fd = (model.shapes(x + step, y, 1) - model.shapes(x - step, y, 1)) / (2 * step)
    curvature = model.shapes(x, y, dx_order=2)
    np.testing.assert_allclose(curvature, fd, atol=1e-6 * np.abs(curvature).max())
    fd2 = (model.shapes(x + 1e-3, y) - 2 * model.shapes(x, y) + model.shapes(x - 1e-3, y)) / 1e-6
    np.testing.assert_allclose(curvature, fd2, atol=1e-4 * np.abs(curvature).max())
    np.testing.assert_allclose(model.strains(x, y), -0.15 * curvature, rtol=1e-15)
    assert model.bottom_fibre_m == 0.15


def test_curvature_nearly_continuous_and_averaged_at_element_boundaries():
    model = seed_model(48, 32)
    ex = model.spec.element_size_m[0]
    nodes = np.arange(1, 48) * ex
    y = np.full(nodes.size, 3.1)
    # Offsets beyond the node snap tolerance (1e-9 of the span); the curvature changes by only
    # ~1e-7 of its peak over them.
    left, right = model.shapes(nodes - 1e-6, y, 2), model.shapes(nodes + 1e-6, y, 2)
    at = model.shapes(nodes, y, 2)
    assert np.abs(left - right).max() > 0.0  # the limits do differ
    np.testing.assert_allclose(at, 0.5 * (left + right), atol=1e-6 * np.abs(at).max())
    # The C¹ element lets the curvature jump across element edges, but for the low modes on this
    # mesh the jump is a tiny fraction of the peak curvature.
    jump = np.abs(left - right).max(axis=0) / np.abs(at).max(axis=0)
    assert np.all(jump[:4] < 2e-3), jump  # observed 2e-5 .. 2e-4
    # Same averaging on a node of both directions (a mesh corner) and via the FE evaluator.
    xc, yc = np.array([6.0]), np.array([4.0])
    quad = [model.shapes(xc + sx, yc + sy, 2) for sx in (-1e-6, 1e-6) for sy in (-1e-6, 1e-6)]
    np.testing.assert_allclose(model.shapes(xc, yc, 2), np.mean(quad, axis=0), atol=1e-6 * np.abs(at).max())
    np.testing.assert_allclose(model.fe.evaluate(_free_modes(model), xc, yc, 2), model.shapes(xc, yc, 2), rtol=1e-12)


def test_three_node_strain_agrees_with_element_strain():
    model = seed_model(48, 32)
    x, y = np.array([3.0, 6.0, 8.25]), np.array([4.0, 2.0, 6.5])
    s = model.default_strain_spacing_m
    assert s == 12.0 / 48
    exact, three = model.strains(x, y)[:, :4], model.strains_three_node(x, y, s)[:, :4]
    np.testing.assert_allclose(three, exact, atol=5e-3 * np.abs(exact).max())


def test_shapes_broadcast_and_scalars():
    model = seed_model(12, 8)
    np.testing.assert_allclose(model.shapes(6.0, np.array([1.0, 2.0])), model.shapes([6.0, 6.0], [1.0, 2.0]))
    assert model.shapes(6.0, 4.0).shape == (1, 6)
    with pytest.raises(ValueError):
        model.shapes([13.0], [1.0])


def test_dense_and_arpack_eigen_paths_agree(monkeypatch):
    from core.bridge import plate_fe

    fe = PlateFE(PlateSpec(**SEED, n_modes=8, nx=12, ny=8))
    monkeypatch.setattr(plate_fe, "_DENSE_MAX_DOFS", 10**9)
    w_dense, phi_dense = fe.eigen(8)
    monkeypatch.setattr(plate_fe, "_DENSE_MAX_DOFS", 0)
    w_arpack, phi_arpack = fe.eigen(8)
    np.testing.assert_allclose(w_arpack, w_dense, rtol=1e-9)
    # Same sign convention on both paths (the seed slab's low modes are not degenerate).
    np.testing.assert_allclose(phi_arpack, phi_dense, atol=1e-7 * np.abs(phi_dense).max())


def test_shapes_of_no_points():
    assert seed_model(12, 8).shapes(np.zeros(0), np.zeros(0), 2).shape == (0, 6)


def test_build_is_deterministic():
    spec = PlateSpec(**SEED, n_modes=6, nx=12, ny=8)
    np.testing.assert_allclose(spec.build().coefficients, seed_model(12, 8).coefficients, atol=1e-12)


# =============================================================================================
# Cache round trip, FE system, validation
# =============================================================================================


def test_arrays_round_trip_through_npz(tmp_path):
    model = seed_model(12, 8)
    path = tmp_path / "plate.npz"
    np.savez(path, **model.to_arrays())
    with np.load(path) as data:
        again = PlateModel.from_arrays(model.spec, dict(data))
    rng = np.random.default_rng(6)
    x, y = rng.uniform(0, 12, 50), rng.uniform(0, 8, 50)
    np.testing.assert_array_equal(again.frequencies_hz, model.frequencies_hz)
    for order in (0, 1, 2):
        np.testing.assert_array_equal(again.shapes(x, y, order), model.shapes(x, y, order))
    assert again._fe is None  # rebuilt without touching the FE system
    np.testing.assert_allclose(_free_modes(again).T @ again.fe.M @ _free_modes(again), np.eye(6), atol=1e-10)


def test_from_arrays_rejects_arrays_of_another_spec():
    arrays = seed_model(12, 8).to_arrays()
    with pytest.raises(ValueError):
        PlateModel.from_arrays(PlateSpec(**SEED, n_modes=6, nx=24, ny=16), arrays)
    with pytest.raises(ValueError):
        PlateModel.from_arrays(PlateSpec(**SEED, n_modes=5, nx=12, ny=8), arrays)


def test_static_point_load_matches_navier_series():
    # All-round SS plate, unit point load at (ξ, η): w = 4/(π⁴ D a b) ΣΣ sin sin sin sin / (m²/a² + n²/b²)².
    spec = PlateSpec(**SEED, n_modes=4, nx=24, ny=16, supports="ss-all")
    fe = PlateFE(spec)
    a, b, xi, eta = 12.0, 8.0, 5.0, 3.0
    w = fe.solve_static(fe.point_load_vector(xi, eta, force_n=1e5))
    px, py = np.array([5.0, 6.0, 2.5]), np.array([3.0, 4.0, 6.0])
    m = np.arange(1, 401)[:, None, None]
    n = np.arange(1, 401)[None, :, None]
    terms = (np.sin(m * np.pi * xi / a) * np.sin(n * np.pi * eta / b) * np.sin(m * np.pi * px / a)
             * np.sin(n * np.pi * py / b) / ((m / a) ** 2 + (n / b) ** 2) ** 2)
    exact = 1e5 * 4.0 / (np.pi**4 * spec.flexural_rigidity * a * b) * terms.sum(axis=(0, 1))
    np.testing.assert_allclose(fe.evaluate(w, px, py), exact, rtol=2e-3)
    # The load vector is the transpose of the point evaluation (reciprocity).
    f = fe.point_load_vector(px, py)
    assert f.shape == (fe.n_free, 3)
    np.testing.assert_allclose(fe.evaluate(w, px, py), f.T @ w, rtol=1e-12)


@pytest.mark.parametrize(
    "change",
    [
        dict(length_m=0.0),
        dict(thickness_m=-0.3),
        dict(poisson_ratio=0.5),
        dict(damping_ratio=-0.01),
        dict(nx=0),
        dict(n_modes=2.5),
        dict(supports="clamped"),
        dict(nx=1, ny=1, n_modes=10),
    ],
)
def test_spec_validation(change):
    kwargs = dict(SEED, n_modes=6, nx=12, ny=8)
    kwargs.update(change)
    with pytest.raises(ValueError):
        PlateSpec(**kwargs)
