"""The deck's stiffness tracked from its first frequency in the free vibration after events
(core.wim.stiffness_tracking, Installation.reference_frequency_hz).

A constructed decay (9 Hz, 3 % damping, a 21.6 Hz mode beside it, 0.002 m/s² noise) gives its
frequency; noise alone or a tail too short gives none. On the 60 s streams of
test_wim_temperature_compensation (seed 4, idealised setting; the deck as calibrated and 5 K warmer
at −0.3 %/K) the reference frequency is what the calibrated deck's events show; the warm stream
tracked against it weighs as the calibrated one.
"""
from dataclasses import replace

import numpy as np
import pytest

from core import CaseError, modal_model
from core.wim.installation import default_installation
from core.wim.pipeline import weigh_record
from core.wim.report import to_json
from core.wim.stiffness_tracking import decay_frequency, event_frequency
from core.wim.stream import simulate_stream
from core.wim.temperature import TemperatureSpec
from core.wim.traffic import TrafficSpec

DT = 0.002


def _decay(f_hz, duration_s=2.0, seed=1):
    t = np.arange(0.0, duration_s, DT)
    rng = np.random.default_rng(seed)
    return (0.1 * np.exp(-0.03 * 2 * np.pi * f_hz * t) * np.cos(2 * np.pi * f_hz * t + 0.3)
            + 0.03 * np.exp(-0.03 * 2 * np.pi * 21.6 * t) * np.sin(2 * np.pi * 21.6 * t)
            + 0.002 * rng.standard_normal(t.size))


def test_a_free_decay_gives_its_frequency():
    for f in (8.8, 9.0, 9.2):
        # measured: 8.808, 9.008, 9.213 Hz: within 0.14 % (the second mode's leak through the band-pass)
        assert decay_frequency(_decay(f), DT, 9.07) == pytest.approx(f, rel=2e-3)
    # a bias shared by both temperatures cancels in the ratio: 0.985 of the stiffness is seen as such
    ratio = (decay_frequency(_decay(9.0 * np.sqrt(0.985)), DT, 9.07) / decay_frequency(_decay(9.0), DT, 9.07)) ** 2
    assert ratio == pytest.approx(0.985, abs=5e-4)
    rng = np.random.default_rng(2)
    assert decay_frequency(0.002 * rng.standard_normal(1000), DT, 9.07) is None
    assert decay_frequency(_decay(9.0, duration_s=0.8), DT, 9.07) is None


@pytest.fixture(scope="module")
def streams():
    inst = default_installation()
    model = modal_model(inst.bridge)
    out = {name: simulate_stream(model, inst, TrafficSpec(seed=4), 60.0, temperature=temp)
           for name, temp in (("as calibrated", None),
                              ("warm", TemperatureSpec(stiffness_per_kelvin=-0.003, offset_k=5.0)))}
    return inst, model, out


def _reference_frequency(inst, model, record):
    """What the installation measures at the calibration's temperature: its events' median."""
    from core.wim.events import find_vehicles

    found = []
    for ev in find_vehicles(record, inst, model):
        if ev.vehicles:
            tail = max(v.kinematics.exit_s(ev.length_m) for v in ev.vehicles) + 0.05
            f = event_frequency(ev.record, inst.accelerometers, tail, float(model.frequencies_hz[0]))
            if f is not None:
                found.append(f)
    assert len(found) >= 2
    return float(np.median(found))


def test_the_warm_deck_tracked_by_its_frequency_weighs_as_calibrated(streams):
    inst, model, records = streams
    (cold, _), (warm, _) = records["as calibrated"], records["warm"]
    f_ref = _reference_frequency(inst, model, cold)
    reference = weigh_record(cold, inst, model)
    plain = weigh_record(warm, inst, model)
    tracked = weigh_record(warm, replace(inst, reference_frequency_hz=f_ref), model)

    def gross(result):
        return np.array([v["gross_weight_n"] for v in sorted(result["vehicles"], key=lambda v: v["arrival_s"])])

    before, after = gross(plain) / gross(reference) - 1.0, gross(tracked) / gross(reference) - 1.0
    assert np.all(before > 0.012)
    # measured: +1.41 to +1.55 % before, -0.11 to +0.03 % after (factor 0.98506 from two tails; true 0.985)
    assert np.all(np.abs(after) < 0.004), after
    factors = [e["stiffness_factor"] for e in tracked["events"] if e["vehicles"]]
    assert factors and all(abs(f - 0.985) < 0.003 for f in factors)
    assert tracked["stiffness_tracking"] == {"reference_frequency_hz": f_ref}
    assert to_json(tracked)["stiffness_tracking"] == tracked["stiffness_tracking"]


def test_bad_tracking_inputs_are_refused_naming_the_field():
    inst = default_installation()
    for fields, field in (({"reference_frequency_hz": -1.0}, "stiffness_tracking.reference_frequency"),
                          ({"reference_frequency_hz": 9.0, "accelerometers": ()}, "stiffness_tracking.reference_frequency"),
                          ({"reference_frequency_hz": 9.0, "stiffness_per_kelvin": -0.003,
                            "deck_temperature_c": ((0.0, 20.0),)}, "stiffness_tracking")):
        with pytest.raises(CaseError) as err:
            replace(inst, **fields)
        assert err.value.field == field
