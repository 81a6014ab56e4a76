"""Tyre contact patch: strain under a wheel converges with the mesh (a point load's does not)."""
import numpy as np
import pytest

from core import Station, presets
from core.vehicles import contact
from core.vehicles.contact import ContactPatch
from core.responses.influence import influence_surface

S2 = Station("S2", 6.0, 2.0)
MESHES = ((24, 16), (48, 32), (96, 64))


@pytest.fixture(scope="module")
def slabs():
    return {m: presets.paper_slab(n_modes=4, nx=m[0], ny=m[1]).build() for m in MESHES}


def test_exact_average_matches_brute_force_integration(slabs):
    slab = slabs[(24, 16)]
    point = influence_surface(slab, S2, "strain", contact_patch=None)
    patch = ContactPatch(0.25, 0.5)
    averaged = influence_surface(slab, S2, "strain", contact_patch=patch)
    n = 400  # midpoint rule on the patch centred at the station (the singular spot)
    xs = S2.x_m + ((np.arange(n) + 0.5) / n - 0.5) * patch.length_m
    ys = S2.y_m + ((np.arange(n) + 0.5) / n - 0.5) * patch.width_m
    X, Y = np.meshgrid(xs, ys)
    assert float(averaged(S2.x_m, S2.y_m)) == pytest.approx(point(X.ravel(), Y.ravel()).mean(), rel=1e-5)
    # at a deck edge the part of the patch over the support carries nothing
    xe = (np.arange(n) + 0.5) / n * 0.125
    Xe, Ye = np.meshgrid(xe, ys)
    assert float(averaged(0.0, S2.y_m)) == pytest.approx(point(Xe.ravel(), Ye.ravel()).mean() / 2, rel=1e-4)


def test_strain_under_the_wheel_converges_with_the_mesh(slabs):
    point = [float(influence_surface(slabs[m], S2, "strain", contact_patch=None)(6.0, 2.0)) for m in MESHES]
    patch = [float(influence_surface(slabs[m], S2, "strain")(6.0, 2.0)) for m in MESHES]
    # The point load's strain is singular: it grows by a constant step per halving of the element.
    assert point[1] / point[0] > 1.08 and point[2] / point[1] > 1.07
    # Over the contact patch it settles: the changes shrink and are within 2 % at the finest pair.
    changes = np.abs(np.diff(patch)) / np.abs(patch[1:])
    assert changes[1] < changes[0]
    assert changes[1] < 0.02


def test_crossing_strain_record_converges_with_the_mesh(slabs):
    """A wheel path over S2 (route R2): the quasi-static strain peak no longer depends on the mesh."""
    x = np.linspace(0.0, 12.0, 481)
    peaks = [float(np.max(influence_surface(slabs[m], S2, "strain")(x, 2.0))) for m in MESHES]
    points = [float(np.max(influence_surface(slabs[m], S2, "strain", contact_patch=None)(x, 2.0))) for m in MESHES]
    assert abs(peaks[2] - peaks[1]) / peaks[2] < 0.02
    assert abs(points[2] - points[1]) / points[2] > 0.05  # what it was before


def test_deflection_and_beams_are_point_loads(slabs):
    from core import BeamSpec

    slab = slabs[(24, 16)]
    X, Y = np.meshgrid(np.linspace(0, 12, 13), np.linspace(0, 8, 9))
    np.testing.assert_array_equal(influence_surface(slab, S2)(X, Y),
                                  influence_surface(slab, S2, contact_patch=None)(X, Y))
    beam = BeamSpec(length_m=20, flexural_rigidity_nm2=1e9, mass_per_length_kg_m=1e3, bottom_fibre_m=0.5).build()
    surface = influence_surface(beam, Station("m", 10.0), "strain")
    assert surface.contact_patch is None


def test_gauss_average_of_a_smooth_field_matches_the_exact_one(slabs):
    slab = slabs[(24, 16)]
    modal = influence_surface(slab, S2, "strain", method="modal", contact_patch=None)
    exact = influence_surface(slab, S2, "strain", method="modal")
    x = np.array([0.1, 3.0, 6.0, 11.95])
    y = np.array([2.0, 0.1, 7.9, 4.0])
    gauss = contact.gauss_patch_average(modal, x, y, 0.25, 0.5, 12.0, 8.0)
    np.testing.assert_allclose(gauss, exact(x, y), rtol=1e-5)


def test_patch_must_be_positive():
    with pytest.raises(ValueError, match="length_m"):
        ContactPatch(0.0, 0.5)
