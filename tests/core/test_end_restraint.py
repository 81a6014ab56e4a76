"""End springs, bearings and a softened zone (core.bridge.restraint) against closed forms.

Units: lengths m, EI N·m², μ kg/m, frequencies Hz, rotational springs N·m/rad (per metre of edge
on a plate), bearings N/m (per metre of edge), influence lines m/N (deflection) and 1/N (strain).

The beam with end springs
-------------------------
``EI w'''' = μ ω² w`` gives ``w = A cos βx + B sin βx + C cosh βx + D sinh βx`` with
``β⁴ = μ ω² / EI``. Virtual work with the springs' energy ``½ k_r w'² + ½ k_v w²`` at each end gives
the boundary conditions

    x = 0:  EI w'' = k_r w',    EI w''' = −k_v w
    x = L:  EI w'' = −k_r w',   EI w''' = k_v w

(``k_r → 0``: pinned, ``k_r → ∞``: clamped; ``k_v → ∞``: ``w = 0``). With rigid bearings and equal
springs, ``κ = k_r L / EI``, the modes are symmetric or antisymmetric about mid-span. With
``ξ = x − L/2`` and ``λ = βL``:

* symmetric, ``w = A cos βξ + C cosh βξ``: ``w(L/2) = 0`` gives ``C = −A cos(λ/2) / cosh(λ/2)``, and
  ``EI w'' + k_r w' = 0`` at ``ξ = L/2`` then gives
  ``2λ cos(λ/2) + κ (sin(λ/2) + cos(λ/2) tanh(λ/2)) = 0``;
* antisymmetric, ``w = B sin βξ + D sinh βξ``: ``D = −B sin(λ/2) / sinh(λ/2)`` and
  ``2λ sin(λ/2) − κ (cos(λ/2) − sin(λ/2) coth(λ/2)) = 0``.

``κ = 0`` gives ``λ = nπ``; ``κ → ∞`` gives ``tan(λ/2) = ∓tanh(λ/2)``, ``λ = 4.7300, 7.8532, 10.9956``.
Each root lies between its pinned and clamped values, which bracket it for ``brentq``. With
bearings the 4×4 determinant of the four conditions is used (:func:`spring_determinant`).

Its static influence line (force method): a unit load at ``a`` on the pinned beam rotates the ends
by ``θ₀ = a b (L + b) / (6 EI L)`` and ``θ_L = a b (L + a) / (6 EI L)`` (``b = L − a``); the
hogging end moments ``M₀, M_L`` rotate them back by ``M₀ L/(3EI) + M_L L/(6EI)`` (and mirrored), and
the springs require that what is left be ``M/k``. Then ``M(x) = M_SS(x) − M₀ (1 − x/L) − M_L x/L`` and
``w(x) = w_SS(x) − [M₀ x (L − x)(2L − x) + M_L x (L² − x²)] / (6 EI L)``. For a central load
``M₀ = M_L = (PL/8) κ / (2 + κ)``, so the mid-span moment is ``(PL/4)(4 + κ) / (2 (2 + κ))``.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from core import SolverSettings, Station, simulate
from core.bridge.beam import BeamModel, BeamSpec
from core.bridge.cache import cache_key
from core.bridge.beam_mesh import modal_nodes, static_nodes
from core.bridge.fe_beam import PARTLY_FIXED_20M, FEBeamModel, n_elements, rotational_stiffness_for_moment_reduction
from core.bridge.plate import PlateModel, PlateSpec
from core.bridge.plate_fe import PlateFE
from core.bridge.restraint import SoftenedZone
from core.vehicles.vehicle import MovingForce

# Issue 21's 20 m beam (see core.bridge.fe_beam.PARTLY_FIXED_20M): μ = 10 t/m, EI = 1.33e10 N·m².
L, EI, MU, C = 20.0, 1.33e10, 1.0e4, 0.5
CLAMPED = (4.730040745, 7.853204624, 10.995607838)  # βL of the clamped–clamped beam


def beam(n_modes=6, **options) -> BeamSpec:
    return BeamSpec(length_m=L, flexural_rigidity_nm2=EI, mass_per_length_kg_m=MU, n_modes=n_modes,
                    bottom_fibre_m=C, **options)


def lam_of(model) -> np.ndarray:
    """Frequency parameters βL of a beam model's modes."""
    return np.sqrt(model.omegas * np.sqrt(MU / EI)) * L


