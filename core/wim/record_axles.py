"""Axles, spacings, speed and lane of each vehicle from the bridge's own records (no detectors).

Used when ``installation.kinematics == "records"`` ("nothing on the road", free of axle
detectors): :func:`axles_from_records` finds the vehicles of one event window from strain gauges
near the entry support (the installation's ``axle_stations``, one or more under each lane), the
line of gauges across mid-span and, when there are any, the accelerometers. The method and its
references are in ``docs/method.md``; the constants below are its defaults.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks

from ..errors import CaseError
from .axles import MAX_AXLE_SPACING_M, SPEED_RANGE_M_S, AxleKinematics, split_long
from .baseline import channel_names, noise_level
from .installation import Installation
from .lateral import lane_bands, quasi_static, response_tables
from .record import StreamRecord
from .record_fit import (  # noqa: F401
    FEATURE_SMOOTH_S,
    MIN_AXLE_SPACING_M,
    SPEED_STEP_COARSE,
    SPEED_STEP_FINE,
    RecordsFit,
)

#: An entry peak must exceed this many noise levels of the feature, and this share of the window's
#: largest entry peak.
FEATURE_SIGMA, FEATURE_SHARE = 3.0, 0.1
#: A peak is another lane's axle seen across the deck where that lane's axle station shows a peak
#: this many times larger within this time (s).
CROSSTALK_RATIO, CROSSTALK_WINDOW_S = 4.0, 0.05
#: Fitted axles lighter than this share of their vehicle's heaviest axle, or than this load (N), are dropped.
MIN_AXLE_SHARE, MIN_AXLE_LOAD_N = 0.25, 1000.0
#: Before a lane's entries are split into vehicles: an axle is dropped below MIN_AXLE_SHARE of the
#: heaviest within the longest axle spacing, or below this share of the lane's heaviest (another
#: lane's axle seen across the deck).
MIN_LANE_SHARE = 0.04
#: Before a lane's entries are split into vehicles, an entry whose feature is below this share of
#: another's within this distance (m, an axle group's reach) is dropped: a wiggle of the entry gauge
#: beside a group's axles (whose features are alike), which a fit may lend a quarter of their load.
HEIGHT_SHARE, GROUP_REACH_M = 0.2, 2.5
#: A vehicle's rear group of two axles this far apart (m), after a spacing longer than
#: GROUP_REACH_M, is tried as three (:func:`_completed_groups`), kept if the residual falls by this share.
SPLIT_GROUP_M, SPLIT_GROUP_GAIN = (1.7, 2.9), 0.003
#: Every how many samples the speed search and the refinement read the records.
SEARCH_STEP, REFINE_STEP = 4, 2
#: Where activity shows no axle: a light vehicle of two axles this far apart (m).
CAR_SPACING_M = 2.6
#: A vehicle found from its entries is dropped if its load is below this share of the window's
#: heaviest; or this many times below one on the span at the same time, or half as many times
#: below one arriving within ECHO_S (s) of it (that vehicle's echo at another lane's entry gauge);
#: or if it follows a heavier vehicle of its lane with its front axle less than MIN_GAP_M (m) behind
#: that one's rear axle (the dynamic wiggles of a vehicle's entry gauge, after its entries).
MIN_VEHICLE_SHARE, MASK_RATIO, ECHO_S, MIN_GAP_M = 0.05, 6.0, 0.05, 2.0
#: A light vehicle is looked for where the residual exceeds this share of the records' peak, and
#: kept if it weighs this much (N) at least, with a speed inside the range; at most this many per window.
LIGHT_ACTIVITY_SHARE, MIN_LIGHT_GROSS_N, MAX_LIGHT_VEHICLES = 0.03, 5000.0, 4
#: A lone entry (one axle) more than this (s) from every entry of its lane's found vehicles is tried
#: as a light vehicle, kept if it lowers the fit's residual by this share at least.
LONE_ENTRY_S, LONE_ENTRY_GAIN = 0.1, 0.02


def axle_stations_by_lane(installation: Installation) -> dict[int, list[str]]:
    """The axle stations of each lane: each station belongs to the lane whose centre is nearest."""
    out: dict[int, list[str]] = {}
    for name in installation.axle_stations:
        out.setdefault(installation.lane_of(installation.station(name).y_m), []).append(name)
    return out


def _slope(x: np.ndarray, dt_s: float) -> np.ndarray:
    """The entry feature: the record's slope, Gaussian-smoothed over :data:`FEATURE_SMOOTH_S` (1/s)."""
    return gaussian_filter1d(np.asarray(x, dtype=float), FEATURE_SMOOTH_S / dt_s, axis=0, order=1) / dt_s


