"""The compiled regularisation searches choose what the plain computations they replaced choose.

* the per-step method's GCV/L-curve sums (:func:`core.identification._kernels.tikhonov_filter_sums`) against the
  filter-factor formulas written out in numpy;
* the whole-crossing method's GCV search, which walks downhill on the coarse grid (from its middle)
  and then on the fine grid (from the coarse best) instead of scoring all 13 + 17 grid points: the
  same α as the full scans on records of several noise levels, road seeds and responses (a 24 × 16
  slab, identified with the simulating model; ``benchmarks/crossing_gcv_valleys.py`` checks the
  coarse walk on every preset and on field-realistic cases).
"""
from dataclasses import replace

import numpy as np
import pytest

from core import SolverSettings, Station, simulate
from core.identification import _kernels
from core.bridge.plate import PlateSpec
from core.identification import IdentificationSettings, NoiseSpec, identify, measurements_from_simulation
from core.identification import crossing
from core.vehicles.kinematics import axle_paths
from core.vehicles.roughness import RoughnessSpec
from core.vehicles.vehicle import SDOFVehicle

STATIONS = [Station("S2", 6.0, 2.0), Station("S5", 6.0, 4.0)]


def test_filter_sums_match_the_formulas():
    rng = np.random.default_rng(8)
    sv = np.abs(rng.normal(size=300)) * rng.choice([0.0, 1.0], size=300, p=[0.2, 0.8])
    beta = rng.normal(size=300)
    grid = np.logspace(-10, 1, 23)
    res, sol, fsum = np.empty(23), np.empty(23), np.empty(23)
    inv = np.divide(1.0, sv, out=np.zeros(300), where=sv > 0)
    _kernels.tikhonov_filter_sums(sv**2, beta, inv, grid, res, sol, fsum)
    f = sv[None, :] ** 2 / (sv[None, :] ** 2 + grid[:, None])  # 0 where σ = 0
    np.testing.assert_allclose(res, np.sum(((1 - f) * beta) ** 2, axis=1), rtol=1e-12)
    np.testing.assert_allclose(sol, np.sum((f * beta * inv) ** 2, axis=1), rtol=1e-12)
    np.testing.assert_allclose(fsum, np.sum(f, axis=1), rtol=1e-12)


@pytest.mark.parametrize("values, expected", [
    ([5, 4, 3, 2, 1, 2, 3], 4),       # minimum right of the start
    ([1, 2, 3, 4, 5, 6, 7], 0),       # left end
    ([3, 3, 3, 3, 3, 3, 3], 0),       # flat: the lowest index, as argmin
    ([9, 1, 5, 7, 6, 0, 8], 1),       # two valleys: a local minimum downhill from the start, not the global one
])
def test_downhill_walk(values, expected):
    calls = []

    def score(i):
        calls.append(i)
        return float(values[i])

    assert crossing._downhill(score, len(values), 3) == expected
    assert len(calls) == len(set(calls))  # each point scored once


@pytest.fixture(scope="module")
def slab():
    return PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                     poisson_ratio=0.15, damping_ratio=0.02, n_modes=12, nx=24, ny=16).build()


def test_walks_find_the_full_scans_minimum(slab, monkeypatch):
    full = []

    def whole_grid(score, n, start):  # the search it replaced: every grid point, argmin
        values = [score(i) for i in range(n)]
        full.append(int(np.argmin(values)))
        return full[-1]

    vehicle = SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0,
                          lateral_position_m=3.0, start_position_m=-2.0)
    checked = 0
    for seed in (11, 12):
        res = simulate(slab, [vehicle], RoughnessSpec(phi0_m3=64e-6, seed=seed), STATIONS,
                       SolverSettings(time_step_s=0.002))
        paths = axle_paths([vehicle], res.time_s)
        for response in ("deflection", "strain"):
            for level in (0.0, 0.02, 0.1):
                s = IdentificationSettings(stations=("S2", "S5"), method="crossing", response=response,
                                           noise=NoiseSpec(level=level, seed=seed))
                meas = measurements_from_simulation(res, s)
                walked = identify(slab, STATIONS, meas, paths, s).regularization.value
                with monkeypatch.context() as m:
                    m.setattr(crossing, "_downhill", whole_grid)
                    scanned = identify(slab, STATIONS, meas, paths, s).regularization.value
                assert walked == scanned, (seed, response, level)
                checked += 1
    assert checked == 12
