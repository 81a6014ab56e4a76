"""Lateral position of each vehicle from the transverse distribution of the responses.

A line of strain gauges across mid-span (G1..G7 of the default installation) sees an axle at
lateral position ``y`` through the transverse shape of the gauges' influence surfaces: the gauge
under a wheel line responds most, its neighbours less. With the vehicles' axle paths along ``x``
known (from detectors or from the records, :mod:`core.wim.axles`), the gauges' records of one event
are fitted by the model's quasi-static response

    R_s(t) ≈ Σ_k Σ_a W_ka · h_s(x_ka(t), y_k),    h_s(x, y) = ½ [IS_s(x, y − T/2) + IS_s(x, y + T/2)]

(``IS_s`` the static influence surface of gauge ``s``, averaged over the tyre patch; ``T`` the
wheels' track; ``W_ka`` the static load of axle ``a`` of vehicle ``k``), by least squares over the
lateral positions ``y_k`` with the axle loads as free linear unknowns (variable projection: for a
trial ``y`` the loads are the linear least-squares solution, and the misfit left is minimised over
``y``). Each axle's load may change linearly while it crosses (:data:`LOAD_KNOT_S`): with
constant loads, two trucks side by side that bounce differently put one of them 0.22 m off on
the default slab (average road); with the trend, 0.03 m, and alone as well as before (0.024 m RMS
over 40 trucks). The loads are a by-product (the static-weight estimate that tells cars from trucks), not
the weighing: that is the identification's job.

Both sides are smoothed by a moving average over one period of the model's first mode, applied
twice (a triangular window, whose response vanishes at the first frequency and its multiples and
falls as (f₁/f)² between them), then kept every quarter period: the quasi-static response lives
below f₁, while the bridge's vibration, nearly uniform across the width, would blur the
transverse shape. Each vehicle's ``y`` is searched on a 0.2 m grid within its lane's band, then
refined by a bounded scalar search to 5 mm, vehicle by vehicle (two sweeps: the vehicles of one
event share the gauges).

The influence surfaces are tabulated once per model and station set on a grid of the deck
(:class:`ResponseTables`, 2 cm along the span, 5 cm across) and interpolated bilinearly. The
smoothing, the interpolation along x and the load bases are linear in the tables' values, so each
vehicle's smoothed columns at a trial ``y`` are one sparse product of a design folded once per
vehicle with the tables' line at ``y`` (the same numbers to rounding, about 2.4 times faster than
smoothing the columns at every trial).
"""
from __future__ import annotations

import collections
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs
from scipy.ndimage import uniform_filter1d
from scipy.optimize import minimize_scalar

from ..responses.influence import influence_matrix, influence_surface
from ..vehicles.contact import DEFAULT_PATCH

#: Knots of each axle's load history in the fit (s): piecewise linear between them while it is on
#: the span, which for a crossing of a second or less is a linear trend (None: constant loads).
LOAD_KNOT_S = 1.0
#: Grid step (m) of the coarse search over y, and the tolerance (m) of its refinement.
Y_GRID_M, Y_TOL_M = 0.2, 0.005

_TABLES: "collections.OrderedDict[tuple, ResponseTables]" = collections.OrderedDict()
_TABLES_LOCK = threading.Lock()
_TABLES_SIZE = 8


