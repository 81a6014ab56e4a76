"""The whole-crossing method's exact GCV trace against dense linear algebra.

* :func:`core.identification._kernels.banded_inverse_band` (the band of ``N⁻¹`` from ``N``'s banded Cholesky
  factor) against ``np.linalg.inv`` on random symmetric positive definite band matrices, bandwidths
  0 to 11, and on a badly conditioned second-difference matrix;
* :func:`core.identification._kernels.csr_hat_trace` against ``trace(M N⁻¹ Mᵀ)``, rows within the band and wider;
* the trace the GCV search scores on real crossing problems (one axle, the 3-axle truck with its
  tandem's group-sharing form, two vehicles), against the dense ``trace(A inv(N) Aᵀ)``.
"""
import numpy as np
import pytest
import scipy.linalg

from core import SolverSettings, Station, simulate
from core.identification import _kernels
from core.bridge.plate import PlateSpec
from core.identification import IdentificationSettings, NoiseSpec, identify, measurements_from_simulation
from core.identification import crossing
from core.vehicles.kinematics import axle_paths
from core.vehicles.roughness import RoughnessSpec
from core.studies.accuracy import calibration_truck
from core.vehicles.vehicle import SDOFVehicle


def _dense(ab: np.ndarray) -> np.ndarray:
    """The symmetric matrix of an upper band in LAPACK's layout (``ab[kd + i − j, j] = M[i, j]``)."""
    kd, n = ab.shape[0] - 1, ab.shape[1]
    M = np.zeros((n, n))
    for d in range(kd + 1):
        j = np.arange(d, n)
        M[j - d, j] = ab[kd - d, d:]
        M[j, j - d] = ab[kd - d, d:]
    return M


def _random_band(rng, n: int, kd: int) -> np.ndarray:
    """Upper band of a random symmetric positive definite matrix (diagonally dominant, cond ~ 10)."""
    ab = np.zeros((kd + 1, n))
    for d in range(1, kd + 1):
        ab[kd - d, d:] = rng.normal(size=n - d)
    M = _dense(ab)
    ab[kd] = np.sum(np.abs(M), axis=1) + rng.uniform(0.1, 1.0, size=n)
    return ab


def _band_of(Z: np.ndarray, kd: int) -> np.ndarray:
    """Upper band of a dense matrix in LAPACK's layout."""
    n = Z.shape[0]
    out = np.zeros((kd + 1, n))
    for d in range(kd + 1):
        out[kd - d, d:] = np.diagonal(Z, d)
    return out


def _rows_of(Z: np.ndarray, kd: int) -> np.ndarray:
    """``out[i, c] = Z[i, i + c]`` (NaN beyond the last column): :func:`banded_inverse_band`'s layout."""
    n = Z.shape[0]
    out = np.full((n, kd + 1), np.nan)
    for c in range(kd + 1):
        out[:n - c, c] = np.diagonal(Z, c)
    return out


def _inverse_band(ab: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cb = ab.copy()
    assert _kernels.banded_cholesky(cb) == 0
    zr = np.full((ab.shape[1], ab.shape[0]), np.nan)  # every entry inside the matrix must be written
    _kernels.banded_inverse_band(cb, zr)
    return cb, zr


@pytest.mark.parametrize("n, kd", [(1, 0), (9, 0), (2, 1), (40, 1), (40, 2), (60, 3), (80, 7), (30, 11), (12, 11)])  # the last: a full matrix
def test_band_of_the_inverse_matches_the_dense_inverse(n, kd):
    rng = np.random.default_rng(100 * n + kd)
    ab = _random_band(rng, n, kd)
    _, zr = _inverse_band(ab)
    expected = _rows_of(np.linalg.inv(_dense(ab)), kd)
    inside = np.isfinite(expected)
    assert np.all(np.isfinite(zr[inside]))
    assert np.max(np.abs(zr - expected)[inside]) <= 1e-12 * np.max(np.abs(expected[inside]))


def test_band_of_the_inverse_of_an_ill_conditioned_matrix():
    # DᵀD of second differences plus a small ridge (the crossing's smoothness term alone): cond ≈ 1.6e5
    n = 200
    D = np.diff(np.eye(n), n=2, axis=0)
    N = D.T @ D + 1e-4 * np.eye(n)
    _, zr = _inverse_band(_band_of(N, 2))
    expected = _rows_of(np.linalg.inv(N), 2)
    inside = np.isfinite(expected)
    rel = np.abs(zr - expected)[inside] / np.max(np.abs(expected[inside]))
    assert np.max(rel) <= 1e-10, np.max(rel)


def test_trace_of_rows_within_and_beyond_the_band():
    rng = np.random.default_rng(5)
    n, kd = 50, 3
    ab = _random_band(rng, n, kd)
    cb, zr = _inverse_band(ab)
    rows = [[0, 1, 3], [10], [20, 23], [7, 30], [0, 49], [48, 49], [12, 13, 14, 15]]  # 2 rows span > kd
    indptr = np.concatenate([[0], np.cumsum([len(r) for r in rows])])
    indices = np.concatenate(rows)
    data = rng.normal(size=indices.size)
    M = np.zeros((len(rows), n))
    M[np.repeat(np.arange(len(rows)), np.diff(indptr)), indices] = data
    expected = np.trace(M @ np.linalg.solve(_dense(ab), M.T))
    work = np.zeros(n)
    trace, outside = _kernels.csr_hat_trace(cb, zr, indptr, indices, data, work)
    assert outside == 2
    assert trace == pytest.approx(expected, rel=1e-12)
    assert not np.any(work)  # left as zeros for the next call
    assert crossing._rows_outside_band(crossing._Rows(indptr, indices, data, n), kd) == 2


STATIONS = [Station("S1", 3.2, 2.0), Station("S2", 6.0, 2.0), Station("S4", 3.2, 4.0), Station("S5", 6.0, 4.0)]


@pytest.fixture(scope="module")
def slab():
    return PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                     poisson_ratio=0.15, damping_ratio=0.02, n_modes=12, nx=24, ny=16).build()


