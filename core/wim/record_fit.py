"""The fit behind :mod:`core.wim.record_axles`: an event window's quasi-static records against the
model's response to trial vehicles (least squares of the axle loads; the speed search; the
nonlinear refinement of arrival, speed, spacings and lateral position). The method is described in
``docs/method.md`` ("Axles from the records").
"""
from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.optimize import least_squares

from .lateral import ResponseTables

#: Gaussian smoothing (s) of the entry feature (the slope of an axle station's record).
FEATURE_SMOOTH_S = 0.012
#: Axles closer than this (m) are one (the larger entry kept).
MIN_AXLE_SPACING_M = 1.0
#: Speed grids of the search: a coarse relative step over the whole range, then steps five times
#: finer around the best (± one step of the grid before) down to the fine one.
SPEED_STEP_COARSE, SPEED_STEP_FINE = 0.1, 0.004
#: The speed search builds the trial's columns for this many samples of its bands at most at once
#: (the speeds of a grid together, within this bound of memory).
GRID_ROWS = 8192


def _least_squares(H: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares coefficients of ``H w ≈ b`` by the normal equations (a few columns, many
    rows), with a ridge of 1e-10 of their mean diagonal against a column that is all zero; also the
    inverse of that Gram matrix (for the projections of the Jacobian)."""
    G = H.T @ H
    G[np.diag_indices_from(G)] += 1e-10 * max(float(np.trace(G)) / max(G.shape[0], 1), 1e-300)
    G_inv = np.linalg.inv(G)
    return G_inv @ (H.T @ b), G_inv


class RecordsFit:
    """The quasi-static records of one window against the model's response to trial vehicles.

    A trial vehicle is a dict: ``lane``, ``y`` (m), ``v`` (m/s) and either ``peaks`` (times of its
    axles' entry features, s from the window's start; the search) or ``t`` (when its front axle is
    at x = 0) and ``s`` (spacings, m; the refinement). Rows are weighted per station by the
    inverse of its records' RMS, so the entry gauges count as much as the mid-span ones; rows are
    station-major (all samples of the first station, then the next).
    """

    def __init__(self, records: np.ndarray, dt_s: float, tables: ResponseTables, track_m, entry_column: dict,
                 step: int = 1):
        self.step = max(1, int(step))
        records = records[::self.step]
        self.n_t, self.n_s = records.shape
        self.time = np.arange(self.n_t) * dt_s * self.step
        rms = np.sqrt(np.mean(records**2, axis=0))
        self.weights = 1.0 / np.maximum(rms, 1e-6 * rms.max(initial=0.0) + 1e-300)
        self.b = (records * self.weights).T.ravel()
        self.tables, self.track, self.entry_column = tables, track_m, entry_column
        self._entry_x: dict[tuple[int, float, float], float] = {}
        self._entry_line: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}
        self.loads = np.zeros(0)

    def entry_x(self, lane: int, y: float, v: float) -> float:
        """x (m) of an axle when its entry feature peaks at the lane's axle station, at speed ``v``."""
        key = (lane, round(y, 2), round(v, 1))
        if key not in self._entry_x:
            # the station's response along x at this y, once; the smoothing in x scales with v
            line_key = key[:2]
            if line_key not in self._entry_line:
                x = np.arange(-1.0, 3.0, 0.005)
                self._entry_line[line_key] = x, self.tables.axle(x, y, self.track)[:, self.entry_column[lane]]
            x, h = self._entry_line[line_key]
            f = gaussian_filter1d(h, FEATURE_SMOOTH_S * v / 0.005, order=1)
            self._entry_x[key] = float(x[int(np.argmax(f))])
        return self._entry_x[key]

    def offsets(self, trial: dict) -> tuple[float, np.ndarray]:
        """(arrival time of the front axle at x = 0, offsets behind it) of a trial."""
        if "peaks" in trial:
            t = np.asarray(trial["peaks"], dtype=float)
            arrival = t[0] - self.entry_x(trial["lane"], trial["y"], trial["v"]) / trial["v"]
            return arrival, (t - t[0]) * trial["v"]
        return trial["t"], np.concatenate([[0.0], np.cumsum(trial["s"])])

    def columns(self, trial: dict, derivatives: bool = False):
        """The trial's weighted influence columns (n_rows, n_axles), and with ``derivatives`` those
        in x and in y: its axle lines (:meth:`axle_line`) interpolated as
        :meth:`ResponseTables.columns` does, over the samples from its arrival to its exit."""
        arrival, offsets = self.offsets(trial)
        v, length = trial["v"], self.tables.length_m
        out = [np.zeros((self.n_s, self.n_t, offsets.size)) for _ in range(3 if derivatives else 1)]
        i0, i1 = self.band(trial)
        if i1 > i0:
            x = (self.time[i0:i1] - arrival)[:, None] * v - offsets[None, :]
            on = (x > 0.0) & (x < length)
            dx = float(self.tables.x_m[1] - self.tables.x_m[0])
            f = (x - float(self.tables.x_m[0])) / dx
            i = np.clip(np.floor(f).astype(np.int64), 0, self.tables.x_m.size - 2)
            frac, mask = np.where(on, f - i, 0.0), on.astype(float)
            lines = (self.axle_line(trial["y"]),) + ((self.axle_line(trial["y"], True),) if derivatives else ())
            for k, line in enumerate(lines):
                lo = np.take(line, i, axis=1)
                step = np.take(np.diff(line, axis=1), i, axis=1)  # line[:, i + 1] - line[:, i]
                out[2 * k][:, i0:i1] = (lo + step * frac) * mask
                if k == 0 and derivatives:
                    out[1][:, i0:i1] = step * (mask / dx)
        out = [c.reshape(self.n_s * self.n_t, -1) for c in out]
        return tuple(out) if derivatives else out[0]

    def band(self, trial: dict) -> tuple[int, int]:
        """The samples ``[i0, i1)`` outside which the trial's columns are zero: from its front
        axle's arrival to its rear axle's exit (a sample more, in case of rounding)."""
        arrival, offsets = self.offsets(trial)
        i0 = int(np.searchsorted(self.time, arrival, side="right"))
        i1 = min(self.n_t, int(np.searchsorted(self.time, arrival + (offsets[-1] + self.tables.length_m) / trial["v"])) + 1)
        return i0, i1

    def solve(self, trials: list[dict]) -> float:
        """Least-squares loads of every trial's axles (kept in ``self.loads``); the residual norm."""
        H = np.hstack([self.columns(tr) for tr in trials]) if trials else np.zeros((self.b.size, 0))
        self.loads = _least_squares(H, self.b)[0] if trials else np.zeros(0)
        return float(np.linalg.norm(H @ self.loads - self.b))

    def axle_line(self, y: float, derivative: bool = False) -> np.ndarray:
        """The weighted response along x of an axle centred at ``y`` (n_s, nx): its wheels' lines
        (:meth:`ResponseTables.line`; with ``derivative`` their derivatives in y), each with its
        share, times the stations' weights."""
        t = self.tables
        line = np.zeros((self.n_s, t.x_m.size))
        for offset, share in t.wheel_offsets(self.track if t.width_m > 0.0 else None):
            wheel = t.line(y + offset, derivative=derivative)
            if wheel is not None:
                line += share * wheel
        return line * self.weights[:, None]

    def best_speed(self, trials: list[dict], k: int, speed_range) -> float:
        """Trial ``k``'s speed by a grid search (coarse, then fine), the others held."""
        # normal equations by blocks: the others' part once, the trial's only over its band of samples
        others = [self.columns(tr) for i, tr in enumerate(trials) if i != k]
        A = np.hstack(others) if others else np.zeros((self.b.size, 0))
        A3 = A.reshape(self.n_s, self.n_t, -1)
        B = self.b.reshape(self.n_s, self.n_t)
        AtA, Atb, btb = A.T @ A, A.T @ self.b, float(self.b @ self.b)
        alone = math.sqrt(max(btb - float(Atb @ _least_squares(A, self.b)[0]), 0.0)) if A.size else math.sqrt(btb)
        trial = trials[k]

        line, on_span = self.axle_line(trial["y"]), self.tables.length_m
        dline = np.diff(line, axis=1)  # line[:, i + 1] - line[:, i], as the interpolation takes it
        x0, dx = float(self.tables.x_m[0]), float(self.tables.x_m[1] - self.tables.x_m[0])
        n_a, tr_AtA = AtA.shape[0], float(np.trace(AtA))
        peaks = "peaks" in trial
        if peaks:
            t_peaks = np.asarray(trial["peaks"], dtype=float)
        else:
            arrival_s, offsets_s = self.offsets(trial)
        known: dict[float, float] = {}  # score by speed (a finer grid holds the best of the coarser)

        def scores(grid: np.ndarray) -> list[float]:
            """The residual norm at each speed of ``grid``: the trial's columns over its band of
            samples (from the front axle's arrival to the rear axle's exit, a sample more in case of
            rounding: a row with no axle on the span adds nothing), built for the whole grid at once,
            then the normal equations by blocks at each speed."""
            todo = [float(v) for v in grid if float(v) not in known]
            bands, rows, arrivals, offs = [], [], [], []
            for v in todo:
                if peaks:
                    arrival = t_peaks[0] - self.entry_x(trial["lane"], trial["y"], v) / v
                    offsets = (t_peaks - t_peaks[0]) * v
                else:
                    arrival, offsets = arrival_s, offsets_s
                i0 = int(np.searchsorted(self.time, arrival, side="right"))
                i1 = min(self.n_t, int(np.searchsorted(self.time, arrival + (offsets[-1] + on_span) / v)) + 1)
                bands.append((i0, max(i0, i1)))
                rows.append(max(i1 - i0, 0))
                arrivals.append(arrival)
                offs.append(offsets)
            Gs, rhss, which = [], [], []
            m = n_a + (offs[0].size if todo else 0)
            first = 0
            while first < len(todo):  # speeds in chunks of at most GRID_ROWS samples (a speed at least)
                last, total = first + 1, rows[first]
                while last < len(todo) and total + rows[last] <= GRID_ROWS:
                    total += rows[last]
                    last += 1
                n = np.asarray(rows[first:last], dtype=np.int64)
                seg = np.repeat(np.arange(last - first), n)
                idx = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) \
                    + np.repeat([b[0] for b in bands[first:last]], n)
                x = (self.time[idx] - np.asarray(arrivals[first:last])[seg])[:, None] \
                    * np.asarray(todo[first:last])[seg, None] - np.asarray(offs[first:last])[seg]
                on = (x > 0.0) & (x < on_span)
                # the trial's weighted columns: its axle line interpolated (as ResponseTables.columns,
                # zero off the span)
                f = (x - x0) / dx
                i = np.clip(np.floor(f).astype(np.int64), 0, line.shape[1] - 2)
                frac = np.where(on, f - i, 0.0)
                H_all = (np.take(line, i, axis=1) + np.take(dline, i, axis=1) * frac) * on
                starts = np.cumsum(n) - n
                count = np.concatenate([[0], np.cumsum(on.any(axis=1))])
                any_on = count[starts + n] > count[starts]
                for q, v in enumerate(todo[first:last]):
                    if n[q] == 0 or not any_on[q]:  # the trial never on the span: the others' fit alone
                        known[v] = alone
                        continue
                    band = slice(*bands[first + q])
                    H = H_all[:, starts[q]:starts[q] + n[q]].reshape(-1, H_all.shape[2])
                    HtH = H.T @ H
                    Htb = H.T @ B[:, band].ravel()
                    AtH = A3[:, band].reshape(H.shape[0], -1).T @ H
                    G = np.empty((m, m))
                    G[:n_a, :n_a], G[:n_a, n_a:], G[n_a:, :n_a], G[n_a:, n_a:] = AtA, AtH, AtH.T, HtH
                    G.flat[::m + 1] += 1e-10 * max((tr_AtA + float(np.trace(HtH))) / m, 1e-300)
                    Gs.append(G)
                    rhss.append(np.concatenate([Atb, Htb]))
                    which.append(v)
                first = last
            if which:
                W = np.linalg.solve(np.stack(Gs), np.stack(rhss)[:, :, None])[:, :, 0]
                for v, w, rhs in zip(which, W, rhss):
                    known[v] = math.sqrt(max(btb - float(w @ rhs), 0.0))
            return [known[float(v)] for v in grid]

        lo, hi = speed_range
        best, step = None, SPEED_STEP_COARSE
        grid = np.exp(np.arange(math.log(lo), math.log(hi) + 1e-12, step))
        while True:
            best = float(grid[int(np.argmin(scores(grid)))])
            if step <= SPEED_STEP_FINE * 1.0001:
                return best
            grid = best * np.exp(np.arange(-step, step + 1e-12, step / 5))
            grid = grid[(grid >= lo) & (grid <= hi)]
            step /= 5

    def refine(self, trials: list[dict], speed_range, max_spacing: float, bands, width: float) -> list[dict]:
        """Every trial's arrival, speed, spacings and lateral position by nonlinear least squares
        (variable projection: the loads solved for at each point; Kaufman's Jacobian)."""
        if not trials:
            return trials
        half = 0.5 * (self.track or 0.0)
        lo, hi, scale, layout, p0 = [], [], [], [], []
        for tr in trials:
            arrival, offsets = self.offsets(tr)
            spacings = np.diff(offsets)
            band = bands[tr["lane"]]
            y_lo, y_hi = (max(band[0], half), min(band[1], width - half)) if width > 0 else (tr["y"] - 1, tr["y"] + 1)
            p0 += [arrival, tr["v"], *spacings, tr["y"]]
            lo += [arrival - 0.2, speed_range[0], *[MIN_AXLE_SPACING_M] * spacings.size, y_lo]
            hi += [arrival + 0.2, speed_range[1], *[max_spacing + 1.0] * spacings.size, y_hi]
            scale += [0.005, 0.1, *[0.02] * spacings.size, 0.05]
            layout.append(spacings.size)
        lo, hi = np.array(lo), np.array(hi)
        p0 = np.clip(np.array(p0), lo, hi)

        def unpack(p):
            out, i = [], 0
            for tr, n in zip(trials, layout):
                out.append({"lane": tr["lane"], "t": float(p[i]), "v": float(p[i + 1]),
                            "s": [float(x) for x in p[i + 2:i + 2 + n]], "y": float(p[i + 2 + n]),
                            **({"light": True} if tr.get("light") else {})})
                i += n + 3
            return out

        state = {}

        def evaluate(p):
            key = p.tobytes()
            if state.get("key") != key:
                parts = [self.columns(tr, derivatives=True) for tr in unpack(p)]
                H = np.hstack([c[0] for c in parts])
                w, G_inv = _least_squares(H, self.b)
                state.update(key=key, parts=parts, H=H, w=w, G_inv=G_inv, r=H @ w - self.b)
            return state

        def jacobian(p):
            st = evaluate(p)
            # the model's derivatives, each trial's only over its band of samples; elsewhere its
            # columns are zero, and so are these, with the signs the products of those zeros have
            # (LAPACK's reflections take the sign of a zero: the same signs, the same steps)
            D = np.empty((self.n_s, self.n_t, p.size))
            a0 = c = 0
            for tr, (_, hx, hy), n in zip(unpack(p), st["parts"], layout):
                i0, i1 = self.band(tr)
                w = st["w"][a0:a0 + n + 1]
                zero = 0.0 * w
                D[:, :, c] = -tr["v"] * zero.sum()
                D[:, :, c + 1] = (self.time - tr["t"]) * zero.sum()
                for j in range(n):
                    D[:, :, c + 2 + j] = -zero[j + 1:].sum()
                D[:, :, c + 2 + n] = zero.sum()
                if i1 > i0:
                    gx = hx.reshape(self.n_s, self.n_t, -1)[:, i0:i1] * w  # each axle's response moved by dx
                    g = gx.sum(axis=2)
                    D[:, i0:i1, c] = -tr["v"] * g  # arrival
                    D[:, i0:i1, c + 1] = (self.time[i0:i1] - tr["t"]) * g  # speed
                    for j in range(n):  # spacing j moves the axles behind it
                        D[:, i0:i1, c + 2 + j] = -gx[:, :, j + 1:].sum(axis=2)
                    D[:, i0:i1, c + 2 + n] = (hy.reshape(self.n_s, self.n_t, -1)[:, i0:i1] * w).sum(axis=2)  # lateral
                a0 += n + 1
                c += n + 3
            D = D.reshape(-1, p.size)
            return D - st["H"] @ (st["G_inv"] @ (st["H"].T @ D))

        res = least_squares(lambda p: evaluate(p)["r"], p0, jac=jacobian, bounds=(lo, hi), x_scale=np.array(scale),
                            method="trf", xtol=1e-6, ftol=1e-8, max_nfev=50)
        out = unpack(res.x)
        self.solve(out)
        return out

    def axle_loads(self, trials: list[dict]) -> list[np.ndarray]:
        self.solve(trials)
        sizes = [self.offsets(tr)[1].size for tr in trials]
        return np.split(self.loads, np.cumsum(sizes)[:-1])
