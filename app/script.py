"""The command line of the viewer and its scripted mode (docs/SPEC.md §7).

``python main.py A B [--scale δ] [--pick A:i | B:i] [--descriptor dep|hks|wks]
[--screenshot PNG] [--export-csv DIR] [--map] [--up AXIS] [--landmarks CSV]
[--gt identity | A.vts B.vts | A2B.map] [--session JSON] [--save-session JSON] [--exit]``

Everything that can be checked without a window (the arguments, the scale, the meshes, the pick)
is checked before Qt starts, so bad input exits 2 with exactly one line on stderr. The actions
then drive the same controller a user drives (:class:`app.model.controller.ViewerController`
of the shown window): load, compute (through the worker), set the scale, pick, screenshot,
export, save the session. Scripted runs ignore QSettings and use the library defaults.

Choices where docs/SPEC.md §7 is silent:

* no mesh: the bundled demo pair (``resources/demo_a.ply``, ``demo_b.ply``) with its identity
  ground truth loaded, exactly as the interactive viewer opens it; one mesh: exit 2.
* ``--scale`` names a DEP scale δ (of the paper's 16); with ``--descriptor hks|wks`` it is bad
  usage (exit 2). ``--descriptor`` selects the descriptor of the maps, the heatmap and the CSVs
  (default ``dep``: then the CSVs equal ``dep compute``'s).
* the screenshot is the whole window at :data:`app.window.DEFAULT_SIZE` (1400 x 820), with the 3D
  views' GL content painted in; ``--export-csv`` also writes ``dep_core``'s JSON sidecars.
* ``--map`` computes the dense correspondence A → B (a functional map from the descriptor,
  ``dep_core.compute_correspondence``) after the descriptors and shows it: A's checkerboard pattern
  on A and carried to B (on A the per-vertex geodesic error instead, when a ground truth is
  loaded, e.g. the demo pair's identity).
* ``--gt`` takes ``identity``, two ``.vts`` files (A's, then B's) or one ``.map`` file; it is
  read and checked against both meshes before Qt starts.
* ``--save-session`` writes the session once everything is drawn (map, pick, δ, colours,
  cameras); ``--session`` of that file then gives the same picture.
* without ``--exit`` the window stays open after the actions. Ctrl-C in the terminal closes the
  window and exits 130; a job still running is cancelled and never waited for more than 1 s.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import dep_core

PROG = "dep-viewer"
def _resources() -> Path:
    """Where the demo pair is: package data of ``app`` in an installed wheel (the build copies
    ``resources/`` there, setup.py), the top-level ``resources/`` folder in a source tree."""
    import importlib.resources

    try:
        packaged = Path(str(importlib.resources.files("app") / "resources"))
    except (ModuleNotFoundError, TypeError):  # not importable as a package (a zip, ...)
        packaged = None
    if packaged is not None and (packaged / "demo_a.ply").is_file():
        return packaged
    return Path(__file__).resolve().parent.parent / "resources"


RESOURCES = _resources()
#: The bundled demo pair, opened when no mesh is given.
DEMO_PAIR = (RESOURCES / "demo_a.ply", RESOURCES / "demo_b.ply")
SCALE_TOLERANCE = 1e-6


class ScriptError(Exception):
    """Bad input for the scripted mode: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage block
        raise ScriptError(message)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="DEP Viewer: compare two meshes with the DEP descriptor. "
                "With no mesh, opens the bundled demo pair.")
    p.add_argument("meshes", nargs="*", metavar="MESH", help="mesh A and mesh B")
    p.add_argument("--scale", type=float, metavar="δ", help="show this computed scale")
    p.add_argument("--pick", metavar="A:i|B:i", help="pick vertex i (0-based) of A or B")
    p.add_argument("--descriptor", choices=("dep", "hks", "wks"), default=None,
                   help="descriptor for the maps and the dissimilarity (default dep)")
    p.add_argument("--screenshot", metavar="PNG", help="save the whole window as PNG")
    p.add_argument("--export-csv", metavar="DIR", help="write DIR/A_<stem>.csv and "
                   "DIR/B_<stem>.csv in the dep_core CSV format")
    p.add_argument("--map", action="store_true", help="functional-map correspondence")
    p.add_argument("--up", choices=("auto", "+x", "-x", "+y", "-y", "+z", "-z"), default=None,
                   help="the world axis shown upward in both views (default auto: guessed)")
    p.add_argument("--landmarks", metavar="CSV", help="landmarks to show (slot,vertex rows)")
    p.add_argument("--gt", nargs="+", metavar="FILE", help="ground truth: identity, "
                   "A.vts B.vts, or A2B.map (0-based, line i = B's vertex of A's vertex i)")
    p.add_argument("--session", metavar="JSON", help="restore a saved session (its meshes, "
                   "parameters, picks, landmarks, the map, colours and cameras) instead of A "
                   "and B")
    p.add_argument("--save-session", metavar="JSON", help="write the session of this run "
                   "once everything is drawn")
    p.add_argument("--exit", action="store_true", help="exit after the actions")
    return p


