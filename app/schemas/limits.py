"""The physical plausibility bounds of the case file's numbers: one table, used by every schema.

A number outside its bound is no bridge or vehicle an engineer would build, and past a point the
engine's numerics break down (an eigen-solve of a plate of E = 1e308 Pa overflows; a beam of
1e-45 m has frequencies of 1e92 Hz): such input is refused by the schema, with a 422 naming the
field and the limit, before any work. The bounds are wide: a laboratory model and the largest
spans built are inside them. ``docs/case-file.md`` lists them (a test keeps it in step).

:func:`bounded` makes a pydantic ``Field`` from an entry; :func:`each` the item type of a list of
such numbers (per-axle values). The bounds show in the OpenAPI document as ``minimum`` and
``maximum`` (or ``exclusiveMinimum``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import Field


def _number(value: float) -> str:
    """``1e6`` rather than ``1e+06``, ``0.25`` as it is."""
    text = f"{value:.6g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        return f"{mantissa}e{int(exponent)}"
    return text


@dataclass(frozen=True)
class Bound:
    """A closed range ``lo ≤ x ≤ hi`` (``lo`` excluded when ``open_low``) in ``unit``."""

    lo: float
    hi: float
    unit: str
    open_low: bool = False

    def text(self) -> str:
        """The range as the descriptions and docs write it: ``1e6 ≤ x ≤ 1e13 Pa``."""
        unit = "" if self.unit == "-" else f" {self.unit}"
        return f"{_number(self.lo)} {'<' if self.open_low else '≤'} x ≤ {_number(self.hi)}{unit}"

    def field_kwargs(self) -> dict:
        low = {"gt": self.lo} if self.open_low else {"ge": self.lo}
        return {**low, "le": self.hi, "allow_inf_nan": False}


#: Every bounded quantity of the case file, by the name its fields use here.
LIMITS: dict[str, Bound] = {
    # bridges
    "span": Bound(0.1, 500.0, "m"),                       # length of a beam or plate
    "deck_width": Bound(0.1, 100.0, "m"),
    "thickness": Bound(0.01, 10.0, "m"),
    "density": Bound(10.0, 1e5, "kg/m³"),                 # foam to steel with non-structural mass smeared in
    "elastic_modulus": Bound(1e6, 1e13, "Pa"),            # rubber-like to ten times steel
    "flexural_rigidity": Bound(1e2, 1e14, "N·m²"),        # a laboratory bar to the stiffest box girder
    "mass_per_length": Bound(1.0, 1e6, "kg/m"),
    "bottom_fibre_distance": Bound(1e-3, 20.0, "m"),
    "bearing_stiffness": Bound(1e3, 1e16, "N/m"),         # (plate: per metre of edge)
    "rotational_stiffness": Bound(0.0, 1e16, "N·m/rad"),  # 0: pinned
    "zone_factor": Bound(0.01, 10.0, "-"),
    "zone_position": Bound(0.0, 500.0, "m"),
    "modes_from_file": Bound(1, 500, "-"),
    # vehicles
    "speed": Bound(1e-3, 100.0, "m/s"),                   # a crawl of 1 mm/s to 360 km/h
    "position": Bound(-1000.0, 1000.0, "m"),              # start and lateral position
    "track": Bound(0.1, 5.0, "m"),
    "load": Bound(1.0, 1e7, "N"),                         # a moving force
    "vehicle_mass": Bound(1.0, 1e6, "kg"),                # body, sprung or SDOF mass
    "unsprung_mass": Bound(1.0, 1e5, "kg"),
    "pitch_inertia": Bound(1.0, 1e9, "kg·m²"),
    "vehicle_stiffness": Bound(1.0, 1e10, "N/m"),         # suspension and tyre springs
    "vehicle_damping": Bound(0.0, 1e8, "N·s/m"),          # suspension and tyre dampers
    "axle_spacing": Bound(0.1, 50.0, "m"),
    "cg_from_front": Bound(0.0, 1500.0, "m"),             # (and between the first and last axle)
    # the crossing
    "patch_size": Bound(0.01, 2.0, "m"),
    "time_step": Bound(1e-6, 0.1, "s"),
    "profile_x": Bound(-1e4, 1e4, "m"),
    "profile_elevation": Bound(-10.0, 10.0, "m"),
    "regularization": Bound(0.0, 1e12, "-"),
}


#: Bounds of dimensionless ratios of several numbers, where each number alone is plausible but their
#: combination is not, and the eigen-solve breaks down (found by sampling every bound above).
RATIOS: dict[str, Bound] = {
    # A plate's length over its width, and an element's, (length / mesh.nx) / (width / mesh.ny).
    "plate_aspect": Bound(0.01, 100.0, "-"),
    "element_aspect": Bound(0.05, 20.0, "-"),
    # A bearing's stiffness relative to the deck's bending stiffness: k·L³/EI (beam), k·L³/D (plate,
    # D = E·t³ / (12 (1 − ν²)), k per metre of edge). Below, the deck floats on its bearings.
    "beam_bearing": Bound(1e-3, 1e16, "-"),
    "plate_bearing": Bound(1e-3, 1e12, "-"),
    # A plate's rotational restraint relative to the slab, k·L/D (about 1e6 is a fixed edge already).
    "plate_restraint": Bound(0.0, 1e8, "-"),
}


def check_ratio(name: str, value: float, field: str, what: str) -> None:
    """Refuse ``value`` outside ``RATIOS[name]`` with a ValueError naming ``field`` and the bound."""
    bound = RATIOS[name]
    if not bound.lo <= value <= bound.hi:
        raise ValueError(f"{field}: {what} is {value:.3g}, outside the plausible range {bound.text()}")


def bounded(name: str, default: Any = ..., description: str = "", **extra) -> Any:
    """A pydantic ``Field`` bounded by ``LIMITS[name]``, its range appended to ``description``."""
    bound = LIMITS[name]
    text = f"{description}, {bound.text()}" if description else bound.text()
    return Field(default, description=text, **bound.field_kwargs(), **extra)


def each(name: str) -> Any:
    """The item type of a list of numbers bounded by ``LIMITS[name]`` (one value per axle, say)."""
    return Annotated[float, Field(**LIMITS[name].field_kwargs())]