def equal_spring_roots(kappa: float, n: int = 3) -> np.ndarray:
    """The first ``n`` roots λ of the symmetric / antisymmetric equations (module docstring)."""
    def sym(lam):
        return 2 * lam * np.cos(lam / 2) + kappa * (np.sin(lam / 2) + np.cos(lam / 2) * np.tanh(lam / 2))

    def anti(lam):
        return 2 * lam * np.sin(lam / 2) - kappa * (np.cos(lam / 2) - np.sin(lam / 2) / np.tanh(lam / 2))

    roots = [brentq(sym if j % 2 else anti, j * np.pi, CLAMPED[j - 1], xtol=1e-15) for j in range(1, n + 1)]
    return np.array(roots)


def spring_determinant(lam: float, kr: float, kv: float) -> float:
    """Determinant of the four end conditions for ``w = Σ c_i f_i(βx)``, ``κ_r = k_r L/EI``,
    ``κ_v = k_v L³/EI`` (both ends alike); rows in units where ``β = λ``, ``x ∈ [0, 1]``."""
    def funcs(u):  # values and three derivatives (wrt u) of cos, sin, cosh, sinh at u
        c, s, ch, sh = np.cos(u), np.sin(u), np.cosh(u), np.sinh(u)
        return np.array([[c, s, ch, sh], [-s, c, sh, ch], [-c, -s, ch, sh], [s, -c, sh, ch]])

    f0, f1 = funcs(0.0), funcs(lam)
    rows = [lam * f0[2] - kr * f0[1], lam**3 * f0[3] + kv * f0[0],
            lam * f1[2] + kr * f1[1], lam**3 * f1[3] - kv * f1[0]]
    return float(np.linalg.det(np.array(rows) / np.cosh(lam)))


def determinant_roots(kr: float, kv: float, n: int = 3) -> np.ndarray:
    grid = np.linspace(0.2, 14.0, 6000)
    vals = np.array([spring_determinant(g, kr, kv) for g in grid])
    change = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[:n]
    return np.array([brentq(spring_determinant, grid[i], grid[i + 1], args=(kr, kv), xtol=1e-15) for i in change])


def force_method(x: float, a: np.ndarray, k0: float, kl: float, ei: float = EI) -> tuple[np.ndarray, np.ndarray]:
    """Deflection (m/N) and sagging moment (N·m/N) at ``x`` under a unit load at each ``a`` (docstring)."""
    a = np.asarray(a, dtype=float)
    b = L - a
    theta0, thetal = a * b * (L + b) / (6 * ei * L), a * b * (L + a) / (6 * ei * L)
    flex = np.array([[L / (3 * ei) + 1 / k0, L / (6 * ei)], [L / (6 * ei), L / (3 * ei) + 1 / kl]])
    m0, ml = np.linalg.solve(flex, np.vstack([theta0, thetal]))
    x1, x2 = np.minimum(x, a), np.maximum(x, a)
    w_ss = x1 * (L - x2) * (2 * L * x2 - x1**2 - x2**2) / (6 * ei * L)
    m_ss = x1 * (L - x2) / L
    w = w_ss - (m0 * x * (L - x) * (2 * L - x) + ml * x * (L**2 - x**2)) / (6 * ei * L)
    return w, m_ss - m0 * (1 - x / L) - ml * x / L


def central_deflection_by_virtual_work(segments) -> float:
    """Mid-span deflection (m/N) of a pinned beam under a central unit load, ``∫ m² / (EI s) dx`` with
    ``m = x/2`` (the moment of the unit load, also the virtual one) over ``(start, end, s)`` segments."""
    moment = lambda x: (x if x <= L / 2 else L - x) / 2  # noqa: E731
    return sum(quad(lambda x: moment(x) ** 2 / (EI * s), lo, hi, points=[L / 2] if lo < L / 2 < hi else None,
                    epsabs=0.0, epsrel=1e-13)[0] for lo, hi, s in segments)


