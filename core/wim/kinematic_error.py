"""The static weights' uncertainty from kinematics estimated out of the records themselves.

With axle detectors a vehicle's arrival, speed and spacings are measured on the road, nearly
exactly, and the weights' intervals (:mod:`core.wim.weigh`) need only the records' noise. Without
detectors (``kinematics: "records"``) they are estimated from the same records the weights come
from (:mod:`core.wim.record_fit`: arrival ``t₀``, speed ``v``, spacings ``s_j`` and lateral
position ``y`` of each vehicle, constant speed); an error in them moves the weights. The weighing
then treats them as what they are, unknowns of one least-squares fit beside the weights: the
model of the records is ``b ≈ A(θ) W`` and, linearised at the estimate, the design gains one
column per kinematic parameter,

    J_k = Σ_a ∂(A_a W_a)/∂θ_k = Σ_a (∂A_a/∂x · ∂x_a/∂θ_k + ∂A_a/∂y · ∂y_a/∂θ_k) W_a,

with ``x_a(t) = v (t − t₀) − Σ_{j<a} s_j``: ``∂x_a/∂t₀ = −v``, ``∂x_a/∂v = t − t₀``,
``∂x_a/∂s_j = −1`` behind spacing ``j``, ``∂y_a/∂y = 1``. ``∂A/∂x`` and ``∂A/∂y`` are central
differences of the influence matrix (:data:`STEP_X_M`, :data:`STEP_Y_M`), two builds of the problem
each, every axle at once (an axle's column depends only on its own path). The HAC sandwich of the
joint design ``[A, J]`` (:func:`core.wim.weigh.hac_covariance`) gives the joint covariance of
weights and kinematics, and its weights' block is the weights' covariance with the kinematics'
error in it: the bread ``(DᵀD)⁻¹``'s weights' block is ``(Aᵀ(I − P_J)A)⁻¹`` (what the records
cannot tell apart from a shift in time, speed or position no longer counts as information on the
weights) and the scores carry the residual's correlation. The kinematics' own covariance is thus
the fit's Gauss–Newton covariance scaled by its (autocorrelated) residual; a vehicle whose
kinematics come from detectors gets no column and its intervals are unchanged.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from ..vehicles.kinematics import AxlePath

#: Steps (m) of the central differences of the influence matrix in x and in y: small against the
#: influence surfaces' features (a span of metres, gauges' lines a few decimetres wide), large
#: against their interpolation's rounding.
STEP_X_M, STEP_Y_M = 0.01, 0.02


def shifted(paths: Sequence[AxlePath], dx_m: float = 0.0, dy_m: float = 0.0) -> list[AxlePath]:
    """Every path moved by ``dx_m`` along the span and ``dy_m`` across it."""
    return [replace(p, position_x_m=np.asarray(p.position_x_m, dtype=float) + dx_m,
                    wheel_y_m=tuple(float(y) + dy_m for y in p.wheel_y_m)) for p in paths]


def influence_derivatives(build: Callable[[list[AxlePath]], object], paths: Sequence[AxlePath],
                          h_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """``∂A/∂x`` and ``∂A/∂y`` (n_t, n_s, n_a) of the influence matrix ``A = H·on`` at ``paths``, in
    the units of a problem scaled by ``h_scale``; ``build(paths)`` returns a problem."""
    def design(p):
        prob = build(p)
        return prob.H * prob.on[:, None, :] * (prob.h_scale / h_scale)

    d_x = (design(shifted(paths, dx_m=STEP_X_M)) - design(shifted(paths, dx_m=-STEP_X_M))) / (2.0 * STEP_X_M)
    d_y = (design(shifted(paths, dy_m=STEP_Y_M)) - design(shifted(paths, dy_m=-STEP_Y_M))) / (2.0 * STEP_Y_M)
    return d_x, d_y


def vehicle_speed(front_x_m: np.ndarray, time_s: np.ndarray) -> float:
    """A constant-speed vehicle's speed (m/s) from its front axle's path."""
    x, t = np.asarray(front_x_m, dtype=float), np.asarray(time_s, dtype=float)
    return float((x[-1] - x[0]) / (t[-1] - t[0])) if t.size > 1 and t[-1] > t[0] else 0.0


def kinematic_columns(d_x: np.ndarray, d_y: np.ndarray, weights_n: np.ndarray, vehicles: Sequence[Sequence[int]],
                      front_x_m: Sequence[np.ndarray], speeds_m_s: Sequence[float]) -> np.ndarray:
    """The design's columns ``J`` (n_t, n_s, n_θ) of the kinematic parameters of ``vehicles``
    (each a list of its axles' indices, front first), in the order arrival, speed, each spacing,
    lateral position, vehicle after vehicle (module docstring). ``front_x_m``: each vehicle's front
    axle's x over the samples (m); ``speeds_m_s``: their speeds."""
    cols = []
    for axles, x_front, v in zip(vehicles, front_x_m, speeds_m_s):
        axles = list(axles)
        moved = d_x[:, :, axles] * np.asarray(weights_n, dtype=float)[axles]  # each axle's response moved by dx
        cols.append(-v * moved.sum(axis=2))  # arrival: every axle back by v·dt₀
        tau = np.asarray(x_front, dtype=float) / v if v > 0.0 else np.zeros(d_x.shape[0])
        cols.append(tau[:, None] * moved.sum(axis=2))  # speed: x_a moves by (t − t₀) dv
        cols += [-moved[:, :, j + 1:].sum(axis=2) for j in range(len(axles) - 1)]  # spacing j: the axles behind
        cols.append((d_y[:, :, axles] * np.asarray(weights_n, dtype=float)[axles]).sum(axis=2))  # lateral
    if not cols:
        return np.zeros(d_x.shape[:2] + (0,))
    J = np.stack(cols, axis=2)
    norms = np.sqrt(np.sum(J**2, axis=(0, 1)))
    # scaled to unit norm: the weights' block of the joint covariance does not depend on the columns'
    # scale, the pseudo-inverse's conditioning does; a column that is all zero stays zero
    return J / np.where(norms > 0.0, norms, 1.0)
