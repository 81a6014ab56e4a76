"""A model that is not the truth: perturbation of specs and scaled imported modes."""
import numpy as np
import pytest

from core import BeamSpec, Station
from core.bridge.perturb import ModelError, ScaledModalModel, perturbed_spec
from core.responses.influence import influence_surface
from core.cases.presets import paper_slab

BEAM = BeamSpec(length_m=25.0, flexural_rigidity_nm2=4.9e10, mass_per_length_kg_m=18358.0, n_modes=6)


def test_plate_spec_perturbation_scales_static_influence_and_frequencies():
    spec = paper_slab(n_modes=6, nx=12, ny=8)
    err = ModelError(stiffness_factor=0.95, mass_factor=1.03, damping_ratio=0.03)
    pert = perturbed_spec(spec, err)
    assert pert.elastic_modulus_pa == pytest.approx(0.95 * spec.elastic_modulus_pa)
    assert pert.density_kg_m3 == pytest.approx(1.03 * spec.density_kg_m3) and pert.damping_ratio == 0.03
    a, b = spec.build(), pert.build()
    st = Station("S5", 6.0, 4.0)
    ha = influence_surface(a, st)(np.array([3.0, 6.0]), np.array([2.0, 4.0]))
    hb = influence_surface(b, st)(np.array([3.0, 6.0]), np.array([2.0, 4.0]))
    np.testing.assert_allclose(hb, ha / 0.95, rtol=1e-9)  # deflection ∝ 1/E
    np.testing.assert_allclose(b.frequencies_hz, a.frequencies_hz * np.sqrt(0.95 / 1.03), rtol=1e-9)


def test_identity_and_description():
    assert ModelError().is_identity and ModelError().describe() == "simulating model (no model error)"
    spec = paper_slab(n_modes=6, nx=12, ny=8)
    assert perturbed_spec(spec, ModelError()) is spec
    d = ModelError(stiffness_factor=0.95, n_modes=8, mesh=(24, 16)).describe()
    assert "stiffness × 0.95" in d and "24×16" in d and "8 modes" in d
    with pytest.raises(ValueError, match="stiffness_factor"):
        ModelError(stiffness_factor=0.0)


def test_scaled_modes_match_the_perturbed_spec():
    # Scaling a model's modes must give what perturbing its spec gives (beam: both exist).
    err = ModelError(stiffness_factor=1.1, mass_factor=0.9, n_modes=4)
    scaled = ScaledModalModel(BEAM.build(), err)
    direct = perturbed_spec(BEAM, err).build()
    np.testing.assert_allclose(scaled.frequencies_hz, direct.frequencies_hz, rtol=1e-9)
    x = np.linspace(1.0, 24.0, 7)
    np.testing.assert_allclose(scaled.shapes(x, 0.0), direct.shapes(x, 0.0), rtol=1e-9, atol=1e-15)
    st = Station("mid", 12.5)
    np.testing.assert_allclose(influence_surface(scaled, st, method="modal")(x),
                               influence_surface(direct, st, method="modal")(x), rtol=1e-9)