LOADS = np.linspace(0.0, L, 83)  # load positions, on and between nodes


# =============================================================================================
# Beam: end rotational springs
# =============================================================================================


@pytest.mark.parametrize("kappa", [0.1, 4 / 3, 10.0, 100.0])
def test_rotational_spring_frequencies_match_characteristic_equation(kappa):
    """First three βL within 1e-7 relative (frequency 2e-7): the 96-element mesh's own error (≈ 1e-7
    on the third mode, h⁴-convergent) is what is left."""
    model = beam(support_rotational_stiffness=kappa * EI / L).build()
    assert isinstance(model, FEBeamModel)
    np.testing.assert_allclose(lam_of(model)[:3], equal_spring_roots(kappa), rtol=1e-7)


@pytest.mark.parametrize("kappa", [4 / 3, 10.0])
def test_rotational_spring_midspan_influence_lines_match_force_method(kappa):
    """The static influence lines are exact (FE nodal values + the element's own clamped part):
    1e-12 of their peak (round-off, ≈ 3e-15 seen), at loads on and between nodes."""
    k = kappa * EI / L
    model = beam(support_rotational_stiffness=k).build()
    w, m = force_method(L / 2, LOADS, k, k)
    got_w = model.static_influence_field(L / 2, 0.0, "deflection", "exact")(LOADS)
    got_e = model.static_influence_field(L / 2, 0.0, "strain", "exact")(LOADS)
    np.testing.assert_allclose(got_w, w, rtol=0, atol=1e-12 * w.max())
    np.testing.assert_allclose(got_e * EI / C, m, rtol=0, atol=1e-12 * m.max())
    # an off-node station too (x = 7.3 m), load in its own element included
    w73, m73 = force_method(7.3, LOADS, k, k)
    np.testing.assert_allclose(model.static_influence_field(7.3, 0.0, "deflection", "exact")(LOADS), w73,
                               rtol=0, atol=1e-12 * w73.max())
    np.testing.assert_allclose(model.static_influence_field(7.3, 0.0, "strain", "exact")(LOADS) * EI / C, m73,
                               rtol=0, atol=1e-12 * m73.max())
    # central load: M = (PL/4)(4 + κ)/(2(2 + κ))
    central = model.static_influence_field(L / 2, 0.0, "strain", "exact")(np.array([L / 2]))[0] * EI / C
    assert central == pytest.approx(L / 4 * (4 + kappa) / (2 * (2 + kappa)), rel=1e-12)


def test_unequal_springs_influence_line():
    k0, kl = 0.3 * EI / L, 25.0 * EI / L
    model = beam(support_rotational_stiffness=(k0, kl)).build()
    w, m = force_method(0.35 * L, LOADS, k0, kl)
    np.testing.assert_allclose(model.static_influence_field(0.35 * L, 0.0, "deflection", "exact")(LOADS), w,
                               rtol=0, atol=1e-12 * w.max())
    np.testing.assert_allclose(model.static_influence_field(0.35 * L, 0.0, "strain", "exact")(LOADS) * EI / C, m,
                               rtol=0, atol=1e-12 * np.abs(m).max())


def test_issue_21_partly_fixed_beam_takes_20_percent_off_the_midspan_moment():
    """k_r = 4EI/(3L) = 8.867e8 N·m/rad on the 20 m beam: mid-span moment 0.8 PL/4, f1 = 5.51 Hz."""
    k = rotational_stiffness_for_moment_reduction(0.20, EI, L)
    assert k == pytest.approx(4 * EI / (3 * L), rel=1e-15)
    assert k == pytest.approx(8.8667e8, rel=1e-4)
    spec = BeamSpec(**PARTLY_FIXED_20M, n_modes=6, bottom_fibre_m=C)
    assert spec.support_rotational_stiffness == pytest.approx(k, rel=1e-15)
    model = spec.build()
    moment = model.static_influence_field(L / 2, 0.0, "strain", "exact")(np.array([L / 2]))[0] * EI / C
    assert moment == pytest.approx(0.8 * L / 4, rel=1e-12)
    deflection = model.static_influence_field(L / 2, 0.0, "deflection", "exact")(np.array([L / 2]))[0]
    assert deflection == pytest.approx(0.70 * L**3 / (48 * EI), rel=1e-12)
    assert model.frequencies_hz[0] == pytest.approx(5.51, abs=0.005)
    assert dataclasses.replace(spec, support_rotational_stiffness=0.0).build().frequencies_hz[0] == pytest.approx(
        4.53, abs=0.005)


