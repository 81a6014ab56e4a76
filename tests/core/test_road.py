"""Tests of core.vehicles.road: roughness labels, the random profile's statistics, reproducibility,
interpolation accuracy against the exact harmonic series, and user-given profiles."""
import logging
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.signal import welch

from core.vehicles import road, roughness
from core.vehicles.roughness import (RoughnessSpec, harmonics, roughness_coefficient, series_elevation,
    theoretical_variance)
from core.vehicles.road import generate_profile, profile_from_samples, smooth_profile

N0 = 1.0 / (2.0 * math.pi)
AVERAGE = 20e-6


# --------------------------------------------------------------------------------------------
# roughness_coefficient
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("label, gd_iso", [
    ("A", 16e-6), ("B", 64e-6), ("C", 256e-6), ("D", 1024e-6),
    ("E", 4096e-6), ("F", 16384e-6), ("G", 65536e-6), ("H", 262144e-6),
])
def test_iso_classes_are_converted_to_n0(label, gd_iso):
    # Gd(n0) = Gd(0.1)·(0.1/n0)² with n0 = 1/(2π): the factor is (0.1·2π)² ≈ 0.3948.
    expected = gd_iso * (0.1 * 2.0 * math.pi) ** 2
    assert roughness_coefficient(label) == pytest.approx(expected, rel=1e-12)
    assert roughness_coefficient(label.lower()) == pytest.approx(expected, rel=1e-12)


def test_class_a_value():
    assert roughness_coefficient("A") == pytest.approx(6.3165e-6, rel=1e-4)


@pytest.mark.parametrize("label, value", [
    ("good", 5e-6), ("average", 20e-6), ("poor", 80e-6), ("smooth", 0.0),
    ("Average", 20e-6), (" poor ", 80e-6), ("SMOOTH", 0.0),
    (3.5e-5, 3.5e-5), (0, 0.0), (np.float64(1e-6), 1e-6),
])
def test_named_surfaces_and_numbers(label, value):
    assert roughness_coefficient(label) == value


@pytest.mark.parametrize("bad", ["I", "Z", "", "very poor", "2e-5", -1e-6, float("nan"),
                                 float("inf"), True, None, [1e-6]])
def test_bad_roughness_names_the_accepted_values(bad):
    with pytest.raises(ValueError) as info:
        roughness_coefficient(bad)
    message = str(info.value)
    for accepted in ('"smooth"', '"A".."H"', '"good"', '"average"', '"poor"'):
        assert accepted in message


# --------------------------------------------------------------------------------------------
# RoughnessSpec
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs", [
    dict(n_min=0.1, n_max=0.1), dict(n_min=1.0, n_max=0.5), dict(n_min=0.0), dict(n_min=-0.01),
    dict(n_max=float("nan")), dict(n_max=float("inf")), dict(delta_n=0.0), dict(delta_n=-1e-3),
    dict(delta_n=5.0), dict(grid_step=0.0), dict(seed=-1), dict(seed=1.5), dict(seed=True),
    dict(seed="1"),
])
def test_spec_validation(kwargs):
    with pytest.raises(ValueError):
        RoughnessSpec(AVERAGE, **kwargs)


@pytest.mark.parametrize("phi0", [-1e-6, float("nan"), "average", None])
def test_spec_refuses_bad_phi0(phi0):
    with pytest.raises(ValueError):
        RoughnessSpec(phi0)


def test_spec_defaults_and_from_roughness():
    spec = RoughnessSpec.from_roughness("average", seed=3)
    assert spec.phi0_m3 == AVERAGE
    assert (spec.n_min, spec.n_max) == (0.01, 3.0)
    assert spec.delta_n == pytest.approx(0.001)
    assert spec.grid_step == pytest.approx(0.05)
    assert spec.node_spacing <= spec.grid_step * (1 + 1e-9)
    assert spec.fft_length == 20000
    assert spec.n_harmonics == 2990
    assert RoughnessSpec.from_roughness("smooth").is_smooth


def test_seed_none_is_picked_and_recorded():
    a, b = RoughnessSpec(AVERAGE), RoughnessSpec(AVERAGE)
    assert isinstance(a.seed, int) and a.seed != b.seed
    x = np.linspace(0.0, 10.0, 101)
    again = RoughnessSpec(AVERAGE, seed=a.seed)
    np.testing.assert_array_equal(generate_profile(a, 0, 10).elevation(x),
                                  generate_profile(again, 0, 10).elevation(x))


