"""Tyre contact patches: a wheel's load spread over a rectangle instead of a point.

Kirchhoff plate theory gives a point load a curvature that grows like ``log(1/r)`` beneath it, so
the strain at a station for a wheel passing over it has no finite point-load value: a finite
element model returns a number that grows with the mesh (24×16, 48×32, 96×64 elements gave
1.90, 2.07, 2.24 × 10⁻¹⁰ /N at the paper's station S2). A real tyre presses on an area. Averaging
the influence field over that area, which by reciprocity is the station's strain under the load
spread uniformly over the patch, is finite and converges with the mesh.

Default patch: 0.25 m along the direction of travel × 0.50 m across, the design-truck tyre contact
area of the AASHTO LRFD bridge specifications (dual tyres, 10 in × 20 in). It applies to each
wheel: to both wheels of an axle given a track, or to the single wheel of an axle without one.

Only strain fields on decks with a width (plates, imported plate modes) are averaged: there the
point value is singular. Deflection under a point load is finite and its patch average differs
from it by ``O(a²·∂²w)``, so deflection stays a point-load quantity; so do beams.

For the plate's bicubic fields the average is exact: the patch is split at element boundaries and
each piece integrated in closed form (the shape functions are cubics). For any other field (a
modal sum of smooth spline shapes) a 4 × 4 Gauss rule over the patch is used.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernels
from ._kernels import plate_patch_average  # noqa: F401 - compiled (see _jit); a plate field calls it from here

#: Default tyre contact patch (m): AASHTO LRFD design tyre, 10 in × 20 in.
DEFAULT_LENGTH_M = 0.25
DEFAULT_WIDTH_M = 0.50


@dataclass(frozen=True)
class ContactPatch:
    """A wheel's contact rectangle, centred on the wheel.

    Parameters
    ----------
    length_m : float
        Extent along x, the direction of travel (m), > 0.
    width_m : float
        Extent along y, across the deck (m), > 0.
    """

    length_m: float = DEFAULT_LENGTH_M
    width_m: float = DEFAULT_WIDTH_M

    def __post_init__(self):
        for name in ("length_m", "width_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"contact patch {name} must be > 0 m, got {value}")


DEFAULT_PATCH = ContactPatch()


def averages(response: str, width_m: float) -> bool:
    """True when a field of this response on a deck this wide is patch-averaged (see module doc)."""
    return response == "strain" and width_m > 0.0


# ---------------------------------------------------------------------------------------------
# Exact averages of bicubic BFS fields (compiled: core.vehicles._jit)
# ---------------------------------------------------------------------------------------------


def patch_weights(u, half, length, n_el, n_dofs):
    """Weights ``w`` (n_dofs,) with ``w · c`` the average over ``[u − half, u + half]`` of the 1-D
    Hermite field with DOFs ``c`` (the part beyond ``[0, length]`` counting as zero)."""
    le = length / n_el
    lo = min(max(u - half, 0.0), length)
    hi = min(max(u + half, 0.0), length)
    cap = int(np.ceil(2.0 * half / le)) + 2
    elems = np.empty(cap, np.int64)
    integrals = np.empty((cap, 4))
    w = np.zeros(n_dofs)
    for i in range(_kernels.element_pieces(lo, hi, n_el, le, elems, integrals)):
        w[2 * elems[i]:2 * elems[i] + 4] += integrals[i]
    return w / (2.0 * half)


# ---------------------------------------------------------------------------------------------
# Gauss averages of smooth fields
# ---------------------------------------------------------------------------------------------

_GAUSS_T, _GAUSS_W = np.polynomial.legendre.leggauss(4)


def gauss_patch_average(field, x, y, a, b, length, width):
    """Patch averages of a smooth field ``field(x, y)`` by a 4 × 4 Gauss rule over the on-deck part.

    Like :func:`plate_patch_average`, the average is over the whole patch: the part beyond the deck's
    edge (over a support) adds nothing to the station's response.
    """
    x0 = np.clip(x - 0.5 * a, 0.0, length)
    x1 = np.clip(x + 0.5 * a, 0.0, length)
    y0 = np.clip(y - 0.5 * b, 0.0, width)
    y1 = np.clip(y + 0.5 * b, 0.0, width)
    xs = 0.5 * (x0 + x1)[:, None] + 0.5 * (x1 - x0)[:, None] * _GAUSS_T[None, :]  # (n, 4)
    ys = 0.5 * (y0 + y1)[:, None] + 0.5 * (y1 - y0)[:, None] * _GAUSS_T[None, :]
    vals = field(np.repeat(xs, 4, axis=1).ravel(), np.tile(ys, (1, 4)).ravel()).reshape(x.size, 4, 4)
    weights = np.outer(_GAUSS_W, _GAUSS_W) / 4.0
    on_deck_share = (x1 - x0) * (y1 - y0) / (a * b)
    return np.einsum("pij,ij->p", vals, weights) * on_deck_share
