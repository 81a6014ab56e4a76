"""Influence surfaces (core.responses.influence): reciprocity, closed forms, modal convergence, the inertia
and damping decomposition of simulated responses (core.responses.rows), grid export and error handling."""
import json
import time

import numpy as np
import pytest

from core.responses import influence as inf
from core.responses import rows as rsp
from core.bridge.beam import BeamSpec
from core.bridge.gridded import ModalFileModel
from core.bridge.plate import PlateSpec
from core import SolverSettings, Station, simulate
from core.vehicles.vehicle import MovingForce

SLAB = dict(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
            poisson_ratio=0.15, damping_ratio=0.02)
BEAM = dict(length_m=25.0, flexural_rigidity_nm2=4.9e10, mass_per_length_kg_m=18358.0, bottom_fibre_m=0.6)
S5 = Station("S5", 6.0, 4.0)
S1 = Station("S1", 3.2, 2.0)


@pytest.fixture(scope="module")
def slab():
    return PlateSpec(**SLAB, n_modes=20, nx=24, ny=16).build()


@pytest.fixture(scope="module")
def slab_many_modes():
    return PlateSpec(**SLAB, n_modes=150, nx=24, ny=16).build()


def beam(n_modes=10):
    return BeamSpec(**BEAM, n_modes=n_modes).build()


# ---------------------------------------------------------------------------------------------
# Plate, static: reciprocity
# ---------------------------------------------------------------------------------------------


def test_plate_deflection_reciprocity_and_direct_solve(slab):
    fe = slab.fe
    rng = np.random.default_rng(0)
    pts = rng.uniform([0.5, 0.0], [11.5, 8.0], size=(8, 2))
    for (xa, ya), (xs, ys) in zip(pts[:4], pts[4:]):
        is_s = inf.influence_surface(slab, Station("S", xs, ys))
        is_a = inf.influence_surface(slab, Station("A", xa, ya))
        assert float(is_s(xa, ya)) == pytest.approx(float(is_a(xs, ys)), rel=1e-9)
        direct = fe.evaluate(fe.solve_static(fe.point_load_vector(xa, ya)), xs, ys)[0]
        assert float(is_s(xa, ya)) == pytest.approx(direct, rel=1e-9)
        assert direct > 0.0  # a downward load deflects the slab downward everywhere


def test_plate_strain_reciprocity(slab):
    """Strain IS of S at A = strain −c ∂²w/∂x² at S of the static field under a unit load at A."""
    fe = slab.fe
    c = slab.bottom_fibre_m
    loads = [(2.0, 1.0), (6.0, 4.0), (7.3, 5.5), (3.2, 2.0), (10.9, 7.6)]
    for st in (S5, S1, Station("edge", 4.1, 0.0)):
        surface = inf.influence_surface(slab, st, "strain", contact_patch=None)
        for xa, ya in loads:
            w = fe.solve_static(fe.point_load_vector(xa, ya))
            expected = -c * fe.evaluate(w, st.x_m, st.y_m, dx_order=2)[0]
            assert float(surface(xa, ya)) == pytest.approx(expected, rel=1e-9, abs=1e-12 * abs(surface(st.x_m, st.y_m)))


