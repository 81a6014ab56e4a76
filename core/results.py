"""Results of a simulated crossing, and their JSON form (schema ``axleload.result/1``).

Units are SI: deflection (m, downward positive), strain (bottom fibre, longitudinal, tension
positive, dimensionless), acceleration (m/s², downward positive), forces (N, compression positive).
"""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

RESULT_SCHEMA = "axleload.result/1"


@dataclass(frozen=True)
class AxleResult:
    """One axle's path and its interaction force history."""

    vehicle: int
    axle: int
    position_x_m: np.ndarray
    lateral_position_m: float
    static_load_n: float
    true_force_n: np.ndarray
    wheel_released: np.ndarray  # True where a wheel of this axle had lost contact

    def on_bridge(self, length_m: float) -> np.ndarray:
        """Boolean mask of the time steps at which the axle is on the bridge."""
        return (self.position_x_m >= 0.0) & (self.position_x_m <= length_m)


@dataclass(frozen=True)
class StationResponse:
    x_m: float
    y_m: float
    deflection_m: np.ndarray
    strain: np.ndarray | None
    acceleration_m_s2: np.ndarray


@dataclass(frozen=True)
class SimulationResult:
    """Everything a crossing produced.

    Attributes
    ----------
    time_s : ndarray (n_t,)
    frequencies_hz : ndarray (n_modes,)
    axles : list of AxleResult
    stations : dict of name → StationResponse
    modal_displacement, modal_velocity, modal_acceleration : ndarray (n_t, n_modes)
        Modal coordinates q, q̇, q̈ (mass-normalised modes).
    vehicle_displacement : ndarray (n_t, n_vehicle_dof)
    road : RoadProfile
        The profile the wheels ran over.
    bridge_length_m : float
    """

    time_s: np.ndarray
    frequencies_hz: np.ndarray
    axles: list[AxleResult]
    stations: dict[str, StationResponse]
    modal_displacement: np.ndarray
    modal_velocity: np.ndarray
    modal_acceleration: np.ndarray
    vehicle_displacement: np.ndarray
    road: Any = None
    bridge_length_m: float = 0.0
    static_correction: bool = False
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The result as plain JSON-ready data (schema ``axleload.result/1``)."""
        axles = []
        for ax in self.axles:
            entry = {
                "vehicle": ax.vehicle, "axle": ax.axle, "position_x": ax.position_x_m.tolist(),
                "lateral_position": ax.lateral_position_m, "static_load": ax.static_load_n,
                "true_force": ax.true_force_n.tolist(),
            }
            if ax.wheel_released.any():
                entry["contact_lost_steps"] = int(ax.wheel_released.sum())
            axles.append(entry)
        stations = {
            name: {
                "x": st.x_m, "y": st.y_m, "deflection": st.deflection_m.tolist(),
                "strain": None if st.strain is None else st.strain.tolist(),
                "acceleration": st.acceleration_m_s2.tolist(),
            }
            for name, st in self.stations.items()
        }
        out = {
            "schema": RESULT_SCHEMA,
            "time": self.time_s.tolist(),
            "modes": {"frequencies_hz": self.frequencies_hz.tolist()},
            "axles": axles,
            "stations": stations,
        }
        out.update(self.extra)
        return out


def write_json_atomic(data: dict, path: str | os.PathLike) -> Path:
    """Write ``data`` as JSON to ``path`` via a temporary file, so a failure leaves no partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(data, fh, allow_nan=False)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
