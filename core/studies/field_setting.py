"""What the accuracy study hands the identification that the truth does not: lateral positions,
sensor noise in absolute units, and realistic setting 2 ("field").

**Lateral position** (:data:`LATERAL_OPTIONS`). An installation knows a truck's lane (from its
detectors), not where in the lane it drives. The study's ``lateral`` option says which lateral
position the identification's axle paths carry:

* ``"lane_centre"`` (default): the centre line of the truck's lane (the traffic population's
  :data:`~core.vehicles.traffic.LANES_Y_M`), whatever its wander;
* ``"estimated"``: fitted from the records of a line of strain gauges across the span
  (:func:`core.wim.lateral.fit_lateral`, the traffic-stream weighing's estimate) through the
  identification model, searched in the lane's band; needs at least three stations at one ``x``;
* ``"true"``: the truck's actual position, wander included (the idealised inverse problem only).

Every axle gets two wheels :data:`~core.vehicles.traffic.TRACK_M` apart about that position.

**Absolute sensor noise** (:class:`AbsoluteNoise`): white noise of a stated RMS per sample (strain,
deflection, acceleration), a constant offset per channel and a linear drift, then the offset
removed as an installation does: the mean of the samples before the first axle reaches the bridge
(known from the detectors) is subtracted. What is left is the noise, the drift since the quiet
stretch and the error of that mean.

**Realistic setting 2** (:func:`field_setting`): see ``docs/accuracy.md``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import CaseError
from ..identification import Measurements
from ..vehicles.traffic import LANES_Y_M, TRACK_M
from ..wim.stream import SensorNoise

LATERAL_OPTIONS = ("lane_centre", "estimated", "true")
#: Stations at one x (within this, m) form a line across the span.
LINE_TOLERANCE_M = 0.01


@dataclass(frozen=True)
class AbsoluteNoise:
    """Sensor noise in absolute units: the traffic stream's :class:`~core.wim.stream.SensorNoise` (white
    noise RMS and offset σ per kind of sensor; its defaults 0.2 µε, 2 µm, 0.002 m/s² RMS and 30 µε,
    0.1 mm, 0.005 m/s² offsets) with a linear drift of each channel at a rate drawn from N(0, rate²):
    the sensors' ``strain_drift_per_h`` for strain gauges, ``deflection_drift_per_h`` (m/h) for
    displacement transducers; accelerometers have their offset only.

    ``seed`` is that of the study's first truck (truck ``i`` uses ``seed + 1 + i``, a calibration run
    ``seed + 1000 + run``).
    """

    sensors: SensorNoise = field(default_factory=SensorNoise)
    deflection_drift_per_h: float = 1e-5
    seed: int | None = 1

    @classmethod
    def none(cls) -> AbsoluteNoise:
        """Perfect sensors."""
        return cls(SensorNoise.none(), 0.0)

    def describe(self) -> str:
        n = self.sensors
        return (f"absolute noise {1e6 * n.strain_rms:g} µε, {1e6 * n.deflection_rms:g} µm, {n.acceleration_rms:g} "
                f"m/s² RMS; offsets removed from the record before arrival; drift {1e6 * n.strain_drift_per_h:g} µε/h, "
                f"{1e6 * self.deflection_drift_per_h:g} µm/h")

    def to_dict(self) -> dict:
        n = self.sensors
        return {"strain_rms": n.strain_rms, "deflection_rms": n.deflection_rms, "acceleration_rms": n.acceleration_rms,
                "strain_offset_std": n.strain_offset_std, "deflection_offset_std": n.deflection_offset_std,
                "acceleration_offset_std": n.acceleration_offset_std, "strain_drift_per_h": n.strain_drift_per_h,
                "deflection_drift_per_h": self.deflection_drift_per_h, "seed": self.seed}

    def corrupt(self, samples: np.ndarray, kind: str, time_s: np.ndarray, quiet: np.ndarray,
                rng: np.random.Generator) -> np.ndarray:
        """``samples`` (n_t,) or (n_t, n_c) as the sensors record them, less the baseline an installation
        takes from the ``quiet`` samples (a mask over n_t: the bridge at rest)."""
        rms, offset = self.sensors.rms(kind), self.sensors.offset_std(kind)
        drift = {"strain": self.sensors.strain_drift_per_h, "deflection": self.deflection_drift_per_h}.get(kind, 0.0)
        x = np.array(samples, dtype=float)
        cols = x.reshape(x.shape[0], -1)
        t = np.asarray(time_s, dtype=float)
        for j in range(cols.shape[1]):
            cols[:, j] += (rng.normal(0.0, 1.0, t.size) * rms + rng.normal(0.0, 1.0) * offset
                           + rng.normal(0.0, 1.0) * drift / 3600.0 * (t - t[0]))
            cols[:, j] -= cols[quiet, j].mean() if quiet.any() else 0.0
        return cols.reshape(x.shape)


def quiet_mask(time_s: np.ndarray, paths, margin_s: float = 0.05) -> np.ndarray:
    """The samples before the first axle reaches the bridge (``x > 0`` on any path), less a margin."""
    x = np.stack([p.position_x_m for p in paths], axis=1)
    onto = np.flatnonzero((x > 0.0).any(axis=1))
    t_arrive = time_s[onto[0]] if onto.size else time_s[-1]
    return np.asarray(time_s) < t_arrive - margin_s


def noisy_measurements(res, settings, noise: AbsoluteNoise, seed: int | None, paths,
                       extra_strain: tuple[str, ...] = ()) -> tuple[Measurements, np.ndarray | None]:
    """A simulated run's records with absolute noise (the identification's channels), and the
    strain records (n_t, n_extra) of the ``extra_strain`` stations (a gauge line), noisy alike."""
    rng = np.random.default_rng(seed)
    quiet = quiet_mask(res.time_s, paths)
    responses = {}
    for name in settings.stations:
        st = res.stations[name]
        clean = st.deflection_m if settings.response == "deflection" else st.strain
        if clean is None:
            raise CaseError("identification.response", "the simulated bridge model gives no strain")
        responses[name] = noise.corrupt(clean, settings.response, res.time_s, quiet, rng)
    accelerations = {name: noise.corrupt(res.stations[name].acceleration_m_s2, "acceleration", res.time_s, quiet, rng)
                     for name in settings.accelerometers}
    gauges = None
    if extra_strain:
        gauges = np.stack([noise.corrupt(res.stations[n].strain, "strain", res.time_s, quiet, rng)
                           for n in extra_strain], axis=1)
    return Measurements(time_s=res.time_s, responses=responses, accelerations=accelerations,
                        modal_acceleration=res.modal_acceleration, modal_velocity=res.modal_velocity), gauges


def noisy_calibration_runs(runs, response: str, noise: AbsoluteNoise):
    """The calibration runs' records with the same absolute noise (seeds ``noise.seed + 1000 + run``)."""
    out = []
    for i, run in enumerate(runs):
        rng = np.random.default_rng(None if noise.seed is None else noise.seed + 1000 + i)
        rec = noise.corrupt(run.records, response, run.time_s, quiet_mask(run.time_s, run.paths), rng)
        out.append(dataclasses.replace(run, records=rec))
    return out