def test_plate_three_node_strain_is_second_difference_of_deflection_surfaces(slab):
    s = slab.default_strain_spacing_m
    c = slab.bottom_fibre_m
    st = S1
    three = inf.influence_surface(slab, st, "strain", strain_formula="three_node", contact_patch=None)
    lo, mid, hi = (inf.influence_surface(slab, Station(n, st.x_m + d, st.y_m)) for n, d in (("lo", -s), ("mid", 0.0), ("hi", s)))
    X, Y = np.meshgrid(np.linspace(0.0, 12.0, 49), np.linspace(0.0, 8.0, 33))
    expected = -c * (lo(X, Y) - 2.0 * mid(X, Y) + hi(X, Y)) / s**2
    np.testing.assert_allclose(three(X, Y), expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    # Close to the exact-curvature surface away from the station (the two strain definitions differ
    # by O(s²) in smooth regions).
    exact = inf.influence_surface(slab, st, "strain", contact_patch=None)
    far = np.hypot(X - st.x_m, Y - st.y_m) > 3.0
    assert np.max(np.abs(three(X, Y) - exact(X, Y))[far]) < 0.05 * np.abs(exact(X, Y)).max()


def test_strain_surface_peaks_positive_at_station(slab):
    X, Y = np.meshgrid(np.linspace(0.0, 12.0, 241), np.linspace(0.0, 8.0, 161))
    hx, hy = slab.spec.element_size_m
    for st in (S5, S1):
        surface = inf.influence_surface(slab, st, "strain", contact_patch=None)
        values = surface(X, Y)
        i = np.unravel_index(np.argmax(values), values.shape)
        assert values[i] > 0.0  # a load at the gauge puts the bottom fibre in tension
        assert abs(X[i] - st.x_m) <= hx and abs(Y[i] - st.y_m) <= hy
        assert float(surface(st.x_m, st.y_m)) == pytest.approx(values.max(), rel=0.05)
    # Beam: the moment influence line peaks exactly at the station.
    b = beam()
    a = np.linspace(0.0, 25.0, 2501)
    strain = inf.influence_surface(b, Station("g", 9.0), "strain")(a)
    assert a[np.argmax(strain)] == pytest.approx(9.0) and strain.max() > 0.0


# ---------------------------------------------------------------------------------------------
# Beam: closed forms and modal convergence
# ---------------------------------------------------------------------------------------------


def _textbook_deflection(L, EI, x, a):
    """Simply supported beam, unit load at a, deflection at x (Roark / Gere)."""
    x, a = np.broadcast_arrays(np.asarray(x, float), np.asarray(a, float))
    b = L - a
    left = b * x * (L**2 - b**2 - x**2) / (6.0 * EI * L)  # x <= a
    xr = L - x  # mirror for x > a
    right = a * xr * (L**2 - a**2 - xr**2) / (6.0 * EI * L)
    return np.where(x <= a, left, right)


def _textbook_moment(L, x, a):
    x, a = np.broadcast_arrays(np.asarray(x, float), np.asarray(a, float))
    return np.where(x <= a, (L - a) * x / L, a * (L - x) / L)


def test_beam_static_matches_textbook():
    b = beam()
    L, EI, c = BEAM["length_m"], BEAM["flexural_rigidity_nm2"], BEAM["bottom_fibre_m"]
    a = np.linspace(0.0, L, 501)
    for xs in (3.0, 12.5, 20.0):
        st = Station("s", xs)
        np.testing.assert_allclose(inf.influence_surface(b, st)(a), _textbook_deflection(L, EI, xs, a),
                                   rtol=1e-12, atol=1e-22)
        np.testing.assert_allclose(inf.influence_surface(b, st, "strain")(a), c * _textbook_moment(L, xs, a) / EI,
                                   rtol=1e-12, atol=1e-22)
    mid = Station("mid", L / 2)
    assert float(inf.influence_surface(b, mid)(L / 2)) == pytest.approx(L**3 / (48.0 * EI), rel=1e-12)
    assert float(inf.influence_surface(b, mid, "strain")(L / 2)) == pytest.approx(c * L / (4.0 * EI), rel=1e-12)
    # Off the deck: no load on the bridge, no response.
    assert np.all(inf.influence_surface(b, mid)(np.array([-1.0, 26.0])) == 0.0)


def test_beam_three_node_static_strain():
    b = beam()
    L, EI, c = BEAM["length_m"], BEAM["flexural_rigidity_nm2"], BEAM["bottom_fibre_m"]
    s = b.default_strain_spacing_m
    a = np.linspace(0.0, L, 301)
    xs = 9.0
    expected = -c * (_textbook_deflection(L, EI, xs - s, a) - 2 * _textbook_deflection(L, EI, xs, a)
                     + _textbook_deflection(L, EI, xs + s, a)) / s**2
    got = inf.influence_surface(b, Station("s", xs), "strain", strain_formula="three_node")(a)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    # Cubic between the three nodes unless the load sits between them: equals the exact moment line
    # outside (x_s − s, x_s + s).
    exact = c * _textbook_moment(L, xs, a) / EI
    outside = np.abs(a - xs) >= s
    np.testing.assert_allclose(got[outside], exact[outside], rtol=1e-9, atol=1e-9 * exact.max())


def test_beam_modal_converges_to_static():
    """Deflection error of the truncated modal flexibility decays like n⁻³ (tail Σ 1/j⁴), strain like n⁻¹."""
    st = Station("s", 0.37 * BEAM["length_m"])
    a = np.linspace(0.0, BEAM["length_m"], 2001)
    ns = np.array([5, 10, 20, 40, 80])
    for response, slope_range in (("deflection", (-3.3, -2.7)), ("strain", (-1.15, -0.85))):
        static = inf.influence_surface(beam(), st, response)(a)
        errors = np.array([
            np.max(np.abs(inf.influence_surface(beam(int(n)), st, response, "modal")(a) - static)) / np.abs(static).max()
            for n in ns
        ])
        assert np.all(np.diff(errors) < 0.0)
        slope = np.polyfit(np.log(ns), np.log(errors), 1)[0]
        assert slope_range[0] < slope < slope_range[1], (response, errors, slope)
    # Deflection: the tail bound Σ_{j>n} 2 L³ / (EI π⁴ j⁴) < 2 L³ / (3 EI π⁴ n³).
    L, EI = BEAM["length_m"], BEAM["flexural_rigidity_nm2"]
    for n in (10, 40):
        err = np.max(np.abs(inf.influence_surface(beam(n), st, method="modal")(a) - inf.influence_surface(beam(), st)(a)))
        assert err < 2 * L**3 / (3 * EI * np.pi**4 * n**3)


# ---------------------------------------------------------------------------------------------
# Plate: modal vs static
# ---------------------------------------------------------------------------------------------


def test_plate_modal_approaches_static(slab_many_modes):
    """150 of the 1,600 FE modes: deflection IS within 0.15 % of its peak everywhere.

    The truncation tail Σ_{j>n} φ_j(S) φ_j(A) / ω_j² is largest for A = S; a plate's modal density is
    constant in ω (ω_j ∝ j), so the tail falls only like n⁻¹ — 0.64 % at 20 modes, 0.078 % at 150
    (measured) — hence the 1.5e-3 tolerance. Strain converges more slowly (the FE curvature under a
    point load is nearly singular), so it is checked only away from the station.
    """
    p = slab_many_modes
    X, Y = np.meshgrid(np.linspace(0.0, 12.0, 97), np.linspace(0.0, 8.0, 65))
    for st in (S5, S1):
        static = inf.influence_surface(p, st)(X, Y)
        modal = inf.influence_surface(p, st, method="modal")(X, Y)
        assert np.max(np.abs(modal - static)) < 1.5e-3 * static.max()
        # Far from the station the tail is much smaller still.
        far = np.hypot(X - st.x_m, Y - st.y_m) > 3.0
        assert np.max(np.abs(modal - static)[far]) < 3e-4 * static.max()
        static_e = inf.influence_surface(p, st, "strain", contact_patch=None)(X, Y)
        modal_e = inf.influence_surface(p, st, "strain", "modal", contact_patch=None)(X, Y)
        assert np.max(np.abs(modal_e - static_e)[far]) < 0.02 * static_e.max()
    # Fewer modes, larger error at the station (the tail shrinks monotonically).
    err_20 = abs(float(inf.influence_surface(PlateSpec(**SLAB, n_modes=20, nx=24, ny=16).build(), S5, method="modal")(6.0, 4.0))
                 - float(inf.influence_surface(p, S5)(6.0, 4.0)))
    err_150 = abs(float(inf.influence_surface(p, S5, method="modal")(6.0, 4.0)) - float(inf.influence_surface(p, S5)(6.0, 4.0)))
    assert err_150 < 0.25 * err_20


def test_modal_surface_equals_modal_sum(slab):
    """The plate's fast modal evaluator is exactly Σ_j s_j φ_j(A)/ω_j² through bridge.shapes."""
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 12, 300), rng.uniform(0, 8, 300)
    for response, formula in (("deflection", "exact"), ("strain", "exact"), ("strain", "three_node")):
        if response == "deflection":
            s = slab.shapes(6.0, 4.0)[0]
        elif formula == "exact":
            s = slab.strains(6.0, 4.0)[0]
        else:
            s = slab.strains_three_node(6.0, 4.0, slab.default_strain_spacing_m)[0]
        expected = slab.shapes(x, y) @ (s / slab.omegas**2)
        got = inf.influence_surface(slab, S5, response, "modal", formula, contact_patch=None)(x, y)
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())


