"""Ahead-of-time builds of the engine's numba kernels, so that a run need not import numba.

A package with compiled kernels keeps their numba source in ``_jit.py`` (the ``@njit`` functions,
``warm_up()``, and ``AHEAD_OF_TIME``: the signatures its callers pass) and gives its code a
façade, ``_kernels.py``, that :func:`install` fills. Importing numba and initialising its compiler
costs about half of a one-case command-line run (~0.7 s of ~1.4 s) whatever the case; an extension
module built from ``_jit.py`` by ``numba.pycc`` loads in about a millisecond and does not import
numba. :func:`core.warm_up` builds one per package (:func:`build`), once, at install time.

A build is used only if it was made from the current source: its name carries a hash of the
``_jit.py`` bytes, of numba's and numpy's versions and of the interpreter's extension-module tag
(:func:`build_key`). Without a current build (a source edited since, no C compiler at install, a
wheel installed without one) every kernel comes from ``_jit`` through numba, as it always did,
with the same numbers.

pycc's exported functions hardly check their arguments: an array of another layout, number of
dimensions or dtype of the same item size is taken as it is, and gives wrong numbers or a crash.
So each call is checked here against the signatures the build was made for, with the types numba's
dispatcher would give the arguments (``numba.typeof``: dtype, dimensions, layout, read-only,
aligned); a call that matches none goes to the numba dispatcher (imported then), which compiles or
loads from its cache what the arguments need. Builds live in the package's ``__pycache__`` beside
numba's own cache: ``_aot_<key><extension suffix>`` and ``_aot_<key>.json``, the exported
functions and their argument types (pycc modules carry no signatures); the JSON is written last,
so its presence marks a complete build.

Foundation layer: imports nothing from the engine (the façades and :mod:`core.warm` import it).
"""
from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import os
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

import numpy as np

#: Where a package's builds go: its ``__pycache__`` (beside numba's cache; ignored by git and
#: by the image's build context, so a build never travels to another machine).
BUILD_DIR = "__pycache__"
#: The interpreter's file-name tag of extension modules (``.cpython-311-x86_64-linux-gnu.so``).
EXTENSION_SUFFIX = importlib.machinery.EXTENSION_SUFFIXES[0]
#: Characters of the SHA-256 digest kept in a build's name.
KEY_LENGTH = 16

_INT64 = (-(2**63), 2**63)


@functools.lru_cache(maxsize=1)
def _numba_fingerprint() -> bytes:
    """The installed numba's version file, found without importing numba (which would cost the
    very time a build saves); b"" when numba is not installed."""
    spec = importlib.util.find_spec("numba")
    if spec is None or not spec.submodule_search_locations:
        return b""
    root = Path(next(iter(spec.submodule_search_locations)))
    for name in ("_version.py", "__init__.py"):
        try:
            return (root / name).read_bytes()
        except OSError:
            continue
    return b""


def build_key(jit_source: Path) -> str:
    """Name of the build a ``_jit.py`` at this path gets: a hash of its bytes, numba's version
    file, numpy's version and :data:`EXTENSION_SUFFIX` (a change to any of them makes an older
    build stale)."""
    digest = hashlib.sha256(Path(jit_source).read_bytes())
    for part in (_numba_fingerprint(), np.__version__.encode(), EXTENSION_SUFFIX.encode()):
        digest.update(b"\0" + part)
    return digest.hexdigest()[:KEY_LENGTH]


def typeof(value) -> tuple | str | None:
    """The type numba's dispatcher gives an argument, in the form :func:`build` records signatures:
    ``(dtype, ndim, layout, readonly, aligned)`` for an array (layout ``"C"`` when C-contiguous,
    else ``"F"`` when Fortran-contiguous, else ``"A"``), the type's name for a scalar, None for
    anything else (which no build takes)."""
    if isinstance(value, np.ndarray):
        flags = value.flags
        layout = "C" if flags.c_contiguous else "F" if flags.f_contiguous else "A"
        return (value.dtype, value.ndim, layout, not flags.writeable, flags.aligned)
    if isinstance(value, (bool, np.bool_)):  # before int: bool is an int
        return "bool"
    if isinstance(value, int):
        return "int64" if _INT64[0] <= value < _INT64[1] else None
    if isinstance(value, float):  # np.float64 included
        return "float64"
    if isinstance(value, np.generic):
        return value.dtype.name
    return None


def _type_record(numba_type) -> list | str:
    """A numba argument type as JSON (recorded at build time, read back by :func:`_as_key`)."""
    from numba import types
    from numba.np.numpy_support import as_dtype

    if isinstance(numba_type, types.Array):
        return [as_dtype(numba_type.dtype).name, numba_type.ndim, numba_type.layout, not numba_type.mutable,
                bool(numba_type.aligned)]
    if isinstance(numba_type, (types.Boolean, types.Integer, types.Float)):
        return as_dtype(numba_type).name if not isinstance(numba_type, types.Boolean) else "bool"
    raise TypeError(f"no ahead-of-time argument type for {numba_type} (arrays, booleans, integers, floats)")


def _as_key(record) -> tuple | str:
    """A recorded argument type in the form :func:`typeof` gives."""
    if isinstance(record, list):
        dtype, ndim, layout, readonly, aligned = record
        return (np.dtype(dtype), ndim, layout, readonly, aligned)
    return record


def _signatures(entry) -> tuple:
    """An ``AHEAD_OF_TIME`` entry (one signature or several) as a tuple of signatures."""
    return (entry,) if isinstance(entry, str) else tuple(entry)


def _pycc() -> ModuleType:
    """``numba.pycc``, without its notice that it is pending deprecation (since numba 0.57; when it
    is gone, importing it fails and every package stays on the JIT path)."""
    import warnings

    from numba.core.errors import NumbaPendingDeprecationWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)
        return importlib.import_module("numba.pycc")