# =============================================================================================
# Beam: pinned and clamped limits
# =============================================================================================


def test_pinned_limit_is_the_closed_form_beam():
    """k = 0 through the FE path: frequencies π²/L² √(EI/μ) n² to 1e-7 (first three), mode shapes to
    1e-5 of their peak, curvature to 2e-4 (piecewise linear), static lines exact (1e-12; the three-node
    strain, a second difference over L/48, 1e-10)."""
    spec = beam(n_modes=6)
    closed = spec.build()
    assert isinstance(closed, BeamModel)  # without an option: the sines, untouched
    fe = FEBeamModel(spec)
    n = np.arange(1, 7)
    np.testing.assert_allclose(closed.frequencies_hz, (n * np.pi / L) ** 2 * np.sqrt(EI / MU) / (2 * np.pi), rtol=1e-14)
    np.testing.assert_allclose(fe.frequencies_hz[:3], closed.frequencies_hz[:3], rtol=1e-7)
    np.testing.assert_allclose(fe.frequencies_hz, closed.frequencies_hz, rtol=1e-5)
    x = np.linspace(0.0, L, 57)
    peak = np.abs(closed.shapes(x)).max()
    np.testing.assert_allclose(fe.shapes(x), closed.shapes(x), rtol=0, atol=1e-5 * peak)
    phi, slope = fe.shapes_and_slopes(x)
    np.testing.assert_allclose(phi, fe.shapes(x), rtol=0, atol=1e-14 * peak)
    np.testing.assert_allclose(slope, fe.shapes(x, None, 1), rtol=0, atol=1e-13 * peak)
    np.testing.assert_allclose(fe.shapes(x, None, 2)[:, 0], closed.shapes(x, None, 2)[:, 0], rtol=0,
                               atol=2e-4 * np.abs(closed.shapes(x, None, 2)[:, 0]).max())
    for xs in (L / 2, 7.3):
        for response, formula in (("deflection", "exact"), ("strain", "exact"), ("strain", "three_node")):
            want = closed.static_influence_field(xs, 0.0, response, formula)(LOADS)
            got = fe.static_influence_field(xs, 0.0, response, formula)(LOADS)
            tol = 1e-10 if formula == "three_node" else 1e-12
            np.testing.assert_allclose(got, want, rtol=0, atol=tol * np.abs(want).max())


def test_pinned_option_values_keep_the_closed_form_bit_for_bit():
    plain = beam()
    for spelled in (beam(support_rotational_stiffness=0.0), beam(support_rotational_stiffness=0),
                    beam(bearing_stiffness=None), beam(bearing_stiffness=math.inf)):
        assert spelled.closed_form and isinstance(spelled.build(), BeamModel)
        assert cache_key(spelled) == cache_key(plain)
        np.testing.assert_array_equal(spelled.build().frequencies_hz, plain.build().frequencies_hz)


def test_fixed_limit_is_the_clamped_beam():
    """k = 1e6 EI/L: βL = 4.7300, 7.8532, 10.9956 (the κ = 1e6 spring leaves βL ≈ 2e-6 short of a
    clamp, so 1e-5), mid-span moment of a central load PL/8 (1e-5); k = inf clamps outright (1e-7; its
    static lines exact, 1e-12)."""
    stiff = beam(support_rotational_stiffness=1e6 * EI / L).build()
    np.testing.assert_allclose(lam_of(stiff)[:3], CLAMPED, rtol=1e-5)
    clamped = beam(support_rotational_stiffness=math.inf).build()
    np.testing.assert_allclose(lam_of(clamped)[:3], CLAMPED, rtol=1e-7)
    for model, tol in ((stiff, 1e-5), (clamped, 1e-12)):
        m = model.static_influence_field(L / 2, 0.0, "strain", "exact")(np.array([L / 2]))[0] * EI / C
        assert m == pytest.approx(L / 8, rel=tol)
        w = model.static_influence_field(L / 2, 0.0, "deflection", "exact")(np.array([L / 2]))[0]
        assert w == pytest.approx(L**3 / (192 * EI), rel=tol)


