"""The bridge alone between the clusters of a simulated stream: each mode advanced by the integrator's
own one-step map (what the solver computes while no wheel is on the deck), and its samples."""
from __future__ import annotations

import numpy as np

from ..bridge.base import ModalModel


class FreeVibration:
    """The bridge alone, advanced by the integrator's own step map of each mode (exactly what the
    solver computes while no wheel is on the deck), and its station records."""

    def __init__(self, bridge: ModalModel, dt: float, integrator: str):
        w2 = np.asarray(bridge.omegas, float) ** 2
        c = 2.0 * np.asarray(bridge.damping_ratios, float) * np.asarray(bridge.omegas, float)
        n = w2.size
        a = np.zeros((n, 2, 2))
        a[:, 0, 1] = 1.0
        a[:, 1, 0] = -w2
        a[:, 1, 1] = -c
        eye = np.broadcast_to(np.eye(2), a.shape)
        ha = dt * a
        if integrator == "rk4":
            h2 = ha @ ha
            self.step = eye + ha + h2 / 2 + (h2 @ ha) / 6 + (h2 @ h2) / 24
        else:  # average-acceleration Newmark = the trapezoidal rule on (q, q̇)
            self.step = np.linalg.solve(eye - ha / 2, eye + ha / 2)
        self.omega2, self.c2 = w2, c

    def advance(self, y: np.ndarray, n_steps: int) -> np.ndarray:
        """The state (n_modes, 2) = (q, q̇) ``n_steps`` later."""
        if n_steps <= 0 or not y.any():
            return y.copy()
        return np.einsum("mij,mj->mi", np.linalg.matrix_power(self.step, int(n_steps)), y)

    def samples(self, y: np.ndarray, first: int, stride: int, count: int, cutoff: float, block: int = 256):
        """The states at steps ``first, first + stride, …`` (``count`` of them) from ``y`` at step 0, as
        (q, q̇) arrays (count, n_modes); zero from where the state falls below ``cutoff``."""
        q = np.zeros((count, y.shape[0]))
        qd = np.zeros((count, y.shape[0]))
        y = self.advance(y, first)
        g = np.linalg.matrix_power(self.step, int(stride))
        powers = np.empty((min(block, count),) + g.shape)
        if powers.shape[0]:
            powers[0] = np.eye(2)
        for i in range(1, powers.shape[0]):
            powers[i] = powers[i - 1] @ g
        jump = powers[-1] @ g if powers.shape[0] else g
        p00, p01, p10, p11 = (np.ascontiguousarray(powers[:, :, i, j]) for i in (0, 1) for j in (0, 1))
        for start in range(0, count, block):
            if np.max(np.abs(y), initial=0.0) <= cutoff:
                break
            m = min(block, count - start)
            q[start:start + m] = p00[:m] * y[:, 0] + p01[:m] * y[:, 1]
            qd[start:start + m] = p10[:m] * y[:, 0] + p11[:m] * y[:, 1]
            y = np.einsum("mij,mj->mi", jump, y)
        return q, qd


class FreeVibrations:
    """:class:`FreeVibration` of the stream's bridge as stiff as it is at a solver step (one per model
    that :class:`~core.wim.temperature.TemperedModels` hands out; a single one while the stiffness is
    constant)."""

    def __init__(self, models, dt: float, integrator: str):
        self.models, self.dt, self.integrator = models, dt, integrator
        self._of: dict[int, FreeVibration] = {}

    def __call__(self, k: int) -> FreeVibration:
        model = self.models.at(k * self.dt)
        free = self._of.get(id(model))
        if free is None:
            free = self._of[id(model)] = FreeVibration(model, self.dt, self.integrator)
        return free
