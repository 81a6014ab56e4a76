"""The ahead-of-time kernels (:mod:`core._compiled`) against numba's: every exported function and
signature gives bitwise the same outputs as the numba dispatcher on the arguments a run passes it; a
build made from another source is ignored; arguments of no exported signature go to numba, with the
same result; and a run with the builds present does not import numba at all.

The builds are made by ``core.warm_up()`` (``make install``); a test here builds a missing one
(a few minutes) and skips when the machine cannot (no C compiler, no ``numba.pycc``).
"""
from __future__ import annotations

import importlib
import inspect
import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from core import _compiled, presets, run_case
from core.bridge import _jit as bridge_jit
from core.bridge import hermite
from core.bridge.beam import BeamSpec
from core.simulation.solver import SolverSettings, Station, simulate
from core.vehicles.vehicle import SDOFVehicle

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("vehicles", "bridge", "simulation", "identification")
JIT = {pkg: importlib.import_module(f"core.{pkg}._jit") for pkg in PACKAGES}
FACADES = {pkg: importlib.import_module(f"core.{pkg}._kernels") for pkg in PACKAGES}
#: Every exported (package, function, signature index).
EXPORTS = [(pkg, name, i) for pkg, jit in JIT.items() for name, entry in jit.AHEAD_OF_TIME.items()
           for i in range(len(_compiled._signatures(entry)))]


@pytest.fixture(scope="module")
def builds():
    """The current build of every package: name → [(compiled function, argument types), ...]."""
    missing = _compiled.missing_toolchain()
    if missing:
        pytest.skip(f"no ahead-of-time build on this machine: {missing}")
    out = {}
    for pkg, jit in JIT.items():
        _compiled.build(jit)  # nothing to do when core.warm_up() has built it
        out[pkg] = _compiled.load(f"core.{pkg}", Path(jit.__file__).parent)
        assert out[pkg], f"core.{pkg}: built but not loaded"
    return out


def _copy(value):
    if isinstance(value, np.ndarray):
        out = value.copy(order="K")
        out.setflags(write=value.flags.writeable)
        return out
    return value


@pytest.fixture(scope="module")
def recorded():
    """The arguments of every exported kernel's first call of each signature in runs that use them: the
    baseline with each method and response, Newmark, two vehicles (several contacts: Fortran-ordered
    tables) with RK4 and Newmark, and a beam (its sine series)."""
    calls: dict[tuple[str, str], list] = {}
    originals = []
    holders = {pkg: [FACADES[pkg]] for pkg in PACKAGES}
    holders["bridge"].append(hermite)
    holders["vehicles"].append(importlib.import_module("core.vehicles.contact"))
    for pkg, name, _ in EXPORTS:
        if (pkg, name) in calls:
            continue
        calls[pkg, name] = []
        kernel = getattr(FACADES[pkg], name)

        def spy(*args, _key=(pkg, name), _kernel=kernel, _seen=set()):  # noqa: B006 - one set per kernel
            types = tuple(map(_compiled.typeof, args))
            if types not in _seen:  # the first call of each argument signature
                _seen.add(types)
                calls[_key].append(tuple(_copy(a) for a in args))
            return _kernel(*args)

        for holder in holders[pkg]:
            if holder.__dict__.get(name) is kernel:
                originals.append((holder, name, kernel))
                setattr(holder, name, spy)
    try:
        base = presets.case("baseline")
        ident = base.identification
        cases = [replace(base, identification=replace(ident, method=m, response=r))
                 for m in ("paper", "moses", "crossing") for r in ("deflection", "strain")]
        cases.append(replace(base, settings=replace(base.settings, integrator="newmark")))
        two = presets.case("two-vehicles-two-lanes")
        cases += [two, replace(two, settings=replace(two.settings, integrator="newmark"))]
        for case in cases:
            run_case(case)
        beam = BeamSpec(length_m=25.0, flexural_rigidity_nm2=4.9e10, mass_per_length_kg_m=18358.0).build()
        simulate(beam, [SDOFVehicle(mass_kg=5750.0, stiffness_n_m=1.595e6, speed_m_s=25.0)], None,
                 [Station("mid", 12.5)], SolverSettings(integrator="newmark"))
    finally:
        for holder, name, kernel in originals:
            setattr(holder, name, kernel)
    for key, args in _synthetic().items():  # beside what the runs recorded (which depends on the caches)
        calls.setdefault(key, []).extend(args)
    return calls