def test_frequencies_rise_monotonically_from_pinned_to_clamped():
    lams = np.array([lam_of(beam(n_modes=3, support_rotational_stiffness=q * EI / L).build())
                     for q in (1e-3, 0.1, 1.0, 10.0, 1e3)])
    assert np.all(np.diff(lams, axis=0) > 0)
    assert np.all(lams[0] > np.pi * np.arange(1, 4) * (1 - 1e-6)) and np.all(lams[-1] < CLAMPED)


# =============================================================================================
# Beam: bearings and a softened zone
# =============================================================================================


@pytest.mark.parametrize("kv_scale, kr_scale", [(50.0, 0.0), (500.0, 0.0), (200.0, 2.0)])
def test_bearing_frequencies_match_the_spring_determinant(kv_scale, kr_scale):
    """Bearings k_v = κ_v EI/L³ (and springs): first three βL from the 4×4 determinant to 1e-7."""
    model = beam(bearing_stiffness=kv_scale * EI / L**3, support_rotational_stiffness=kr_scale * EI / L).build()
    np.testing.assert_allclose(lam_of(model)[:3], determinant_roots(kr_scale, kv_scale), rtol=1e-7)


def test_bearing_influence_line_and_rigid_limit():
    """Pinned ends on bearings: the simply supported line plus the rigid-body settlement of the
    reactions (1 − a/L)/k_v and (a/L)/k_v, exact; frequencies rise to the rigid ones as k_v grows."""
    kv = 5e8
    model = beam(bearing_stiffness=kv).build()
    x = 0.3 * L
    want = (force_method(x, LOADS, 1e-30, 1e-30)[0] + (1 - x / L) * (1 - LOADS / L) / kv
            + (x / L) * (LOADS / L) / kv)
    np.testing.assert_allclose(model.static_influence_field(x, 0.0, "deflection", "exact")(LOADS), want,
                               rtol=0, atol=1e-12 * want.max())
    rigid = beam().build().frequencies_hz[:3]
    f = np.array([beam(n_modes=3, bearing_stiffness=q * EI / L**3).build().frequencies_hz for q in (10, 1e2, 1e4, 1e9)])
    assert np.all(np.diff(f, axis=0) > 0) and np.all(f < rigid * (1 + 1e-9))
    np.testing.assert_allclose(f[-1], rigid, rtol=1e-6)  # the penalty's gap ∝ 1/κ_v: 2e-7 at κ_v = 1e9


def test_softened_zone_beam():
    """A zone over the whole span scales frequencies by √factor and lines by 1/factor (1e-7, 1e-12);
    a zone 8–12 m at 0.5: the mid-span deflection of a central load by virtual work (exact, the zone
    edges are nodes), lower f1, more deflection."""
    whole = beam(softened_zone=SoftenedZone(0.0, L, 0.64)).build()
    closed = beam().build()
    np.testing.assert_allclose(whole.frequencies_hz[:3], 0.8 * closed.frequencies_hz[:3], rtol=1e-7)
    want = closed.static_influence_field(L / 2, 0.0, "deflection", "exact")(LOADS) / 0.64
    np.testing.assert_allclose(whole.static_influence_field(L / 2, 0.0, "deflection", "exact")(LOADS), want,
                               rtol=0, atol=1e-12 * want.max())
    zone = {"start_m": 8.0, "end_m": 12.0, "factor": 0.5}
    spec = beam(softened_zone=zone)
    assert spec.softened_zone == SoftenedZone(8.0, 12.0, 0.5) and cache_key(spec) == cache_key(
        beam(softened_zone=SoftenedZone(8.0, 12.0, 0.5)))
    model = spec.build()
    assert {8.0, 12.0} <= set(model.mesh.nodes)  # the nearest nodes moved onto the zone's edges
    virtual = central_deflection_by_virtual_work(((0, 8, 1.0), (8, 12, 0.5), (12, 20, 1.0)))
    got = model.static_influence_field(L / 2, 0.0, "deflection", "exact")(np.array([L / 2]))[0]
    assert got == pytest.approx(virtual, rel=1e-12)
    assert got > L**3 / (48 * EI) and model.frequencies_hz[0] < closed.frequencies_hz[0]
    # strain at the zone's edge (8 m) under the central load: M = 4 N·m/N, curvature M/EI on one side
    # and M/(0.5 EI) on the other; the mean of both is given
    edge = model.static_influence_field(8.0, 0.0, "strain", "exact")(np.array([L / 2]))[0]
    assert edge == pytest.approx(C * 4.0 * (1.0 + 2.0) / 2.0 / EI, rel=1e-12)