# --------------------------------------------------------------------------------------------
# Variance
# --------------------------------------------------------------------------------------------
def test_theoretical_variance():
    assert theoretical_variance(AVERAGE, 0.01, 3.0) == pytest.approx(
        AVERAGE / (4 * math.pi ** 2) * (100.0 - 1.0 / 3.0), rel=1e-14)
    assert theoretical_variance(0.0, 0.01, 3.0) == 0.0


@pytest.mark.parametrize("n_min, n_max, delta_n", [
    (0.01, 3.0, None), (0.0123, 2.71, 7e-4), (0.05, 10.0, 0.002),
])
def test_discrete_variance_matches_closed_form(n_min, n_max, delta_n):
    # Each harmonic carries the exact PSD integral over its bin, so Σ A²/2 = σ² to round-off,
    # also when the band edges do not fall on the Δn grid (clipped edge bins).
    spec = RoughnessSpec(AVERAGE, n_min=n_min, n_max=n_max, delta_n=delta_n, seed=0)
    h = harmonics(spec)
    assert h.variance == pytest.approx(theoretical_variance(AVERAGE, n_min, n_max), rel=1e-12)
    assert spec.variance == pytest.approx(h.variance, rel=1e-12)
    assert np.all(np.diff(h.frequencies) > 0)
    assert h.frequencies[0] >= n_min - spec.delta_n / 2 and h.frequencies[-1] <= n_max + spec.delta_n / 2


def test_bin_power_versus_textbook_midpoint_rule():
    # Textbook amplitude sqrt(2 Φ(n_k) Δn) against ours: for bin [a, b] with centre m,
    # ∫Φ dn / (Φ(m) Δn) = m²/(ab) = 1 + (Δn/2)²/(ab), largest in the first bin (+0.23 % for
    # Δn = n_min/10). The midpoint rule under-estimates σ² by a few 1e-4 only.
    spec = RoughnessSpec(AVERAGE, seed=0)
    h = harmonics(spec)
    dn = spec.delta_n
    a, b = h.frequencies - dn / 2, h.frequencies + dn / 2
    midpoint_power = roughness.psd(h.frequencies, AVERAGE) * dn
    ratio = (h.amplitudes ** 2 / 2) / midpoint_power
    np.testing.assert_allclose(ratio, h.frequencies ** 2 / (a * b), rtol=1e-12)
    assert ratio[0] == pytest.approx(1.0 + 0.25 / 110.0, rel=1e-9)
    bias = midpoint_power.sum() / spec.variance - 1.0
    assert -1e-3 < bias < 0.0


def test_variance_over_a_full_period_is_exact():
    # Over one repeat length 1/Δn the node samples of the (anti-periodic) series are exactly
    # orthogonal, so their mean square is exactly Σ A_k²/2 = σ²: a check of the FFT
    # construction (amplitudes, no aliasing, no lost harmonics), independent of randomness.
    spec = RoughnessSpec(AVERAGE, seed=11)
    h = spec.node_spacing
    m = spec.fft_length
    x = np.arange(m) * h
    profile = generate_profile(spec, 0.0, x[-1])
    r = profile.elevation(x)
    assert np.mean(r ** 2) == pytest.approx(spec.variance, rel=1e-9)
    # The mean vanishes only over the full period 2/Δn (the n_k are odd multiples of Δn/2).
    x2 = np.arange(2 * m) * h
    assert abs(np.mean(generate_profile(spec, 0.0, x2[-1]).elevation(x2))) < 1e-12
    # The slope's mean square is Σ (2π n_k A_k)²/2 ≈ Φ(n0)(n_max − n_min) (white slope spectrum).
    s = profile.slope(x)
    hs = harmonics(spec)
    assert np.mean(s ** 2) == pytest.approx(
        0.5 * np.sum((2 * math.pi * hs.frequencies * hs.amplitudes) ** 2), rel=1e-9)
    assert np.mean(s ** 2) == pytest.approx(AVERAGE * (3.0 - 0.01), rel=1e-3)