@dataclass(frozen=True, eq=False)
class ResponseTables:
    """Static influence values of some stations on a regular grid of the deck.

    Attributes
    ----------
    stations : tuple of str
        Station names, in the order of the last axis of :meth:`wheel` and :meth:`axle`.
    x_m, y_m : ndarray
        Grid along and across the span (m); a beam has ``y_m == [0]``.
    values : ndarray (ny, n_stations, nx)
        Response per newton at each grid point (1/N for strain, m/N for deflection).
    length_m, width_m : float
    """

    stations: tuple[str, ...]
    x_m: np.ndarray
    y_m: np.ndarray
    values: np.ndarray
    length_m: float
    width_m: float

    def locate(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where points ``x`` (any shape) fall in the grid: the mask of those on the span
        (``0 < x < L``), and for those (in C order) the cell index and the fraction across it (n_on, 1)."""
        x = np.asarray(x, dtype=float)
        on = (x > 0.0) & (x < self.length_m)
        f = (x[on] - self.x_m[0]) / (self.x_m[1] - self.x_m[0])
        i = np.clip(np.floor(f).astype(np.int64), 0, self.x_m.size - 2)
        return on, i, (f - i)[:, None]

    def line(self, y: float, derivative: bool = False) -> np.ndarray | None:
        """The grid's values along the line ``y`` (n_s, nx), interpolated (or their derivative in
        ``y``, per m); None off the deck."""
        if self.y_m.size == 1:
            return np.zeros_like(self.values[0]) if derivative else self.values[0]
        if not (0.0 <= y <= self.width_m):
            return None
        dy = self.y_m[1] - self.y_m[0]
        f = (y - self.y_m[0]) / dy
        i = min(max(int(math.floor(f)), 0), self.y_m.size - 2)
        if derivative:
            return (self.values[i + 1] - self.values[i]) / dy
        f -= i
        return self.values[i] * (1.0 - f) + self.values[i + 1] * f

    def wheel_offsets(self, track_m: float | None) -> tuple[tuple[float, float], ...]:
        """(lateral offset from the axle's centre, share of its load) of each wheel of an axle."""
        if not track_m or self.width_m <= 0.0:
            return ((0.0, 1.0),)
        return ((-0.5 * track_m, 0.5), (0.5 * track_m, 0.5))

    def wheel(self, x, y: float) -> np.ndarray:
        """Response per newton of a wheel load at ``x`` (n_t,) and lateral position ``y``: (n_t, n_s).

        Zero off the span (``x ≤ 0`` or ``x ≥ L``) and off the deck across (``y`` outside 0..W)."""
        return self.columns(np.reshape(x, (-1, 1)), y, None)[:, :, 0].T

    def axle(self, x, y: float, track_m: float | None) -> np.ndarray:
        """Response per newton of an axle centred at ``y`` whose load its two wheels (``track_m``
        apart; None: one wheel) share equally: (n_t, n_s)."""
        return self.columns(np.reshape(x, (-1, 1)), y, track_m)[:, :, 0].T

    def columns(self, positions_x_m: np.ndarray, y: float, track_m: float | None, located=None,
                derivatives: bool = False):
        """One vehicle's influence columns, station-major: (n_s, n_t, n_axles) for its axles' x
        (n_t, n_axles) at ``y`` (``located``: :meth:`locate` of the positions, when the caller
        keeps it). With ``derivatives`` also their derivatives in x and in y (per m), alike in shape."""
        pos = np.asarray(positions_x_m, dtype=float)
        if located is None:
            located = self.locate(pos)
        on, i, f = located
        out = [np.zeros((len(self.stations),) + pos.shape) for _ in range(3 if derivatives else 1)]
        rows = np.flatnonzero(on.any(axis=1))
        if rows.size == 0:
            return tuple(out) if derivatives else out[0]
        # only the samples where some axle is on the span; there every point, those off it times 0
        band = slice(int(rows[0]), int(rows[-1]) + 1)
        full_i = np.zeros(pos.shape, dtype=np.int64)
        full_f = np.zeros(pos.shape)
        full_i[on], full_f[on] = i, f[:, 0]
        i, mask = full_i[band], on[band].astype(float)
        f_on = full_f[band] * mask
        dx = self.x_m[1] - self.x_m[0]
        for offset, share in self.wheel_offsets(track_m if self.width_m > 0.0 else None):
            line = self.line(y + offset)
            if line is None:
                continue
            lo, hi = np.take(line, i, axis=1), np.take(line, i + 1, axis=1)
            out[0][:, band] += share * (lo * mask + (hi - lo) * f_on)
            if derivatives:
                out[1][:, band] += (share / dx) * ((hi - lo) * mask)
                slope = self.line(y + offset, derivative=True)
                s_lo, s_hi = np.take(slope, i, axis=1), np.take(slope, i + 1, axis=1)
                out[2][:, band] += share * (s_lo * mask + (s_hi - s_lo) * f_on)
        return tuple(out) if derivatives else out[0]


def influence_kind(model) -> str:
    """The influence surfaces used: static where the model has a stiffness (plate, beam), else modal."""
    return "static" if model.has_static_stiffness else "modal"


def response_tables(model, stations: Sequence, response: str = "strain", contact_patch=DEFAULT_PATCH,
                    dx_m: float = 0.02, dy_m: float = 0.05) -> ResponseTables:
    """The stations' influence surfaces tabulated on the deck (cached per model and station set).

    Parameters
    ----------
    model : ModalModel
        The identification model (not the truth).
    stations : sequence of Station
    response : {"strain", "deflection"}
    contact_patch : ContactPatch or None
        The tyre patch the strain surfaces are averaged over (as the identification assumes).
    dx_m, dy_m : float
        Grid steps along and across the span (m).
    """
    method = influence_kind(model)
    content = model.influence_cache_key() if method == "static" else None
    key = (content if content is not None else id(model), tuple(stations), response, method, contact_patch,
           float(dx_m), float(dy_m))
    with _TABLES_LOCK:
        hit = _TABLES.get(key)
        if hit is not None and (content is not None or hit[0] is model):
            _TABLES.move_to_end(key)
            return hit[1]
    length, width = float(model.length_m), float(model.width_m)
    xg = np.linspace(0.0, length, int(round(length / dx_m)) + 1)
    yg = np.zeros(1) if width <= 0.0 else np.linspace(0.0, width, int(round(width / dy_m)) + 1)
    surfaces = [influence_surface(model, s, response=response, method=method, contact_patch=contact_patch)
                for s in stations]
    X, Y = np.meshgrid(xg, yg, indexing="ij")
    values = influence_matrix(surfaces, X.ravel(), Y.ravel() if width > 0.0 else None)
    values = np.ascontiguousarray(values.reshape(xg.size, yg.size, len(surfaces)).transpose(1, 2, 0))
    tables = ResponseTables(stations=tuple(s.name for s in stations), x_m=xg, y_m=yg, values=values,
                            length_m=length, width_m=width)
    with _TABLES_LOCK:
        _TABLES[key] = (model, tables)
        while len(_TABLES) > _TABLES_SIZE:
            _TABLES.popitem(last=False)
    return tables


def period_average(samples: np.ndarray, width: int) -> np.ndarray:
    """Moving average over ``width`` samples along the first axis, applied twice (centred, zero
    outside): a triangular window of ``2·width − 1`` samples. ``width ≤ 1``: unchanged."""
    samples = np.asarray(samples, dtype=float)
    if width <= 1:
        return samples
    once = uniform_filter1d(samples, width, axis=0, mode="constant")
    return uniform_filter1d(once, width, axis=0, mode="constant")


def lane_bands(lanes_y_m: Sequence[float], width_m: float, margin_m: float = 0.5) -> list[tuple[float, float]]:
    """The band of y each lane's vehicles are searched in: halfway to the neighbouring lanes' centres
    (the deck's edges for the outer lanes), widened by ``margin_m``."""
    ys = np.asarray(lanes_y_m, dtype=float)
    order = np.argsort(ys)
    bands = [(0.0, 0.0)] * ys.size
    for rank, i in enumerate(order):
        lo = 0.0 if rank == 0 else 0.5 * (ys[order[rank - 1]] + ys[i])
        hi = width_m if rank == ys.size - 1 else 0.5 * (ys[order[rank + 1]] + ys[i])
        bands[i] = (lo - margin_m, hi + margin_m)
    return bands


@dataclass(frozen=True)
class LateralFit:
    """The lateral fit of one event.

    Attributes
    ----------
    lateral_position_m : ndarray (n_vehicles,)
        Each vehicle's centre line (m across the deck).
    axle_loads_n : tuple of ndarray
        Each vehicle's static axle loads of the fit (N): an estimate for telling cars from trucks.
    residual_percent : float
        RMS misfit of the smoothed records, % of their RMS.
    """

    lateral_position_m: np.ndarray
    axle_loads_n: tuple[np.ndarray, ...]
    residual_percent: float

    @property
    def gross_weights_n(self) -> np.ndarray:
        return np.array([float(np.sum(w)) for w in self.axle_loads_n])


class _StaticFit:
    """Variable projection over the vehicles' y: smoothed records against smoothed columns.

    With ``knot`` (samples) each axle's load is piecewise linear in time between knots that far
    apart while it is on the span, otherwise constant."""

    def __init__(self, records, tables, positions, track_m, width, knot: int | None = None):
        self.tables, self.track, self.width = tables, track_m, max(1, int(width))
        self.step = max(1, self.width // 4)
        self.b = self.smooth(records).ravel()
        self.n_out, self.n_s = -(-records.shape[0] // self.step), records.shape[1]
        self.btb = float(self.b @ self.b)
        self.cache: dict[tuple[int, float], tuple[int, np.ndarray]] = {}
        self.gram: dict[tuple, np.ndarray] = {}
        self.rhs: dict[tuple, np.ndarray] = {}
        # each vehicle's columns are zero but while it is on the span: only that band (and the
        # smoothing's reach either side, from a multiple of the step) is computed
        self.bands, self.positions, self.located, self.bases = [], [], [], []
        for p in positions:
            p = np.asarray(p, dtype=float)
            on = tables.locate(p)[0]
            rows = np.flatnonzero(on.any(axis=1))
            lo = 0 if rows.size == 0 else max(0, int(rows[0]) - 2 * self.width)
            lo -= lo % self.step
            hi = p.shape[0] if rows.size == 0 else min(p.shape[0], int(rows[-1]) + 2 * self.width + 1)
            self.bands.append((lo, hi))
            self.positions.append(p[lo:hi])
            self.located.append(tables.locate(p[lo:hi]))
            self.bases.append([self._basis(on[:, a], knot)[lo:hi] for a in range(on.shape[1])])
        self.designs = [self._design(k) for k in range(len(self.bands))]
        self.edges = np.concatenate([[0], np.cumsum([d[3] for d in self.designs])]).astype(np.int64)

    def _smoothing(self, n_band: int, n_o: int, used: np.ndarray):
        """The matrix (n_o, n_band) of :meth:`smooth` on a band of ``n_band`` samples (zero outside
        it), its output rows cut at ``n_o``, sparse; exact in the columns ``used`` (the others are
        not needed): the shifted impulse response, and near either edge (where the first pass's
        zeros beyond the band change the second) the filter applied to impulses there."""
        from scipy.sparse import csc_matrix

        reach = 2 * self.width  # the two passes' reach either side of a sample
        impulse = np.zeros(2 * reach + 1)
        impulse[reach] = 1.0
        taps = period_average(impulse, self.width)
        used = np.asarray(used, dtype=np.int64)
        near = (used <= self.width) | (used >= n_band - 1 - self.width)
        inner = used[~near]
        o = np.arange(n_o)
        lag = (o * self.step)[:, None] - inner[None, :] + reach  # (n_o, n_inner)
        keep = (lag >= 0) & (lag < taps.size)
        rows, cols = np.nonzero(keep)
        parts = [(taps[lag[rows, cols]], o[rows], inner[cols])]
        if near.any():
            edge = used[near]
            impulses = np.zeros((n_band, edge.size))
            impulses[edge, np.arange(edge.size)] = 1.0
            block = self.smooth(impulses)[:n_o]
            r, c = np.nonzero(block)
            parts.append((block[r, c], r, edge[c]))
        vals, r, c = (np.concatenate(x) for x in zip(*parts))
        return csc_matrix((vals, (r, c)), shape=(n_o, n_band))

    def _design(self, k: int) -> tuple[slice, object, int, int]:
        """Vehicle ``k``'s smoothed, subsampled design as a linear map of the tables' values along a
        line: ``(grid columns used, D, n_o, n_c)`` with ``D`` sparse (n_o·n_c, n_x_used) such that the
        block at ``y`` is ``D @ line(y)ᵀ`` (n_o·n_c, n_s), rows (output sample, column).

        The smoothing is linear and the interpolation along x linear in the tables' values, so
        smoothing the columns at every trial ``y`` (what :meth:`block` used to do) is the same as
        this product, up to rounding: the axles' paths, load bases and the smoothing are folded
        into ``D`` once per vehicle."""
        from scipy.sparse import coo_matrix, csr_matrix

        on, i, f = self.located[k]
        n_band = on.shape[0]
        first = self.bands[k][0] // self.step
        n_o = min(-(-n_band // self.step), max(0, self.n_out - first))
        n_c = sum(basis.shape[1] for basis in self.bases[k])
        if not on.any() or n_o == 0:
            return slice(0, 0), csr_matrix((n_o * n_c, 0)), n_o, n_c
        full_i = np.zeros(on.shape, dtype=np.int64)
        full_f = np.zeros(on.shape)
        full_i[on], full_f[on] = i, f[:, 0]
        j_lo, j_hi = int(i.min()), int(i.max()) + 2
        n_j = j_hi - j_lo
        S = self._smoothing(n_band, n_o, np.flatnonzero(on.any(axis=1)))
        rows, cols, vals, c0 = [], [], [], 0
        for a, basis in enumerate(self.bases[k]):
            t = np.flatnonzero(on[:, a])
            j = full_i[t, a] - j_lo
            fr = full_f[t, a]
            for c in range(basis.shape[1]):
                w = basis[t, c]
                rows += [t, t]
                cols += [(c0 + c) * n_j + j, (c0 + c) * n_j + j + 1]
                vals += [w * (1.0 - fr), w * fr]
            c0 += basis.shape[1]
        E = csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_band, n_c * n_j))
        P = coo_matrix(S @ E)  # (n_o, n_c·n_j): output sample, (column, grid point)
        D = csr_matrix((P.data, (P.row * n_c + P.col // n_j, P.col % n_j)), shape=(n_o * n_c, n_j))
        return slice(j_lo, j_hi), D, n_o, n_c

    def _line(self, y: float) -> np.ndarray:
        """The tables' values along ``y`` as an axle there sees them: its wheels' lines, weighted by
        their shares (n_s, n_x); zero for a wheel off the deck."""
        out = np.zeros_like(self.tables.values[0])
        for offset, share in self.tables.wheel_offsets(self.track if self.tables.width_m > 0.0 else None):
            line = self.tables.line(y + offset)
            if line is not None:
                out += share * line
        return out

    @staticmethod
    def _basis(on: np.ndarray, knot: int | None) -> np.ndarray:
        """(n_t, n_knots) hat functions over the samples where the axle is on the span (one column
        of ones when the load is constant)."""
        n_t = on.size
        if not knot:
            return np.ones((n_t, 1))
        rows = np.flatnonzero(on)
        if rows.size == 0:
            return np.ones((n_t, 1))
        centres = np.arange(rows[0], rows[-1] + knot, knot, dtype=float)
        t = np.arange(n_t, dtype=float)
        return np.maximum(0.0, 1.0 - np.abs(t[:, None] - centres[None, :]) / knot)

    def smooth(self, samples: np.ndarray) -> np.ndarray:
        return period_average(samples, self.width)[::self.step]

    def block(self, k: int, y: float) -> tuple[int, np.ndarray]:
        """Vehicle ``k``'s smoothed columns at ``y``, compactly: (first row, rows) of the full
        (n_out·n_s, n_c) block, which is zero outside those rows (rows time-major): the line of
        the tables at ``y`` times the vehicle's design (:meth:`_design`)."""
        key = (k, round(float(y), 9))
        if key not in self.cache:
            used, D, n_o, n_c = self.designs[k]
            smooth = (D @ np.ascontiguousarray(self._line(float(y))[:, used].T)).reshape(n_o, n_c, self.n_s)
            first = self.bands[k][0] // self.step
            self.cache[key] = (first * self.n_s, np.ascontiguousarray(smooth.transpose(0, 2, 1)).reshape(-1, n_c))
        return self.cache[key]

    def _cross(self, a: tuple, b: tuple) -> np.ndarray:
        """``A_a^T A_b`` of two cached blocks (keys of :attr:`cache`), over their common rows."""
        key = (a, b)
        if key not in self.gram:
            (lo_a, ra), (lo_b, rb) = self.cache[a], self.cache[b]
            lo, hi = max(lo_a, lo_b), min(lo_a + ra.shape[0], lo_b + rb.shape[0])
            self.gram[key] = (ra[lo - lo_a:hi - lo_a].T @ rb[lo - lo_b:hi - lo_b] if hi > lo
                              else np.zeros((ra.shape[1], rb.shape[1])))
        return self.gram[key]

    def _rhs(self, a: tuple) -> np.ndarray:
        if a not in self.rhs:
            lo, rows = self.cache[a]
            self.rhs[a] = rows.T @ self.b[lo:lo + rows.shape[0]]
        return self.rhs[a]

    def solve(self, ys) -> tuple[np.ndarray, float]:
        """Least-squares coefficients at lateral positions ``ys`` and the residual sum of squares.

        By the normal equations assembled from cached products of the vehicles' blocks (a search
        over one vehicle's y leaves the others' products as they were), solved by Cholesky with a
        ridge of 1e-12 of the mean diagonal; the matrix is small (a few columns per axle).
        Should it not be positive definite, the full least-squares problem is solved instead."""
        keys = [(k, round(float(y), 9)) for k, y in enumerate(ys)]
        for k, key in enumerate(keys):
            if key not in self.cache:
                self.block(k, ys[k])
        rhs = np.concatenate([self._rhs(a) for a in keys]) if keys else np.zeros(0)
        edges = self.edges
        n = int(edges[-1])
        G = np.empty((n, n))
        for i, a in enumerate(keys):
            for j in range(i, len(keys)):
                cross = self._cross(a, keys[j])
                G[edges[i]:edges[i + 1], edges[j]:edges[j + 1]] = cross
                G[edges[j]:edges[j + 1], edges[i]:edges[i + 1]] = cross.T
        G.flat[::n + 1] += 1e-12 * max(float(G.trace()) / max(n, 1), 1e-300)
        try:
            # LAPACK's Cholesky factor and solve, as scipy.linalg.cho_factor / cho_solve call them
            factor, info = dpotrf(G, lower=0, clean=0)
            if info > 0:
                raise np.linalg.LinAlgError("not positive definite")
            loads, info = dpotrs(factor, rhs, lower=0)
            if info != 0:
                raise np.linalg.LinAlgError("the Cholesky solve failed")
            return loads, max(self.btb - float(loads @ rhs), 0.0)
        except np.linalg.LinAlgError:
            A = np.zeros((self.b.size, rhs.size))
            c = 0
            for a in keys:
                lo, rows = self.cache[a]
                A[lo:lo + rows.shape[0], c:c + rows.shape[1]] = rows
                c += rows.shape[1]
            loads, *_ = np.linalg.lstsq(A, self.b, rcond=None)
            r = A @ loads - self.b
            return loads, float(r @ r)

    def axle_loads(self, coefficients: np.ndarray) -> list[np.ndarray]:
        """Each vehicle's axle loads: the mean of each axle's load history while it is on the span."""
        out, i = [], 0
        for (on, _, _), bases in zip(self.located, self.bases):
            loads = []
            for a, basis in enumerate(bases):
                c = coefficients[i:i + basis.shape[1]]
                i += basis.shape[1]
                w = basis @ c
                loads.append(float(np.mean(w[on[:, a]])) if on[:, a].any() else float(np.mean(w)))
            out.append(np.array(loads))
        return out


def fit_lateral(records: np.ndarray, dt_s: float, tables: ResponseTables, positions: Sequence[np.ndarray],
                y_start: Sequence[float], y_bounds: Sequence[tuple[float, float]], track_m: float | None = 1.8,
                first_frequency_hz: float | None = None, sweeps: int = 2) -> LateralFit:
    """Each vehicle's lateral position from the records of a line of gauges (see the module docstring).

    Parameters
    ----------
    records : ndarray (n_t, n_s)
        The gauges' records over the event window (baseline removed), columns in ``tables.stations`` order.
    dt_s : float
    tables : ResponseTables
        Influence tables of those gauges.
    positions : sequence of ndarray (n_t, n_axles_k)
        Each vehicle's axle positions along x at the window's samples (m).
    y_start : sequence of float
        Where each vehicle's search starts (its lane's centre).
    y_bounds : sequence of (float, float)
        Each vehicle's search band (m); clipped to where both wheels are on the deck.
    track_m : float or None
        Wheels' track (m); None: one wheel per axle.
    first_frequency_hz : float or None
        The model's first natural frequency (Hz): the records and the model are averaged over its
        period (see the module docstring); None: not smoothed.
    sweeps : int
        Passes over the vehicles (one is enough for a vehicle alone).
    """
    n_v = len(positions)
    width = round(1.0 / (first_frequency_hz * dt_s)) if first_frequency_hz else 1
    fit = _StaticFit(records, tables, positions, track_m, width,
                     None if not LOAD_KNOT_S else max(1, int(round(LOAD_KNOT_S / dt_s))))
    half = 0.5 * (track_m or 0.0)
    deck = tables.width_m
    ys = [float(y) for y in y_start]
    if deck > 0.0 and n_v:
        bounds = [(max(lo, half), min(hi, deck - half)) for lo, hi in y_bounds]
        for _ in range(max(1, sweeps) if n_v > 1 else 1):
            for k in range(n_v):
                lo, hi = bounds[k]
                if hi <= lo:
                    ys[k] = float(np.clip(ys[k], half, deck - half))
                    continue

                def rss(y, k=k):
                    trial = list(ys)
                    trial[k] = float(y)
                    return fit.solve(trial)[1]

                grid = np.linspace(lo, hi, max(2, int(math.ceil((hi - lo) / Y_GRID_M)) + 1))
                scores = [rss(y) for y in grid]
                j = int(np.argmin(scores))
                a, b = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
                res = minimize_scalar(rss, bounds=(a, b), method="bounded", options={"xatol": Y_TOL_M})
                ys[k] = float(res.x) if res.fun <= scores[j] else float(grid[j])
    coefficients, r2 = fit.solve(ys) if n_v else (np.zeros(0), float(fit.b @ fit.b))
    denom = float(fit.b @ fit.b)
    return LateralFit(lateral_position_m=np.array(ys), axle_loads_n=tuple(fit.axle_loads(coefficients)),
                      residual_percent=100.0 * math.sqrt(r2 / denom) if denom > 0 else 0.0)


def quasi_static(records: np.ndarray, dt_s: float, model, stations: Sequence, response: str,
                 accelerations: np.ndarray | None, accelerometers: Sequence) -> np.ndarray:
    """The records net of the bridge's own inertia and damping responses (eq. 23 of
    ``docs/method.md``), estimated from the accelerometers as the identification's ``"sensors"``
    option does (the lowest modes by modal expansion, velocities integrated from rest: the window
    must start with the bridge at rest). Unchanged without accelerometers or modes.

    Parameters
    ----------
    records : ndarray (n_t, n_s)
    dt_s : float
    model : ModalModel
    stations : sequence of Station
        The records' stations, in column order.
    response : {"strain", "deflection"}
    accelerations : ndarray (n_t, n_acc) or None
        The accelerometers' records (m/s², baseline removed).
    accelerometers : sequence of Station
    """
    if accelerations is None or not len(accelerometers) or not getattr(model, "n_modes", 0):
        return records
    from scipy.integrate import cumulative_trapezoid

    from ..identification.inputs import Measurements
    from ..identification.problem import estimate_modal_acceleration
    from ..responses.rows import damping_response, inertia_response

    time = np.arange(records.shape[0]) * dt_s
    meas = Measurements(time_s=time, responses={},
                        accelerations={s.name: accelerations[:, i] for i, s in enumerate(accelerometers)})
    qdd = estimate_modal_acceleration(model, [s.name for s in accelerometers], meas, list(accelerometers))
    qd = cumulative_trapezoid(qdd, time, axis=0, initial=0.0)
    out = np.array(records, dtype=float)
    for i, st in enumerate(stations):
        out[:, i] -= inertia_response(model, st, qdd, response=response)
        out[:, i] -= damping_response(model, st, qd, response=response)
    return out