def test_mesh_rule():
    from core.bridge.restraint import restraint_of
    assert n_elements(6) == 96 and n_elements(40) == 240 and n_elements(41) == 246
    plain = restraint_of(beam(), L)
    np.testing.assert_array_equal(modal_nodes(L, 96, plain), np.linspace(0.0, L, 97))
    np.testing.assert_array_equal(static_nodes(L, plain), [0.0, L])
    awkward = restraint_of(beam(softened_zone=SoftenedZone(math.pi, 2 * math.pi, 0.5)), L)
    nodes = modal_nodes(L, 96, awkward)
    assert nodes[15] == math.pi and nodes[30] == 2 * math.pi and np.all(np.diff(nodes) > 0.5 * L / 96)
    np.testing.assert_array_equal(static_nodes(L, awkward), [0.0, math.pi, 2 * math.pi, L])


def test_zone_edges_anywhere():
    """Zone edges at π and 2π m: nodes are moved onto them, so the static line is exact (1e-12 against
    virtual work) and f1 converges as h⁴ (within 1e-7 of a 300-element mesh's)."""
    zone = SoftenedZone(math.pi, 2 * math.pi, 0.5)
    model = beam(softened_zone=zone).build()
    virtual = central_deflection_by_virtual_work(((0, math.pi, 1.0), (math.pi, 2 * math.pi, 0.5),
                                                  (2 * math.pi, L, 1.0)))
    assert virtual == pytest.approx(L**3 / (48 * EI) + ((2 * math.pi) ** 3 - math.pi**3) / (12 * EI), rel=1e-13)
    got = model.static_influence_field(L / 2, 0.0, "deflection", "exact")(np.array([L / 2]))[0]
    assert got == pytest.approx(virtual, rel=1e-12)
    fine = beam(n_modes=50, softened_zone=zone).build()  # 300 elements
    assert model.frequencies_hz[0] == pytest.approx(fine.frequencies_hz[0], rel=1e-7)


def test_fe_beam_crossing_matches_the_closed_form_beam():
    """A moving force over the pinned FE beam (k = 1e-9 EI/L, a spring too weak to matter) and over
    the sine beam: the mid-span deflection histories agree to 1e-5 of the static deflection."""
    settings = SolverSettings(time_step_s=2e-3)
    force = [MovingForce(load_n=1e5, speed_m_s=20.0)]
    runs = [simulate(b, force, None, [Station("m", L / 2)], settings)
            for b in (beam(n_modes=5).build(), beam(n_modes=5, support_rotational_stiffness=1e-9 * EI / L).build())]
    static = 1e5 * L**3 / (48 * EI)
    np.testing.assert_allclose(runs[1].stations["m"].deflection_m, runs[0].stations["m"].deflection_m,
                               rtol=0, atol=1e-5 * static)


@pytest.mark.parametrize("options, message", [
    ({"support_rotational_stiffness": -1.0}, "support_rotational_stiffness"),
    ({"support_rotational_stiffness": (1.0, 2.0, 3.0)}, "pair"),
    ({"bearing_stiffness": 0.0}, "bearing_stiffness"),
    ({"bearing_stiffness": float("nan")}, "bearing_stiffness"),
    ({"softened_zone": {"start_m": 5.0, "end_m": 25.0, "factor": 0.5}}, "end_m"),
    ({"softened_zone": {"start_m": 5.0, "end_m": 4.0, "factor": 0.5}}, "start_m < end_m"),
    ({"softened_zone": {"start_m": 5.0, "end_m": 6.0, "factor": 0.0}}, "factor"),
])
def test_bad_options_are_refused_by_name(options, message):
    with pytest.raises(ValueError, match=message):
        beam(**options)
    with pytest.raises(ValueError, match=message):
        PlateSpec(**PLATE, nx=12, ny=4, **options)


