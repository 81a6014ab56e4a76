"""The true bridge's stiffness following the deck's temperature in a simulated stream (core.wim.temperature):
the scaled model against the beam's closed forms, a constant factor against a stiffer bridge simulated
outright, the daily cycle, the default path unchanged, and bad input named."""
import math
from dataclasses import replace

import numpy as np
import pytest
from pydantic import ValidationError

from core import presets
from core.bridge.beam import BeamSpec
from core.bridge.cache import modal_model
from core.bridge.plate import PlateSpec
from core.errors import CaseError
from core.wim.installation import default_installation
from core.wim.stream import SensorNoise, simulate_stream
from core.wim.temperature import TemperatureSpec, TemperedModel, temperature_phase
from core.wim.traffic import TrafficSpec

COARSE = PlateSpec(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
                   poisson_ratio=0.15, damping_ratio=0.02, n_modes=8, nx=24, ny=16)
BUSY = TrafficSpec(trucks_per_h=(500.0, 300.0), cars_per_h=(300.0, 300.0), platoon_share=0.3, seed=2)
L, EI, MU = 20.0, 3.2e9, 9000.0


def test_the_scaled_beam_has_the_closed_form_frequencies_and_static_deflection():
    """A simply supported beam with EI × f: f_n = (n²π / 2L²)·√(f·EI/μ), and a unit load at mid-span
    deflects mid-span by L³ / (48 f EI)."""
    beam = modal_model(BeamSpec(length_m=L, flexural_rigidity_nm2=EI, mass_per_length_kg_m=MU, damping_ratio=0.0,
                                n_modes=6))
    f = 1.2
    warm = TemperedModel(beam, f)
    n = np.arange(1, 7)
    exact = n ** 2 * math.pi / (2 * L ** 2) * math.sqrt(f * EI / MU)
    assert np.allclose(warm.frequencies_hz, exact, rtol=1e-12)
    x = np.array([5.0, 10.0])
    assert np.array_equal(warm.shapes(x, np.zeros(2)), beam.shapes(x, np.zeros(2)))
    field = warm.static_influence_field(L / 2, 0.0, "deflection", "exact")
    mid = float(np.ravel(field(np.array([L / 2]), np.array([0.0])))[0])
    assert mid == pytest.approx(L ** 3 / (48 * f * EI), rel=1e-9)
    assert warm.has_static_stiffness and warm.influence_cache_key() != beam.influence_cache_key()


def test_a_constant_factor_is_the_stiffer_bridge_simulated_outright():
    """ΔT constant (no daily swing): the stream over the tempered model equals the stream over the slab
    with E × factor, whose modes are solved anew (frequencies × √factor, the same shapes), to the
    eigensolver's round-off."""
    temperature = TemperatureSpec(stiffness_per_kelvin=0.01, amplitude_k=0.0, offset_k=6.0)  # E × 1.06
    installation = default_installation()
    warm, _ = simulate_stream(modal_model(COARSE), installation, BUSY, 8.0, noise=SensorNoise.none(),
                              temperature=temperature)
    stiff_spec = replace(COARSE, elastic_modulus_pa=COARSE.elastic_modulus_pa * 1.06)
    stiff, _ = simulate_stream(modal_model(stiff_spec), installation, BUSY, 8.0, noise=SensorNoise.none())
    nominal, _ = simulate_stream(modal_model(COARSE), installation, BUSY, 8.0, noise=SensorNoise.none())
    for name, values in stiff.channels.items():
        peak = np.max(np.abs(values))
        assert np.max(np.abs(warm.channels[name] - values)) <= 1e-9 * peak, name  # 7e-11 measured
    g = "G4.strain"
    assert np.max(np.abs(nominal.channels[g] - stiff.channels[g])) > 0.03 * np.max(np.abs(nominal.channels[g]))


def test_the_factor_follows_the_daily_cycle():
    """On a short cycle (period 20 s) the factors the pieces were simulated with span the relation's
    range over the record, and the truth records the relation."""
    noise = replace(SensorNoise.none(seed=5), drift_period_s=20.0)
    temperature = TemperatureSpec(stiffness_per_kelvin=-0.003, amplitude_k=8.0, offset_k=0.0)
    _, truth = simulate_stream(modal_model(COARSE), default_installation(), BUSY, 12.0, noise=noise,
                               temperature=temperature, max_segment_s=1.0)
    info = truth.settings["temperature"]
    phase = temperature_phase(5)
    assert info["phase_rad"] == phase and info["period_s"] == 20.0
    t = np.linspace(0.0, 12.0, 2401)
    expected = 1.0 - 0.003 * 8.0 * (np.sin(2 * np.pi * t / 20.0 + phase) - np.sin(phase))
    assert expected.min() - 1e-9 <= info["factor_min"] < info["factor_max"] <= expected.max() + 1e-9
    assert info["factor_max"] - info["factor_min"] > 0.5 * (expected.max() - expected.min())


def test_no_temperature_is_the_stream_as_before():
    """A zero coefficient takes the constant-stiffness path: the same record to the bit, no summary."""
    coarse = modal_model(COARSE)
    a, ta = simulate_stream(coarse, default_installation(), BUSY, 6.0)
    b, tb = simulate_stream(coarse, default_installation(), BUSY, 6.0, temperature=TemperatureSpec(amplitude_k=5.0))
    assert all(np.array_equal(a.channels[k], b.channels[k]) for k in a.channels)
    assert ta.settings["temperature"] is None and tb.settings["temperature"] is None


@pytest.mark.parametrize("kwargs, field", [
    ({"amplitude_k": -1.0}, "temperature.amplitude"),
    ({"stiffness_per_kelvin": 0.02, "amplitude_k": 20.0}, "temperature.stiffness_per_kelvin"),
    ({"offset_k": math.nan}, "temperature.offset_k"),
])
def test_bad_temperatures_name_the_field(kwargs, field):
    with pytest.raises(CaseError) as err:
        TemperatureSpec(**kwargs)
    assert err.value.field == field


def test_the_case_file_block():
    """``temperature`` in a stream case: off by default, the engine's spec when on, the limit named."""
    from app.schemas.wim import WimCaseSchema

    case = WimCaseSchema.model_validate(presets.preset("wim"))
    assert case.temperature.to_core() is None
    on = WimCaseSchema.model_validate({**presets.preset("wim"), "temperature": {"stiffness_per_kelvin": -0.003,
                                                                                "amplitude": 8, "offset": -2}})
    assert on.temperature.to_core() == TemperatureSpec(-0.003, 8.0, -2.0)
    with pytest.raises(ValidationError, match="stiffness_per_kelvin: changes the stiffness by up to 400 %"):
        WimCaseSchema.model_validate({**presets.preset("wim"), "temperature": {"stiffness_per_kelvin": 0.05,
                                                                               "amplitude": 40}})