def _synthetic() -> dict:
    """Arguments for the kernels the runs above do not call: the banded Cholesky of a given α, the band of
    its inverse and a plate field's scattered patch averages; and for one they call only while the static influence
    fields are not in the modes cache yet (the tyre patch's pieces of an element line)."""
    rng = np.random.default_rng(7)
    n, kd = 7, 2
    b = rng.normal(size=(n, n))
    a = b @ b.T + n * np.eye(n)
    band = np.zeros((kd + 1, n))
    for j in range(n):
        for i in range(max(0, j - kd), j + 1):
            band[kd + i - j, j] = a[i, j]
    factor = band.copy()
    assert JIT["identification"].banded_cholesky(factor) == 0
    nx, ny = 3, 2
    x = np.array([0.1, 2.0, 5.9, 6.0, 7.0, 3.3])
    y = np.array([0.0, 1.5, 3.9, 4.0, 2.0, -1.0])
    plate = (rng.normal(size=(nx * ny, 16)), nx, ny, 6.0, 4.0, x, y, 0.25, 0.5, np.empty(x.size))
    return {("identification", "banded_cholesky"): [(band,)],
            ("identification", "banded_cholesky_solve"): [(factor, rng.normal(size=(n, 2)))],
            # the forces' bands ask for it only when a result is written (core/identification/uncertainty.py)
            ("identification", "banded_inverse_band"): [(factor, np.zeros((n, kd + 1)))],
            ("vehicles", "plate_patch_average"): [plate],
            ("vehicles", "element_pieces"): [(0.3, 1.7, 4, 0.5, np.zeros(8, dtype=np.int64), np.zeros((8, 4)))]}


def _conform(args: tuple, signature: tuple):
    """``args`` as copies of the types of ``signature`` (layout, dtype, read-only), or None when they
    cannot be (an array of one column is C-ordered whatever it is asked for)."""
    out = []
    for value, want in zip(args, signature):
        if isinstance(want, tuple) and isinstance(value, np.ndarray):
            dtype, _, layout, readonly, _ = want
            value = np.array(value, dtype=dtype, order="F" if layout == "F" else "C", copy=True)
            value.setflags(write=not readonly)
        else:
            value = _copy(value)
        out.append(value)
    return out if len(args) == len(signature) and tuple(map(_compiled.typeof, out)) == signature else None


def _same_bits(a, b) -> bool:
    """Arrays of the same bytes, or returned numbers (None, tuples) of the same exact repr."""
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return repr(a) == repr(b)


@pytest.mark.parametrize("pkg, name, index", EXPORTS, ids=[f"{p}.{n}[{i}]" for p, n, i in EXPORTS])
def test_ahead_of_time_matches_numba_bitwise(builds, recorded, pkg, name, index):
    compiled, signature = builds[pkg][name][index]
    candidates = [c for c in (_conform(args, signature) for args in recorded[pkg, name]) if c is not None]
    assert candidates, f"no recorded call of {name} has (or converts to) signature {index}: {signature}"
    dispatcher = getattr(JIT[pkg], name)
    for args in candidates:
        aot_args, jit_args = [_copy(a) for a in args], [_copy(a) for a in args]
        aot_result, jit_result = compiled(*aot_args), dispatcher(*jit_args)
        assert _same_bits(aot_result, jit_result), f"{name}: returned {aot_result!r}, numba {jit_result!r}"
        for k, (a, b) in enumerate(zip(aot_args, jit_args)):
            assert _same_bits(a, b), f"{name}: argument {k} differs after the call"


def test_a_build_of_another_source_is_ignored(builds, tmp_path):
    """The build is named by its source's hash: edit the source and the façade takes numba's kernels."""
    source = Path(JIT["vehicles"].__file__)
    package = tmp_path / "copy"
    (package / _compiled.BUILD_DIR).mkdir(parents=True)
    shutil.copy(source, package / "_jit.py")
    key = _compiled.build_key(source)
    for built in (source.parent / _compiled.BUILD_DIR).glob(f"_aot_{key}*"):
        shutil.copy(built, package / _compiled.BUILD_DIR / built.name)
    assert set(_compiled.load("copy", package)) == set(JIT["vehicles"].AHEAD_OF_TIME)

    with open(package / "_jit.py", "a", encoding="utf-8") as fh:
        fh.write("\n# an edit\n")
    assert _compiled.load("copy", package) == {}
    namespace = {"__file__": str(package / "_kernels.py"), "__package__": "copy", "__name__": "copy._kernels"}
    getattr_ = _compiled.install(namespace, lambda: JIT["vehicles"])
    assert "cubic_cells" not in namespace
    assert getattr_("cubic_cells") is JIT["vehicles"].cubic_cells and namespace["cubic_cells"] is JIT["vehicles"].cubic_cells