# =============================================================================================
# Plate
# =============================================================================================

PLATE = dict(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
             poisson_ratio=0.15, damping_ratio=0.02, n_modes=6)
D = PlateSpec(**PLATE, nx=12, ny=4).flexural_rigidity  # N·m


def plate(nx=24, ny=8, **options) -> PlateSpec:
    return PlateSpec(**PLATE, nx=nx, ny=ny, **options)


def test_plate_without_springs_is_todays_ss_free_plate():
    """k = 0 spelled out: identical matrices and frequencies; a spring of 1e-9·D/L moves them < 1e-9."""
    base = plate()
    fe0, fe1 = PlateFE(base), PlateFE(plate(support_rotational_stiffness=0.0, bearing_stiffness=None))
    for a, b in ((fe0.K, fe1.K), (fe0.M, fe1.M)):
        assert (a != b).nnz == 0
    assert cache_key(plate(support_rotational_stiffness=0.0)) == cache_key(base)
    f0 = base.build().frequencies_hz
    np.testing.assert_allclose(plate(support_rotational_stiffness=0.0).build().frequencies_hz, f0, rtol=1e-15)
    np.testing.assert_allclose(plate(support_rotational_stiffness=1e-9 * D / 12.0).build().frequencies_hz, f0, rtol=1e-9)


def test_plate_with_springs_and_no_poisson_is_the_spring_beam():
    """ν = 0 and free long edges: y-uniform modes are exact plate modes, the beam with EI = D W,
    k = k_r W (per metre × width), μ = ρh W. κ = k_r L/D (κ_v = k_v L³/D); the first two beam roots
    appear among the plate's frequencies to 1e-6 and 1e-5: the 24-element BFS mesh's own error,
    h⁴-convergent (6e-7 and 5e-6 at κ = 10)."""
    spec0 = PlateSpec(**{**PLATE, "poisson_ratio": 0.0, "width_m": 4.0}, nx=24, ny=2)
    cases = [({"support_rotational_stiffness": kappa * spec0.flexural_rigidity / 12.0}, equal_spring_roots(kappa, 2))
             for kappa in (4 / 3, 10.0)]
    cases.append(({"bearing_stiffness": 300.0 * spec0.flexural_rigidity / 12.0**3}, determinant_roots(0.0, 300.0, 2)))
    for options, roots in cases:
        spec = dataclasses.replace(spec0, **options)
        omega = spec.build().omegas
        scale = np.sqrt(spec.flexural_rigidity / spec.mass_per_area) / spec.length_m**2
        for lam, tol in zip(roots, (1e-6, 1e-5)):
            assert np.min(np.abs(omega / (lam**2 * scale) - 1)) < tol, options


def test_plate_frequencies_rise_with_rotational_stiffness_to_the_clamped_edge():
    ks = [0.0, 0.1 * D, D, 10 * D, 1e3 * D, 1e5 * D]
    f = np.array([plate(support_rotational_stiffness=k).build().frequencies_hz for k in ks])
    clamped = plate(support_rotational_stiffness=math.inf).build().frequencies_hz
    assert np.all(np.diff(f, axis=0) > 0) and np.all(f < clamped)
    np.testing.assert_allclose(f[-1], clamped, rtol=1e-4)
    assert clamped[0] > 2.0 * f[0, 0]  # the clamped slab's first mode: far above the pinned one


def test_plate_bearings_lower_the_frequencies_and_tend_to_the_rigid_case():
    rigid = plate().build().frequencies_hz
    f = np.array([plate(bearing_stiffness=kv).build().frequencies_hz for kv in (1e7, 1e8, 1e9, 1e10, 1e12)])
    assert np.all(f < rigid) and np.all(np.diff(f, axis=0) > 0)
    np.testing.assert_allclose(f[-1], rigid, rtol=1e-3)
    one_end = plate(bearing_stiffness=(1e8, None)).build().frequencies_hz
    assert np.all(f[1] < one_end) and np.all(one_end < rigid)