# ---------------------------------------------------------------------------------------------
# Inertia and damping responses
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("response,formula", [("deflection", "exact"), ("strain", "exact"), ("strain", "three_node")])
def test_modal_inertia_identity(slab, response, formula):
    """−Σ s_j q̈_j/ω_j² (modal) equals −u_Sᵀ M Φ q̈ (nodal inertia forces through the static IS)."""
    rng = np.random.default_rng(7)
    qdd = rng.standard_normal((200, slab.n_modes)) * slab.omegas  # all modes matter
    for st in (S5, S1, Station("corner-ish", 11.0, 7.5)):
        modal = rsp.inertia_response(slab, st, qdd, response, formula)
        fe_way = rsp.inertia_response_fe(slab, st, qdd, response, formula)
        assert modal.shape == (200,)
        assert np.max(np.abs(modal - fe_way)) < 1e-10 * np.max(np.abs(modal))


def test_quasi_static_crossing_and_exact_decomposition(slab_many_modes):
    """A force crawling at 0.3 m/s: response = P·IS_modal(x(t)) + inertia + damping (exactly), the
    dynamic remainder is ~α = v/(2 f₁ L) ≈ 1e-3 of the peak, and P·IS_static is within the truncation."""
    p = slab_many_modes
    P = 50e3
    force = MovingForce(load_n=P, speed_m_s=0.3, lateral_position_m=2.0)
    res = simulate(p, [force], None, [S5, S1], SolverSettings(time_step_s=0.01, integrator="newmark",
                                                               static_correction=False))
    x = res.axles[0].position_x_m
    assert x[-1] >= 12.0 and x[0] == 0.0
    for st in (S5, S1):
        for response, key in (("deflection", "deflection_m"), ("strain", "strain")):
            got = getattr(res.stations[st.name], key)
            modal = P * inf.influence_surface(p, st, response, "modal", contact_patch=None)(x, 2.0)
            inertia = rsp.inertia_response(p, st, res.modal_acceleration, response)
            damping = rsp.damping_response(p, st, res.modal_velocity, response)
            peak = np.max(np.abs(modal))
            # Newmark satisfies the modal equations at every step, so the split is exact.
            assert np.max(np.abs(got - (modal + inertia + damping))) < 1e-10 * peak
            # Quasi-static: the dynamic part is tiny.
            assert np.max(np.abs(got - modal)) < 3e-3 * peak
            assert np.max(np.abs(damping)) < np.max(np.abs(inertia))
        # Deflection also matches the FE static surface within the modal truncation (test above).
        got = res.stations[st.name].deflection_m
        static = P * inf.influence_surface(p, st)(x, 2.0)
        assert np.max(np.abs(got - static)) < 3e-3 * np.max(static)


