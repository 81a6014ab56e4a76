"""Conventional bridge weigh-in-motion (Moses 1979): one constant load per axle.

The whole crossing, every time step and station, is one least-squares problem in ``n_axles``
unknowns. It gives static axle and gross weights (COST 323 classes), not dynamic loads, and needs no
regularisation; it is not limited to as many axles on the span as stations.
"""
from __future__ import annotations

import numpy as np

from .inputs import Problem
from .registry import Solution, Strategy, register

__all__ = ["Moses", "static_weights"]


@register
class Moses(Strategy):
    name = "moses"
    summary = "static axle weights (B-WIM, Moses 1979)"
    needs_determined = False
    gives_static_weights = True
    regularized = False
    regularization_meaning = "not used: one constant load per axle by ordinary least squares"

    def solve(self, problem: Problem, settings) -> Solution:
        W = static_weights(problem)
        return Solution(forces_n=np.where(problem.on, W[None, :], np.nan), static_weights_n=W,
                        regularization=self.regularization(0.0, settings.regularization))


def static_weights(problem: Problem) -> np.ndarray:
    """Constant load per axle over the whole crossing (N, as the problem is scaled), shape (n_a,)."""
    n_t, n_s, n_a = problem.H.shape
    A = (problem.H * problem.on[:, None, :]).reshape(n_t * n_s, n_a)
    b = problem.R.reshape(-1)
    used = np.any(A != 0, axis=1)
    W, *_ = np.linalg.lstsq(A[used], b[used], rcond=None)
    return W