def test_plate_softened_zone():
    """Factor over the whole span: frequencies × √factor (1e-10, round-off; D scaled, mass not); factor 1: no
    change; a zone 4–8 m at 0.6 lowers f1 and raises the centre deflection under a centre load."""
    base = plate().build()
    whole = plate(softened_zone=SoftenedZone(0.0, 12.0, 0.49)).build()
    np.testing.assert_allclose(whole.frequencies_hz, 0.7 * base.frequencies_hz, rtol=1e-10)
    np.testing.assert_allclose(plate(softened_zone=SoftenedZone(3.1, 7.7, 1.0)).build().frequencies_hz,
                               base.frequencies_hz, rtol=1e-10)
    soft = plate(softened_zone={"start_m": 4.0, "end_m": 8.0, "factor": 0.6}).build()
    assert soft.frequencies_hz[0] < base.frequencies_hz[0]
    w = [m.static_influence_field(6.0, 4.0, "deflection", "exact")(np.array([6.0]), np.array([4.0]))[0]
         for m in (base, soft)]
    assert w[1] > w[0]


def test_plate_with_options_round_trips_through_arrays_and_keys_apart():
    spec = plate(nx=12, ny=4, bearing_stiffness=(2e8, 3e8), support_rotational_stiffness=[1e7, 2e7])
    assert spec.support_rotational_stiffness == (1e7, 2e7)  # a list is kept as a tuple (hashable)
    model = spec.build()
    again = PlateModel.from_arrays(spec, model.to_arrays())
    np.testing.assert_array_equal(again.frequencies_hz, model.frequencies_hz)
    field = model.static_influence_field(6.0, 4.0, "deflection", "exact")
    back = again.static_field_from_arrays(model.static_field_to_arrays(field))
    pts = np.linspace(0.0, 12.0, 9)
    np.testing.assert_array_equal(back(pts, np.full(9, 4.0)), field(pts, np.full(9, 4.0)))
    assert field(np.array([0.0]), np.array([4.0]))[0] > 0.0  # the bearing settles under the load
    keys = {cache_key(s) for s in (plate(nx=12, ny=4), spec, plate(nx=12, ny=4, bearing_stiffness=2e8),
                                   plate(nx=12, ny=4, support_rotational_stiffness=1e7),
                                   plate(nx=12, ny=4, softened_zone=SoftenedZone(1.0, 2.0, 0.5)),
                                   plate(nx=12, ny=4, softened_zone=SoftenedZone(1.0, 2.0, 0.6)))}
    assert len(keys) == 6


def test_specs_without_options_key_as_before():
    """The digests of two specs as the code before the options computed them: old disk entries stay valid."""
    assert cache_key(BeamSpec(length_m=20.0, flexural_rigidity_nm2=1.33e10, mass_per_length_kg_m=1e4, n_modes=6)) == (
        "00a9f404fd16dfbcffcdca81a0e32b6adfba77edc9d7508ae6f06a30f5e0a700")
    assert cache_key(PlateSpec(**PLATE, nx=12, ny=8)) == (
        "da0d87f529cdb1a5f232c82f2db41b28be26aaf1d24e6e44016bbe9c66750a33")


def test_spellings_of_one_support_give_one_spec():
    assert beam(bearing_stiffness=(math.inf, None)) == beam()
    assert beam(support_rotational_stiffness=[3e8, 3e8]) == beam(support_rotational_stiffness=3e8)
    assert beam(bearing_stiffness=[5e8, math.inf]).bearing_stiffness == (5e8, None)
    with pytest.raises(ValueError, match="start_m, end_m and factor"):
        beam(softened_zone={"start": 1.0, "end_m": 2.0, "factor": 0.5})
    with pytest.raises(ValueError, match="finite"):
        beam(softened_zone={"start_m": 1.0, "end_m": 2.0, "factor": math.inf})