def gauge_line(stations) -> tuple:
    """The largest set (≥ 3) of stations at one x with distinct y, sorted by y; () when there is none."""
    best: list = []
    for s in stations:
        line = [t for t in stations if abs(t.x_m - s.x_m) <= LINE_TOLERANCE_M]
        if len({round(t.y_m, 6) for t in line}) == len(line) and len(line) > len(best):
            best = line
    return tuple(sorted(best, key=lambda t: t.y_m)) if len(best) >= 3 else ()


def check_lateral(option: str, stations, response_has_strain: bool = True) -> tuple:
    """The gauge line the ``option`` needs (() unless "estimated"); a CaseError naming ``lateral`` otherwise."""
    if option not in LATERAL_OPTIONS:
        raise CaseError("lateral", f"must be one of {LATERAL_OPTIONS}, got {option!r}")
    if option != "estimated":
        return ()
    line = gauge_line(stations)
    if not line:
        raise CaseError("lateral", "'estimated' needs a line of at least three strain gauges across the span "
                        "(stations at one x, distinct y); this installation has none: use 'lane_centre'")
    if not response_has_strain:
        raise CaseError("lateral", "'estimated' fits strain records: the bridge model gives no strain")
    return line


def with_lateral(paths, y_m: float, track_m: float = TRACK_M) -> list:
    """The axle paths with their wheels ``track_m`` apart about ``y_m`` (one wheel on a beam)."""
    wheels = (float(y_m),) if len(paths[0].wheel_y_m) == 1 else (y_m - 0.5 * track_m, y_m + 0.5 * track_m)
    return [dataclasses.replace(p, wheel_y_m=tuple(float(w) for w in wheels)) for p in paths]


def estimate_lateral(model, line, gauges: np.ndarray, time_s: np.ndarray, paths, lane: int,
                     lanes_y_m=LANES_Y_M) -> float:
    """The truck's lateral position from the gauge line's records (:func:`core.wim.lateral.fit_lateral`)."""
    from ..wim.lateral import fit_lateral, lane_bands, response_tables

    tables = response_tables(model, list(line), "strain")
    x = np.stack([p.position_x_m for p in paths], axis=1)
    dt = float(np.mean(np.diff(time_s)))
    f1 = float(model.frequencies_hz[0]) if getattr(model, "n_modes", 0) else None
    band = lane_bands(lanes_y_m, float(model.width_m))[lane]
    fit = fit_lateral(gauges, dt, tables, [x], [lanes_y_m[lane]], [band], TRACK_M, f1, sweeps=1)
    return float(fit.lateral_position_m[0])


def lateral_summary(rows: list[dict]) -> dict:
    """RMS and largest error (m) of the lateral positions used, over the trucks."""
    e = np.array([r["lateral"]["error_m"] for r in rows if "lateral" in r], dtype=float)
    if e.size == 0:
        return {"rms_error_m": None, "max_abs_error_m": None, "n": 0}
    return {"rms_error_m": float(math.sqrt(np.mean(e**2))), "max_abs_error_m": float(np.max(np.abs(e))),
            "n": int(e.size)}
