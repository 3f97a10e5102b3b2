"""Launch the polyscope inspector in its own process.

Polyscope owns its window and GL context and cannot live inside a Qt widget; its context also
conflicts with pyvistaqt's in one process. So the viewer writes both meshes, their descriptors, the
current dissimilarity map and the matches into a temporary ``.npz`` and starts
``python -m app.polyscope_inspector payload.npz`` as a detached child. This module never imports
polyscope (nor Qt): it only writes and reads the payload and starts the process.

Payload format (``np.savez``, read back with ``allow_pickle=False``)::

    version          () int64           PAYLOAD_VERSION
    a_vertices       (N_a, 3) float64   a_faces (M_a, 3) int64   a_name () unicode
    b_vertices       (N_b, 3) float64   b_faces (M_b, 3) int64   b_name () unicode
    desc_a           (N_a, D) float64   desc_b  (N_b, D) float64
    columns          (D,) unicode       column names, e.g. "dep_0.05"
    dissimilarity    (N_other,) float64 optional: map on the mesh opposite to the pick
    picked           () int64           picked vertex index, -1 when none
    pick_side        () unicode         "A" or "B": the mesh the picked vertex lies on
    matches          (N_a,) int64       optional: matches[i] = vertex of B matched to A's vertex i
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dep_core import ParameterError

PAYLOAD_VERSION = 1
TEMP_PREFIX = "dep-polyscope-"
PAYLOAD_NAME = "payload.npz"
LOG_NAME = "inspector.log"
PID_NAME = "child.pid"
#: Exit code of the child when the graphics backend cannot start (bad payload exits 2).
EXIT_NO_BACKEND = 3
#: Gap between A and B, in multiples of A's bounding-box width.
SIDE_BY_SIDE_FACTOR = 1.2

Dissimilarity = np.ndarray | tuple


# ---------------------------------------------------------------------------------------------
# Pure helpers (used by the child; tested without a GL context)
# ---------------------------------------------------------------------------------------------

def side_by_side_offset(vertices_a: np.ndarray, vertices_b: np.ndarray) -> np.ndarray:
    """Translation to add to B so that it sits to the right of A without overlapping.

    B's bounding box starts at A's left edge plus ``1.2 *`` A's width; for two meshes in the same
    frame (a FAUST pair) that is a plain shift by 1.2 widths along x.

    Examples
    --------
    >>> a = np.array([[0., 0, 0], [1, 1, 1]])
    >>> side_by_side_offset(a, a).tolist()
    [1.2, 0.0, 0.0]
    """
    a = np.asarray(vertices_a, dtype=np.float64)
    b = np.asarray(vertices_b, dtype=np.float64)
    width = float(np.ptp(a[:, 0]))
    if width <= 0.0:  # a mesh flat in x: fall back on its largest extent
        width = float(np.ptp(a, axis=0).max()) or 1.0
    dx = a[:, 0].min() + SIDE_BY_SIDE_FACTOR * width - b[:, 0].min()
    return np.array([dx, 0.0, 0.0])


def xyz_colors(vertices: np.ndarray) -> np.ndarray:
    """(N, 3) RGB in [0, 1]: each coordinate normalised by the mesh's bounding box.

    Examples
    --------
    >>> xyz_colors(np.array([[0., 0, 0], [2, 1, 4]])).tolist()
    [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]
    """
    v = np.asarray(vertices, dtype=np.float64)
    lo = v.min(axis=0)
    span = np.ptp(v, axis=0)
    span[span == 0] = 1.0  # a flat axis maps to 0, not NaN
    return (v - lo) / span


def transferred_colors(vertices_b: np.ndarray, matches: np.ndarray) -> np.ndarray:
    """Colour of A's vertex i = xyz-colour of B's vertex ``matches[i]``.

    With a correct map, A shows the same smooth colour field as B; mistakes show as patches of the
    wrong colour.

    Examples
    --------
    >>> b = np.array([[0., 0, 0], [1, 1, 1]])
    >>> transferred_colors(b, np.array([1, 1, 0])).tolist()
    [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]
    """
    return xyz_colors(vertices_b)[np.asarray(matches, dtype=np.int64)]


def default_column(columns: Sequence[str]) -> int | None:
    """Index of the column shown first: the first DEP scale, else the first column, else None.

    Examples
    --------
    >>> default_column(["hks_1", "dep_0.05", "dep_0.1"])
    1
    """
    for q, name in enumerate(columns):
        if str(name).lower().startswith("dep"):
            return q
    return 0 if len(columns) else None


# ---------------------------------------------------------------------------------------------
# The payload
# ---------------------------------------------------------------------------------------------

def inspector_frames(model) -> dict[str, np.ndarray]:
    """The viewer's frame of each mesh (:func:`app.model.camera.view_basis` of its up axis and
    default view direction): the inspector shows each mesh as the viewer's views do, the same
    axis up, from the same side."""
    from .model.camera import axis_vector, view_basis

    return {slot: view_basis(model.view_direction(slot), axis_vector(model.up_axis(slot)))
            for slot in ("A", "B")}


def build_payload(mesh_a, mesh_b, desc_a, desc_b, columns, dissimilarity: Dissimilarity | None = None,
                  matches=None, *, pick_side: str = "A",
                  frames: dict | None = None) -> dict[str, np.ndarray]:
    """Validate the inspector's inputs and pack them as plain arrays (see the module docstring).

    Parameters
    ----------
    mesh_a, mesh_b : dep_core.Mesh
    desc_a, desc_b : (N_a, D), (N_b, D) arrays, or None for no descriptor
    columns : sequence of D str
    dissimilarity : array or (array, picked), optional
        The dissimilarity map on the mesh opposite to ``pick_side`` (B by default), optionally
        with the index of the picked vertex.
    matches : (N_a,) int array, optional
        Vertex of B matched to each vertex of A.
    pick_side : {"A", "B"}
        The mesh the picked vertex lies on.
    frames : {"A": (3, 3), "B": (3, 3)}, optional
        Rotations (rows: screen right, up, towards the eye; :func:`inspector_frames`) applied
        to each mesh before it is shown: the inspector's y-up front view then matches the
        viewer's. Default: the meshes as they are (y up).

    Raises
    ------
    ParameterError
        Shapes that do not fit the meshes, indices out of range.

    Examples
    --------
    >>> from dep_core import mesh_from_arrays
    >>> m = mesh_from_arrays(np.eye(3), [[0, 1, 2]], name="tri")
    >>> p = build_payload(m, m, np.zeros((3, 1)), np.zeros((3, 1)), ["dep_0.05"])
    >>> str(p["columns"][0]), int(p["picked"])
    ('dep_0.05', -1)
    """
    if pick_side not in ("A", "B"):
        raise ParameterError(f"inspector: pick_side must be 'A' or 'B', got {pick_side!r}")
    cols = [str(c) for c in columns]
    p: dict[str, np.ndarray] = {"version": np.array(PAYLOAD_VERSION, dtype=np.int64),
                                "columns": np.array(cols, dtype=np.str_).reshape(len(cols))}
    for key, mesh, desc in (("a", mesh_a, desc_a), ("b", mesh_b, desc_b)):
        p[f"{key}_vertices"] = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
        p[f"{key}_faces"] = np.ascontiguousarray(mesh.faces, dtype=np.int64)
        p[f"{key}_name"] = np.array(str(mesh.name), dtype=np.str_)
        n = mesh.vertices.shape[0]
        d = np.zeros((n, 0)) if desc is None else np.asarray(desc, dtype=np.float64)
        p[f"desc_{key}"] = d
    picked = -1
    if dissimilarity is not None:
        if isinstance(dissimilarity, tuple):
            dissimilarity, picked = dissimilarity
            picked = -1 if picked is None else int(picked)
        p["dissimilarity"] = np.asarray(dissimilarity, dtype=np.float64)
    for slot, rotation in (frames or {}).items():
        p[f"{slot.lower()}_frame"] = np.asarray(rotation, dtype=np.float64)
    p["picked"] = np.array(picked, dtype=np.int64)
    p["pick_side"] = np.array(pick_side, dtype=np.str_)
    if matches is not None:
        m = np.asarray(matches)
        if not np.issubdtype(m.dtype, np.integer):
            raise ParameterError(f"inspector: matches must be integer vertex indices, got {m.dtype}")
        p["matches"] = m.astype(np.int64)
    check_payload(p, "inspector")
    return p


def check_payload(p: dict[str, np.ndarray], source: str) -> None:
    """Raise :class:`ParameterError` naming ``source`` when the payload's arrays do not fit.

    Examples
    --------
    >>> check_payload({}, "x.npz")
    Traceback (most recent call last):
    ...
    dep_core.core.errors.ParameterError: x.npz: missing array 'version'
    """
    def bad(problem: str) -> ParameterError:
        return ParameterError(f"{source}: {problem}")

    for key in ("version", "a_vertices", "a_faces", "b_vertices", "b_faces", "desc_a", "desc_b",
                "columns"):
        if key not in p:
            raise bad(f"missing array {key!r}")
    if int(p["version"]) != PAYLOAD_VERSION:
        raise bad(f"payload version {int(p['version'])}, this inspector reads {PAYLOAD_VERSION}")
    n = {}
    for key in ("a", "b"):
        v, f = p[f"{key}_vertices"], p[f"{key}_faces"]
        if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
            raise bad(f"{key}_vertices must be (N, 3), got {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
            raise bad(f"{key}_faces must be (M, 3) integers, got {f.shape} {f.dtype}")
        if f.size and (f.min() < 0 or f.max() >= v.shape[0]):
            raise bad(f"{key}_faces index vertices outside 0..{v.shape[0] - 1}")
        n[key] = v.shape[0]
        frame = p.get(f"{key}_frame")
        if frame is not None and (frame.shape != (3, 3) or not np.allclose(
                frame @ frame.T, np.eye(3), atol=1e-6)):
            raise bad(f"{key}_frame must be a (3, 3) rotation, got {frame.shape}")
    cols = p["columns"]
    if cols.ndim != 1 or cols.dtype.kind != "U":
        raise bad(f"columns must be a 1-d unicode array, got {cols.shape} {cols.dtype}")
    for key in ("a", "b"):
        d = p[f"desc_{key}"]
        if d.shape != (n[key], cols.shape[0]):
            raise bad(f"desc_{key} must be ({n[key]}, {cols.shape[0]}) to fit the mesh and the "
                      f"columns, got {d.shape}")
    side = str(p.get("pick_side", "A"))
    if side not in ("A", "B"):
        raise bad(f"pick_side must be 'A' or 'B', got {side!r}")
    other = "b" if side == "A" else "a"
    if "dissimilarity" in p and p["dissimilarity"].shape != (n[other],):
        raise bad(f"dissimilarity must be ({n[other]},), one value per vertex of "
                  f"{other.upper()}, got {p['dissimilarity'].shape}")
    picked = int(p.get("picked", -1))
    if picked < -1 or picked >= n[side.lower()]:
        raise bad(f"picked vertex {picked} is not a vertex of {side} (0..{n[side.lower()] - 1})")
    if "matches" in p:
        m = p["matches"]
        if m.shape != (n["a"],) or not np.issubdtype(m.dtype, np.integer):
            raise bad(f"matches must be ({n['a']},) integers, got {m.shape} {m.dtype}")
        if m.size and (m.min() < 0 or m.max() >= n["b"]):
            raise bad(f"matches point outside B's vertices 0..{n['b'] - 1}")


def write_payload(path: str | Path, payload: dict[str, np.ndarray]) -> Path:
    """Write a payload built by :func:`build_payload` to ``path`` (an uncompressed ``.npz``).

    Examples
    --------
    >>> import tempfile, os
    >>> from dep_core import mesh_from_arrays
    >>> m = mesh_from_arrays(np.eye(3), [[0, 1, 2]])
    >>> d = tempfile.mkdtemp()
    >>> p = write_payload(os.path.join(d, "p.npz"), build_payload(m, m, None, None, []))
    >>> sorted(read_payload(p))[:2]
    ['a_faces', 'a_name']
    """
    path = Path(path)
    with open(path, "wb") as fh:  # a file object: savez would append ".npz" to a bare name
        np.savez(fh, **payload)
    return path


def read_payload(path: str | Path) -> dict[str, np.ndarray]:
    """Load and check a payload; never unpickles.

    Raises
    ------
    ParameterError
        Unreadable file, not an npz, or arrays that do not fit (the message names the file).

    Examples
    --------
    >>> read_payload("/nonexistent.npz")
    Traceback (most recent call last):
    ...
    dep_core.core.errors.ParameterError: /nonexistent.npz: cannot read the payload (No such file or directory)
    """
    source = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            p = {k: z[k] for k in z.files}
    except FileNotFoundError as exc:
        raise ParameterError(f"{source}: cannot read the payload ({exc.strerror})") from None
    except (OSError, ValueError, EOFError) as exc:  # a pickle, truncated zip, not an npz...
        raise ParameterError(f"{source}: not an inspector payload ({exc})".splitlines()[0]) from None
    check_payload(p, source)
    return p


# ---------------------------------------------------------------------------------------------
# The process
# ---------------------------------------------------------------------------------------------

def launch_inspector(mesh_a, mesh_b, desc_a, desc_b, columns, dissimilarity: Dissimilarity | None = None,
                     matches=None, *, screenshot: str | Path | None = None,
                     backend: str | None = None, pick_side: str = "A",
                     show: str | None = None, frames: dict | None = None) -> subprocess.Popen:
    """Open both meshes and their quantities in a polyscope window in a separate process.

    Returns at once: the child runs detached from the GUI (its own session, stdin closed,
    stdout/stderr to ``inspector.log`` in its temp dir). The temp dir is removed when the child
    exits 0; a failed run keeps its log until the next launch sweeps it.

    Parameters
    ----------
    mesh_a, mesh_b : dep_core.Mesh
    desc_a, desc_b : (N_a, D), (N_b, D) arrays (None: no descriptor)
    columns : sequence of D str
        Column names, used as quantity names (``dep_0.05``...).
    dissimilarity : array or (array, picked), optional
        Map on the mesh opposite to ``pick_side`` for the picked vertex, optionally with that
        vertex's index (drawn as a marker; the best match as a white ball).
    matches : (N_a,) int array, optional
        Vertex of B matched to each vertex of A, shown as transferred colours.
    screenshot : path, optional
        Render one frame to this PNG and exit instead of opening a window.
    backend : str, optional
        Polyscope backend (``openGL3_egl`` for headless). Default: polyscope's own choice.
    pick_side : {"A", "B"}
        The mesh the picked vertex lies on.
    show : str, optional
        Quantity enabled at start: a column name (default: the first DEP scale),
        ``"dissimilarity"`` or ``"matches"``.
    frames : dict, optional
        Each mesh's view frame (:func:`build_payload`, :func:`inspector_frames`).

    Returns
    -------
    subprocess.Popen
        With extra attributes ``tempdir`` and ``log_path`` (Paths).

    Raises
    ------
    ParameterError
        Inputs that do not fit the meshes (checked before anything is started).

    Examples
    --------
    >>> proc = launch_inspector(mesh_a, mesh_b, res_a.values, res_b.values,
    ...                         res_a.columns, (dis, picked), matches)   # doctest: +SKIP
    """
    payload = build_payload(mesh_a, mesh_b, desc_a, desc_b, columns, dissimilarity, matches,
                            pick_side=pick_side, frames=frames)
    shows = list(payload["columns"]) + [k for k in ("dissimilarity", "matches") if k in payload]
    if show is not None and show not in shows:
        raise ParameterError(f"inspector: cannot show {show!r}, the payload has {shows}")
    sweep_stale_dirs()
    tmp = Path(tempfile.mkdtemp(prefix=TEMP_PREFIX))
    try:
        payload_path = write_payload(tmp / PAYLOAD_NAME, payload)
        cmd = [sys.executable, "-m", "app.polyscope_inspector", str(payload_path), "--delete-payload"]
        if screenshot is not None:
            cmd += ["--screenshot", str(Path(screenshot).resolve())]
        if backend:
            cmd += ["--backend", str(backend)]
        if show is not None:
            cmd += ["--show", str(show)]
        log_path = tmp / LOG_NAME
        with open(log_path, "wb") as log:
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=log,
                                    env=_child_env(), cwd=str(tmp), **_detach_kwargs())
        (tmp / PID_NAME).write_text(str(proc.pid))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    proc.tempdir = tmp
    proc.log_path = log_path
    # A daemon thread reaps the child (no zombie) and cleans up; it dies with the GUI, and the
    # next launch's sweep then removes what it left behind.
    threading.Thread(target=_reap, args=(proc, tmp), name="polyscope-reaper", daemon=True).start()
    return proc


def sweep_stale_dirs(root: str | Path | None = None, min_age_s: float = 60.0) -> list[Path]:
    """Remove inspector temp dirs whose child is gone (left by a crash or a failed run).

    A dir without a pid file is only removed once older than ``min_age_s`` (a launch may be
    writing it right now). Returns the removed dirs.

    Examples
    --------
    >>> isinstance(sweep_stale_dirs(), list)
    True
    """
    removed = []
    for d in Path(root or tempfile.gettempdir()).glob(TEMP_PREFIX + "*"):
        try:
            if not d.is_dir():
                continue
            pid_file = d / PID_NAME
            if pid_file.exists():
                stale = not _pid_alive(int(pid_file.read_text().strip() or -1))
            else:
                stale = time.time() - d.stat().st_mtime > min_age_s
        except (OSError, ValueError):
            continue
        if stale:
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


def _reap(proc: subprocess.Popen, tmp: Path) -> None:
    if proc.wait() == 0:
        shutil.rmtree(tmp, ignore_errors=True)


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)  # signal 0: existence check only, sends nothing
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return False
    return True


def _child_env() -> dict[str, str]:
    # The child imports `app` by module name: make sure the project root is on its path even when
    # the GUI was started from another directory without an installed package.
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
    return env


def _detach_kwargs() -> dict[str, Any]:
    if sys.platform == "win32":
        return {"creationflags": subprocess.CREATE_NEW_PROCESS_GROUP}
    # Own session: Ctrl-C in the GUI's terminal and the GUI's exit do not take the inspector down.
    return {"start_new_session": True}
