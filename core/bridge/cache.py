"""Content-addressed cache of built bridge models (modal analyses).

A plate's eigen-solution takes a noticeable fraction of a second, and a web session or a parameter
study asks for the same bridge again and again. :func:`modal_model` returns ``spec.build()``,
remembered under a key derived from the spec's *content*:

``key = sha256(canonical JSON of {cache format version, spec class, spec fields, token})``

* Fields are read from the (frozen) dataclass, nested dataclasses included; numbers are written
  as floats in ``repr`` form (so ``12`` and ``12.0`` give the same key), containers as lists and
  dict keys sorted, so the key does not depend on how the spec was typed in.
* A field whose metadata has :data:`OMIT_AT_DEFAULT` is left out while it holds its default (a
  support option added to the beam and plate specs later: ``0.0`` and ``None``), so specs that do
  not use it key as they did before it existed.
* ``token`` is ``spec.cache_token()`` when the spec has that method: a
  :class:`~core.bridge.modal_file.ModalFileSpec` returns the sha256 of the file it points at, so
  editing the file (same path, new content) gives a new key.

Two layers:

1. **In memory** — a small thread-safe LRU (:data:`MEMORY_CACHE_SIZE` models). Concurrent requests
   for the same key build once; the others wait and share the result.
2. **On disk** — ``<cache_dir>/<key>.npz``, for models that can be stored as arrays, i.e. whose
   class has ``to_arrays()`` and a ``from_arrays(spec, arrays)`` classmethod (the plate).
   Closed-form models (the beam) are cheaper to rebuild than to read and are not written.
   Files are written atomically and carry the format version, the key, the model class and a
   checksum of the arrays; a file that does not verify or load is discarded with a warning and
   the model rebuilt.

The default directory is ``$AXLELOAD_CACHE_DIR``, else ``~/.cache/axleload/modes``;
``cache_dir=False`` disables the disk layer.

**Static influence fields** (one FE factorisation and one solve per station of a plate) are stored
beside the modes of the model they belong to, as ``<cache_dir>/static-<field key>.npz`` with
``field key = sha256(static-field format version, the modes' key, station x and y, response,
strain formula)`` and the same atomic writes, checksum and discard-and-recompute rules
(:func:`static_influence_field`). A model's static fields go to the directory its modes were first
requested with; a model that never had a disk directory (``cache_dir=False``, or built directly
with ``spec.build()``) solves them in memory only.

Models returned from the cache are shared between callers: treat them as read-only.
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import importlib
import json
import logging
import math
import os
import threading
import time
import weakref
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from ..fileio import atomic_write
from .base import ModalModel

__all__ = [
    "CACHE_FORMAT_VERSION",
    "MEMORY_CACHE_SIZE",
    "OMIT_AT_DEFAULT",
    "STATIC_FIELD_FORMAT_VERSION",
    "CacheInfo",
    "cache_info",
    "cache_key",
    "clear_memory_cache",
    "default_cache_dir",
    "modal_model",
    "static_field_key",
    "static_influence_field",
]

log = logging.getLogger(__name__)

#: Field metadata: a spec field so marked is left out of the key while it holds its default, so
#: an option added to a spec later leaves the keys of specs that do not use it (and their disk
#: entries) as they were.
OMIT_AT_DEFAULT = "axleload.cache.omit_at_default"
#: Bump when the key recipe or the disk layout changes: old entries then simply stop matching.
CACHE_FORMAT_VERSION = 1
#: Bump when the static-field key recipe or the arrays a model stores for a field change.
STATIC_FIELD_FORMAT_VERSION = 1
#: Number of models kept in memory (least recently used evicted first).
MEMORY_CACHE_SIZE = 8
#: Environment variable naming the disk cache directory.
CACHE_DIR_ENV = "AXLELOAD_CACHE_DIR"

_META_PREFIX = "__axleload_"
_META_VERSION = _META_PREFIX + "cache_version__"
_META_KEY = _META_PREFIX + "key__"
_META_CLASS = _META_PREFIX + "model_class__"
_META_CHECKSUM = _META_PREFIX + "checksum__"
_STATIC_PREFIX = "static-"
# Model classes are re-imported from disk entries only from this package (never arbitrary code).
_TRUSTED_PACKAGE = __name__.split(".")[0]


# ---------------------------------------------------------------------------------------------
# Keys
# ---------------------------------------------------------------------------------------------


def _class_name(obj_or_cls) -> str:
    cls = obj_or_cls if isinstance(obj_or_cls, type) else type(obj_or_cls)
    return f"{cls.__module__}.{cls.__qualname__}"


def _canonical(value: Any) -> Any:
    """A JSON-ready, representation-independent form of a spec value."""
    if value is None or isinstance(value, (bool, np.bool_)):
        return None if value is None else bool(value)
    if isinstance(value, (int, np.integer)):
        value = int(value)
        return float(value) if abs(value) <= 2**53 else value
    if isinstance(value, (float, np.floating)):
        value = float(value)
        # json would write NaN/Infinity, which are not JSON; spell them out instead.
        return value if math.isfinite(value) else {"__float__": repr(value)}
    if isinstance(value, str):
        return value
    if isinstance(value, enum.Enum):
        return {"__enum__": _class_name(value), "value": _canonical(value.value)}
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            "__class__": _class_name(value),
            "fields": {f.name: _canonical(getattr(value, f.name)) for f in dataclasses.fields(value)
                       if not _omitted(f, getattr(value, f.name))},
        }
    if isinstance(value, np.ndarray):
        return {"__ndarray__": str(value.dtype), "shape": list(value.shape), "data": _canonical(value.tolist())}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, (set, frozenset)):
        return sorted((_canonical(v) for v in value), key=lambda v: json.dumps(v, sort_keys=True))
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in value.items()}
    raise TypeError(f"cannot derive a cache key from a {type(value).__name__} value ({value!r})")


def _omitted(f: dataclasses.Field, value) -> bool:
    """A field marked :data:`OMIT_AT_DEFAULT` that holds its default (an option added to a spec later)."""
    if not f.metadata.get(OMIT_AT_DEFAULT):
        return False
    default = f.default
    if value is None or default is None:
        return value is default
    return (isinstance(value, (int, float)) and not isinstance(value, bool) and isinstance(default, (int, float))
            and float(value) == float(default))


def cache_key(spec) -> str:
    """The content key (64 hex digits) of a bridge spec.

    Parameters
    ----------
    spec : dataclass instance with ``build()``
        The bridge specification. If it has a ``cache_token()`` method, its string result (e.g.
        the hash of a referenced file) is part of the key.

    Raises
    ------
    TypeError
        If ``spec`` is not a dataclass instance or holds a value with no canonical form.
    """
    if not (dataclasses.is_dataclass(spec) and not isinstance(spec, type)):
        raise TypeError(f"a bridge spec must be a dataclass instance, got {type(spec).__name__}")
    token_fn = getattr(spec, "cache_token", None)
    if not callable(token_fn):
        try:
            return _content_key(spec, CACHE_FORMAT_VERSION)
        except TypeError:  # an unhashable spec (a list or array field), or no canonical form: below
            pass
    return _key_of(spec, str(token_fn()) if callable(token_fn) else "", CACHE_FORMAT_VERSION)


@functools.lru_cache(maxsize=256)
def _content_key(spec, version: int) -> str:
    """:func:`cache_key` of a spec without a token, kept by value: specs are frozen dataclasses, so
    equal specs have one content, and hashing one costs a microsecond where its canonical JSON costs
    tens (every run of a case asks for its bridge's key). A spec with a token (a file's hash) is keyed
    afresh each time: the file may have changed."""
    return _key_of(spec, "", version)


def _key_of(spec, token: str, version: int) -> str:
    payload = {
        "version": version,
        "spec": _canonical(spec),
        "token": token,
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def default_cache_dir() -> Path:
    """``$AXLELOAD_CACHE_DIR`` if set (and non-empty), else ``~/.cache/axleload/modes``."""
    env = os.environ.get(CACHE_DIR_ENV, "").strip()
    return Path(env).expanduser() if env else Path.home() / ".cache" / "axleload" / "modes"


def _resolve_dir(cache_dir) -> Path | None:
    if cache_dir is False:
        return None
    if cache_dir is None or cache_dir is True:
        return default_cache_dir()
    return Path(cache_dir).expanduser()


# ---------------------------------------------------------------------------------------------
# Statistics
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class CacheInfo:
    """Cache statistics since the last :func:`clear_memory_cache`.

    Attributes
    ----------
    memory_hits, disk_hits, builds : int
        How many requests were answered from memory, from a disk file, or by building.
    disk_writes : int
        Disk entries written.
    discarded : int
        Corrupt or unreadable disk entries (modes or static fields) thrown away.
    static_disk_hits, static_solves, static_disk_writes : int
        Static influence fields read from disk, solved (because no good entry was on disk), and
        written (:func:`static_influence_field`).
    size, maxsize : int
        Models in memory now, and the memory capacity.
    last : {"memory", "disk", "build"} or None
        How the calling thread's most recent :func:`modal_model` request was answered.
    last_key : str or None
        That request's key.
    last_seconds : float or None
        Its wall time (s).
    """

    memory_hits: int
    disk_hits: int
    builds: int
    disk_writes: int
    discarded: int
    static_disk_hits: int
    static_solves: int
    static_disk_writes: int
    size: int
    maxsize: int
    last: str | None
    last_key: str | None
    last_seconds: float | None


class _ModelCache:
    def __init__(self, maxsize: int):
        self.maxsize = int(maxsize)
        self._lock = threading.Lock()
        self._models: OrderedDict[str, ModalModel] = OrderedDict()
        self._building: dict[str, threading.Lock] = {}
        self._local = threading.local()
        # model -> (directory, modes key): where its static fields are stored (see the module docstring)
        self._homes: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._reset_counts()

    def _reset_counts(self) -> None:
        self.memory_hits = self.disk_hits = self.builds = self.disk_writes = self.discarded = 0
        self.static_disk_hits = self.static_solves = self.static_disk_writes = 0

    def clear(self) -> None:
        with self._lock:
            self._models.clear()
            self._reset_counts()
        self._local.__dict__.clear()

    def info(self) -> CacheInfo:
        with self._lock:
            return CacheInfo(
                memory_hits=self.memory_hits,
                disk_hits=self.disk_hits,
                builds=self.builds,
                disk_writes=self.disk_writes,
                discarded=self.discarded,
                static_disk_hits=self.static_disk_hits,
                static_solves=self.static_solves,
                static_disk_writes=self.static_disk_writes,
                size=len(self._models),
                maxsize=self.maxsize,
                last=getattr(self._local, "last", None),
                last_key=getattr(self._local, "last_key", None),
                last_seconds=getattr(self._local, "last_seconds", None),
            )

    def _lookup(self, key: str) -> ModalModel | None:
        with self._lock:
            model = self._models.get(key)
            if model is not None:
                self._models.move_to_end(key)
            return model

    def _store(self, key: str, model: ModalModel) -> None:
        with self._lock:
            self._models[key] = model
            self._models.move_to_end(key)
            while len(self._models) > self.maxsize:
                self._models.popitem(last=False)

    def _count(self, name: str) -> None:
        with self._lock:
            setattr(self, name, getattr(self, name) + 1)

    def get(self, spec, cache_dir) -> ModalModel:
        t0 = time.perf_counter()
        key = cache_key(spec)
        directory = _resolve_dir(cache_dir)
        model = self._lookup(key)
        outcome = "memory"
        if model is None:
            with self._lock:
                build_lock = self._building.setdefault(key, threading.Lock())
            try:
                with build_lock:  # one thread builds a given key; the others wait for it
                    model = self._lookup(key)
                    if model is None:
                        model = None if directory is None else self._load(spec, key, directory)
                        if model is not None:
                            outcome = "disk"
                        else:
                            outcome = "build"
                            model = self._build(spec, key, directory)
                        self._store(key, model)
            finally:
                with self._lock:
                    self._building.pop(key, None)
        self._count({"memory": "memory_hits", "disk": "disk_hits", "build": "builds"}[outcome])
        if directory is not None and _storable(model):
            self._set_home(model, directory, key)
        elapsed = time.perf_counter() - t0
        self._local.last, self._local.last_key, self._local.last_seconds = outcome, key, elapsed
        log.debug("modal cache %s for %s (%s…) in %.4f s", outcome, type(spec).__name__, key[:12], elapsed)
        return model

    # -- disk ----------------------------------------------------------------------------------

    def _load(self, spec, key: str, directory: Path) -> ModalModel | None:
        path = directory / f"{key}.npz"
        if not path.exists():
            return None
        try:
            class_name, arrays = _read_entry(path, key)
            model = _model_class(class_name).from_arrays(spec, arrays)
            if not isinstance(model, ModalModel):
                raise TypeError(f"{class_name}.from_arrays returned a {type(model).__name__}")
        except Exception as exc:  # noqa: BLE001 - any damage means: discard and rebuild
            self._discard(path, "modal cache entry", exc)
            return None
        return model

    def _discard(self, path: Path, what: str, exc: Exception) -> None:
        log.warning("discarding unreadable %s %s (%s: %s); rebuilding", what, path, type(exc).__name__, exc)
        self._count("discarded")
        try:
            path.unlink()
        except OSError:
            pass

    def _build(self, spec, key: str, directory: Path | None) -> ModalModel:
        t0 = time.perf_counter()
        model = spec.build()
        log.info("built %s modes in %.3f s (cache key %s…)", type(spec).__name__, time.perf_counter() - t0, key[:12])
        if directory is not None and _storable(model):
            try:
                _write_entry(directory / f"{key}.npz", key, model)
            except Exception as exc:  # noqa: BLE001 - a cache that cannot be written is just slower
                log.warning("could not write modal cache entry in %s (%s: %s)", directory, type(exc).__name__, exc)
            else:
                self._count("disk_writes")
        return model


    # -- static influence fields beside the modes ---------------------------------------------

    def _set_home(self, model, directory: Path, key: str) -> None:
        try:
            with self._lock:
                self._homes.setdefault(model, (directory, key))  # the first directory stays
        except TypeError:  # an unhashable model class: its static fields stay in memory
            pass

    def _home(self, model) -> tuple[Path, str] | None:
        try:
            with self._lock:
                return self._homes.get(model)
        except TypeError:
            return None

    def static_field(self, bridge, xs: float, ys: float, response: str, strain_formula: str):
        home = self._home(bridge)
        if home is None or not callable(getattr(bridge, "static_field_from_arrays", None)):
            return bridge.static_influence_field(xs, ys, response, strain_formula)
        directory, modes_key = home
        key = static_field_key(modes_key, xs, ys, response, strain_formula)
        path = directory / f"{_STATIC_PREFIX}{key}.npz"
        if path.exists():
            try:
                class_name, arrays = _read_entry(path, key)
                if class_name != _entry_class(bridge):
                    raise ValueError(f"a field of a {class_name}, not of a {_entry_class(bridge)}")
                field = bridge.static_field_from_arrays(arrays)
            except Exception as exc:  # noqa: BLE001 - any damage means: discard and solve again
                self._discard(path, "static influence field entry", exc)
            else:
                self._count("static_disk_hits")
                return field
        field = bridge.static_influence_field(xs, ys, response, strain_formula)
        self._count("static_solves")
        try:
            _write_arrays(path, key, _entry_class(bridge), bridge.static_field_to_arrays(field), "static_field_to_arrays")
        except Exception as exc:  # noqa: BLE001 - a cache that cannot be written is just slower
            log.warning("could not write static influence field entry in %s (%s: %s)", directory,
                        type(exc).__name__, exc)
        else:
            self._count("static_disk_writes")
        return field


def _storable(model) -> bool:
    """Whether a model can go to disk: array round trip, and a class that :func:`_model_class` accepts."""
    cls = type(model)
    return (
        callable(getattr(model, "to_arrays", None))
        and callable(getattr(cls, "from_arrays", None))
        and cls.__module__.split(".")[0] == _TRUSTED_PACKAGE
        and "<locals>" not in cls.__qualname__
    )


def _model_class(name: str) -> type:
    module_name, _, qualname = name.rpartition(":")
    if not module_name or module_name.split(".")[0] != _TRUSTED_PACKAGE:
        raise ValueError(f"model class {name!r} is not part of the {_TRUSTED_PACKAGE!r} package")
    obj: Any = importlib.import_module(module_name)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    if not (isinstance(obj, type) and issubclass(obj, ModalModel) and callable(getattr(obj, "from_arrays", None))):
        raise TypeError(f"{name!r} is not a ModalModel class with from_arrays")
    return obj


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    digest = hashlib.sha256()
    for name in sorted(arrays):
        arr = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}|{arr.dtype.str}|{arr.shape}|".encode())
        digest.update(arr.tobytes())
    return digest.hexdigest()


def _entry_class(obj) -> str:
    cls = type(obj)
    return f"{cls.__module__}:{cls.__qualname__}"


def _write_entry(path: Path, key: str, model) -> None:
    _write_arrays(path, key, _entry_class(model), model.to_arrays(), "to_arrays")


def _write_arrays(path: Path, key: str, class_name: str, arrays, source: str) -> None:
    """One disk entry: the arrays plus the format version, key, class name and checksum, atomically."""
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    bad = [k for k in arrays if k.startswith(_META_PREFIX)]
    if bad or any(a.dtype == object for a in arrays.values()):
        raise ValueError(f"{source} must return plain numeric arrays without reserved names, got {sorted(arrays)}")
    meta = {
        _META_VERSION: np.array(CACHE_FORMAT_VERSION),
        _META_KEY: np.array(key),
        _META_CLASS: np.array(class_name),
        _META_CHECKSUM: np.array(_checksum(arrays)),
    }
    atomic_write(path, lambda fh: np.savez(fh, **arrays, **meta))


def _read_entry(path: Path, key: str) -> tuple[str, dict[str, np.ndarray]]:
    """The class name and arrays of a disk entry; raises if it is damaged or is not the entry of ``key``."""
    with np.load(path, allow_pickle=False) as npz:
        stored = {name: npz[name] for name in npz.files}
    version = int(stored.pop(_META_VERSION))
    if version != CACHE_FORMAT_VERSION:
        raise ValueError(f"cache format version {version}, expected {CACHE_FORMAT_VERSION}")
    if str(stored.pop(_META_KEY)) != key:
        raise ValueError("the entry's key does not match its file name")
    class_name = str(stored.pop(_META_CLASS))
    checksum = str(stored.pop(_META_CHECKSUM))
    arrays = {k: v for k, v in stored.items() if not k.startswith(_META_PREFIX)}
    if _checksum(arrays) != checksum:
        raise ValueError("checksum mismatch (the arrays were altered or damaged)")
    return class_name, arrays


# ---------------------------------------------------------------------------------------------
# Public entry points
# ---------------------------------------------------------------------------------------------

_CACHE = _ModelCache(MEMORY_CACHE_SIZE)


def modal_model(spec, cache_dir: str | os.PathLike | bool | None = None) -> ModalModel:
    """The built model of a bridge spec, from the cache when its content was seen before.

    Parameters
    ----------
    spec : frozen dataclass with ``build()``
        ``BeamSpec``, ``PlateSpec``, ``ModalFileSpec`` or any other bridge spec.
    cache_dir : str, path-like, bool or None
        Disk cache directory. ``None`` (or ``True``): :func:`default_cache_dir`; ``False``: memory
        only.

    Returns
    -------
    ModalModel
        Shared with other callers asking for the same content: do not modify it.

    Notes
    -----
    Errors from ``spec.build()`` propagate unchanged and nothing is cached for that key. Disk
    problems never fail the call: an unreadable entry is rebuilt, an unwritable directory only
    logs a warning.
    """
    return _CACHE.get(spec, cache_dir)


def static_field_key(modes_key: str, xs: float, ys: float, response: str, strain_formula: str) -> str:
    """The content key (64 hex digits) of a station's static influence field.

    Parameters
    ----------
    modes_key : str
        :func:`cache_key` of the bridge spec (the model's content).
    xs, ys : float
        Station position on the deck (m); written in ``repr`` form, so the key is exact.
    response : {"deflection", "strain"}
    strain_formula : {"exact", "three_node"}
        Part of the key for strain only (deflection does not depend on it).
    """
    payload = {
        "version": STATIC_FIELD_FORMAT_VERSION,
        "modes": str(modes_key),
        "station": [_canonical(float(xs)), _canonical(float(ys))],
        "response": str(response),
        "strain_formula": str(strain_formula) if response == "strain" else "",
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def static_influence_field(bridge: ModalModel, xs: float, ys: float, response: str, strain_formula: str):
    """``bridge.static_influence_field(xs, ys, response, strain_formula)``, through the disk layer.

    For a model that came from :func:`modal_model` with a disk directory and can store its fields
    (``static_field_to_arrays(field)`` and ``static_field_from_arrays(arrays)``, the plate), the
    field is read from ``<cache_dir>/static-<static_field_key>.npz`` when a good entry is there and
    solved and written otherwise; a damaged entry is discarded with a warning and solved again. Any
    other model: solved. The in-process cache of fields is :func:`core.responses.influence.static_field`.

    Returns
    -------
    The model's field object (for the plate a :class:`~core.bridge.plate.PlateField`), identical
    to a fresh solve (the stored arrays are the solve's own float64 values).
    """
    return _CACHE.static_field(bridge, xs, ys, response, strain_formula)


def cache_info() -> CacheInfo:
    """Statistics of the cache, including how this thread's last request was answered."""
    return _CACHE.info()


def clear_memory_cache() -> None:
    """Forget every model held in memory and reset the statistics (disk entries stay)."""
    _CACHE.clear()