def test_inertia_and_damping_responses_validate_shapes(slab):
    with pytest.raises(ValueError, match="modes"):
        rsp.inertia_response(slab, S5, np.zeros((10, 3)))
    with pytest.raises(ValueError, match="modes"):
        rsp.damping_response(slab, S5, np.zeros((10, 3)))
    with pytest.raises(ValueError, match="PlateModel"):
        rsp.inertia_response_fe(beam(), Station("s", 5.0), np.zeros((10, 10)))
    qd = np.ones((3, slab.n_modes))
    expected = -(qd @ (slab.shapes(6.0, 4.0)[0] * 2 * slab.damping_ratios / slab.omegas))
    np.testing.assert_allclose(rsp.damping_response(slab, S5, qd), expected, rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# Export, imported modes, options, cache, speed
# ---------------------------------------------------------------------------------------------


def test_grid_export(slab):
    surface = inf.influence_surface(slab, S1, "strain", contact_patch=None)
    g = surface.on_grid(31, 21)
    json.dumps(g)  # JSON-ready
    assert len(g["x"]) == 31 and len(g["y"]) == 21
    values = np.asarray(g["values"])
    assert values.shape == (21, 31)
    assert g["x"][0] == 0.0 and g["x"][-1] == 12.0 and g["y"][-1] == 8.0
    X, Y = np.meshgrid(g["x"], g["y"])
    np.testing.assert_allclose(values, surface(X, Y), rtol=1e-12, atol=1e-12 * np.abs(values).max())
    assert g["units"] == "1/N" and g["response"] == "strain" and g["station"]["name"] == "S1"
    assert np.allclose(values[:, [0, -1]], 0.0, rtol=0, atol=1e-12 * np.abs(values).max())  # supported ends
    # A beam: one row, y ignored.
    b = inf.influence_surface(beam(), Station("m", 12.5)).on_grid(51, 40)
    assert b["y"] == [0.0] and np.asarray(b["values"]).shape == (1, 51)
    assert max(b["values"][0]) == pytest.approx(BEAM["length_m"] ** 3 / (48 * BEAM["flexural_rigidity_nm2"]))
    # Modal plate surfaces export through the same path.
    m = inf.influence_surface(slab, S1, method="modal").on_grid(13, 9)
    Xm, Ym = np.meshgrid(m["x"], m["y"])
    np.testing.assert_allclose(m["values"], inf.influence_surface(slab, S1, method="modal")(Xm, Ym), rtol=1e-12)


def test_call_broadcasts_and_handles_off_deck(slab):
    surface = inf.influence_surface(slab, S5)
    assert surface(6.0, 4.0).shape == ()
    x = np.linspace(0.0, 12.0, 7)[:, None]
    y = np.linspace(0.0, 8.0, 5)[None, :]
    v = surface(x, y)
    assert v.shape == (7, 5)
    assert np.allclose(v[[0, -1], :], 0.0, atol=1e-20)  # supported edges
    assert np.all(surface(np.array([-0.5, 13.0, 6.0]), np.array([4.0, 4.0, 9.0])) == 0.0)
    with pytest.raises(ValueError, match="y is required"):
        surface(6.0)
    mat = inf.influence_matrix([surface, inf.influence_surface(slab, S1)], x, y)
    assert mat.shape == (35, 2)
    np.testing.assert_allclose(mat[:, 0], v.ravel())


def _grid_beam_model(n_modes=8):
    """Imported modes: the closed-form beam's modes sampled on a grid."""
    b = beam(n_modes)
    xg = np.linspace(0.0, BEAM["length_m"], 201)
    return b, ModalFileModel(b.frequencies_hz, xg, None, b.shapes(xg).T, bottom_fibre_m=BEAM["bottom_fibre_m"])


def test_imported_modes_modal_only():
    b, grid = _grid_beam_model()
    st = Station("s", 9.0)
    with pytest.raises(ValueError, match="modal"):
        inf.influence_surface(grid, st, method="static")
    a = np.linspace(0.0, BEAM["length_m"], 301)
    ref = inf.influence_surface(b, st, method="modal")(a)
    got = inf.influence_surface(grid, st, method="modal")(a)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6 * ref.max())
    strain = inf.influence_surface(grid, st, "strain", method="modal")(a)
    ref_e = inf.influence_surface(b, st, "strain", method="modal")(a)
    np.testing.assert_allclose(strain, ref_e, rtol=0, atol=1e-4 * ref_e.max())
    assert rsp.inertia_response(grid, st, np.ones((2, 8))).shape == (2,)