def test_ensemble_variance_matches_theory():
    # E[r(x)²] = Σ A_k²/2 = σ² at every x (random phases), so the mean square over a window,
    # averaged over independent seeds, estimates σ² without bias (the mean square about zero is
    # used: the sample variance about the window mean would be biased low by the wavelengths
    # longer than the window). Its sampling error is estimated from the spread between seeds;
    # we allow 4 standard errors (a false failure every ~1/16 000 seed sets — and the seeds are
    # fixed, so the test is deterministic) and check that the test is sharp (SE < 10 % of σ²).
    seeds = range(100, 160)
    x = np.arange(0.0, 300.0, 0.0737)
    mean_squares = np.array([
        np.mean(generate_profile(RoughnessSpec(AVERAGE, seed=s), 0.0, 300.0).elevation(x) ** 2)
        for s in seeds])
    sigma2 = theoretical_variance(AVERAGE, 0.01, 3.0)
    se = mean_squares.std(ddof=1) / math.sqrt(len(mean_squares))
    assert se < 0.1 * sigma2
    assert abs(mean_squares.mean() - sigma2) < 4.0 * se


# --------------------------------------------------------------------------------------------
# PSD
# --------------------------------------------------------------------------------------------
def test_welch_psd_slope_and_level():
    # One full period (2/Δn = 2 km) per seed, 6 seeds, Welch with 204.8 m Hann segments
    # (resolution 0.0049 cycle/m, ~19 segments per seed). scipy's one-sided 'density' PSD with
    # fs in samples/m is in m²/(cycle/m), the same one-sided convention as Φ(n).
    # Per-bin scatter is ~1/sqrt(6·19·…) ≲ 10 %, so the fitted log-log slope over the ~400 bins
    # of [0.05, 2] cycle/m has a standard error of ~0.01; ±0.1 leaves room for leakage.
    # The band edges are avoided: below 0.05 the Welch bins are too coarse for the steep
    # spectrum at n_min, above 2 the Hann main lobe reaches the cut at n_max.
    spec0 = RoughnessSpec(AVERAGE, seed=0)
    h = spec0.node_spacing
    x = np.arange(2 * spec0.fft_length) * h
    psds = []
    for seed in range(6):
        spec = replace(spec0, seed=seed)
        r = generate_profile(spec, x[0], x[-1]).elevation(x)
        n, p = welch(r, fs=1.0 / h, window="hann", nperseg=4096)
        psds.append(p)
    p = np.mean(psds, axis=0)
    # One-sided convention: the PSD integrated between two Welch bins in the band is the
    # variance of that band (a two-sided estimate would give half). Trapezoid error on the
    # 0.0049 cycle/m grid of a 1/n² spectrum from 0.05 cycle/m is < 1 %.
    upper = (n >= 0.05) & (n <= 2.9)
    assert np.trapezoid(p[upper], n[upper]) == pytest.approx(
        theoretical_variance(AVERAGE, n[upper][0], n[upper][-1]), rel=0.03)
    band = (n >= 0.05) & (n <= 2.0)
    slope, intercept = np.polyfit(np.log(n[band]), np.log(p[band]), 1)
    assert slope == pytest.approx(-2.0, abs=0.1)
    ratio = p[band] / roughness.psd(n[band], AVERAGE)
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.05)
    for lo, hi in [(0.05, 0.2), (0.2, 0.8), (0.8, 2.0)]:
        sub = (n[band] >= lo) & (n[band] < hi)
        assert np.mean(ratio[sub]) == pytest.approx(1.0, abs=0.15)
    # Out of band the PSD is far below the in-band level.
    assert np.mean(p[(n > 3.5) & (n < 9.0)]) < 1e-3 * roughness.psd(3.0, AVERAGE)


# --------------------------------------------------------------------------------------------
# Reproducibility and window independence
# --------------------------------------------------------------------------------------------
def test_same_seed_same_profile_different_seed_different():
    x = np.linspace(-30.0, 30.0, 3001)
    spec = RoughnessSpec(AVERAGE, seed=42)
    first = generate_profile(spec, -30, 30).elevation(x)
    roughness._node_transform.cache_clear()
    again = generate_profile(RoughnessSpec(AVERAGE, seed=42), -30, 30).elevation(x)
    np.testing.assert_array_equal(first, again)
    other = generate_profile(RoughnessSpec(AVERAGE, seed=43), -30, 30).elevation(x)
    assert np.sqrt(np.mean((other - first) ** 2)) > 0.3 * math.sqrt(spec.variance)


