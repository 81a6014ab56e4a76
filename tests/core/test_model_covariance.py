"""The model term of the static weights' intervals (core.wim.weigh.model_scale_covariance) in its two
parts: a scale part u_s² W Wᵀ and a redistribution part that moves load between a vehicle's axles and
keeps its total; and the study's split of its model uncertainty into its parts (core.studies.intervals)."""
import numpy as np
import pytest

from core.studies.intervals import (
    GROUP_SPLIT_SHARE,
    REDISTRIBUTION_SHARE,
    SCALE_SHARE,
    model_parts,
)
from core.wim.weigh import model_scale_covariance


def test_the_redistribution_part_keeps_the_gross_variance_and_adds_the_stated_amount_to_an_axle():
    w = np.array([60e3, 95e3, 80e3, 80e3])
    u_r = 0.07
    C = model_scale_covariance(w, 0.0, u_r)
    # nothing to the vehicle's gross weight: 1ᵀ C 1 = 0
    assert abs(C.sum()) <= 1e-9 * (u_r * w.sum()) ** 2
    # u_r² W_a² (1 − W_a²/ΣW²) to each axle's variance
    np.testing.assert_allclose(np.diag(C), u_r ** 2 * w ** 2 * (1.0 - w ** 2 / np.sum(w ** 2)), rtol=1e-12)
    # positive semi-definite (the smallest eigenvalue, 0, along the vehicle's total)
    assert np.linalg.eigvalsh(C).min() >= -1e-9 * np.abs(C).max()
    # a group (the tandem 2, 3) gets u_r² (Σ_g W² − (Σ_g W²)² / ΣW²)
    d = np.sum(w[2:] ** 2)
    assert C[2:, 2:].sum() == pytest.approx(u_r ** 2 * (d - d * d / np.sum(w ** 2)), rel=1e-12)


def test_the_parts_add_and_the_redistribution_stays_within_each_vehicle():
    w = np.array([50e3, 70e3, 40e3, 45e3, 45e3])
    vehicles = [[0, 1], [2, 3, 4]]
    u_s, u_r = 0.01, 0.05
    C = model_scale_covariance(w, u_s, u_r, vehicles)
    scale = u_s ** 2 * np.outer(w, w)
    np.testing.assert_allclose(C - model_scale_covariance(w, 0.0, u_r, vehicles), scale, rtol=1e-12)
    red = C - scale
    assert np.all(red[np.ix_([0, 1], [2, 3, 4])] == 0.0)  # no covariance between vehicles from it
    for v in vehicles:  # each vehicle's gross weight: the scale part alone
        assert C[np.ix_(v, v)].sum() == pytest.approx((u_s * w[v].sum()) ** 2, rel=1e-9)
    # a single axle vehicle gets no redistribution; without it the scale part is the whole term
    assert np.all(model_scale_covariance(w[:1], 0.0, u_r) == 0.0)
    np.testing.assert_array_equal(model_scale_covariance(w, u_s), scale)


def test_the_study_splits_its_model_uncertainty_by_the_tuned_shares():
    assert model_parts(0.02) == pytest.approx((SCALE_SHARE * 0.02, REDISTRIBUTION_SHARE * 0.02,
                                               GROUP_SPLIT_SHARE * 0.02))
    assert model_parts(0.0) == (0.0, 0.0, 0.0)
