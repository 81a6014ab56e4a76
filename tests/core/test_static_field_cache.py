"""Static influence fields on disk beside the modes: hit, miss, keys, version, damaged entries."""
from __future__ import annotations

import logging

import numpy as np
import pytest

from core.bridge import cache
from core.bridge.cache import cache_info, cache_key, clear_memory_cache, modal_model, static_field_key
from core.bridge.plate_field import PlateField
from core.bridge.plate_fe import PlateFE
from core.bridge.plate import PlateSpec
from core.responses.influence import clear_influence_cache, influence_surface
from core.responses.stations import Station

SLAB = dict(length_m=12.0, width_m=8.0, thickness_m=0.3, density_kg_m3=2300.0, elastic_modulus_pa=2.1e11,
            poisson_ratio=0.15, damping_ratio=0.02)
SPEC = PlateSpec(**SLAB, n_modes=8, nx=16, ny=10)
STATION = Station("S", 5.3, 2.9)
LOADS = (np.linspace(0.0, 12.0, 41), np.linspace(0.5, 7.5, 41))


@pytest.fixture(autouse=True)
def isolated(monkeypatch, tmp_path):
    """Fresh memory caches (modes and influence fields), and a default directory in tmp."""
    monkeypatch.setenv(cache.CACHE_DIR_ENV, str(tmp_path / "default-cache"))
    clear_memory_cache()
    clear_influence_cache()
    yield
    clear_memory_cache()
    clear_influence_cache()


@pytest.fixture
def solves(monkeypatch):
    """Count the real static solves (PlateFE.solve_static calls)."""
    counter = {"n": 0}
    real = PlateFE.solve_static

    def counting(self, load):
        counter["n"] += 1
        return real(self, load)

    monkeypatch.setattr(PlateFE, "solve_static", counting)
    return counter


def static_entries(directory):
    return sorted(p for p in directory.glob("static-*.npz"))


def fresh():
    """A new process as far as the caches go: nothing in memory, the disk as it is."""
    clear_memory_cache()
    clear_influence_cache()


def field_of(model, response="strain", formula="exact", station=STATION):
    return influence_surface(model, station, response=response, method="static", strain_formula=formula,
                             contact_patch=None)


def test_miss_writes_then_a_new_process_reads_the_same_values(tmp_path, solves):
    model = modal_model(SPEC, cache_dir=tmp_path)
    first = field_of(model)
    assert solves["n"] == 1
    info = cache_info()
    assert (info.static_solves, info.static_disk_writes, info.static_disk_hits) == (1, 1, 0)
    (entry,) = static_entries(tmp_path)
    xs, ys = STATION.x_m, STATION.y_m
    assert entry.name == f"static-{static_field_key(cache_key(SPEC), xs, ys, 'strain', 'exact')}.npz"
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically, nothing left behind

    fresh()
    model2 = modal_model(SPEC, cache_dir=tmp_path)
    second = field_of(model2)
    assert solves["n"] == 1 and cache_info().static_disk_hits == 1 and cache_info().static_solves == 0
    # Identical to a solve on a model that never saw a cache.
    reference = SPEC.build().static_influence_field(xs, ys, "strain", "exact")
    assert isinstance(second._field, PlateField)
    np.testing.assert_array_equal(second._field.dofs_free, reference.dofs_free)
    np.testing.assert_array_equal(second._field.coefficients, reference.coefficients)
    np.testing.assert_array_equal(second(*LOADS), first(*LOADS))
    np.testing.assert_array_equal(second(*LOADS), reference(*LOADS))


def test_key_tells_stations_responses_and_strain_formulas_apart(tmp_path, solves):
    model = modal_model(SPEC, cache_dir=tmp_path)
    field_of(model, "strain", "exact")
    field_of(model, "strain", "three_node")
    field_of(model, "deflection", "exact")
    field_of(model, "deflection", "three_node")  # deflection does not depend on the strain formula
    field_of(model, "deflection", station=Station("T", 5.3, 3.0))
    assert solves["n"] == 4 and len(static_entries(tmp_path)) == 4
    key = cache_key(SPEC)
    assert static_field_key(key, 5.3, 2.9, "deflection", "exact") == static_field_key(key, 5.3, 2.9, "deflection",
                                                                                        "three_node")
    assert static_field_key(key, 5.3, 2.9, "strain", "exact") != static_field_key(key, 5.3, 2.9, "strain",
                                                                                    "three_node")
    assert static_field_key(key, 5.3, 2.9, "strain", "exact") != static_field_key(key, 5.3, 2.9 + 1e-12, "strain",
                                                                                    "exact")
    other = PlateSpec(**{**SLAB, "thickness_m": 0.31}, n_modes=8, nx=16, ny=10)
    assert static_field_key(cache_key(other), 5.3, 2.9, "strain", "exact") != static_field_key(key, 5.3, 2.9,
                                                                                                "strain", "exact")