def test_elevation_does_not_depend_on_the_interval_requested():
    spec = RoughnessSpec(AVERAGE, seed=7)
    x = np.random.default_rng(0).uniform(-2.0, 5.0, 1000)
    windows = [(-20.0, 5.0), (-2.0, 40.0), (-2.0, 5.0), (-500.0, 700.0), (-2.0000001, 5.3)]
    results = []
    for lo, hi in windows:
        roughness._node_transform.cache_clear()
        results.append(generate_profile(spec, lo, hi).evaluate(x))
    for elevation, slope in results[1:]:
        np.testing.assert_allclose(elevation, results[0][0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(slope, results[0][1], rtol=0, atol=1e-15)


def test_profile_is_antiperiodic_and_long_windows_warn(caplog):
    spec = RoughnessSpec(AVERAGE, seed=5)
    period = spec.repeat_length
    x = np.linspace(0.0, 10.0, 77)
    with caplog.at_level(logging.WARNING, logger="core.vehicles.road"):
        profile = generate_profile(spec, 0.0, period + 10.0)
    assert any("repeat" in rec.message for rec in caplog.records)
    np.testing.assert_allclose(profile.elevation(x + period), -profile.elevation(x), atol=1e-12)


# --------------------------------------------------------------------------------------------
# Accuracy of the interpolation against the exact series
# --------------------------------------------------------------------------------------------
def test_nodes_are_exact_series_values():
    spec = RoughnessSpec(AVERAGE, seed=9)
    h = spec.node_spacing
    x = np.arange(-200, 200) * h
    profile = generate_profile(spec, x[0], x[-1])
    sigma_r = math.sqrt(spec.variance)
    np.testing.assert_allclose(profile.elevation(x), series_elevation(spec, x),
                               rtol=0, atol=1e-12 * sigma_r)
    np.testing.assert_allclose(profile.slope(x), series_elevation(spec, x, derivative=1),
                               rtol=0, atol=1e-11 * sigma_r)


def _interpolation_errors(spec, x):
    profile = generate_profile(spec, x.min(), x.max())
    e, s = profile.evaluate(x)
    de = e - series_elevation(spec, x)
    ds = s - series_elevation(spec, x, derivative=1)
    return np.sqrt(np.mean(de ** 2)), np.abs(de).max(), np.sqrt(np.mean(ds ** 2)), np.abs(ds).max()


def test_interpolation_error_against_exact_series():
    # Defaults (h = 0.05 m, ~6.7 nodes per shortest wavelength): measured elevation RMS error
    # ~4e-5 σ_r and slope RMS error ~0.2 % σ_s. Bounds below have about a factor 2-3 of margin.
    spec = RoughnessSpec(AVERAGE, seed=1)
    x = np.random.default_rng(2).uniform(-40.0, 40.0, 2000)
    sigma_r = math.sqrt(spec.variance)
    sigma_s = math.sqrt(AVERAGE * (spec.n_max - spec.n_min))
    e_rms, e_max, s_rms, s_max = _interpolation_errors(spec, x)
    assert e_rms < 1e-4 * sigma_r and e_max < 5e-4 * sigma_r
    assert s_rms < 5e-3 * sigma_s and s_max < 2e-2 * sigma_s
    # Cubic Hermite with exact node slopes: error ∝ h⁴ (elevation) and h³ (slope).
    finer = replace(spec, grid_step=spec.grid_step / 2)
    f_rms, _, fs_rms, _ = _interpolation_errors(finer, x)
    assert e_rms / f_rms > 10.0      # ideal 16
    assert s_rms / fs_rms > 5.0      # ideal 8


def test_slope_is_consistent_with_the_elevation():
    spec = RoughnessSpec(AVERAGE, seed=3)
    profile = generate_profile(spec, -10.0, 10.0)
    x = np.random.default_rng(4).uniform(-9.0, 9.0, 500)
    d = 1e-5
    fd = (profile.elevation(x + d) - profile.elevation(x - d)) / (2 * d)
    sigma_s = math.sqrt(AVERAGE * 3.0)
    # Central differences of a C¹ piecewise cubic: O(d²) inside a cell, O(d·|jump of r''|)
    # across a node (r'' ~ 0.1 1/m here), plus round-off ~1e-16·σ_r/d.
    np.testing.assert_allclose(profile.slope(x), fd, rtol=0, atol=1e-4 * sigma_s)
    # The slope integrates to the elevation (trapezoid rule, fine grid).
    xs = np.linspace(-9.0, 9.0, 200001)
    integral = np.trapezoid(profile.slope(xs), xs)
    assert integral == pytest.approx(profile.elevation(9.0) - profile.elevation(-9.0),
                                     abs=1e-9)
    # The series' own derivative agrees with a finite difference of the series.
    xe = np.array([-3.3, 0.0, 1.234, 7.5])
    fd_series = (series_elevation(spec, xe + d) - series_elevation(spec, xe - d)) / (2 * d)
    np.testing.assert_allclose(series_elevation(spec, xe, derivative=1), fd_series,
                               rtol=0, atol=1e-4 * sigma_s)


# --------------------------------------------------------------------------------------------
# Profile interface
# --------------------------------------------------------------------------------------------
def test_random_profile_interval_and_shapes():
    spec = RoughnessSpec(AVERAGE, seed=8)
    profile = generate_profile(spec, -20.0, 5.0)
    assert profile.covers(-20.0, 5.0)
    assert profile.x_min <= -20.0 and profile.x_max >= 5.0
    assert profile.x_max - profile.x_min < 25.0 + 5 * spec.node_spacing
    assert not profile.covers(-30.0, 0.0) and not profile.covers(0.0, 6.0)
    grid = np.linspace(-20.0, 5.0, 12).reshape(3, 4)
    assert profile.elevation(grid).shape == (3, 4)
    assert profile.slope(grid).shape == (3, 4)
    e, s = profile.evaluate(grid)
    np.testing.assert_array_equal(e, profile.elevation(grid))
    np.testing.assert_array_equal(s, profile.slope(grid))
    assert np.ndim(profile.elevation(1.0)) == 0
    assert float(profile.elevation(1.0)) == pytest.approx(float(series_elevation(spec, 1.0)),
                                                        abs=5e-4 * math.sqrt(spec.variance))
    assert profile.elevation(np.array([])).shape == (0,)
    assert profile.elevation(profile.x_max).shape == ()
    for bad in (-25.0, 6.0, np.array([0.0, 100.0]), float("nan")):
        with pytest.raises(ValueError, match="outside"):
            profile.elevation(bad)
        with pytest.raises(ValueError, match="outside"):
            profile.slope(bad)


def test_generate_profile_bad_interval():
    spec = RoughnessSpec(AVERAGE, seed=1)
    with pytest.raises(ValueError):
        generate_profile(spec, 5.0, -5.0)
    with pytest.raises(ValueError):
        generate_profile(spec, float("-inf"), 5.0)


def test_smooth_profile():
    flat = smooth_profile()
    assert flat.covers(-1e12, 1e12)
    x = np.linspace(-1e6, 1e6, 7).reshape(7, 1)
    assert np.all(flat.elevation(x) == 0.0) and flat.elevation(x).shape == (7, 1)
    assert np.all(flat.slope(x) == 0.0)
    from_spec = generate_profile(RoughnessSpec.from_roughness("smooth", seed=1), -10.0, 10.0)
    assert from_spec.covers(-100.0, 100.0)
    assert np.all(from_spec.evaluate(x)[0] == 0.0) and np.all(from_spec.evaluate(x)[1] == 0.0)


# --------------------------------------------------------------------------------------------
# User-given profiles
# --------------------------------------------------------------------------------------------
def test_profile_from_samples_interpolation_and_slope():
    profile = profile_from_samples([0.0, 1.0, 3.0], [0.0, 0.01, -0.01])
    assert (profile.x_min, profile.x_max) == (0.0, 3.0)
    np.testing.assert_allclose(profile.elevation([0.0, 0.5, 1.0, 2.0, 3.0]),
                               [0.0, 0.005, 0.01, 0.0, -0.01], atol=1e-15)
    # Slope of the interpolant: segment slopes 0.01 and -0.01; at an inner sample the right
    # segment's, at the last sample the last segment's.
    np.testing.assert_allclose(profile.slope([0.0, 0.5, 0.999, 1.0, 2.0, 3.0]),
                               [0.01, 0.01, 0.01, -0.01, -0.01, -0.01], atol=1e-15)
    grid = np.array([[0.25, 2.5], [1.5, 2.9]])
    e, s = profile.evaluate(grid)
    assert e.shape == s.shape == (2, 2)
    assert np.ndim(profile.elevation(0.5)) == 0
    # The slope is the derivative of the interpolant.
    x = np.array([0.3, 1.7, 2.2])
    fd = (profile.elevation(x + 1e-6) - profile.elevation(x - 1e-6)) / 2e-6
    np.testing.assert_allclose(profile.slope(x), fd, atol=1e-8)


def test_profile_from_samples_covers_and_outside():
    profile = profile_from_samples(np.array([-5.0, 0.0, 30.0]), np.array([0.0, 0.002, 0.0]))
    assert profile.covers(-5.0, 30.0) and profile.covers(0.0, 10.0)
    assert not profile.covers(-5.1, 10.0) and not profile.covers(0.0, 30.1)
    for bad in (-5.1, 30.1, [0.0, 31.0], float("nan")):
        with pytest.raises(ValueError, match="outside"):
            profile.elevation(bad)
        with pytest.raises(ValueError, match="outside"):
            profile.slope(bad)


def test_profile_from_samples_does_not_alias_the_input():
    x = np.array([0.0, 1.0, 2.0])
    z = np.array([0.0, 1e-3, 0.0])
    profile = profile_from_samples(x, z)
    z[1] = 5.0
    assert profile.elevation(1.0) == pytest.approx(1e-3)


@pytest.mark.parametrize("x, z, field", [
    ([0.0, 1.0, 1.0], [0.0, 0.0, 0.0], "road.profile.x"),       # not strictly increasing
    ([0.0, 2.0, 1.0], [0.0, 0.0, 0.0], "road.profile.x"),       # decreasing
    ([0.0], [0.0], "road.profile.x"),                            # one point
    ([], [], "road.profile.x"),                                  # empty
    ([0.0, 1.0, 2.0], [0.0, 0.0], "road.profile.elevation"),    # lengths differ
    ([0.0, np.nan, 2.0], [0.0, 0.0, 0.0], "road.profile.x"),     # non-finite x
    ([0.0, 1.0, np.inf], [0.0, 0.0, 0.0], "road.profile.x"),
    ([0.0, 1.0, 2.0], [0.0, np.nan, 0.0], "road.profile.elevation"),
    ([[0.0, 1.0], [2.0, 3.0]], [0.0, 0.0], "road.profile.x"),   # not 1-D
    ([0.0, 1.0], [[0.0, 0.0]], "road.profile.elevation"),
    (["a", "b"], [0.0, 0.0], "road.profile.x"),                  # not numbers
    ([0.0, 1.0], ["a", 0.0], "road.profile.elevation"),
])
def test_profile_from_samples_errors(x, z, field):
    with pytest.raises(ValueError) as info:
        profile_from_samples(x, z)
    assert field in str(info.value)
    assert getattr(info.value, "field", field) == field


def test_fft_length_and_transform_match_scipy():
    """The road's FFT length rule and transform (numpy's) are scipy.fft's, to the bit."""
    import scipy.fft

    from core.vehicles.roughness import _next_fast_len, _node_transform

    assert all(_next_fast_len(n) == scipy.fft.next_fast_len(n) for n in range(1, 20001))
    assert all(_next_fast_len(n) == scipy.fft.next_fast_len(n) for n in (65537, 123457, 1000003))
    spec = RoughnessSpec(phi0_m3=64e-6, seed=7)
    rng = np.random.default_rng(0)
    x = rng.normal(size=spec.fft_length) + 1j * rng.normal(size=spec.fft_length)
    assert np.array_equal(np.fft.ifft(x, norm="forward"), scipy.fft.ifft(x, norm="forward"))
    assert _node_transform(spec).shape == (spec.fft_length,)


def test_compiled_evaluation_equals_the_numpy_one():
    """evaluate() (one compiled pass) gives exactly what elevation() and slope() give, and refuses
    points outside the profile's interval the same way."""
    profile = generate_profile(RoughnessSpec(phi0_m3=64e-6, seed=3), -5.0, 40.0)
    x = np.linspace(profile.x_min, profile.x_max, 10000).reshape(1000, 10)
    r, s = profile.evaluate(x)
    assert r.shape == x.shape
    np.testing.assert_array_equal(r, profile.elevation(x))
    np.testing.assert_array_equal(s, profile.slope(x))
    for bad in (profile.x_max + 1.0, np.nan):
        with pytest.raises(ValueError, match="outside its interval"):
            profile.evaluate(np.array([0.0, bad]))
