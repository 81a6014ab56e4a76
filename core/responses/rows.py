"""Station responses of the modal model: station rows, the static correction, inertia and damping.

Modal superposition gives ``q_j = (Σ_c φ_j(A_c) P_c − q̈_j − 2 ξ_j ω_j q̇_j) / ω_j²``, so every
station response ``r = Σ_j s_j q_j`` (``s_j`` the deflection or strain mode shape at the station,
its **station row**) splits exactly into the quasi-static part ``Σ_c P_c · IS_S^modal(A_c)`` plus

* the response to the bridge's own inertia forces, ``−Σ_j s_j q̈_j / ω_j²``
  (:func:`inertia_response`); for the plate this equals the paper's recipe "nodal accelerations
  times the mass, pushed through the influence surface", ``−u_Sᵀ M Φ q̈`` with ``u_S`` the static
  influence vector (:func:`inertia_response_fe`), because ``K⁻¹ M Φ = Φ Ω⁻²``;
* the response to the modal damping forces, ``−Σ_j s_j 2 ξ_j ω_j q̇_j / ω_j²``
  (:func:`damping_response`).

The solver's station records are ``Σ_j s_j q_j`` plus, where the model knows its stiffness, the
**static correction** of the modes left out (mode-acceleration method):
``Σ_c P_c · (IS_static − IS_modal)(A_c)`` (:func:`static_correction`). Truncated modes miss most of
the local strain under a wheel; this restores it.

Units are SI; deflections (m) downward positive, strain (−) bottom fibre, tension positive.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..bridge.base import ModalModel, station_row_kind
from ..bridge.plate import PlateModel
from ..vehicles.contact import DEFAULT_PATCH, ContactPatch
from .influence import check_options, influence_matrix, influence_surfaces, static_field
from .stations import Station, station_point

__all__ = ["damping_response", "inertia_response", "inertia_response_fe", "static_correction", "station_rows"]


def station_rows(bridge: ModalModel, stations: Sequence[Station], strain_formula: str = "exact"):
    """Deflection and strain station rows, each (n_stations, n_modes); strain is None when the model
    gives no strain (no bottom-fibre distance and no strain shapes)."""
    if not stations:
        return np.zeros((0, bridge.n_modes)), np.zeros((0, bridge.n_modes))
    x = np.array([s.x_m for s in stations])
    y = np.array([s.y_m for s in stations])
    defl = bridge.station_rows(x, y, "deflection")
    if not bridge.gives_strain(strain_formula):
        return defl, None
    return defl, bridge.station_rows(x, y, station_row_kind("strain", strain_formula))


def static_correction(bridge: ModalModel, fields: Sequence[tuple[Station, str]], strain_formula: str,
                      rows: np.ndarray, x_c: np.ndarray, y_c: np.ndarray, phi_c: np.ndarray, forces: np.ndarray,
                      patch: ContactPatch | None = DEFAULT_PATCH) -> np.ndarray:
    """Static response of the truncated modes at stations: ``Σ_c P_c (IS_static − IS_modal)(x_c)``.

    The modes carry point loads (their forcing is ``φ(x_c)·P``); the static term is the wheel's load
    over its contact patch where that matters (strain on a plate, :mod:`core.vehicles.contact`), so that the
    records' quasi-static part is exactly ``Σ_c P_c IS_static``, the model identification inverts.

    Parameters
    ----------
    bridge : ModalModel
        A model with ``has_static_stiffness``.
    fields : sequence of (Station, response)
        The station records to correct, response ``"deflection"`` or ``"strain"`` each.
    strain_formula : {"exact", "three_node"}
    rows : ndarray (n_fields, n_modes)
        Each field's deflection or strain station row, formed as the records are.
    x_c, y_c : ndarray (n_t, n_contacts)
        Contact positions (m) at each step.
    phi_c : ndarray (n_t, n_contacts, n_modes)
        Mode shapes at the contacts (zero off the deck).
    forces : ndarray (n_t, n_contacts)
        Contact forces (N).
    patch : ContactPatch or None
        The tyre contact patch (None: point loads).

    Returns
    -------
    ndarray (n_t, n_fields)
        Deflection (m) or strain (−) to add to each modal record.
    """
    n_t, n_c = x_c.shape
    out = np.zeros((n_t, len(fields)))
    on = (x_c >= 0.0) & (x_c <= bridge.length_m)
    if not fields or not on.any():
        return out
    # Only the (step, contact) pairs on the deck contribute (off it φ = 0 and there is no static
    # field); np.nonzero orders them by step, then contact.
    steps, contacts = np.nonzero(on)
    surfaces = influence_surfaces(bridge, fields, strain_formula, patch)
    static = influence_matrix(surfaces, x_c[on], np.asarray(y_c)[on])  # (n_on, n_fields)
    # The truncated modal flexibility of every field at once: one (n_on, n_m) × (n_m, n_fields) product.
    weights = np.ascontiguousarray((np.asarray(rows, dtype=float) / bridge.omegas**2).T)
    static -= phi_c[steps, contacts] @ weights
    static *= forces[steps, contacts][:, None]
    if n_c == 1:
        out[steps] = static
    else:  # sum the contacts of each step, in contact order
        first = np.flatnonzero(np.diff(steps, prepend=-1))
        out[steps[first]] = np.add.reduceat(static, first, axis=0)
    return out


def _modal_history(values, n_modes: int, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.shape[-1:] != (n_modes,):
        raise ValueError(f"{name}: last axis must have the bridge's {n_modes} modes, got shape {arr.shape}")
    return arr


def _modal_response(bridge, station, history, name: str, weights: np.ndarray, response: str,
                    strain_formula: str) -> np.ndarray:
    """``−Σ_j s_j w_j h_j(t)``: a modal history weighted per mode and read at a station."""
    check_options(response, None, strain_formula)
    xs, ys = station_point(bridge, station)
    h = _modal_history(history, bridge.n_modes, name)
    s = bridge.station_row(xs, ys, response, strain_formula)
    return -(h @ (s * weights))


def inertia_response(bridge: ModalModel, station: Station, modal_acceleration, response: str = "deflection",
                     strain_formula: str = "exact") -> np.ndarray:
    """Station response caused by the bridge's own inertia forces (modal form).

    ``r_I(t) = −Σ_j s_j q̈_j(t) / ω_j²`` with ``s_j`` the deflection (m) or strain mode shape at
    the station per unit modal coordinate.

    Parameters
    ----------
    bridge : ModalModel
    station : Station
    modal_acceleration : array_like, shape (n_t, n_modes)
        Modal accelerations ``q̈`` (``SimulationResult.modal_acceleration``).
    response : {"deflection", "strain"}
    strain_formula : {"exact", "three_node"}

    Returns
    -------
    ndarray, shape (n_t,)
        Deflection (m) or strain (−).
    """
    return _modal_response(bridge, station, modal_acceleration, "modal_acceleration", 1.0 / bridge.omegas**2,
                           response, strain_formula)


def damping_response(bridge: ModalModel, station: Station, modal_velocity, response: str = "deflection",
                     strain_formula: str = "exact") -> np.ndarray:
    """Station response caused by the bridge's modal damping forces.

    ``r_D(t) = −Σ_j s_j 2 ξ_j ω_j q̇_j(t) / ω_j²``.

    Parameters
    ----------
    bridge : ModalModel
    station : Station
    modal_velocity : array_like, shape (n_t, n_modes)
        Modal velocities ``q̇`` (``SimulationResult.modal_velocity``).
    response : {"deflection", "strain"}
    strain_formula : {"exact", "three_node"}

    Returns
    -------
    ndarray, shape (n_t,)
        Deflection (m) or strain (−).
    """
    weights = 2.0 * np.asarray(bridge.damping_ratios, dtype=float) / bridge.omegas  # 2ξω/ω²
    return _modal_response(bridge, station, modal_velocity, "modal_velocity", weights, response, strain_formula)


def inertia_response_fe(plate_model: PlateModel, station: Station, modal_acceleration, response: str = "deflection",
                        strain_formula: str = "exact") -> np.ndarray:
    """Station response to the plate's inertia forces, computed the paper's way.

    The nodal inertia forces ``f(t) = −M Φ q̈(t)`` (consistent mass ``M``, mode shapes ``Φ`` on the
    free DOFs) are pushed through the station's static influence vector ``u_S`` (the same one solve
    as :func:`influence_surface` with ``method="static"``): ``r_I(t) = u_Sᵀ f(t) = −u_Sᵀ M Φ q̈``.
    Since ``K⁻¹ M Φ = Φ Ω⁻²`` this equals :func:`inertia_response` to round-off.

    Parameters
    ----------
    plate_model : PlateModel
    station : Station
    modal_acceleration : array_like, shape (n_t, n_modes)
    response : {"deflection", "strain"}
    strain_formula : {"exact", "three_node"}

    Returns
    -------
    ndarray, shape (n_t,)
        Deflection (m) or strain (−).
    """
    if not isinstance(plate_model, PlateModel):
        raise ValueError(f"inertia_response_fe needs a PlateModel (with its FE mass matrix), got {type(plate_model).__name__}")
    check_options(response, None, strain_formula)
    xs, ys = station_point(plate_model, station)
    qdd = _modal_history(modal_acceleration, plate_model.n_modes, "modal_acceleration")
    fe = plate_model.fe
    u_s = static_field(plate_model, xs, ys, response, strain_formula).dofs_free
    phi_free = plate_model.coefficients.reshape(plate_model.n_modes, -1)[:, fe.free]  # (n_modes, n_free)
    modal_gain = phi_free @ (fe.M @ u_s)  # Φᵀ M u_S, (n_modes,)
    return -(qdd @ modal_gain)
