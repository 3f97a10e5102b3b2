"""The viewer's own small files, without Qt: landmarks CSV and session JSON.

Landmarks (File ▸ Landmarks ▸ Save / Load, ``--landmarks``): CSV with a header ``slot,vertex``
and one row per landmark, ``A,123`` (slot A or B, a 0-based vertex id). Reading checks every
row and names the first bad one (file, line, what is wrong); nothing is applied unless the whole
file is good.

Sessions (File ▸ Save / Open session, ``--session``): a small JSON object::

    {"format": "dep-viewer-session", "version": 3,
     "meshes": {"A": "/path/a.off", "B": "/path/b.off"},
     "ground_truth": null | {"kind": "identity" | "vts" | "map", "paths": [...]},
     "parameters": {"scales": null | [...], "num_scales": 0, "c": 0.1,
                    "geodesic": "dijkstra", "normalization": "default"},
     "descriptor": "dep", "scale_index": 5, "pick": null | ["A", 12],
     "landmarks": [["A", 1], ["B", 7]],
     "display": {"colormap": "viridis", "shared_range": true, "self_dissimilarity": false,
                 "up": "auto", "colour": {...}, "style": "surface", "flat": false,
                 "backface": true, "show_map": false, "map_view": "pattern"},
     "correspondence": false,
     "map_options": null | {"k": [30, 40, 50], "k_final": 110, ...},
     "cameras": {"A": {"position": [...], "focal_point": [...], "view_up": [...],
                       "window_center": [x, y]}, "B": {...}}}

Mesh paths are stored absolute and, when the session file sits beside them, relative too
(``meshes_relative``); opening tries the relative path first, so a folder can be moved whole.
:func:`parse_session` checks everything before the window changes anything.

``correspondence`` (version 2) says a map was computed: opening the session computes it again
from the same meshes, descriptors and parameters (the map is deterministic) and shows it as it was
(``show_map``, ``map_view``: its pattern or its error). ``map_options`` (version 3) are the
options it was computed with (:class:`dep_core.CorrespondenceOptions`, every field but the
landmarks, which are the session's own list); null: the viewer's defaults. Versions 1 and 2 still
open (a map shown in a version 1 file is restored too; without ``map_options`` the map is
computed with the options the viewer has).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import dep_core

from .camera import UP_CHOICES, Camera
from .colour import ColourSettings
from .params import COLORMAPS, KINDS, NORMALIZATIONS, SLOTS, Parameters

SESSION_FORMAT = "dep-viewer-session"
SESSION_VERSION = 3
#: Session versions this viewer reads (1: no ``correspondence`` entry; 2: no ``map_options``).
READS_VERSIONS = (1, 2, 3)
#: The map options a session keeps: all but the landmarks (the session's own list).
MAP_OPTION_FIELDS = tuple(f.name for f in fields(dep_core.CorrespondenceOptions)
                          if f.name != "landmarks")
GEODESICS = ("dijkstra", "heat", "exact")
STYLES = ("surface", "surface with edges", "wireframe")


class FileFormatError(ValueError):
    """A landmarks or session file that cannot be used: the message names the file and why."""


# ====================================================================== landmarks
def landmarks_csv(landmarks) -> str:
    """The CSV text of ``[(slot, vertex), ...]``.

    Examples
    --------
    >>> print(landmarks_csv([("A", 3), ("B", 10)]), end="")
    slot,vertex
    A,3
    B,10
    """
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["slot", "vertex"])
    for slot, i in landmarks:
        w.writerow([slot, int(i)])
    return out.getvalue()


def parse_landmarks(text: str, source: str = "landmarks",
                    sizes: dict | None = None) -> list[tuple[str, int]]:
    """Read landmarks CSV text; ``sizes`` (slot -> vertex count, None: not loaded) checks the
    ids. Raises :class:`FileFormatError` naming the first bad line.

    Examples
    --------
    >>> parse_landmarks("slot,vertex\\nA,3\\nb, 10\\n")
    [('A', 3), ('B', 10)]
    >>> parse_landmarks("slot,vertex\\nA,x\\n", "lm.csv")
    Traceback (most recent call last):
    ...
    app.model.files.FileFormatError: lm.csv, line 2: vertex 'x' is not a whole number
    >>> parse_landmarks("slot,vertex\\nA,700\\n", "lm.csv", {"A": 642, "B": 642})
    Traceback (most recent call last):
    ...
    app.model.files.FileFormatError: lm.csv, line 2: mesh A has 642 vertices (ids 0 to 641), not 700
    """
    lines = text.splitlines()
    rows = [(n, line) for n, line in enumerate(lines, 1) if line.strip()]
    if not rows:
        raise FileFormatError(f"{source}: the file is empty (expected a header 'slot,vertex')")
    n0, header = rows[0]
    cells = [c.strip().lower() for c in next(csv.reader([header]))]
    if cells != ["slot", "vertex"]:
        raise FileFormatError(f"{source}, line {n0}: expected the header 'slot,vertex', got "
                              f"{header.strip()!r}")
    out = []
    for n, line in rows[1:]:
        cells = [c.strip() for c in next(csv.reader([line]))]
        if len(cells) != 2:
            raise FileFormatError(f"{source}, line {n}: expected 2 values (slot,vertex), got "
                                  f"{len(cells)}")
        slot = cells[0].upper()
        if slot not in SLOTS:
            raise FileFormatError(f"{source}, line {n}: slot {cells[0]!r} is not A or B")
        try:
            i = int(cells[1])
        except ValueError:
            raise FileFormatError(f"{source}, line {n}: vertex {cells[1]!r} is not a whole "
                                  "number") from None
        if i < 0:
            raise FileFormatError(f"{source}, line {n}: vertex ids are 0-based, got {i}")
        if sizes is not None:
            count = sizes.get(slot)
            if count is None:
                raise FileFormatError(f"{source}, line {n}: mesh {slot} is not loaded")
            if i >= count:
                raise FileFormatError(f"{source}, line {n}: mesh {slot} has {count} vertices "
                                      f"(ids 0 to {count - 1}), not {i}")
        if (slot, i) not in out:
            out.append((slot, i))
    return out


def read_landmarks(path, sizes: dict | None = None) -> list[tuple[str, int]]:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise FileFormatError(f"{path}: {getattr(err, 'strerror', None) or err}") from None
    return parse_landmarks(text, str(path), sizes)


# ====================================================================== sessions
@dataclass
class Session:
    """A checked session (see the module docstring)."""

    meshes: dict = field(default_factory=dict)          # slot -> path
    ground_truth: dict | None = None
    parameters: Parameters = field(default_factory=Parameters)
    descriptor: str = "dep"
    scale_index: int = 0
    pick: tuple[str, int] | None = None
    landmarks: list = field(default_factory=list)
    colormap: str = "viridis"
    shared_range: bool = True
    self_dissimilarity: bool = False
    up: str = "auto"
    colour: ColourSettings = field(default_factory=ColourSettings)
    style: str = "surface"
    flat: bool = False
    backface: bool = True
    show_map: bool = False
    map_view: str = "pattern"
    correspondence: bool = False                        # a map was computed
    map_options: dep_core.CorrespondenceOptions | None = None   # None: not in the file
    cameras: dict = field(default_factory=dict)         # slot -> Camera


def session_json(s: Session, where=None) -> str:
    """The JSON text of a session; ``where`` (the session file) adds relative mesh paths."""
    meshes = {k: str(Path(v).resolve()) for k, v in s.meshes.items() if v}
    rel = {}
    if where is not None:
        base = Path(where).resolve().parent
        for k, v in meshes.items():
            try:
                rel[k] = os.path.relpath(v, base)
            except ValueError:   # another drive
                pass
    p = s.parameters
    d = {"format": SESSION_FORMAT, "version": SESSION_VERSION, "meshes": meshes,
         "meshes_relative": rel, "ground_truth": s.ground_truth,
         "parameters": {"scales": list(p.scales) if p.scales else None,
                        "num_scales": p.num_scales, "c": p.c, "geodesic": p.geodesic,
                        "normalization": p.normalization},
         "descriptor": s.descriptor, "scale_index": s.scale_index,
         "pick": list(s.pick) if s.pick else None,
         "landmarks": [[a, int(b)] for a, b in s.landmarks],
         "display": {"colormap": s.colormap, "shared_range": s.shared_range,
                     "self_dissimilarity": s.self_dissimilarity, "up": s.up,
                     "colour": s.colour.to_dict(), "style": s.style, "flat": s.flat,
                     "backface": s.backface, "show_map": s.show_map, "map_view": s.map_view},
         "correspondence": bool(s.correspondence),
         "map_options": _map_options_json(s.map_options),
         "cameras": {k: {"position": list(c.position), "focal_point": list(c.focal_point),
                         "view_up": list(c.view_up), "window_center": list(c.window_center)}
                     for k, c in s.cameras.items()}}
    return json.dumps(d, indent=1) + "\n"


def _map_options_json(options: dep_core.CorrespondenceOptions | None) -> dict | None:
    if options is None:
        return None
    d = asdict(options)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()
            if k in MAP_OPTION_FIELDS}


def _parse_map_options(d, source: str) -> dep_core.CorrespondenceOptions | None:
    """The session's map options (None when it has none), checked by the library."""
    if d is None:
        return None
    _need(isinstance(d, dict), source, "'map_options' must be null or an object")
    unknown = sorted(set(d) - set(MAP_OPTION_FIELDS))
    _need(not unknown, source, f"'map_options' has unknown entries: {', '.join(unknown)}")
    try:
        return dep_core.CorrespondenceOptions(**d)
    except (dep_core.DepError, TypeError, ValueError) as err:
        raise FileFormatError(f"{source}: bad map options: {err}") from None


