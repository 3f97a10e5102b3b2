"""What ``dep batch INPUT...`` means: mesh files, folders of mesh files, glob patterns."""
from __future__ import annotations

import glob
import os
from pathlib import Path

from ..core.errors import DepError
from ..io.formats import SUPPORTED_FORMATS

#: File extensions a folder is searched for (every format the loader reads).
MESH_EXTENSIONS = tuple(sorted({e for exts in SUPPORTED_FORMATS.values() for e in exts}))
_GLOB_CHARS = set("*?[")


def expand_inputs(items: list[str]) -> list[Path]:
    """The mesh files named by ``items``, in the order given (each file once).

    A folder stands for its mesh files (not recursive, sorted by name); a pattern with ``*``,
    ``?`` or ``[`` for the files it matches (sorted); anything else for itself, whatever its
    extension (a bad file fails its own row later). Two inputs with the same stem would write
    the same outputs: that is refused before any work starts.

    Raises
    ------
    DepError
        A path that does not exist, a folder or pattern that yields no mesh file, or two inputs
        with the same stem (the message names both).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for n in ("b.off", "a.ply", "notes.txt"):
    ...     _ = (d / n).write_text("x")
    >>> [p.name for p in expand_inputs([str(d)])]
    ['a.ply', 'b.off']
    """
    out: list[Path] = []
    seen: set[Path] = set()
    for item in items:
        for path in _expand_one(item):
            key = path.resolve()
            if key not in seen:
                seen.add(key)
                out.append(path)
    _check_stems(out)
    return out


def _expand_one(item: str) -> list[Path]:
    p = Path(item)
    if p.is_dir():
        found = sorted(f for f in p.iterdir()
                       if f.is_file() and f.suffix.lower() in MESH_EXTENSIONS)
        if not found:
            raise DepError(f"{item}: the folder holds no mesh file "
                           f"({', '.join(MESH_EXTENSIONS)})")
        return found
    if _GLOB_CHARS & set(item) and not p.exists():
        found = sorted(Path(f) for f in glob.glob(os.path.expanduser(item)) if Path(f).is_file())
        if not found:
            raise DepError(f"{item}: the pattern matches no file")
        return found
    if not p.exists():
        raise DepError(f"{item}: no such file")
    return [p]


def _check_stems(paths: list[Path]) -> None:
    first: dict[str, Path] = {}
    for p in paths:
        other = first.setdefault(p.stem, p)
        if other is not p:
            raise DepError(f"{other} and {p} have the same stem {p.stem!r}: their outputs would "
                           "collide; rename one or run them separately")
