"""A simulated B-WIM record: a traffic stream over an installation, every vehicle with all the others.

:func:`simulate_stream` draws the traffic (:mod:`core.wim.traffic`), simulates the coupled
vehicle–bridge interaction of the whole stream, samples the installation's channels at the record
rate, adds the detectors' hits and the sensors' noise, offsets and drift, and returns the
:class:`~core.wim.record.StreamRecord` with its :class:`StreamTruth`.

How the stream is simulated: one coupled run, cut into pieces
---------------------------------------------------------------
Vehicles wait at rest on a smooth road before their run-up (``TrafficSpec.run_up_m`` of rough
road ahead of the bridge), so a vehicle's motion does not depend on when a simulation started. A
**cluster** is a chain of vehicles whose run-ups and crossings overlap in time; between two
clusters no vehicle is on the bridge or its run-up, and the bridge vibrates freely. Each cluster is
simulated by :func:`core.simulation.solver.simulate` **starting from the bridge's state left by
the previous one** (its free vibration carried through the gap by the integrator's own one-step map
of each mode, :class:`~core.wim.free_vibration.FreeVibration`), so that every vehicle meets the
bridge as it is. A cluster longer than ``max_segment_s`` is cut into segments that carry the whole state (bridge and
vehicles) across each cut. Since the integrators are one-step methods, this is the same
computation as a single coupled run over the whole record (``split=False``): the two agree to
round-off (2e-13 of each channel's peak on a stream of two clusters in five segments; a test
requires 1e-10).
The only other approximation: a carried free vibration that has decayed below
:data:`FREE_VIBRATION_CUTOFF` of the largest modal amplitude so far is set to zero.

Memory stays bounded by the longest segment (the solver keeps every step of a segment), not by
the record: an hour is simulated segment by segment and written into the record's arrays,
sampled from the solver's step at the record's rate (point samples: ``1/sample_rate`` must be a
whole number of solver steps).

Sensor noise, offsets and drift (:class:`SensorNoise`) are added last, in absolute units. The
bridge's stiffness may follow its temperature over the record (:mod:`core.wim.temperature`).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from ..bridge.base import ModalModel
from ..errors import CaseError
from ..field.detectors import DetectorSpec, simulate_hits
from ..responses.rows import station_rows
from ..simulation.solver import InitialState, SolverSettings, simulate
from ..vehicles.road import RoadProfile, generate_profile
from ..vehicles.roughness import RoughnessSpec, roughness_coefficient
from .formats import installation_channels
from .free_vibration import FreeVibration, FreeVibrations
from .installation import Installation
from .record import StreamRecord, hits_array
from .temperature import TemperatureSpec, TemperedModels, temperature_phase
from .traffic import STRETCH_BEYOND_M, StreamVehicle, TrafficSpec, _sub_seed, draw_traffic

TRUTH_SCHEMA = "axleload.stream-truth/1"
#: A carried free vibration below this share of the largest modal amplitude so far is set to zero.
FREE_VIBRATION_CUTOFF = 1e-12
#: Vehicles wait this long (s) at rest before their run-up starts, within their cluster.
_GUARD_S = 0.05
#: Length (m) over which the road's roughness fades in at the start of the run-up (and out past the bridge).
TAPER_M = 5.0


@dataclass(frozen=True)
class SensorNoise:
    """The installation's sensors: noise, offsets and drift in absolute units, and the detectors' timing.

    Parameters
    ----------
    strain_rms, deflection_rms, acceleration_rms : float
        White noise RMS per sample (strain −, m, m/s²).
    strain_offset_std, deflection_offset_std, acceleration_offset_std : float
        Each channel's constant offset is drawn from a normal distribution with this standard
        deviation (strain −, m, m/s²).
    strain_drift_per_h : float
        Temperature drift rate of the strain gauges (strain per hour). Channel ``i`` drifts by
        ``d_i(t) = g_i · D · P/(2π) · (sin(2πt/P + φ) − sin φ)`` with ``D = strain_drift_per_h / 3600``,
        ``P = drift_period_s``, ``φ ~ U(−π/3, π/3)`` common to all gauges (the temperature's phase)
        and ``g_i ~ N(1, 0.3)`` per gauge: smooth, zero at t = 0, at most ``|g_i|·D`` per second, and
        between half and all of it during the first hours.
    drift_period_s : float
        Period of the temperature cycle (s; a day).
    hit_resolution_s, hit_jitter_s : float
        Axle detectors: hit times rounded to the resolution, after a Gaussian jitter
        (:class:`~core.field.detectors.DetectorSpec`).
    seed : int
    """

    strain_rms: float = 0.2e-6
    deflection_rms: float = 2e-6
    acceleration_rms: float = 0.002
    strain_offset_std: float = 30e-6
    deflection_offset_std: float = 1e-4
    acceleration_offset_std: float = 0.005
    strain_drift_per_h: float = 3e-6
    drift_period_s: float = 86400.0
    hit_resolution_s: float = 0.001
    hit_jitter_s: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for name, value in asdict(self).items():
            if name == "seed":
                continue
            if not (math.isfinite(value) and value >= 0):
                raise CaseError(f"noise.{name}", f"must be finite and ≥ 0, got {value!r}")
        if self.drift_period_s <= 0:
            raise CaseError("noise.drift_period_s", "must be > 0 s")

    @classmethod
    def none(cls, seed: int = 0) -> "SensorNoise":
        """Perfect sensors: no noise, offset or drift; exact hit times."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 86400.0, 0.0, 0.0, seed)

    def rms(self, kind: str) -> float:
        return {"strain": self.strain_rms, "deflection": self.deflection_rms, "acceleration": self.acceleration_rms}[kind]

    def offset_std(self, kind: str) -> float:
        return {"strain": self.strain_offset_std, "deflection": self.deflection_offset_std,
                "acceleration": self.acceleration_offset_std}[kind]


@dataclass(frozen=True, eq=False)
class _RunUpProfile(RoadProfile):
    """A random road between ``x_on`` and ``x_off`` (faded in and out over :data:`TAPER_M` by a raised
    cosine), smooth elsewhere: where vehicles wait, they are at rest."""

    base: RoadProfile
    x_on: float
    x_off: float
    x_min: float = -math.inf
    x_max: float = math.inf

    def evaluate(self, x):
        x = np.asarray(x, dtype=float)
        r, s = np.zeros(x.shape), np.zeros(x.shape)
        inside = (x > self.x_on) & (x < self.x_off)
        if inside.any():
            xi = x[inside]
            r0, s0 = self.base.evaluate(xi)
            # The fades: w = ¼(1 − cos πu_in)(1 − cos πu_out), u the distance into each over TAPER_M.
            fade = (xi < self.x_on + TAPER_M) | (xi > self.x_off - TAPER_M)
            if fade.any():
                xf = xi[fade]
                u_in = np.clip((xf - self.x_on) / TAPER_M, 0.0, 1.0)
                u_out = np.clip((self.x_off - xf) / TAPER_M, 0.0, 1.0)
                a, b = 1 - np.cos(np.pi * u_in), 1 - np.cos(np.pi * u_out)
                w = 0.25 * a * b
                dw = 0.25 * np.pi / TAPER_M * (np.sin(np.pi * u_in) * b - a * np.sin(np.pi * u_out))
                s0[fade] = w * s0[fade] + dw * r0[fade]
                r0[fade] *= w
            r[inside], s[inside] = r0, s0
        return (r[()] if r.ndim == 0 else r), (s[()] if s.ndim == 0 else s)


def stream_road(traffic: TrafficSpec, bridge_length_m: float, longest_wheelbase_m: float = 20.0) -> RoadProfile:
    """The road of a stream: rough from the run-up's start to past the bridge, smooth elsewhere.

    One profile lies under every wheel path (as a case file's road ``"tracks": "same"``); its seed
    comes from the traffic's seed.
    """
    spec = RoughnessSpec(phi0_m3=roughness_coefficient(traffic.road),
                         seed=int(_sub_seed(traffic.seed, "road").integers(2**31 - 1)))
    x_on = -float(traffic.run_up_m)
    x_off = bridge_length_m + longest_wheelbase_m + STRETCH_BEYOND_M + TAPER_M
    return _RunUpProfile(base=generate_profile(spec, x_on - 1.0, x_off + 1.0), x_on=x_on, x_off=x_off)


@dataclass(frozen=True)
class StreamTruth:
    """What a simulated stream really was.

    Attributes
    ----------
    vehicles : tuple of StreamVehicle
    t0_s, dt_s : float
        The record's clock (samples at ``t0_s + i·dt_s``).
    n_samples : int
    channels : dict
        ``STATION.CHANNEL`` → ``{"offset": …, "drift_gain": …}`` (SI units; drift gain 0 off strain).
    drift : dict
        ``phase_rad``, ``period_s``, ``rate_per_h``: the strain drift's common terms (:class:`SensorNoise`).
    forces : dict of ndarray
        Each axle's force while it is on the deck (0 ≤ x ≤ L), at the record's samples:
        ``axle_vehicle``, ``axle_index``, ``axle_first_sample`` (record index of its first sample),
        ``axle_count``, ``axle_offset`` (into ``forces_n``), ``static_load_n``, and ``forces_n``
        (every axle's samples, concatenated).
    clusters, segments : int
        How the stream was simulated (module docstring).
    settings : dict
        The traffic and noise settings, the record's rate and duration.
    """

    vehicles: tuple[StreamVehicle, ...]
    t0_s: float
    dt_s: float
    n_samples: int
    channels: dict
    drift: dict
    forces: dict
    clusters: int
    segments: int
    settings: dict

    def vehicle_dict(self, v: StreamVehicle, length_m: float) -> dict:
        offsets = v.axle_offsets_m()
        first_seen = min(v.time_at(min(self.settings["detector_positions_m"], default=0.0)), v.arrival_s)
        end = self.t0_s + self.n_samples * self.dt_s
        return {"index": v.index, "kind": v.kind, "configuration": v.configuration, "axle_count": int(offsets.size),
                "groups": [list(g) for g in v.groups], "lane": v.lane, "lateral_position_m": v.lateral_position_m,
                "speed_m_s": v.speed_m_s, "arrival_s": v.arrival_s, "axle_spacings_m": list(v.spacings_m),
                "static_axle_loads_n": list(v.static_axle_loads_n), "gross_weight_n": float(sum(v.static_axle_loads_n)),
                "exit_s": float(v.time_at(length_m, offsets[-1])), "platoon": v.platoon or None,
                "complete": bool(first_seen >= self.t0_s and v.time_at(length_m, offsets[-1]) < end)}

    def to_dict(self) -> dict:
        length = self.settings["bridge_length_m"]
        rows = [self.vehicle_dict(v, length) for v in self.vehicles]
        for r in rows:
            r["with"] = []
        for i, r in enumerate(rows):  # the vehicles on the span at the same time (rows are in order of arrival)
            for other in rows[i + 1:]:
                if other["arrival_s"] >= r["exit_s"]:  # and so do all later arrivals
                    break
                r["with"].append(other["index"])
                other["with"].append(r["index"])
        for r in rows:
            r["with"].sort()
        return {"schema": TRUTH_SCHEMA, "t0_s": self.t0_s, "dt_s": self.dt_s, "n_samples": self.n_samples,
                "settings": self.settings, "vehicles": rows, "trucks": sum(v.kind == "truck" for v in self.vehicles),
                "cars": sum(v.kind == "car" for v in self.vehicles), "channels": self.channels, "drift": self.drift,
                "clusters": self.clusters, "segments": self.segments}

    def force_history(self, vehicle: int, axle: int) -> tuple[np.ndarray, np.ndarray]:
        """(time s, force N) of one axle while it is on the deck."""
        return force_history(self.forces, vehicle, axle, self.t0_s, self.dt_s)


def force_history(forces: dict, vehicle: int, axle: int, t0_s: float, dt_s: float):
    """(time s, force N) of one axle from a truth's force arrays (:attr:`StreamTruth.forces`, or the NPZ)."""
    rows = np.flatnonzero((forces["axle_vehicle"] == vehicle) & (forces["axle_index"] == axle))
    if rows.size != 1:
        raise KeyError(f"no axle {axle} of vehicle {vehicle} in the truth")
    r = int(rows[0])
    first, count, off = (int(forces[k][r]) for k in ("axle_first_sample", "axle_count", "axle_offset"))
    return t0_s + dt_s * np.arange(first, first + count), forces["forces_n"][off:off + count]


def _model_of(bridge) -> ModalModel:
    if isinstance(bridge, ModalModel):
        return bridge
    from ..bridge.cache import modal_model

    return modal_model(bridge)


def _decimation(settings: SolverSettings, sample_rate_hz: float) -> int:
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise CaseError("sample_rate", f"must be > 0 Hz, got {sample_rate_hz!r}")
    ratio = 1.0 / (sample_rate_hz * settings.time_step_s)
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-6 * ratio:
        raise CaseError("sample_rate", f"the record's step 1/{sample_rate_hz:g} Hz must be a whole number of solver "
                        f"steps ({settings.time_step_s:g} s)")
    return k


def simulate_stream(bridge, installation: Installation, traffic: TrafficSpec, duration_s: float,
                    sample_rate_hz: float = 500.0, settings: SolverSettings = SolverSettings(),
                    noise: SensorNoise = SensorNoise(), max_segment_s: float = 8.0, split: bool = True,
                    progress: Callable[[float], None] | None = None,
                    temperature: TemperatureSpec | None = None) -> tuple[StreamRecord, StreamTruth]:
    """Simulate a traffic stream over an installation: the record it makes, and the truth.

    Parameters
    ----------
    bridge : ModalModel or a bridge spec
        The *true* bridge (what the vehicles cross; the installation's own bridge is the
        identification model, which may differ).
    installation : Installation
        Stations, lanes, detectors; every station records one channel (:func:`installation_channels`).
    traffic : TrafficSpec
    duration_s : float
        Length of the record (s), from t = 0.
    sample_rate_hz : float
        The record's rate; ``1/sample_rate_hz`` must be a whole number of solver steps.
    settings : SolverSettings
        The solver's (``free_vibration_s`` is not used: the stream carries the bridge's vibration).
    noise : SensorNoise
    max_segment_s : float
        Longest piece simulated at once (s): bounds the memory (module docstring).
    split : bool
        False: one coupled run over the whole stream (the reference the pieces are equal to; its
        memory grows with the record: for short streams and tests).
    progress : callable, optional
        Called with the fraction of the record done.
    temperature : TemperatureSpec, optional
        The true bridge's stiffness following the deck's temperature (None: constant).

    Returns
    -------
    (StreamRecord, StreamTruth)
    """
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise CaseError("duration", f"must be > 0 s, got {duration_s!r}")
    model = _model_of(bridge)
    k_dec = _decimation(settings, sample_rate_hz)
    dt = float(settings.time_step_s)
    n_samples = int(math.floor(duration_s * sample_rate_hz + 1e-9))
    names = installation_channels(installation)
    stations = list(installation.stations)
    vehicles = draw_traffic(traffic, [lane.y_m for lane in installation.lanes], duration_s, model.length_m,
                            model.width_m)
    road = stream_road(traffic, model.length_m, max((v.wheelbase_m for v in vehicles), default=0.0))
    defl_rows, strain_rows = station_rows(model, stations, settings.strain_formula)
    # Accelerations come from the modal accelerations (as the solver forms them): the solver need not
    # form, nor statically correct, the accelerometers' deflections and strains.
    solver_stations = [st for st, name in zip(stations, names) if not name.endswith(".acceleration")]
    out = _Assembly(model, names, stations, n_samples, k_dec, k_dec * dt, defl_rows, strain_rows)
    temps = TemperedModels(model, temperature, noise.drift_period_s, temperature_phase(noise.seed))
    free_at = FreeVibrations(temps, dt, settings.integrator)  # the bridge alone, as stiff as at a step
    sim_settings = replace(settings, free_vibration_s=0.0)
    spans = [_Span(v, traffic.run_up_m, model.length_m, dt) for v in vehicles]
    spans.sort(key=lambda s: (s.k_in, s.vehicle.index))
    segments = clusters = 0
    y = np.zeros((model.n_modes, 2))  # the bridge's (q, q̇) at step k_state
    k_state = min((s.k_in for s in spans), default=0)
    peak = 0.0
    i = 0
    carried: dict[int, tuple] = {}
    active: list[_Span] = []
    max_steps = math.inf if not split else max(1, int(round(max_segment_s / dt)))
    min_steps = int(round(1.0 / dt))
    while i < len(spans) or active:
        if not active:  # a new cluster: the free vibration through the gap
            clusters += 1
            k_a = max(spans[i].k_in, k_state)
            free = free_at(k_state)
            out.free(free, y, k_state, k_a, FREE_VIBRATION_CUTOFF * peak)
            y = free.advance(y, k_a - k_state)
            if np.max(np.abs(y), initial=0.0) <= FREE_VIBRATION_CUTOFF * peak:
                y = np.zeros_like(y)
            k_state = k_a
        k_a = k_state
        seg = list(active)
        end = max((s.k_out for s in seg), default=k_a)
        cut = None
        while i < len(spans) and (spans[i].k_in <= end or not split):
            s = spans[i]
            if s.k_in > k_a + min_steps and max(end, s.k_out) - k_a > max_steps:
                cut = s.k_in
                break
            seg.append(s)
            end = max(end, s.k_out)
            i += 1
        segments += 1
        res = _simulate_segment(temps.at(k_a * dt), seg, k_a, y, carried, road, solver_stations, sim_settings)
        n_t = res.time_s.size
        if cut is not None and cut - k_a > n_t - 1:  # every vehicle has left by the cut: a cluster's end
            cut = None
        k_end = k_a + n_t - 1 if cut is None else cut
        out.segment(res, seg, k_a, k_end + (1 if cut is None else 0))
        n = k_end - k_a
        y = np.stack([res.modal_displacement[n], res.modal_velocity[n]], axis=1)
        peak = max(peak, float(np.max(np.abs(res.modal_displacement), initial=0.0)))
        carried = {}
        if cut is not None:
            base = 0
            active = []
            for s in seg:
                n_dof = s.vehicle.vehicle.linear_model().n_dof
                if s.t_exit > cut * dt:  # its last axle still before x = L: it goes on in the next segment
                    carried[s.vehicle.index] = (res.vehicle_displacement[n, base:base + n_dof].copy(),
                                                res.vehicle_velocity[n, base:base + n_dof].copy())
                    active.append(s)
                base += n_dof
            k_state = cut
        else:
            active = []
            k_state = k_end + 1
            y = free_at(k_end).advance(y, 1)
        del res
        if progress is not None:
            progress(min(1.0, max(0.0, k_state * dt / duration_s)))
    out.free(free_at(k_state), y, k_state, max(k_state, n_samples * k_dec), FREE_VIBRATION_CUTOFF * peak)
    channels = out.channels
    hits = _hits(vehicles, installation, noise, n_samples / sample_rate_hz)
    meta, drift = _add_noise(channels, names, 1.0 / sample_rate_hz, noise)
    record = StreamRecord(t0_s=0.0, dt_s=1.0 / sample_rate_hz, channels=channels, hits=hits)
    info = {"duration_s": float(duration_s), "sample_rate_hz": float(sample_rate_hz), "bridge_length_m": model.length_m,
            "lanes_y_m": [lane.y_m for lane in installation.lanes],
            "detector_positions_m": list(installation.detector_positions_m),
            "solver": {"time_step_s": dt, "integrator": settings.integrator},
            "traffic": _plain(asdict(traffic)), "noise": asdict(noise), "max_segment_s": max_segment_s, "split": split,
            "temperature": temps.summary()}
    truth = StreamTruth(vehicles=tuple(vehicles), t0_s=0.0, dt_s=1.0 / sample_rate_hz, n_samples=n_samples,
                        channels=meta, drift=drift, forces=out.forces(), clusters=clusters, segments=segments,
                        settings=info)
    if progress is not None:
        progress(1.0)
    return record, truth


def _plain(d):
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


class _Span:
    """A vehicle's time on the stretch, in solver steps: from its run-up to its last axle leaving."""

    def __init__(self, v: StreamVehicle, run_up_m: float, length_m: float, dt: float):
        self.vehicle = v
        self.t_exit = v.time_at(length_m, v.wheelbase_m)
        self.k_in = int(math.floor((v.time_at(-run_up_m) - _GUARD_S) / dt))
        self.k_out = int(math.ceil(self.t_exit / dt)) + 1


def _simulate_segment(model, seg, k_a, y, carried, road, stations, settings):
    dt = settings.time_step_s
    vehicles = [s.vehicle.at(s.vehicle.speed_m_s * (k_a * dt - s.vehicle.arrival_s)) for s in seg]
    state = InitialState(modal_displacement=y[:, 0].copy(), modal_velocity=y[:, 1].copy(),
                         vehicles=tuple(carried.get(s.vehicle.index) for s in seg))
    return simulate(model, vehicles, road, stations, settings, initial_state=state)


class _Assembly:
    """The record's arrays and the axles' force histories, filled piece by piece."""

    def __init__(self, model, names, stations, n_samples, k_dec, dt_rec, defl_rows, strain_rows):
        self.model, self.names, self.stations, self.k_dec, self.dt_rec = model, names, stations, k_dec, dt_rec
        self.n_samples = n_samples
        self.channels = {name: np.zeros(n_samples) for name in names}
        rows = []
        for name, st in zip(names, stations):
            kind = name.rsplit(".", 1)[1]
            i = stations.index(st)
            if kind == "strain" and strain_rows is None:
                raise CaseError("installation.response", model.no_strain_reason())
            rows.append((kind, defl_rows[i] if kind != "strain" else strain_rows[i]))
        self.rows = rows
        self._force: dict[tuple[int, int], list] = {}  # (vehicle, axle) → pieces (first sample, forces, static)

    def _sample_range(self, k_from: int, k_to: int):
        """Record samples whose solver step is in [k_from, k_to)."""
        s0 = max(0, -(-k_from // self.k_dec))
        s1 = min(self.n_samples, -(-k_to // self.k_dec))
        return s0, max(s0, s1)

    def segment(self, res, seg, k_a: int, k_stop: int) -> None:
        s0, s1 = self._sample_range(k_a, k_stop)
        if s1 > s0:
            local = np.arange(s0, s1) * self.k_dec - k_a
            for name, st, (kind, row) in zip(self.names, self.stations, self.rows):
                if kind == "acceleration":
                    self.channels[name][s0:s1] = res.modal_acceleration[local] @ row
                else:
                    resp = res.stations[st.name]
                    self.channels[name][s0:s1] = (resp.deflection_m if kind == "deflection" else resp.strain)[local]
        length = self.model.length_m
        for ax in res.axles:
            v = seg[ax.vehicle].vehicle
            o = v.axle_offsets_m()[ax.axle]
            a0 = max(s0, int(math.ceil(v.time_at(0.0, o) / self.dt_rec - 1e-9)))
            a1 = min(s1, int(math.floor(v.time_at(length, o) / self.dt_rec + 1e-9)) + 1)
            if a1 > a0:
                self._force.setdefault((v.index, ax.axle), []).append(
                    (a0, ax.true_force_n[np.arange(a0, a1) * self.k_dec - k_a], ax.static_load_n))

    def free(self, free: FreeVibration, y, k_from: int, k_to: int, cutoff: float) -> None:
        """Records of the free vibration from state ``y`` at step ``k_from`` over steps [k_from, k_to)."""
        s0, s1 = self._sample_range(k_from, k_to)
        if s1 <= s0 or not y.any():
            return
        q, qd = free.samples(y, s0 * self.k_dec - k_from, self.k_dec, s1 - s0, cutoff)
        for name, (kind, row) in zip(self.names, self.rows):
            if kind == "acceleration":
                self.channels[name][s0:s1] = (-(free.omega2 * q) - free.c2 * qd) @ row
            else:
                self.channels[name][s0:s1] = q @ row

    def forces(self) -> dict:
        keys = sorted(self._force)
        first, count, offset, veh, axle, static, parts = [], [], [], [], [], [], []
        total = 0
        for key in keys:
            pieces = sorted(self._force[key], key=lambda p: p[0])
            start = pieces[0][0]
            values = np.concatenate([p[1] for p in pieces])
            veh.append(key[0])
            axle.append(key[1])
            first.append(start)
            count.append(values.size)
            offset.append(total)
            static.append(pieces[0][2])
            parts.append(values)
            total += values.size
        ints = lambda v: np.asarray(v, dtype=np.int64)  # noqa: E731
        return {"axle_vehicle": ints(veh), "axle_index": ints(axle), "axle_first_sample": ints(first),
                "axle_count": ints(count), "axle_offset": ints(offset), "static_load_n": np.asarray(static, float),
                "forces_n": np.concatenate(parts) if parts else np.zeros(0)}


def _hits(vehicles, installation: Installation, noise: SensorNoise, end_s: float) -> np.ndarray:
    """Every axle's hit on every detector of its lane, in the record (unlabelled)."""
    if not installation.detector_positions_m:
        return hits_array([], [], [])
    lanes, xs, ts = [], [], []
    for lane in range(len(installation.lanes)):
        in_lane = [v for v in vehicles if v.lane == lane]
        if not in_lane:
            continue
        spec = DetectorSpec(positions_m=tuple(installation.detector_positions_m), resolution_s=noise.hit_resolution_s,
                            jitter_s=noise.hit_jitter_s,
                            seed=int(np.random.SeedSequence([noise.seed, 11, lane]).generate_state(1)[0]))
        # On the record's clock: each vehicle's front axle at x = −v·arrival at t = 0.
        for h in simulate_hits([v.at(-v.speed_m_s * v.arrival_s) for v in in_lane], spec):
            for k, x in enumerate(h.positions_m):
                t = h.times_s[k]
                ok = np.isfinite(t) & (t >= 0.0) & (t < end_s)
                lanes += [lane] * int(ok.sum())
                xs += [float(x)] * int(ok.sum())
                ts += t[ok].tolist()
    return hits_array(lanes, xs, ts)


def _add_noise(channels: dict, names, dt_s: float, noise: SensorNoise) -> tuple[dict, dict]:
    """Offsets, the strain drift and white noise added to every channel in place (module docstring)."""
    phase = temperature_phase(noise.seed)
    period = noise.drift_period_s
    amp = noise.strain_drift_per_h / 3600.0 * period / (2 * np.pi)
    meta = {}
    for j, name in enumerate(names):
        kind = name.rsplit(".", 1)[1]
        rng = np.random.default_rng(np.random.SeedSequence([noise.seed, 13, j]))
        offset = float(rng.normal(0.0, noise.offset_std(kind))) if noise.offset_std(kind) > 0 else 0.0
        gain = float(rng.normal(1.0, 0.3)) if kind == "strain" and amp > 0 else 0.0
        x = channels[name]
        chunk = 1 << 18
        for start in range(0, x.size, chunk):
            stop = min(x.size, start + chunk)
            seg = x[start:stop]
            seg += offset
            if gain:
                t = dt_s * np.arange(start, stop)
                seg += gain * amp * (np.sin(2 * np.pi * t / period + phase) - np.sin(phase))
            if noise.rms(kind) > 0:
                seg += noise.rms(kind) * rng.standard_normal(stop - start)
        meta[name] = {"offset": offset, "drift_gain": gain}
    return meta, {"phase_rad": phase, "period_s": period, "rate_per_h": noise.strain_drift_per_h}


def write_forces(truth: StreamTruth, path) -> None:
    """The truth's force histories as a compressed NPZ (atomically), with the record's clock."""
    from ..simulation.results import write_npz_atomic

    write_npz_atomic({**truth.forces, "t0_s": np.array(truth.t0_s), "dt_s": np.array(truth.dt_s)}, path)
