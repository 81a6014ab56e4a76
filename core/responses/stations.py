"""Measuring stations, the one rule for "on the deck", and the layout checks of a case.

The deck occupies ``0 ≤ x ≤ length_m`` and, for a deck with a width, ``0 ≤ y ≤ width_m``; a beam
(``width_m == 0``) ignores ``y``. Points within :data:`EDGE_TOL` (relative to the extent, at least
1 m) outside an edge count as on it, so that a coordinate computed with round-off (``12.000000000000002``
for a 12 m span) is not refused or dropped. Every check in the engine and the case-file schema goes
through :func:`on_deck`.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..bridge.deck import off_deck_message, on_deck, point_on_deck
from ..errors import CaseError

__all__ = ["Station", "check_layout", "station_point"]  # the on-deck rule itself is core.bridge.deck's


@dataclass(frozen=True)
class Station:
    """A measuring point on the underside of the deck.

    Attributes
    ----------
    name : str
        Unique within a case.
    x_m, y_m : float
        Position on the deck (m); ``y_m`` is ignored on a beam.
    """

    name: str
    x_m: float
    y_m: float = 0.0


def station_point(bridge, station: Station) -> tuple[float, float]:
    """The station's ``(x, y)`` on ``bridge`` (``y = 0`` on a beam); ValueError when it is off the deck."""
    xs = float(station.x_m)
    ys = float(station.y_m) if bridge.width_m > 0.0 else 0.0
    if not (math.isfinite(xs) and math.isfinite(ys)) or not point_on_deck(xs, ys, bridge.length_m, bridge.width_m):
        raise ValueError(off_deck_message(station.name, station.x_m, station.y_m, bridge.length_m, bridge.width_m))
    return xs, ys


def check_layout(bridge, vehicles: Sequence, stations: Sequence[Station]) -> None:
    """Stations on the deck with unique names; vehicles with a positive speed and wheels on the deck.

    ``bridge`` is anything with ``length_m`` and ``width_m`` (a :class:`~core.bridge.base.ModalModel`).

    Raises
    ------
    CaseError
        Naming the field (``stations.2``, ``vehicles.0.speed``, ...).
    """
    if not vehicles:
        raise CaseError("vehicles", "at least one vehicle is needed")
    for i, st in enumerate(stations):
        if not point_on_deck(st.x_m, st.y_m, bridge.length_m, bridge.width_m):
            raise CaseError(f"stations.{i}", off_deck_message(st.name, st.x_m, st.y_m, bridge.length_m,
                                                              bridge.width_m))
    names = [st.name for st in stations]
    if len(set(names)) != len(names):
        raise CaseError("stations", "station names must be unique")
    for i, veh in enumerate(vehicles):
        if veh.speed_m_s <= 0:
            raise CaseError(f"vehicles.{i}.speed", f"must be > 0 m/s, got {veh.speed_m_s}")
        if bridge.width_m > 0:
            wheels = veh.wheel_y_m()
            lo, hi = min(wheels), max(wheels)
            if not on_deck(0.0, np.array([lo, hi]), bridge.length_m, bridge.width_m).all():
                raise CaseError(f"vehicles.{i}.lateral_position",
                                f"wheels at y = {lo:g}..{hi:g} m leave the deck width 0..{bridge.width_m:g} m")