def test_arguments_of_no_exported_signature_go_to_numba(builds):
    """pycc's functions would take a strided array, or a float for an integer, without a word and give
    wrong numbers; the check sends such calls to numba, which gives the right ones."""
    loads = []

    def jit():
        loads.append(1)
        return JIT["vehicles"]

    kernel = _compiled._checked("cubic_cells", builds["vehicles"]["cubic_cells"], jit)
    rng = np.random.default_rng(3)
    cubic, quadratic = rng.normal(size=(4, 6)), rng.normal(size=(3, 6))
    points = np.linspace(0.0, 5.9, 41)

    def run(x, spacing=1.0):
        values, slopes = np.empty(x.size), np.empty(x.size)
        index = kernel(cubic, quadratic, 0, spacing, 0.0, 6.0, x, values, slopes)
        return index, values, slopes

    expected = run(np.ascontiguousarray(points[::2]))
    assert not loads  # a contiguous array: the build
    strided = run(points[::2])
    assert loads == [1]  # a strided view: numba
    integer_spacing = run(np.ascontiguousarray(points[::2]), spacing=1)
    assert loads == [1, 1]  # an int for a float: numba
    for got in (strided, integer_spacing):
        assert got[0] == expected[0]
        assert all(_same_bits(a, b) for a, b in zip(got[1:], expected[1:]))


def test_a_run_with_the_builds_imports_no_numba(builds, tmp_path):
    code = ("import sys, core; core.run_case(core.presets.case('baseline')); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite'))[:5])")
    env = dict(os.environ, PYTHONPATH=str(ROOT), AXLELOAD_CACHE_DIR=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]", f"the run imported {proc.stdout.strip()}"


def test_every_signature_fits_its_function():
    """Each exported name is a compiled function of its ``_jit``, each signature one type per parameter."""
    from numba.core import sigutils
    from numba.core.registry import CPUDispatcher

    for pkg, name, index in EXPORTS:
        dispatcher = getattr(JIT[pkg], name)
        assert isinstance(dispatcher, CPUDispatcher), f"core.{pkg}._jit.{name}"
        args, _ = sigutils.normalize_signature(_compiled._signatures(JIT[pkg].AHEAD_OF_TIME[name])[index])
        assert len(args) == len(inspect.signature(dispatcher.py_func).parameters), f"{name}[{index}]"
        assert all(_compiled._type_record(t) for t in args)


def test_the_compiled_element_search_snaps_as_hermite_does():
    assert bridge_jit._NODE_SNAP == hermite._NODE_SNAP


@pytest.mark.parametrize("value, expected", [
    (1, "int64"), (True, "bool"), (np.bool_(False), "bool"), (2.5, "float64"), (np.float64(1.0), "float64"),
    (np.int32(3), "int32"), (2**64, None), ("text", None)])
def test_scalar_types_as_numba_gives_them(value, expected):
    assert _compiled.typeof(value) == expected


def test_array_types_as_numba_gives_them():
    from numba import typeof

    a = np.zeros((4, 3))
    readonly = a.copy()
    readonly.setflags(write=False)
    for value in (a, np.asfortranarray(a), a[:, ::2], a[:, :1], readonly, np.zeros(5, np.int64), np.zeros((2, 2), bool)):
        numba_type = typeof(value)
        assert _compiled.typeof(value) == _compiled._as_key(_compiled._type_record(numba_type)), numba_type


@pytest.mark.parametrize("missing", ["no working C and C++ compiler", None], ids=["no compiler", "builds fail"])
def test_warm_up_without_builds_warns_once(monkeypatch, caplog, missing):
    """No compiler, or every build failing: one warning, and the kernels stay on numba's cache."""
    from core import warm

    def failing_build(module, force=False):
        raise RuntimeError("compiler error")

    monkeypatch.setattr(_compiled, "is_current", lambda module: False)
    monkeypatch.setattr(_compiled, "missing_toolchain", lambda: missing)
    monkeypatch.setattr(_compiled, "build", failing_build)
    with caplog.at_level("WARNING", logger="core.warm"):
        warm.warm_up()
    warnings = [r for r in caplog.records if r.name == "core.warm"]
    assert len(warnings) == 1 and warnings[0].levelname == "WARNING"
    assert (missing or "compiler error") in warnings[0].getMessage()