def _sdof(y_m: float, start_m: float) -> SDOFVehicle:
    return SDOFVehicle(mass_kg=5000.0, stiffness_n_m=1e6, damping_ns_m=500.0, speed_m_s=10.0, lateral_position_m=y_m,
                       start_position_m=start_m)


CASES = {
    "one axle": ([_sdof(2.0, -2.0)], ("S5",), 0.02),
    "3-axle truck": ([calibration_truck(speed_m_s=20.0)], ("S1", "S2", "S4", "S5"), 0.02),
    "two vehicles": ([_sdof(1.0, -2.0), _sdof(6.0, -6.0)], ("S4", "S5"), 0.05),
}


@pytest.mark.parametrize("name", list(CASES))
def test_gcv_trace_is_the_dense_trace_on_crossing_problems(slab, monkeypatch, name):
    vehicles, stations, noise = CASES[name]
    res = simulate(slab, vehicles, RoughnessSpec(phi0_m3=64e-6, seed=3), STATIONS, SolverSettings(time_step_s=0.002))
    s = IdentificationSettings(stations=stations, method="crossing", noise=NoiseSpec(level=noise, seed=3))
    scored = []
    original = crossing._Normal.scores

    def recording(self, alpha, beta, want_trace=False):
        out = original(self, alpha, beta, want_trace)
        scored.append((self, alpha, beta, out[2]))
        return out

    monkeypatch.setattr(crossing._Normal, "scores", recording)
    identify(slab, STATIONS, measurements_from_simulation(res, s), axle_paths(vehicles, res.time_s), s)
    normals = list(dict.fromkeys(e[0] for e in scored))  # one per influence model the records chose between
    checked = 0
    for normal in normals:
        searched = [e for e in scored if e[0] is normal]
        assert len(searched) >= 5  # the coarse walk (its start and both neighbours) and the fine walk (two more)
        for alpha in np.logspace(-8, 16, 13):  # and the whole coarse grid, which the walks do not all score
            normal.scores(alpha, searched[0][2], want_trace=True)
        mine = [e for e in scored if e[0] is normal]
        assert normal.rows_outside_band == 0  # every data row fits the band: no row solved apart
        rows = normal.sys.A
        index = normal.sys.index
        step_of = np.empty(normal.n, dtype=int)
        step_of[index[index >= 0]] = np.nonzero(index >= 0)[0]
        starts = rows.indptr[:-1]
        first = np.repeat(step_of[rows.indices[starts]], np.diff(rows.indptr))
        assert np.array_equal(step_of[rows.indices], first)  # each row: the unknowns of one time step
        A = np.zeros((rows.indptr.size - 1, normal.n))
        A[np.repeat(np.arange(A.shape[0]), np.diff(rows.indptr)), rows.indices] = rows.data
        if name == "3-axle truck":
            assert normal.band >= 5 and len(normal.sys.pairs) == 6  # three axles per step, tandem shared form
        for alpha, beta, trace in {(e[1], e[2]): e[1:] for e in mine}.values():  # each α scored
            ab = normal._ab_data + alpha * normal._ab_smooth
            ab[-1] += beta
            N = _dense(ab)
            expected = np.trace(A @ scipy.linalg.cho_solve(scipy.linalg.cho_factor(N), A.T))
            low, high = (scipy.linalg.eigvals_banded(ab, select="i", select_range=(k, k))[0] for k in (0, normal.n - 1))
            if low > 1e-8 * high:
                # Both sides carry round-off of order cond(N)·ε: at cond ≤ 1e8 (every α of the fine walk, the
                # coarse scan up to 1e6–1e8) far below 1e-10.
                assert trace == pytest.approx(expected, rel=1e-10), (name, alpha, high / low)
                checked += 1
            else:  # the coarse scan's largest α (smoothing has taken over): N is numerically singular
                assert 0.0 < trace < A.shape[0]
    assert checked >= 12
