"""A content-keyed on-disk cache of descriptors (docs/SPEC.md §6).

Entries are ``.npy`` files in one folder, named ``<kind>-<digest>.npy`` where the digest is a
BLAKE2b hash of the key's canonical JSON (sorted keys, no spaces). The key is a JSON-serialisable
dict naming everything the result depends on (see :func:`dep_core.core.descriptors.cache_key`: mesh
content hash, every parameter, the compute mode, the package version), so changing any of them
misses.

Rules:

* the folder is ``DEP_CACHE_DIR`` or the user's cache folder (``platformdirs``), created on the
  first :meth:`DescriptorCache.put`;
* a size cap (``DEP_CACHE_MAX``, e.g. ``512M``; default 2 GiB): after each put, entries are
  removed oldest first (by modification time; a hit refreshes it) until the total is within the
  cap; an entry larger than the cap is not stored;
* a corrupt, truncated or unreadable entry is deleted and reported as a miss, so the caller
  recomputes; the cache never raises on a read-only, missing or full folder: it warns
  (:class:`CacheWarning`) and the computation carries on;
* writes are atomic (temporary file + rename), so concurrent processes never see a partial entry.

Descriptors are ``kind='descriptor'`` (float64 ``(N, D)``). Other arrays, e.g. geodesic
distances (cached only on request), use :meth:`DescriptorCache.get_array` /
:meth:`DescriptorCache.put_array` with their own kind; those can be memory-mapped.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import ExportError, atomic_write

DEFAULT_MAX_BYTES = 2 * 1024**3
DESCRIPTOR_KIND = "descriptor"

_KIND_RE = re.compile(r"^[a-z0-9_]+$")
_ENTRY_RE = re.compile(r"^([a-z0-9_]+)-([0-9a-f]{40})\.npy$")
_TMP_SUFFIX = ".tmp"
#: Temporary files older than this are leftovers of a killed process and are swept.
_STALE_TMP_SECONDS = 3600.0


class CacheWarning(UserWarning):
    """The cache could not be read or written; the computation goes on without it."""


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"cache key: {type(obj).__name__} is not JSON serialisable")


def key_digest(key: Any) -> str:
    """The hex digest naming a key's entry: BLAKE2b-160 of its canonical JSON.

    Examples
    --------
    >>> key_digest({"b": 1, "a": [0.5]}) == key_digest({"a": (0.5,), "b": 1})
    True
    """
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=True, default=_jsonable)
    return hashlib.blake2b(text.encode("utf-8"), digest_size=20).hexdigest()


def default_directory() -> Path:
    """``DEP_CACHE_DIR`` if set, else the user's cache folder for ``dep-viewer``."""
    env = os.environ.get("DEP_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("dep-viewer"))


def default_max_bytes() -> int:
    """``DEP_CACHE_MAX`` (e.g. ``2G``, ``512M``) if set, else 2 GiB.

    Raises
    ------
    ParameterError
        ``DEP_CACHE_MAX`` is not a size.
    """
    env = os.environ.get("DEP_CACHE_MAX")
    if not env:
        return DEFAULT_MAX_BYTES
    from ..core.errors import ParameterError
    from ..core.geodesics import parse_size

    try:
        return parse_size(env)
    except ParameterError as err:
        raise ParameterError(f"DEP_CACHE_MAX: {err}") from None


class DescriptorCache:
    """An on-disk cache of descriptor arrays, keyed by a JSON-serialisable dict.

    Parameters
    ----------
    directory : str or Path, optional
        Default: ``DEP_CACHE_DIR`` or the user's cache folder.
    max_bytes : int or str, optional
        Size cap (``2147483648`` or ``"2G"``). Default: ``DEP_CACHE_MAX`` or 2 GiB.

    Examples
    --------
    >>> import numpy as np, tempfile
    >>> cache = DescriptorCache(tempfile.mkdtemp())
    >>> key = {"mesh": "abc", "spec": {"kind": "dep"}, "mode": "exact", "version": "0.1.0"}
    >>> cache.get(key) is None
    True
    >>> cache.put(key, np.ones((4, 2)))
    >>> cache.get(key).shape
    (4, 2)
    >>> cache.info()["entries"]
    1
    """

    def __init__(self, directory: str | os.PathLike | None = None,
                 max_bytes: int | str | None = None):
        self.directory = Path(directory).expanduser() if directory is not None \
            else default_directory()
        if max_bytes is None:
            self.max_bytes = default_max_bytes()
        elif isinstance(max_bytes, str):
            from ..core.geodesics import parse_size

            self.max_bytes = parse_size(max_bytes)
        else:
            self.max_bytes = int(max_bytes)
        if self.max_bytes < 0:
            from ..core.errors import ParameterError

            raise ParameterError(f"cache size cap must be >= 0, got {self.max_bytes}")

    def __repr__(self) -> str:
        return f"DescriptorCache({str(self.directory)!r}, max_bytes={self.max_bytes})"

    # ------------------------------------------------------------------ paths

    def path_for(self, key: Any, kind: str = DESCRIPTOR_KIND) -> Path:
        """The file an entry lives in (whether or not it exists)."""
        if not _KIND_RE.match(kind):
            raise ValueError(f"cache kind must match [a-z0-9_]+, got {kind!r}")
        return self.directory / f"{kind}-{key_digest(key)}.npy"

    def _entries(self) -> list[tuple[Path, os.stat_result]]:
        out = []
        try:
            it = os.scandir(self.directory)
        except OSError:
            return out
        with it:
            for e in it:
                if _ENTRY_RE.match(e.name):
                    with contextlib.suppress(OSError):
                        out.append((Path(e.path), e.stat()))
        return out

    # ------------------------------------------------------------------ descriptors

    def get(self, key: Any) -> np.ndarray | None:
        """The cached float64 ``(N, D)`` array for ``key``, or ``None`` on a miss.

        A corrupt or unreadable entry is deleted and counts as a miss; never raises for
        anything on disk.
        """
        arr = self.get_array(DESCRIPTOR_KIND, key, mmap=False)
        if arr is None:
            return None
        if arr.dtype != np.float64 or arr.ndim != 2:
            self._discard(self.path_for(key), f"unexpected {arr.dtype} array of shape {arr.shape}")
            return None
        return arr

    def put(self, key: Any, values: np.ndarray) -> None:
        """Store ``values`` (converted to float64 ``(N, D)``) under ``key``; never raises on I/O.

        Then evicts the oldest entries until the cache is within its cap.
        """
        arr = np.ascontiguousarray(values, dtype=np.float64)
        if arr.ndim == 1:
            arr = arr[:, None]
        self.put_array(DESCRIPTOR_KIND, key, arr)

    # ------------------------------------------------------------------ any array

    def get_array(self, kind: str, key: Any, mmap: bool = False) -> np.ndarray | None:
        """The array stored under ``(kind, key)``, or ``None``.

        Parameters
        ----------
        kind : str
            ``[a-z0-9_]+``, e.g. ``'geodesics'``.
        key : dict
        mmap : bool
            Return a read-only memory map instead of reading the file (large N x N arrays).
        """
        path = self.path_for(key, kind)
        try:
            arr = np.load(path, mmap_mode="r" if mmap else None, allow_pickle=False)
        except (FileNotFoundError, NotADirectoryError):
            return None
        except OSError as err:  # permission, I/O error: not the entry's fault, keep it
            warnings.warn(f"descriptor cache {path}: cannot read ({err.strerror or err}); "
                          "recomputing", CacheWarning, stacklevel=2)
            return None
        except Exception as err:  # noqa: BLE001 (truncated, garbage, not .npy, ...: recompute)
            self._discard(path, str(err))
            return None
        if not isinstance(arr, np.ndarray) or arr.dtype.hasobject:
            self._discard(path, "not a plain array")
            return None
        with contextlib.suppress(OSError):
            os.utime(path)  # least-recently-used order for eviction
        return arr

    def put_array(self, kind: str, key: Any, array: np.ndarray) -> None:
        """Store ``array`` (as given: e.g. float32 N x N distances) under ``(kind, key)``.

        Atomic; never raises on I/O errors (warns instead); evicts afterwards.
        """
        path = self.path_for(key, kind)
        arr = np.asarray(array)
        nbytes = arr.nbytes + 128  # + the .npy header
        if nbytes > self.max_bytes:
            return  # would be evicted at once; keep what is there
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            self._write(path, arr)
        except OSError as err:
            warnings.warn(f"descriptor cache {self.directory}: cannot store an entry "
                          f"({err.strerror or err}); going on without caching",
                          CacheWarning, stacklevel=2)
            return
        self._evict(keep=path)

    def _write(self, path: Path, arr: np.ndarray) -> None:
        try:
            atomic_write(path, lambda fh: np.save(fh, arr, allow_pickle=False))
        except ExportError as err:  # the caller warns and goes on without caching
            raise OSError(err.problem) from None

    def _discard(self, path: Path, why: str) -> None:
        """Delete a bad entry (so it is recomputed); quiet if that is impossible."""
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass
        except OSError as err:
            warnings.warn(f"descriptor cache {path}: corrupt entry ({why}) cannot be removed "
                          f"({err.strerror or err})", CacheWarning, stacklevel=3)

    def _evict(self, keep: Path | None = None) -> None:
        """Remove entries oldest first until the total is within ``max_bytes``."""
        self._sweep_temporaries()
        entries = self._entries()
        total = sum(st.st_size for _, st in entries)
        if total <= self.max_bytes:
            return
        for path, st in sorted(entries, key=lambda e: (e[1].st_mtime_ns, e[0].name)):
            if total <= self.max_bytes:
                break
            if keep is not None and path == keep:
                continue
            try:
                os.unlink(path)
            except FileNotFoundError:
                pass  # another process got there first
            except OSError as err:
                warnings.warn(f"descriptor cache {path}: cannot evict ({err.strerror or err})",
                              CacheWarning, stacklevel=3)
                return
            total -= st.st_size

    def _sweep_temporaries(self, max_age: float = _STALE_TMP_SECONDS) -> int:
        """Remove temporary files left by killed writers (older than ``max_age`` seconds)."""
        removed = 0
        now = time.time()
        try:
            it = os.scandir(self.directory)
        except OSError:
            return 0
        with it:
            for e in it:
                if not (e.name.startswith(".") and e.name.endswith(_TMP_SUFFIX)
                        and _ENTRY_RE.match(e.name[1:].rsplit(".", 2)[0])):
                    continue
                with contextlib.suppress(OSError):
                    if now - e.stat().st_mtime >= max_age:
                        os.unlink(e.path)
                        removed += 1
        return removed

    # ------------------------------------------------------------------ management

    def info(self) -> dict:
        """``{'directory', 'entries', 'total_bytes', 'max_bytes', 'kinds'}`` (JSON-ready).

        ``kinds`` counts entries per kind, e.g. ``{'descriptor': 3}``.
        """
        entries = self._entries()
        kinds: dict[str, int] = {}
        for path, _ in entries:
            k = _ENTRY_RE.match(path.name).group(1)
            kinds[k] = kinds.get(k, 0) + 1
        return {"directory": str(self.directory), "entries": len(entries),
                "total_bytes": int(sum(st.st_size for _, st in entries)),
                "max_bytes": int(self.max_bytes), "kinds": kinds}

    def clear(self) -> int:
        """Remove every entry (only this cache's own files). Returns how many were removed."""
        removed = 0
        for path, _ in self._entries():
            try:
                os.unlink(path)
                removed += 1
            except FileNotFoundError:
                pass
            except OSError as err:
                warnings.warn(f"descriptor cache {path}: cannot remove ({err.strerror or err})",
                              CacheWarning, stacklevel=2)
        self._sweep_temporaries(max_age=0.0)
        return removed


def default_cache() -> DescriptorCache:
    """The cache the CLI and the viewer use: ``DEP_CACHE_DIR`` / user cache folder, cap from
    ``DEP_CACHE_MAX`` or 2 GiB. Reads the environment at each call.

    Examples
    --------
    >>> default_cache().max_bytes > 0
    True
    """
    return DescriptorCache()
