"""What an identification is given: the settings (the case file's ``identification`` block), the
measurement noise of a simulated record, the measurements, and the linear problem ``R = H F`` a
strategy solves. Plain data, so that the strategy registry and the problem builder can share it
without importing each other.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..vehicles.contact import DEFAULT_PATCH, ContactPatch


INERTIA = ("none", "full", "sensors")


RESPONSES = ("deflection", "strain")


NOISE_MODELS = ("std", "proportional")


INFLUENCE = ("auto", "static", "modal")

#: The whole-crossing method's ``load_prior`` (a share of the mean static axle weight): its bounds.
LOAD_PRIOR_RANGE = (0.01, 10.0)


@dataclass(frozen=True)
class NoiseSpec:
    """Measurement noise added to every channel used.

    ``"std"``: ``R + E·σ(R)·N(0, 1)`` with σ the standard deviation of the clean record;
    ``"proportional"``: ``R·(1 + E·N(0, 1))``. ``level`` is E (0.05 = 5 %).
    """

    level: float = 0.0
    model: str = "std"
    seed: int | None = 0


@dataclass(frozen=True)
class IdentificationSettings:
    """How to identify (the case file's ``identification`` block).

    Parameters
    ----------
    response : {"deflection", "strain"}
    stations : tuple of str
        Names of the stations whose response is used.
    method : str
        A registered strategy (:func:`core.identification.strategy_names`): "paper", "moses" or
        "crossing" in this release.
    inertia : {"none", "full", "sensors"}
        "none": conventional B-WIM; "full": the paper's idealisation, the inertia term from the
        accelerations of the whole bridge (modal accelerations of the simulation); "sensors":
        estimated from the accelerometers named in ``accelerometers`` by modal expansion.
    accelerometers : tuple of str
        Station names whose accelerations are measured (for ``inertia="sensors"``).
    regularization : float or {"auto", "gcv", "lcurve"}
        A dimensionless weight, or a rule to choose it ("auto" = GCV, generalised cross-validation).
        What the weight weighs depends on the strategy (its ``regularization_meaning``): the
        per-step Tikhonov λ for "paper", the time-smoothness weight α for "crossing"; "moses"
        uses none.
    noise : NoiseSpec
    influence : {"auto", "static", "modal"}
        Influence surfaces from the model's static stiffness (the paper's) or its truncated modes;
        "auto": static where the model has a stiffness (plate, beam), modal for imported modes.
    include_damping : bool or None
        Also subtract the response to the bridge's modal damping forces. None: the strategy's
        default (:meth:`~core.identification.registry.Strategy.default_damping`): no for
        ``"paper"`` (its eq. 23 neglects damping), yes for the other methods whenever an inertia
        term is used (with ``"sensors"`` the modal velocities are the integral of the estimated
        modal accelerations from rest).
    trim_fraction : float
        Share of the span excluded at each end for the trimmed error (the paper's conclusion 5).
    strain_formula : {"exact", "three_node"}
        How the strain records were formed (the simulation's ``solver.strain_formula``); the strain
        influence surfaces and inertia terms are formed the same way.
    contact_patch : ContactPatch or None
        The tyre contact patch the model assumes for each wheel: strain influence surfaces of a plate
        are averaged over it (a point load's strain is singular there, :mod:`core.vehicles.contact`). None:
        point loads.
    load_prior : float or None
        The whole-crossing method's prior on the time-varying loads (``"crossing"`` only): the standard
        deviation of every axle's load about its static weight, as a share of the mean static axle weight
        of the vehicles identified together (a vehicle-dynamics prior: a truck's body bounce and axle hop rarely move an axle's
        load by more than a third of its static value). None (default): a weak prior, ten times the
        loads' spread measured mid-span, which decides the loads only where the records say nothing
        (docs/method.md).
    """

    response: str = "deflection"
    stations: tuple[str, ...] = ()
    method: str = "paper"
    inertia: str = "full"
    accelerometers: tuple[str, ...] = ()
    regularization: float | str = "auto"
    noise: NoiseSpec = NoiseSpec()
    influence: str = "auto"
    include_damping: bool | None = None
    trim_fraction: float = 0.1
    strain_formula: str = "exact"
    contact_patch: ContactPatch | None = DEFAULT_PATCH
    load_prior: float | None = None


@dataclass(frozen=True)
class Measurements:
    """What the sensors recorded.

    Attributes
    ----------
    time_s : ndarray (n_t,)
    responses : mapping of station name → ndarray (n_t,)
        Deflection (m, downward) or strain (tension positive) per station.
    accelerations : mapping of station name → ndarray (n_t,)
        Vertical accelerations (m/s², downward) at accelerometer stations.
    modal_acceleration, modal_velocity : ndarray (n_t, n_modes) or None
        The whole bridge's motion, available only from a simulation (``inertia="full"``).
    """

    time_s: np.ndarray
    responses: Mapping[str, np.ndarray]
    accelerations: Mapping[str, np.ndarray] = field(default_factory=dict)
    modal_acceleration: np.ndarray | None = None
    modal_velocity: np.ndarray | None = None


@dataclass(frozen=True)
class Problem:
    """The linear problem ``R = H F`` of one crossing, in scaled units.

    Both ``H`` and ``R`` are divided by the peak influence value ``h_scale``, so the largest
    ``|H|`` is 1 and ``F`` comes out in newtons; a dimensionless regularisation weight then has the
    same meaning on every bridge.
    """

    H: np.ndarray  # (n_t, n_s, n_a) influence values (scaled: max |H| = 1)
    R: np.ndarray  # (n_t, n_s) responses minus the bridge's own part (scaled like H)
    on: np.ndarray  # (n_t, n_a) axle on the span (0 < x < L)
    h_scale: float  # physical influence = H · h_scale
    #: Pairs of neighbouring axles of one vehicle closer than GROUP_SPACING_M (tandem, tridem):
    #: strategies may assume they share their group's load.
    group_pairs: tuple = ()
    #: The bridge's own (inertia, damping) response subtracted from the records, (n_t, n_s), physical
    #: units; None when not known.
    bridge_part: np.ndarray | None = None