def test_a_new_format_version_misses(tmp_path, solves, monkeypatch):
    field_of(modal_model(SPEC, cache_dir=tmp_path))
    old_key = static_field_key(cache_key(SPEC), STATION.x_m, STATION.y_m, "strain", "exact")
    monkeypatch.setattr(cache, "STATIC_FIELD_FORMAT_VERSION", cache.STATIC_FIELD_FORMAT_VERSION + 1)
    assert static_field_key(cache_key(SPEC), STATION.x_m, STATION.y_m, "strain", "exact") != old_key
    fresh()
    field_of(modal_model(SPEC, cache_dir=tmp_path))
    assert solves["n"] == 2 and cache_info().static_solves == 1 and len(static_entries(tmp_path)) == 2


def _garbage(path):
    path.write_bytes(b"\x00not an npz file" * 10)


def _truncated(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _rewrite(path, change):
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    change(arrays)
    np.savez(path, **arrays)


def _tampered(path):
    _rewrite(path, lambda a: a.__setitem__("dofs_free", a["dofs_free"] * 1.01))


def _old_version(path):
    _rewrite(path, lambda a: a.__setitem__(cache._META_VERSION, np.array(cache.CACHE_FORMAT_VERSION - 1)))


def _other_class(path):
    _rewrite(path, lambda a: a.__setitem__(cache._META_CLASS, np.array("core.bridge.beam:BeamModel")))


def _wrong_shape(path):
    def change(a):
        a["dofs_free"] = a["dofs_free"][:-3]
        a[cache._META_CHECKSUM] = np.array(cache._checksum({"dofs_free": a["dofs_free"]}))
    _rewrite(path, change)


def _not_finite(path):
    def change(a):
        a["dofs_free"] = np.full_like(a["dofs_free"], np.nan)
        a[cache._META_CHECKSUM] = np.array(cache._checksum({"dofs_free": a["dofs_free"]}))
    _rewrite(path, change)


@pytest.mark.parametrize("damage", [_garbage, _truncated, _tampered, _old_version, _other_class, _wrong_shape,
                                    _not_finite], ids=lambda f: f.__name__.strip("_"))
def test_damaged_entry_is_discarded_solved_again_and_rewritten(tmp_path, solves, caplog, damage):
    original = field_of(modal_model(SPEC, cache_dir=tmp_path))
    (entry,) = static_entries(tmp_path)
    damage(entry)
    fresh()
    with caplog.at_level(logging.WARNING, logger=cache.__name__):
        again = field_of(modal_model(SPEC, cache_dir=tmp_path))
    assert solves["n"] == 2
    info = cache_info()
    assert (info.discarded, info.static_solves, info.static_disk_writes) == (1, 1, 1)
    assert any("discarding unreadable static influence field entry" in r.getMessage() for r in caplog.records)
    np.testing.assert_array_equal(again(*LOADS), original(*LOADS))
    fresh()
    field_of(modal_model(SPEC, cache_dir=tmp_path))
    assert solves["n"] == 2 and cache_info().static_disk_hits == 1


def test_no_disk_directory_means_memory_only(tmp_path, solves):
    model = modal_model(SPEC, cache_dir=False)
    field_of(model)
    assert not (tmp_path / "default-cache").exists() and cache_info().static_solves == 0
    clear_influence_cache()  # (in memory, fields are shared by content)
    built = SPEC.build()  # a model the modes cache never saw
    field_of(built)
    assert solves["n"] == 2 and not (tmp_path / "default-cache").exists()


def test_unwritable_directory_only_warns(tmp_path, caplog):
    directory = tmp_path / "cache"
    model = modal_model(SPEC, cache_dir=directory)
    for p in directory.iterdir():
        p.unlink()
    directory.rmdir()
    directory.write_text("a file where the directory was")
    with caplog.at_level(logging.WARNING, logger=cache.__name__):
        surface = field_of(model)
    assert np.all(np.isfinite(surface(*LOADS)))
    assert any("could not write static influence field entry" in r.getMessage() for r in caplog.records)
    assert cache_info().static_disk_writes == 0