def missing_toolchain() -> str | None:
    """Why no build can be made here (``numba.pycc`` not importable, no working C and C++ compiler),
    or None."""
    try:
        _pycc()
        from numba.pycc.platform import external_compiler_works
    except ImportError as exc:
        return f"numba.pycc is not available ({exc})"
    if not external_compiler_works():
        return "no working C and C++ compiler (numba.pycc compiles its module's runtime with them)"
    return None


def _paths(jit_source: Path) -> tuple[Path, Path]:
    """The JSON and the extension module of the current build of a ``_jit.py``."""
    base = Path(jit_source).parent / BUILD_DIR / f"_aot_{build_key(jit_source)}"
    return base.with_suffix(".json"), Path(str(base) + EXTENSION_SUFFIX)


def is_current(jit: ModuleType) -> bool:
    """True when the build of a package's ``_jit`` from its current source exists."""
    return all(path.exists() for path in _paths(Path(jit.__file__)))


def build(jit: ModuleType, force: bool = False) -> Path | None:
    """Build the ahead-of-time module of a package's ``_jit`` (the ``AHEAD_OF_TIME`` signatures of
    its functions) into the package's ``__pycache__``, and remove the package's older builds.

    Returns the path of the build's JSON, or None when the current build exists and ``force`` is
    false. Costs ~10 s of C compilation per package (numba's runtime for the module) and LLVM's
    time per exported signature: ~1.5 min of CPU for the engine's four packages, most of it the
    step loops. Raises what the build raises: ImportError without ``numba.pycc``, a compiler's
    error without a working C compiler.
    """
    import tempfile

    from numba.core import sigutils

    if not force and is_current(jit):
        return None
    CC = _pycc().CC
    source = Path(jit.__file__)
    manifest, library = _paths(source)
    name, out_dir = manifest.stem, manifest.parent  # _aot_<key>, the package's __pycache__
    out_dir.mkdir(exist_ok=True)
    functions: dict[str, list] = {}
    with tempfile.TemporaryDirectory(prefix="aot-", dir=out_dir) as tmp:
        cc = CC(name, source_module=jit)
        cc.output_dir = tmp
        cc.verbose = False
        for function, entry in jit.AHEAD_OF_TIME.items():
            dispatcher = getattr(jit, function)
            for i, signature in enumerate(_signatures(entry)):
                symbol = f"{function}__{i}"
                args, _ = sigutils.normalize_signature(signature)
                functions.setdefault(function, []).append([symbol, [_type_record(t) for t in args]])
                cc.export(symbol, signature)(dispatcher.py_func)
        cc.compile()
        os.replace(Path(tmp) / cc.output_file, library)
        text = json.dumps({"source": source.name, "build": name, "functions": functions}, indent=1)
        (Path(tmp) / "manifest").write_text(text, encoding="utf-8")
        os.replace(Path(tmp) / "manifest", manifest)
    for old in out_dir.glob("_aot_*"):  # the package's builds of earlier sources
        if not old.name.startswith(name):
            old.unlink(missing_ok=True)
    return manifest


def load(package: str, directory: Path) -> dict[str, list[tuple[Callable, tuple]]]:
    """The current build of the package whose ``_jit.py`` is in ``directory``: for each function it
    exports, its compiled function and argument types (as :func:`typeof` gives them) per signature;
    {} when there is no current build."""
    manifest_path, library = _paths(directory / "_jit.py")
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    spec = importlib.util.spec_from_file_location(f"{package}.{library.name.partition('.')[0]}", library)
    if spec is None:
        return {}
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ImportError:
        return {}
    return {name: [(getattr(module, symbol), tuple(_as_key(t) for t in args)) for symbol, args in exports]
            for name, exports in manifest["functions"].items()}


def _checked(name: str, variants: list[tuple[Callable, tuple]], jit: Callable[[], ModuleType]) -> Callable:
    """``name`` from the build for arguments of one of its signatures, else from numba."""

    def kernel(*args):
        types = tuple(map(typeof, args))
        for function, signature in variants:
            if types == signature:
                return function(*args)
        return getattr(jit(), name)(*args)

    kernel.__name__ = kernel.__qualname__ = name
    kernel.__doc__ = (f"Ahead-of-time build of ``{name}`` (see the package's ``_jit`` module), for "
                      f"{len(variants)} argument signature(s); any other arguments go to numba's ``{name}``.")
    kernel.ahead_of_time = tuple(function for function, _ in variants)  # for tests: the build's own functions
    kernel.signatures = tuple(signature for _, signature in variants)
    return kernel


def install(namespace: dict, jit: Callable[[], ModuleType]) -> Callable[[str], Any]:
    """Fill a package's kernels façade: its ``globals()`` get the current build's functions (each
    checking its arguments), and the returned function, the façade's module ``__getattr__``, gives
    every other name from ``jit()`` (the package's ``_jit``, imported on first use) and keeps it.

    A façade is then a few lines, and its names stay plain module attributes: a test can replace one
    (``monkeypatch.setattr(_kernels, ...)``) and callers that look them up at call time see the
    replacement.
    """
    for name, variants in load(namespace["__package__"], Path(namespace["__file__"]).parent).items():
        namespace[name] = _checked(name, variants, jit)

    def __getattr__(name: str):
        if name.startswith("__"):  # probes for module dunders (__path__, __wrapped__, ...): not kernels
            raise AttributeError(f"module {namespace['__name__']!r} has no attribute {name!r}")
        value = getattr(jit(), name)
        namespace[name] = value
        return value

    return __getattr__