def _need(cond: bool, source: str, what: str) -> None:
    if not cond:
        raise FileFormatError(f"{source}: {what}")


def _vec(v, n: int) -> bool:
    return isinstance(v, list) and len(v) == n and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)


def parse_session(text: str, source: str = "session", where=None) -> Session:
    """Check a session's JSON text (every entry) and return it; FileFormatError naming the
    first problem. ``where`` is the session file (its folder resolves relative mesh paths)."""
    try:
        d = json.loads(text)
    except json.JSONDecodeError as err:
        raise FileFormatError(f"{source}: not JSON (line {err.lineno}, column {err.colno}: "
                              f"{err.msg})") from None
    _need(isinstance(d, dict), source, "a session is a JSON object")
    _need(d.get("format") == SESSION_FORMAT, source,
          f"not a DEP Viewer session (format must be {SESSION_FORMAT!r})")
    _need(d.get("version") in READS_VERSIONS, source,
          f"session version {d.get('version')!r} is not supported (this viewer reads "
          f"versions {', '.join(map(str, READS_VERSIONS))})")
    s = Session()
    meshes = d.get("meshes", {})
    _need(isinstance(meshes, dict) and set(meshes) <= set(SLOTS)
          and all(isinstance(v, str) for v in meshes.values()), source,
          "'meshes' must map A and/or B to file paths")
    rel = d.get("meshes_relative") or {}
    _need(isinstance(rel, dict), source, "'meshes_relative' must be an object")
    base = Path(where).resolve().parent if where is not None else None
    for slot, path in meshes.items():
        chosen = path
        r = rel.get(slot)
        if base is not None and isinstance(r, str) and (base / r).is_file():
            chosen = str((base / r).resolve())
        s.meshes[slot] = chosen
    gt = d.get("ground_truth")
    if gt is not None:
        _need(isinstance(gt, dict) and gt.get("kind") in ("identity", "vts", "map")
              and isinstance(gt.get("paths", []), list)
              and all(isinstance(p, str) for p in gt.get("paths", [])), source,
              "'ground_truth' must be null or {kind: identity|vts|map, paths: [...]}")
        s.ground_truth = {"kind": gt["kind"], "paths": list(gt.get("paths", []))}
    p = d.get("parameters", {})
    _need(isinstance(p, dict), source, "'parameters' must be an object")
    try:
        scales = p.get("scales")
        _need(scales is None or (isinstance(scales, list) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in scales)),
            source, "'parameters.scales' must be null or a list of numbers")
        _need(p.get("geodesic", "dijkstra") in GEODESICS, source,
              f"'parameters.geodesic' must be one of {', '.join(GEODESICS)}")
        _need(p.get("normalization", "default") in NORMALIZATIONS, source,
              f"'parameters.normalization' must be one of {', '.join(NORMALIZATIONS)}")
        num = p.get("num_scales", 0)
        _need(isinstance(num, int) and not isinstance(num, bool) and 0 <= num <= 1000, source,
              "'parameters.num_scales' must be a whole number from 0 to 1000")
        c = p.get("c", Parameters.c)
        _need(isinstance(c, (int, float)) and not isinstance(c, bool), source,
              "'parameters.c' must be a number")
        s.parameters = Parameters(scales=tuple(float(x) for x in scales) if scales else None,
                                  num_scales=num, c=float(c),
                                  geodesic=p.get("geodesic", "dijkstra"),
                                  normalization=p.get("normalization", "default"))
        s.parameters.spec("dep")
    except FileFormatError:
        raise
    except (dep_core.DepError, TypeError, ValueError) as err:   # ParameterError and friends
        raise FileFormatError(f"{source}: bad parameters: {err}") from None
    s.descriptor = d.get("descriptor", "dep")
    _need(s.descriptor in KINDS, source, f"'descriptor' must be one of {', '.join(KINDS)}")
    s.scale_index = d.get("scale_index", 0)
    _need(isinstance(s.scale_index, int) and not isinstance(s.scale_index, bool)
          and s.scale_index >= 0, source, "'scale_index' must be a whole number >= 0")
    pick = d.get("pick")
    if pick is not None:
        _need(isinstance(pick, list) and len(pick) == 2 and pick[0] in SLOTS
              and isinstance(pick[1], int) and pick[1] >= 0, source,
              "'pick' must be null or [\"A\" or \"B\", vertex id]")
        s.pick = (pick[0], int(pick[1]))
    lms = d.get("landmarks", [])
    _need(isinstance(lms, list) and all(
        isinstance(x, list) and len(x) == 2 and x[0] in SLOTS and isinstance(x[1], int)
        and not isinstance(x[1], bool) and x[1] >= 0 for x in lms), source,
        "'landmarks' must be a list of [\"A\" or \"B\", vertex id]")
    s.landmarks = [(a, int(b)) for a, b in lms]
    disp = d.get("display", {})
    _need(isinstance(disp, dict), source, "'display' must be an object")
    s.colormap = disp.get("colormap", "viridis")
    _need(s.colormap in COLORMAPS, source, f"'display.colormap' must be one of "
          f"{', '.join(COLORMAPS)}")
    for key in ("shared_range", "self_dissimilarity", "flat", "backface", "show_map"):
        v = disp.get(key, getattr(s, key))
        _need(isinstance(v, bool), source, f"'display.{key}' must be true or false")
        setattr(s, key, v)
    s.up = disp.get("up", "auto")
    _need(s.up in UP_CHOICES, source, f"'display.up' must be one of {', '.join(UP_CHOICES)}")
    s.style = disp.get("style", "surface")
    _need(s.style in STYLES, source, f"'display.style' must be one of {', '.join(STYLES)}")
    s.map_view = disp.get("map_view", "pattern")
    _need(s.map_view in ("pattern", "error"), source,
          "'display.map_view' must be 'pattern' or 'error'")
    s.correspondence = d.get("correspondence", s.show_map)
    _need(isinstance(s.correspondence, bool), source, "'correspondence' must be true or false")
    s.map_options = _parse_map_options(d.get("map_options"), source)
    try:
        s.colour = ColourSettings.from_dict(disp.get("colour", {}))
    except (ValueError, TypeError) as err:
        raise FileFormatError(f"{source}: bad colour settings: {err}") from None
    cams = d.get("cameras", {})
    _need(isinstance(cams, dict) and set(cams) <= set(SLOTS), source,
          "'cameras' must map A and/or B to cameras")
    for slot, c in cams.items():
        _need(isinstance(c, dict) and _vec(c.get("position"), 3)
              and _vec(c.get("focal_point"), 3) and _vec(c.get("view_up"), 3)
              and _vec(c.get("window_center", [0, 0]), 2), source,
              f"camera {slot} needs position, focal_point and view_up (3 numbers each)")
        s.cameras[slot] = Camera(tuple(c["position"]), tuple(c["focal_point"]),
                                 tuple(c["view_up"]), tuple(c.get("window_center", [0, 0])))
    return s


def read_session(path) -> Session:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise FileFormatError(f"{path}: {getattr(err, 'strerror', None) or err}") from None
    return parse_session(text, str(path), where=path)


__all__ = [
    "SESSION_FORMAT",
    "SESSION_VERSION",
    "FileFormatError",
    "Session",
    "landmarks_csv",
    "parse_landmarks",
    "parse_session",
    "read_landmarks",
    "read_session",
    "session_json",
]
