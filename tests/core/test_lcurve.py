"""The L-curve rule's corner (``lcurve_corner``): where it is on curves of known shape, and that
round-off cannot move it.

The rule's constants were chosen on presets with noise seeds 1–3; the cases here use seeds 7 and 8.
"""
from dataclasses import replace

import numpy as np
import pytest

from benchmarks.lcurve_corner import recorded_lcurves
from core import presets
from core.bridge.cache import modal_model
from core.cases.case import identify_simulated, run_case
from core.identification import NoiseSpec
from core.identification.per_step import lcurve_corner


def _legs(corner_at: int, n: int = 41, wiggle: float = 0.0, seed: int = 0):
    """An L of two straight legs in log-log, its corner at grid point ``corner_at``, with stationary
    tails (the norms stop changing where λ is far off the spectrum) carrying round-off ``wiggle``."""
    grid = np.logspace(-10, 10, n)
    t = np.arange(n, dtype=float)
    k = corner_at
    lo, hi = max(k - 8, 0), min(k + 8, n - 1)  # the curve moves only between lo and hi
    s = np.clip(t, lo, hi)
    rho = np.where(s < k, 0.0, s - k)  # flat residual, then growing
    eta = np.where(s < k, k - s, 0.0)  # shrinking solution norm, then flat
    rng = np.random.default_rng(seed)
    rho = rho + wiggle * rng.standard_normal(n)
    eta = eta + wiggle * rng.standard_normal(n)
    return grid, np.exp(2 * (rho + 3.0)), np.exp(2 * (eta + 5.0))


@pytest.mark.parametrize("k", [12, 20, 27])
def test_corner_of_an_l_is_found_and_its_flat_tails_ignored(k):
    grid, res2, sol2 = _legs(k)
    assert lcurve_corner(grid, res2, sol2) == grid[k]
    # Round-off in the stationary tails (1e-13 in the log norms): differences there are noise over
    # noise, which a derivative rule takes for an enormous curvature. Not this one.
    for seed in range(5):
        assert lcurve_corner(*_legs(k, wiggle=1e-13, seed=seed)) == grid[k]


def test_no_corner_and_ties():
    grid = np.logspace(-6, 6, 25)
    flat = np.full(grid.size, 2.0)
    assert lcurve_corner(grid, flat, flat) == grid[12]  # nothing moves: the middle of the grid
    line = np.exp(np.linspace(0.0, 5.0, grid.size))
    assert lcurve_corner(grid, line, 1.0 / line) == grid[12]  # a straight line: no point bends more
    # Two corners of the same curvature (a staircase): the larger λ, the more regularised.
    rho = np.array([0, 0, 0, 1, 2, 2, 2, 3, 4], dtype=float)
    eta = np.array([4, 3, 2, 2, 2, 1, 0, 0, 0], dtype=float)
    g = np.logspace(-4, 4, 9)
    assert lcurve_corner(g, np.exp(2 * rho), np.exp(2 * eta)) == g[6]


def _naive_corner(grid, res2, sol2):
    """The rule before: finite-difference curvature in log λ, largest value inside the grid's ends."""
    rho, eta, t = 0.5 * np.log(res2), 0.5 * np.log(sol2), np.log(grid)
    d_rho, d_eta = np.gradient(rho, t), np.gradient(eta, t)
    dd_rho, dd_eta = np.gradient(d_rho, t), np.gradient(d_eta, t)
    k = (d_rho * dd_eta - dd_rho * d_eta) / np.maximum((d_rho**2 + d_eta**2) ** 1.5, 1e-300)
    return grid[2:-2][int(np.argmax(k[2:-2]))]


@pytest.fixture(scope="module")
def lcurves():
    """The L-curves (grid, squared residual, squared solution norm) the per-step and whole-crossing
    methods draw on presets (24×16 mesh), noise 1–10 %, seeds 7 and 8, exactly as they compute them
    (recorded by the L-curve benchmark's hook)."""
    with recorded_lcurves() as captured:
        for name in ("baseline", "station-S1", "speed-20", "road-poor", "two-vehicles-two-lanes"):
            data = presets.preset(name)
            data["bridge"]["mesh"] = {"nx": 24, "ny": 16}
            case = presets.case_from_dict(data)
            bridge = modal_model(case.bridge, cache_dir=False)
            res = run_case(replace(case, identification=None), cache_dir=False)
            methods = ("crossing",) if len(case.vehicles) > 1 else ("paper", "crossing")
            for method in methods:
                for level in (0.01, 0.05, 0.1):
                    for seed in (7, 8):
                        ident = replace(case.identification, method=method, regularization="lcurve",
                                        noise=NoiseSpec(level=level, seed=seed))
                        identify_simulated(bridge, replace(case, identification=ident), res, cache_dir=False)
    return captured


def _worst_shift_in_steps(corner, grid, res2, sol2, rel: float, draws: int = 10) -> float:
    rng = np.random.default_rng(0)
    step = np.log(grid[1] / grid[0])
    lam = corner(grid, res2, sol2)
    return max(abs(np.log(corner(grid, res2 * (1 + rel * rng.standard_normal(res2.shape)),
                                 sol2 * (1 + rel * rng.standard_normal(sol2.shape))) / lam)) / step
               for _ in range(draws))


def test_round_off_does_not_move_the_corner_on_presets(lcurves):
    assert len(lcurves) == 4 * 2 * 6 + 6  # every identification drew exactly one L-curve
    shifts = [_worst_shift_in_steps(lcurve_corner, *c, rel=1e-12) for c in lcurves]
    assert max(shifts) <= 1.0 + 1e-9, shifts
    # These are cases where it matters: the finite-difference rule moved by more than a grid step on
    # most of them, perturbed the same way (the tails' round-off decided its maximum).
    naive = [_worst_shift_in_steps(_naive_corner, *c, rel=1e-12) for c in lcurves]
    assert sum(s > 1.0 for s in naive) > len(lcurves) // 2
    # The margin: ten thousand times more than round-off still does not move it.
    assert max(_worst_shift_in_steps(lcurve_corner, *c, rel=1e-8, draws=3) for c in lcurves) <= 1.0 + 1e-9