#: Options whose values start with a dash (``--up -z``): argparse alone takes ``-z`` for an
#: option and says "expected one argument", so :func:`join_dash_values` glues them on.
DASH_VALUED = ("--up",)


def join_dash_values(argv: Sequence[str]) -> list[str]:
    """``['--up', '-z']`` -> ``['--up=-z']``, the form argparse reads; other words unchanged.

    Examples
    --------
    >>> join_dash_values(["a.off", "--up", "-z", "--exit"])
    ['a.off', '--up=-z', '--exit']
    >>> join_dash_values(["--up", "--exit"])    # no value: argparse reports it
    ['--up', '--exit']
    """
    out: list[str] = []
    words = list(argv)
    i = 0
    while i < len(words):
        word = words[i]
        value = words[i + 1] if i + 1 < len(words) else ""
        if word in DASH_VALUED and value[:1] == "-" and value[1:2] not in ("-", ""):
            out.append(f"{word}={value}")
            i += 2
            continue
        out.append(word)
        i += 1
    return out


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Parse the viewer's arguments; raises :class:`ScriptError` with a one-line message."""
    words = join_dash_values(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(words)
    if len(args.meshes) > 2:
        raise ScriptError(f"at most two meshes (A and B), got {len(args.meshes)}")
    return args


def is_scripted(args: argparse.Namespace) -> bool:
    """True when any scripted action is asked for (then QSettings are ignored)."""
    return any(getattr(args, k) not in (None, False)
               for k in ("scale", "pick", "descriptor", "screenshot", "export_csv", "exit",
                         "map", "up", "landmarks", "session", "gt", "save_session"))


def nearest_scale(value: float, scales: Sequence[float]) -> int:
    """Index of the computed δ within 1e-6 of ``value``.

    Examples
    --------
    >>> nearest_scale(0.05, dep_core.PAPER_SCALES)
    5
    >>> nearest_scale(0.051, (0.05, 0.1))
    Traceback (most recent call last):
    ...
    app.script.ScriptError: --scale 0.051 is not a computed scale; the computed scales are 0.05, 0.1
    """
    diffs = [abs(float(value) - s) for s in scales]
    i = min(range(len(diffs)), key=diffs.__getitem__)
    if diffs[i] > SCALE_TOLERANCE:
        listed = ", ".join(f"{s:g}" for s in scales)
        raise ScriptError(f"--scale {value:g} is not a computed scale; the computed scales "
                          f"are {listed}")
    return i


def parse_pick(text: str) -> tuple[str, int]:
    """'A:12' -> ('A', 12); raises :class:`ScriptError` for anything else."""
    slot, sep, idx = str(text).partition(":")
    slot = slot.strip().upper()
    if not sep or slot not in ("A", "B"):
        raise ScriptError(f"--pick {text!r}: expected A:i or B:i (i a 0-based vertex index)")
    try:
        i = int(idx)
    except ValueError:
        raise ScriptError(f"--pick {text!r}: {idx!r} is not a vertex index") from None
    if i < 0:
        raise ScriptError(f"--pick {text!r}: vertex indices are 0-based and non-negative")
    return slot, i


@dataclass
class Plan:
    """The checked actions of a scripted run."""

    meshes: dict = field(default_factory=dict)     # slot -> (Mesh, path)
    kind: str = "dep"
    scale_index: int | None = None
    pick: tuple[str, int] | None = None
    screenshot: str | None = None
    export_dir: str | None = None
    exit: bool = False
    map: bool = False
    up: str | None = None
    landmarks: list = field(default_factory=list)
    session: object = None        # app.model.files.Session
    gt: tuple | None = None       # (path A or None, path B or None, kind)
    save_session: str | None = None


def parse_gt(values: Sequence[str]) -> tuple[str | None, str | None, str]:
    """``--gt`` values -> (path A, path B, kind) for ``dep_core.load_correspondence``.

    Examples
    --------
    >>> parse_gt(["identity"]), parse_gt(["a.vts", "b.vts"]), parse_gt(["a2b.map"])
    ((None, None, 'identity'), ('a.vts', 'b.vts', 'vts'), ('a2b.map', None, 'map'))
    """
    if list(values) == ["identity"]:
        return None, None, "identity"
    if len(values) == 2:
        return values[0], values[1], "vts"
    if len(values) == 1:
        if values[0].lower().endswith(".vts"):
            raise ScriptError(f"--gt {values[0]}: a .vts ground truth is two files, A's and "
                              "B's (--gt A.vts B.vts)")
        return values[0], None, "map"
    raise ScriptError(f"--gt takes identity, A.vts B.vts or A2B.map, not {len(values)} values")


def prepare(args: argparse.Namespace, demo: Sequence[Path]) -> Plan:
    """Check everything that needs no window: scale, meshes, pick, landmarks, session.
    Raises ScriptError."""
    from app.model.files import FileFormatError, read_landmarks, read_session

    session = None
    if args.session is not None:
        if args.meshes:
            raise ScriptError("--session names its own meshes: give no mesh with it")
        try:
            session = read_session(args.session)
        except FileFormatError as err:
            raise ScriptError(str(err)) from None
        if set(session.meshes) != {"A", "B"}:
            raise ScriptError(f"--session {args.session}: the session has no mesh "
                              f"{', '.join(sorted({'A', 'B'} - set(session.meshes)))}")
        args.meshes = [session.meshes["A"], session.meshes["B"]]
    paths = list(args.meshes) or [str(p) for p in demo]
    if len(paths) != 2:
        raise ScriptError("the scripted mode needs two meshes, A and B (or none for the demo)")
    plan = Plan(kind=args.descriptor or (session.descriptor if session else "dep"),
                screenshot=args.screenshot, export_dir=args.export_csv, exit=bool(args.exit),
                map=bool(args.map), up=args.up, session=session,
                save_session=args.save_session)
    if args.scale is not None:
        if plan.kind != "dep":
            raise ScriptError(f"--scale selects a DEP scale δ; it cannot be used with "
                              f"--descriptor {plan.kind}")
        plan.scale_index = nearest_scale(args.scale, session.parameters.dep_scales()
                                         if session else dep_core.PAPER_SCALES)
    if args.pick is not None:
        plan.pick = parse_pick(args.pick)
    for slot, path in zip(("A", "B"), paths):
        try:
            mesh = dep_core.load_mesh(path)
        except dep_core.DepError as err:
            raise ScriptError(str(err)) from None
        except (OSError, ValueError) as err:
            raise ScriptError(f"{path}: {err}") from None
        plan.meshes[slot] = (mesh, path)
    if plan.pick is not None:
        slot, i = plan.pick
        n = plan.meshes[slot][0].n_vertices
        if i >= n:
            raise ScriptError(f"--pick {slot}:{i}: mesh {slot} ({plan.meshes[slot][1]}) has "
                              f"{n} vertices, indices 0..{n - 1}")
    sizes = {slot: plan.meshes[slot][0].n_vertices for slot in plan.meshes}
    if args.landmarks is not None:
        try:
            plan.landmarks = read_landmarks(args.landmarks, sizes)
        except FileFormatError as err:
            raise ScriptError(f"--landmarks {err}") from None
    if session is not None:
        for slot, i in ([session.pick] if session.pick else []) + list(session.landmarks):
            if i >= sizes[slot]:
                raise ScriptError(f"--session {args.session}: vertex {slot}:{i} is not on mesh "
                                  f"{slot} ({sizes[slot]} vertices)")
    if args.gt is not None:
        plan.gt = parse_gt(args.gt)
        try:
            dep_core.load_correspondence(*plan.gt, n_a=sizes["A"], n_b=sizes["B"])
        except dep_core.DepError as err:
            raise ScriptError(f"--gt: {err}") from None
    for flag, out in (("--screenshot", plan.screenshot), ("--save-session", plan.save_session)):
        folder = Path(out).resolve().parent if out else None
        if folder is not None and not folder.is_dir():
            raise ScriptError(f"{flag} {out}: folder {folder} does not exist")
    return plan


def run(window, plan: Plan, app) -> None:
    """Carry out a checked plan on a shown window, through its controller (a session is
    applied once, whole; the options then go on top). Raises ScriptError on failure."""
    c, m = window.controller, window.model
    meshes = {s: plan.meshes[s][0] for s in ("A", "B")}
    if plan.session is not None:
        c.apply_session(plan.session, meshes)
    if plan.up is not None:
        m.set_up(plan.up)
    c.set_kind(plan.kind)
    for slot in ("A", "B"):
        if m.meshes[slot] is not meshes[slot]:
            c.set_mesh(slot, meshes[slot], plan.meshes[slot][1])
    demo = [Path(plan.meshes[s][1]).resolve() for s in ("A", "B")] == \
        [p.resolve() for p in DEMO_PAIR]
    if plan.gt is not None:
        c.load_ground_truth(*plan.gt)
    elif demo and plan.session is None:  # what a user sees on the demo pair: its identity
        c.load_demo_ground_truth()
    c.wait_idle()
    if c.errors:
        raise ScriptError(c.errors[0].replace("\n", " "))
    missing = m.missing()
    if missing:
        raise ScriptError(f"the {plan.kind.upper()} descriptor of {', '.join(missing)} "
                          "was not computed")
    if plan.scale_index is not None:
        m.set_scale_index(plan.scale_index)
    if plan.landmarks:
        m.set_landmarks(plan.landmarks)
    if plan.pick is not None:
        m.set_pick(*plan.pick)
        window.refresh()
        window.turn_to_pick()   # the pick and its best match visible (docs/SPEC.md §7)
    if plan.map and m.correspondence is None:  # the dense map A -> B (app.model.map_state)
        n_err = len(c.errors)
        c.compute_correspondence()
        c.wait_idle()
        if len(c.errors) > n_err or m.correspondence is None:
            msg = c.errors[-1] if len(c.errors) > n_err else "no map was computed"
            raise ScriptError(f"--map: {msg}".replace("\n", " "))
    window.refresh()
    for _ in range(3):
        app.processEvents()
    if plan.screenshot and not window.save_screenshot(plan.screenshot):
        raise ScriptError(c.errors[-1])
    if plan.export_dir:
        out = Path(plan.export_dir)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ScriptError(f"--export-csv {out}: {err.strerror or err}") from None
        for slot in ("A", "B"):
            stem = Path(plan.meshes[slot][1]).stem
            if not c.export_descriptors(slot, str(out / f"{slot}_{stem}.csv")):
                raise ScriptError(c.errors[-1])
    if plan.save_session and not c.save_session(plan.save_session):
        raise ScriptError(c.errors[-1])


def quiet_qt_messages() -> None:
    """Keep Qt's own warnings (e.g. XDG_RUNTIME_DIR) off stderr in scripted runs."""
    from PySide6.QtCore import QtMsgType, qInstallMessageHandler

    def handler(mode, _context, message):
        if mode in (QtMsgType.QtCriticalMsg, QtMsgType.QtFatalMsg):
            sys.stderr.write(f"{message}\n")

    qInstallMessageHandler(handler)


def fail(message: str) -> int:
    """Print the one-line error and return exit status 2."""
    line = " ".join(str(message).split())
    sys.stderr.write(f"{PROG}: error: {line}\n")
    sys.stderr.flush()
    return 2


__all__ = [
    "DEMO_PAIR",
    "Plan",
    "ScriptError",
    "build_parser",
    "fail",
    "is_scripted",
    "join_dash_values",
    "nearest_scale",
    "parse_args",
    "parse_gt",
    "parse_pick",
    "prepare",
    "run",
]