def test_option_errors(slab):
    with pytest.raises(ValueError, match="response"):
        inf.influence_surface(slab, S5, "rotation")
    with pytest.raises(ValueError, match="method"):
        inf.influence_surface(slab, S5, method="exact")
    with pytest.raises(ValueError, match="strain_formula"):
        inf.influence_surface(slab, S5, "strain", strain_formula="five_node")
    with pytest.raises(ValueError, match="off the deck"):
        inf.influence_surface(slab, Station("far", 13.0, 4.0))
    no_fibre = BeamSpec(length_m=10.0, flexural_rigidity_nm2=1e9, mass_per_length_kg_m=1e3).build()
    with pytest.raises(ValueError, match="bottom"):
        inf.influence_surface(no_fibre, Station("s", 5.0), "strain")


def test_cache_reuses_one_static_solve(monkeypatch):
    bridge = PlateSpec(**SLAB, n_modes=6, nx=12, ny=8).build()
    fe = bridge.fe
    calls = []
    original = fe.solve_static
    monkeypatch.setattr(fe, "solve_static", lambda f: calls.append(1) or original(f))
    inf.clear_influence_cache()
    first = inf.influence_surface(bridge, Station("a", 4.0, 3.0), "strain")
    again = inf.influence_surface(bridge, Station("renamed", 4.0, 3.0), "strain")
    assert len(calls) == 1
    assert again.station.name == "renamed" and again(2.0, 1.0) == first(2.0, 1.0)
    inf.influence_surface(bridge, Station("a", 4.0, 3.0), "deflection")
    inf.influence_surface(bridge, Station("a", 4.0, 3.0), "strain", strain_formula="three_node")
    assert len(calls) == 3
    # inertia_response_fe reuses the cached static vector.
    rsp.inertia_response_fe(bridge, Station("a", 4.0, 3.0), np.zeros((2, 6)), "strain")
    assert len(calls) == 3


def test_evaluation_is_fast(slab):
    surface = inf.influence_surface(slab, S5)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 12, 2500), rng.uniform(0, 8, 2500)
    surface(x, y)
    best = min(_timed(surface, x, y) for _ in range(7))
    assert best < 5e-3  # ≈ 0.3 ms measured; generous bound for loaded machines


def _timed(f, *args):
    t0 = time.perf_counter()
    f(*args)
    return time.perf_counter() - t0