def _slope_gain(dt_s: float) -> float:
    """Noise gain of :func:`_slope`: σ of the slope of unit white noise (1/s)."""
    impulse = np.zeros(int(20 * FEATURE_SMOOTH_S / dt_s) + 1)
    impulse[impulse.size // 2] = 1.0
    return float(np.linalg.norm(_slope(impulse, dt_s)))


def _entry_peaks(slopes: dict[int, np.ndarray], noise: dict[int, float], dt_s: float) -> dict[int, np.ndarray]:
    """Sample indices of each lane's axle entries: peaks of its axle station's slope, above the
    noise and a share of the largest, not another lane's axle seen across the deck."""
    top = max((float(np.max(f, initial=0.0)) for f in slopes.values()), default=0.0)
    near = max(1, int(round(CROSSTALK_WINDOW_S / dt_s)))
    out = {}
    for lane, f in slopes.items():
        peaks, props = find_peaks(f, height=max(FEATURE_SIGMA * noise[lane], FEATURE_SHARE * top),
                                  distance=max(1, int(round(0.02 / dt_s))))
        keep = [i for i, h in zip(peaks, props["peak_heights"])
                if all(np.max(g[max(0, i - near):i + near + 1]) < CROSSTALK_RATIO * h
                       for other, g in slopes.items() if other != lane)]
        out[lane] = np.array(keep, dtype=np.int64)
    return out


def _keep_heavy(trials: list[dict], loads: list[np.ndarray], share: float,
                reach_m: float | None = None) -> tuple[list[dict], bool]:
    """Trials without their axles fitted lighter than ``share`` of the trial's heaviest (or than
    :data:`MIN_AXLE_LOAD_N`); a trial left without any is dropped. Also whether any was dropped.

    With ``reach_m`` (a lane's entries before they are split into vehicles, which may hold a light
    truck and a heavy one) the share is of the heaviest axle within that distance (at the trial's
    speed), and of :data:`MIN_LANE_SHARE` of the trial's heaviest; an entry whose feature is below
    :data:`HEIGHT_SHARE` of one within :data:`GROUP_REACH_M` is dropped too."""
    out, changed = [], False
    for tr, w in zip(trials, loads):
        top = np.max(w, initial=0.0)
        if reach_m is not None and "peaks" in tr and w.size:
            t = np.asarray(tr["peaks"], dtype=float)
            near = np.abs(t[:, None] - t[None, :]) * tr["v"] <= reach_m
            local = np.max(np.where(near, w[None, :], -np.inf), axis=1)
            ok = (w >= share * local) & (w >= MIN_LANE_SHARE * top) & (w >= MIN_AXLE_LOAD_N)
            h = np.asarray(tr.get("heights", np.ones(t.size)), dtype=float)
            group = np.abs(t[:, None] - t[None, :]) * tr["v"] <= GROUP_REACH_M
            ok &= h >= HEIGHT_SHARE * np.max(np.where(group, h[None, :], -np.inf), axis=1)
        else:
            ok = (w >= share * top) & (w >= MIN_AXLE_LOAD_N)
        changed |= not ok.all()
        if not ok.any():
            continue
        if "peaks" in tr:
            out.append(dict(tr, peaks=np.asarray(tr["peaks"])[ok],
                            heights=np.asarray(tr.get("heights", np.ones(ok.size)))[ok]))
        else:
            offsets = np.concatenate([[0.0], np.cumsum(tr["s"])])[ok]
            out.append(dict(tr, t=tr["t"] + offsets[0] / tr["v"], s=[float(x) for x in np.diff(offsets)]))
    return out, changed


def _search_speeds(search: RecordsFit, trials: list[dict], speed_range, sweeps: int) -> None:
    """Each trial's speed by :meth:`RecordsFit.best_speed`, the others held, ``sweeps`` times round."""
    for _ in range(sweeps):
        for k in range(len(trials)):
            trials[k]["v"] = search.best_speed(trials, k, speed_range)


def _vehicle_speeds(search: RecordsFit, trials: list[dict], speed_range, max_spacing: float) -> list[dict]:
    """The trials split into vehicles (:func:`_split`) at their speeds; where one split, the speed of
    each part of more than one axle searched again (:func:`_search_speeds`, once round).

    A lane's entries as one trial hold every vehicle of that lane in the window at one speed: with
    two trucks of different speeds, the loads at that speed are wrong for one of them (a tridem's
    axles fitted light or negative and dropped), so axles are judged only at each vehicle's speed;
    for the same reason entries closer than :data:`MIN_AXLE_SPACING_M` are merged only at each
    part's own speed (at a wrong one a tridem's are). Runs are cut here only at gaps: a run longer
    than a vehicle is split (:func:`core.wim.axles.split_long`) once its light axles are dropped."""
    parts = [part for tr in trials for part in _split(tr, tr["v"], max_spacing, merge=False, whole=True)]
    if len(parts) == len(trials):
        return trials
    for k, part in enumerate(parts):
        if len(part["peaks"]) > 1:
            part["v"] = search.best_speed(parts, k, speed_range)
    return [merged for part in parts for merged in _split(part, part["v"], math.inf, whole=True)]


def _refined(fit: RecordsFit, trials: list[dict], speed_range, max_spacing: float, bands, width: float,
             lanes_y) -> list[dict]:
    """Refined trials, implausible parts dropped (and the fit repeated) until none is: axles fitted
    lighter than :data:`MIN_AXLE_SHARE` of their vehicle's heaviest; vehicles left with one axle,
    lighter than :data:`MIN_VEHICLE_SHARE` of the window's heaviest, masked by a heavier one (see
    :data:`MASK_RATIO`; but a light vehicle put in for unexplained activity), or whose speed went
    to a bound of the range (what fits there is the vibration or a heavier vehicle's echo at the
    other entry gauge, not a vehicle)."""
    lo, hi = speed_range
    for _ in range(4):
        trials = fit.refine(trials, speed_range, max_spacing, bands, width)
        kept, changed = _keep_heavy(trials, fit.axle_loads(trials), MIN_AXLE_SHARE)
        gross = [float(np.sum(w)) for w in fit.axle_loads(kept)] if kept else []
        top = max(gross, default=0.0)
        spans = [_span(fit, tr) for tr in kept]
        layout = [fit.offsets(tr) for tr in kept]
        lane = [_nearest_lane(lanes_y, tr["y"]) for tr in kept]

        def masked(i: int) -> bool:
            for j in range(len(kept)):
                if j == i:
                    continue
                overlap = spans[j][0] < spans[i][1] and spans[i][0] < spans[j][1]
                if not overlap:
                    continue
                if gross[j] >= MASK_RATIO * gross[i] or (  # an echo of a much heavier vehicle,
                        gross[j] >= 0.5 * MASK_RATIO * gross[i] and abs(spans[j][0] - spans[i][0]) < ECHO_S):
                    return True  # or of a heavier one arriving with it
                if lane[j] == lane[i] and spans[j][0] <= spans[i][0] and gross[j] >= gross[i]:
                    # behind a heavier vehicle of its lane, overlapping it: found in that one's wiggles
                    (t_lead, o_lead), (t_follow, _) = layout[j], layout[i]
                    if kept[j]["v"] * (t_follow - t_lead) - o_lead[-1] < MIN_GAP_M:
                        return True
            return False

        plausible = [tr for i, (tr, g) in enumerate(zip(kept, gross))
                     if len(tr["s"]) >= 1 and lo * 1.02 < tr["v"] < hi / 1.02
                     and (tr.get("light") or (g >= MIN_VEHICLE_SHARE * top and not masked(i)))]
        if not changed and len(plausible) == len(kept):
            return plausible
        trials = plausible
        if not trials:
            return trials
    return trials


def _completed_groups(fit: RecordsFit, trials: list[dict], speed_range, max_spacing: float, bands,
                      width: float) -> list[dict]:
    """Each vehicle whose rear group is two axles :data:`SPLIT_GROUP_M` apart tried with a third
    axle between them (a tridem whose middle entry the entry gauge did not show: on a light
    trailer the slope of its first axle's response, falling by then, hides it), refined; kept if
    the fit's residual falls by :data:`SPLIT_GROUP_GAIN` at least and the group's three loads are
    each above :data:`MIN_AXLE_SHARE` of the vehicle's heaviest."""
    for k in range(len(trials)):
        s = list(trials[k]["s"])
        if trials[k].get("light") or len(s) < 2 or not (SPLIT_GROUP_M[0] <= s[-1] <= SPLIT_GROUP_M[1]) \
                or s[-2] <= GROUP_REACH_M:
            continue
        before = fit.solve(trials)
        trial = dict(trials[k], s=s[:-1] + [0.5 * s[-1], 0.5 * s[-1]])
        out = fit.refine(trials[:k] + [trial] + trials[k + 1:], speed_range, max_spacing, bands, width)
        w = fit.axle_loads(out)[k]
        after = fit.solve(out)
        if after < (1.0 - SPLIT_GROUP_GAIN) * before and np.all(w[-3:] >= MIN_AXLE_SHARE * np.max(w)) \
                and min(out[k]["s"][-2:]) >= MIN_AXLE_SPACING_M:
            trials = out
    return trials


def _nearest_lane(lanes_y, y: float) -> int:
    """The lane whose centre is nearest ``y``."""
    return int(np.argmin(np.abs(np.asarray(lanes_y, dtype=float) - y)))


def _entry_times(fit: RecordsFit, trial: dict, lane: int) -> np.ndarray:
    """When each of a trial vehicle's axles makes its entry feature at ``lane``'s axle station (s)."""
    arrival, offsets = fit.offsets(trial)
    return arrival + (offsets + fit.entry_x(lane, trial["y"], trial["v"])) / trial["v"]


def _span(fit: RecordsFit, trial: dict) -> tuple[float, float]:
    """When a trial vehicle is on the span: front axle's arrival at x = 0 to rear axle's exit at x = L (s)."""
    arrival, offsets = fit.offsets(trial)
    return arrival, arrival + (fit.tables.length_m + offsets[-1]) / trial["v"]


def _light_vehicle(fit: RecordsFit, trials: list[dict], weigh_rows: list[int], sigma: float, lanes_y,
                   speed_range) -> dict | None:
    """A light vehicle where the weigh stations show activity the found vehicles leave unexplained,
    at a time none of them is on the span (its axles too light for the entry gauges): two axles
    :data:`CAR_SPACING_M` apart, its speed searched in each lane, the better lane kept.

    Unexplained activity: the residual of the weigh stations' sum, averaged over 20 ms, above 6
    noise levels and above :data:`LIGHT_ACTIVITY_SHARE` of the records' peak (so that what the
    model leaves of a heavy vehicle's passage and vibration is not taken for a car)."""
    fit.solve(trials)
    H = np.hstack([fit.columns(tr) for tr in trials]) if trials else np.zeros((fit.b.size, 0))
    r = (fit.b - H @ fit.loads).reshape(fit.n_s, fit.n_t) / fit.weights[:, None]
    total = r[weigh_rows].sum(axis=0)
    records = (fit.b.reshape(fit.n_s, fit.n_t) / fit.weights[:, None])[weigh_rows].sum(axis=0)
    width = max(1, int(round(0.02 / (fit.time[1] - fit.time[0])))) if fit.n_t > 1 else 1
    level = max(6.0 * sigma / math.sqrt(width), LIGHT_ACTIVITY_SHARE * float(np.max(np.abs(records), initial=0.0)))
    active = np.abs(np.convolve(total, np.ones(width) / width, mode="same")) > level
    for tr in trials:  # only where no found vehicle is on the span
        arrival, offsets = fit.offsets(tr)
        length = fit.tables.length_m
        active &= ~((fit.time > arrival - 0.1) & (fit.time < arrival + (length + offsets[-1]) / tr["v"] + 0.1))
    runs = np.flatnonzero(active)
    if runs.size < max(2, int(0.1 / (fit.time[1] - fit.time[0]))):
        return None
    start = float(fit.time[runs[0]])
    best, best_score = None, math.inf
    for lane, y in enumerate(lanes_y):
        trial = {"lane": lane, "y": y, "t": max(0.0, start - 0.1), "s": [CAR_SPACING_M], "v": 20.0, "light": True}
        trial["v"] = fit.best_speed(trials + [trial], len(trials), speed_range)
        score = fit.solve(trials + [trial])
        if score < best_score:
            best, best_score = trial, score
    return best


def _split(trial: dict, v: float, max_spacing: float, merge: bool = True, whole: bool = False) -> list[dict]:
    """A lane's entries split into vehicles where consecutive ones are more than ``max_spacing``
    apart, after merging those closer than :data:`MIN_AXLE_SPACING_M` (the larger kept; not with
    ``merge`` False), and runs longer than one vehicle split by :func:`core.wim.axles.split_long`
    (not with ``whole``)."""
    peaks = np.asarray(trial["peaks"], dtype=float)
    heights = np.asarray(trial.get("heights", np.ones(peaks.size)), dtype=float)
    keep = [0] if peaks.size else []
    for i in range(1, peaks.size):
        if merge and (peaks[i] - peaks[keep[-1]]) * v < MIN_AXLE_SPACING_M:
            if heights[i] > heights[keep[-1]]:
                keep[-1] = i
        else:
            keep.append(i)
    peaks, heights = peaks[keep], heights[keep]
    cuts = np.flatnonzero(np.diff(peaks) * v > max_spacing) + 1
    return [dict(trial, peaks=p[part], heights=h[part], v=v)
            for p, h in zip(np.split(peaks, cuts), np.split(heights, cuts))
            for part in ([slice(None)] if whole else split_long((p - p[0]) * v))]


def axles_from_records(window: StreamRecord, installation: Installation, model=None, track_m: float | None = 1.8,
                       speed_range: tuple[float, float] = SPEED_RANGE_M_S,
                       max_axle_spacing_m: float = MAX_AXLE_SPACING_M, contact_patch=None) -> list[AxleKinematics]:
    """Axles, spacings, speed and lane of the vehicles of one event window, from the records alone.

    The method ("nothing on the road", free of axle detectors; ``docs/method.md``):

    1. the records net of the bridge's own inertia and damping responses, from the accelerometers
       (:func:`core.wim.lateral.quasi_static`): what is left is the quasi-static response, which
       the model's influence surfaces describe;
    2. *entries*: each lane's axle station (a strain gauge near the entry support, under the lane)
       rises sharply as an axle enters the span; the peaks of its slope (Gaussian derivative over
       :data:`FEATURE_SMOOTH_S`) above :data:`FEATURE_SIGMA` noise levels and
       :data:`FEATURE_SHARE` of the window's largest are candidate axles, but for those another
       lane's station shows :data:`CROSSTALK_RATIO` times larger (a neighbour lane's axle);
    3. *speed*: each lane's candidates as one trial vehicle whose speed is searched on a grid
       (steps of :data:`SPEED_STEP_COARSE`, refined fivefold down to :data:`SPEED_STEP_FINE`), the other lanes' held,
       twice round: the speed whose model response (axle loads by least squares) fits all the
       stations' records best. The speed ties the entry times to the mid-span gauges' response;
    4. *axles*: candidates whose least-squares load is below :data:`MIN_AXLE_SHARE` of the
       heaviest within :data:`MAX_AXLE_SPACING_M` of them (a dynamic load's wiggle at the entry
       gauge, which the mid-span gauges do not confirm; a light truck's axle is not measured
       against the heavy truck behind it) or below :data:`MIN_LANE_SHARE` of the lane's heaviest
       are dropped, the speed searched again and the light ones dropped again; the rest split
       into vehicles where consecutive axles are more than :data:`MAX_AXLE_SPACING_M` apart (those
       closer than :data:`MIN_AXLE_SPACING_M` merged), each vehicle's speed searched again;
    5. *refinement*: every vehicle's arrival, speed, spacings and lateral position by nonlinear
       least squares of all the stations' records, the axle loads eliminated (variable
       projection, :meth:`RecordsFit.refine`); implausible axles and vehicles dropped and the fit
       repeated (:func:`_refined`); a rear group of two axles :data:`SPLIT_GROUP_M` apart is tried
       as three (:func:`_completed_groups`: a tridem whose middle entry was hidden);
    6. *light vehicles*: a lone entry no found vehicle of its lane explains is tried as a light
       vehicle (two axles :data:`CAR_SPACING_M` apart, kept if the residual falls by
       :data:`LONE_ENTRY_GAIN`); activity the found vehicles leave unexplained while none of them is on the
       span is a light vehicle (:func:`_light_vehicle`), kept if it weighs
       :data:`MIN_LIGHT_GROSS_N` at least; again, up to :data:`MAX_LIGHT_VEHICLES`.

    Parameters
    ----------
    window : StreamRecord
        The event window of the corrected record, starting with the bridge at rest.
    installation : Installation
        ``axle_stations`` (one or more per lane), ``weigh_stations``, ``accelerometers``.
    model : ModalModel, optional
        The identification model (default: the installation's bridge).

    Returns
    -------
    list of AxleKinematics
        Constant speed (``acceleration_m_s2 = 0``), ``source = "records"``, ``misfit`` the fit's
        residual (% of the weighted records' norm), by arrival.
    """
    if model is None:
        from ..bridge.cache import modal_model

        model = modal_model(installation.bridge)
    by_lane = axle_stations_by_lane(installation)
    missing = [lane for lane in range(len(installation.lanes)) if lane not in by_lane]
    if missing:
        raise CaseError("kinematics.stations", f"lane(s) {missing} have no axle station (a strain gauge near the "
                        "entry support under the lane, nearer its centre than any other lane's): their axles "
                        "cannot be found from the records")
    names = list(installation.weigh_stations) + [n for n in installation.axle_stations
                                                 if n not in installation.weigh_stations]
    stations = [installation.station(n) for n in names]
    records = np.stack([np.asarray(window.channels[c], dtype=float)
                        for c in channel_names(window, names, installation.response)], axis=1)
    accelerations = None
    if installation.accelerometers:
        acc = channel_names(window, installation.accelerometers, "acceleration")
        accelerations = np.stack([np.asarray(window.channels[c], dtype=float) for c in acc], axis=1)
    dt = window.dt_s
    qs = quasi_static(records, dt, model, stations, installation.response, accelerations,
                      [installation.station(n) for n in installation.accelerometers])
    kw = {} if contact_patch is None else {"contact_patch": contact_patch}
    tables = response_tables(model, stations, installation.response, **kw)
    width = float(model.width_m)
    lanes_y = [lane.y_m for lane in installation.lanes]
    bands = lane_bands(lanes_y, width)
    col = {n: i for i, n in enumerate(names)}
    gain = _slope_gain(dt)
    slopes = {lane: _slope(qs[:, [col[n] for n in ns]].sum(axis=1), dt) for lane, ns in by_lane.items()}
    noise = {lane: noise_level(records[:, [col[n] for n in ns]].sum(axis=1)) * gain for lane, ns in by_lane.items()}
    entries = _entry_peaks(slopes, noise, dt)
    entry_column = {lane: col[ns[0]] for lane, ns in by_lane.items()}
    search = RecordsFit(qs, dt, tables, track_m, entry_column, step=SEARCH_STEP)
    trials = [{"lane": lane, "y": lanes_y[lane], "peaks": peaks * dt, "heights": slopes[lane][peaks],
               "v": float(np.sqrt(np.prod(speed_range)))} for lane, peaks in sorted(entries.items()) if peaks.size]
    for _ in range(2):
        _search_speeds(search, trials, speed_range, 2 if len(trials) > 1 else 1)
        trials = _vehicle_speeds(search, trials, speed_range, max_axle_spacing_m)
        trials, changed = _keep_heavy(trials, search.axle_loads(trials), MIN_AXLE_SHARE, max_axle_spacing_m)
        if not changed:
            break
    parts = [part for tr in trials for part in _split(tr, tr["v"], max_axle_spacing_m)]
    trials = [part for part in parts if len(part["peaks"]) > 1]
    if len(trials) > 1:
        _search_speeds(search, trials, speed_range, 1)
    fit = RecordsFit(qs, dt, tables, track_m, entry_column, step=REFINE_STEP)
    trials = _refined(fit, trials, speed_range, max_axle_spacing_m, bands, width, lanes_y)

    trials = _completed_groups(fit, trials, speed_range, max_axle_spacing_m, bands, width)

    def with_light(trials: list[dict], light: dict, gain: float = 0.0) -> list[dict] | None:
        """The trials with a light vehicle added and refined, if it stays one (a light vehicle more,
        each light one weighing MIN_LIGHT_GROSS_N at least, its loads positive, its speed inside the
        range) and the fit's residual falls by ``gain`` at least; else None."""
        out = _refined(fit, trials + [light], speed_range, max_axle_spacing_m, bands, width, lanes_y)
        loads = fit.axle_loads(out)
        if sum(bool(tr.get("light")) for tr in out) <= sum(bool(tr.get("light")) for tr in trials) or not all(
                float(np.sum(w)) >= MIN_LIGHT_GROSS_N and np.all(w > 0)
                and speed_range[0] * 1.02 < tr["v"] < speed_range[1] / 1.02
                for tr, w in zip(out, loads) if tr.get("light")):
            return None
        return out if gain <= 0.0 or fit.solve(out) < (1.0 - gain) * fit.solve(trials) else None

    # a lone entry no found vehicle of its lane explains: a light vehicle whose rear axle the entry
    # gauge did not show (a car beside or just behind a truck, where the activity test cannot look)
    for single in sorted((p for p in parts if len(p["peaks"]) == 1), key=lambda p: -float(p["heights"][0])):
        t_entry, lane = float(single["peaks"][0]), single["lane"]
        if any(_nearest_lane(lanes_y, tr["y"]) == lane and np.any(np.abs(_entry_times(fit, tr, lane) - t_entry)
                                                                   < LONE_ENTRY_S) for tr in trials):
            continue
        v = float(single["v"])
        light = {"lane": lane, "y": lanes_y[lane], "t": t_entry - fit.entry_x(lane, lanes_y[lane], v) / v,
                 "s": [CAR_SPACING_M], "v": v, "light": True}
        light["v"] = fit.best_speed(trials + [light], len(trials), speed_range)
        trials = with_light(trials, light, LONE_ENTRY_GAIN) or trials
    weigh_rows = [col[n] for n in installation.weigh_stations]
    sigma = noise_level(records[:, weigh_rows].sum(axis=1))
    for _ in range(MAX_LIGHT_VEHICLES):  # light vehicles one at a time, while activity is left unexplained
        light = _light_vehicle(fit, trials, weigh_rows, sigma, lanes_y, speed_range)
        added = None if light is None else with_light(trials, light)
        if added is None:
            break
        trials = added
    misfit = 100.0 * fit.solve(trials) / max(float(np.linalg.norm(fit.b)), 1e-300)
    out = [AxleKinematics(lane=installation.lane_of(tr["y"]) if width > 0 else tr["lane"],
                          t_ref_s=window.t0_s + tr["t"], x_ref_m=0.0, speed_m_s=tr["v"], acceleration_m_s2=0.0,
                          offsets_m=np.concatenate([[0.0], np.cumsum(tr["s"])]), source="records", misfit=misfit)
           for tr in trials]
    return sorted(out, key=lambda k: k.arrival_s)
