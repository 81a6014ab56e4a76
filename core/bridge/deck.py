"""The one rule for "on the deck".

The deck occupies ``0 ≤ x ≤ length_m`` and, for a deck with a width, ``0 ≤ y ≤ width_m``; a beam
(``width_m == 0``) ignores ``y``. Points within :data:`EDGE_TOL` (relative to the extent, at least
1 m) outside an edge count as on it, so that a coordinate computed with round-off (``12.000000000000002``
for a 12 m span) is not refused or dropped. Every check in the engine and the case-file schema goes
through :func:`on_deck`.
"""
from __future__ import annotations


import numpy as np



#: Points this far outside the deck (relative to its extent, at least 1 m) still count as on its edge.
EDGE_TOL = 1e-9


def on_deck(x, y, length_m: float, width_m: float) -> np.ndarray:
    """Boolean mask of the points ``(x, y)`` that lie on the deck, edges included.

    Parameters
    ----------
    x, y : array_like, broadcastable
        Deck coordinates (m); ``y`` may be None, and is ignored when ``width_m == 0`` (a beam).
    length_m, width_m : float
        Deck extent (m).

    Returns
    -------
    ndarray of bool
        NaN coordinates are off the deck.
    """
    x = np.asarray(x, dtype=float)
    tol_x = EDGE_TOL * max(length_m, 1.0)
    inside = (x >= -tol_x) & (x <= length_m + tol_x)
    if width_m > 0.0 and y is not None:
        y = np.asarray(y, dtype=float)
        tol_y = EDGE_TOL * max(width_m, 1.0)
        inside = inside & (y >= -tol_y) & (y <= width_m + tol_y)
    return inside


def point_on_deck(x: float, y: float, length_m: float, width_m: float) -> bool:
    """:func:`on_deck` for one point (plain floats; no arrays for a single comparison)."""
    x, y = float(x), float(y)
    tol_x = EDGE_TOL * max(length_m, 1.0)
    if not (-tol_x <= x <= length_m + tol_x):
        return False
    if width_m > 0.0:
        tol_y = EDGE_TOL * max(width_m, 1.0)
        return -tol_y <= y <= width_m + tol_y
    return True


def deck_extent_text(length_m: float, width_m: float) -> str:
    """The deck's extent in words for error messages: ``0 ≤ x ≤ 12, 0 ≤ y ≤ 8``."""
    return f"0 ≤ x ≤ {length_m:g}" + (f", 0 ≤ y ≤ {width_m:g}" if width_m > 0 else "")


def off_deck_message(name: str, x_m: float, y_m: float, length_m: float, width_m: float) -> str:
    return f"station {name!r} at ({x_m:g}, {y_m:g}) m is off the deck ({deck_extent_text(length_m, width_m)})"
