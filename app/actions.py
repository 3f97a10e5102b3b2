"""The window's actions as one declarative table (no Qt here): text, shortcut, what it does,
when it is enabled and checked, and where it sits in the menus.

``run(w)`` gets the window (:class:`app.window.MainWindow`); a checkable action's
``run(w, checked)`` also gets its new state: an action that is not checkable never receives
``triggered``'s bool (it arrived as an argument — e.g. as the number of lines of *Matched
pairs*, which then drew one). ``enabled(c)`` and ``checked(c)`` read the controller
(:class:`app.model.controller.ViewerController`) and its model only; the window evaluates them
after the model changes, not at every δ step (no predicate reads the scale).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .model.params import SLOTS


@dataclass(frozen=True)
class ActionSpec:
    key: str
    text: str
    run: Callable[..., Any]
    shortcut: str = ""
    tip: str = ""
    checkable: bool = False
    enabled: Callable[[Any], bool] | None = None
    checked: Callable[[Any], bool] | None = None


def _both(c) -> bool:
    return c.model.normalized() is not None


def _has(slot: str):
    return lambda c: c.model.meshes[slot] is not None


def _pair(c) -> bool:
    return all(c.model.meshes[s] is not None for s in SLOTS)


def _sweepable(c) -> bool:
    have = [s for s in SLOTS if c.model.meshes[s] is not None]
    return bool(have) and all(c.model.values(s) is not None for s in have)


A = ActionSpec
ACTIONS: tuple[ActionSpec, ...] = (
    A("open_a", "Open A…", lambda w: w.ask_open("A"), "Ctrl+O",
      "Open a mesh file into view A (or drop a file on the view)"),
    A("open_b", "Open B…", lambda w: w.ask_open("B"), "Ctrl+Shift+O",
      "Open a mesh file into view B (or drop a file on the view)"),
    A("session_open", "Open session…", lambda w: w.ask_open_session(), "",
      "Restore meshes, parameters, picks, landmarks, the map, colours and cameras from a "
      "session file"),
    A("session_save", "Save session…", lambda w: w.controller.save_session(), "",
      "Save what is on screen (meshes, parameters, picks, landmarks, the map, colours, "
      "cameras) as a small JSON file", enabled=lambda c: any(
          c.model.meshes[s] is not None for s in SLOTS)),
    A("gt_identity", "Identity (vertex i ↔ vertex i)",
      lambda w: w.controller.load_ground_truth(kind="identity"), "",
      "Both meshes share their vertices (same order)", enabled=_pair),
    A("gt_vts", ".vts pair (1-based, line k ↔ line k)…",
      lambda w: w.ask_ground_truth("vts"), "",
      "Two .vts files (SHREC/TOSCA style): line k of A's file corresponds to line k of B's",
      enabled=_pair),
    A("gt_map", ".map / map file (0-based, line i = target of i)…",
      lambda w: w.ask_ground_truth("map"), "",
      "One file: line i holds the vertex of B matching vertex i of A", enabled=_pair),
    A("gt_clear", "Clear correspondence", lambda w: w.model.clear_ground_truth(), "",
      "Forget the ground truth"),
    A("exp_a", "Descriptors of A (CSV)…", lambda w: w.controller.export_descriptors("A"), "",
      "The current descriptor of A in the dep compute CSV format",
      enabled=lambda c: c.model.result("A") is not None),
    A("exp_b", "Descriptors of B (CSV)…", lambda w: w.controller.export_descriptors("B"), "",
      "The current descriptor of B in the dep compute CSV format",
      enabled=lambda c: c.model.result("B") is not None),
    A("exp_map", "Dissimilarity map (CSV)…", lambda w: w.controller.export_dissimilarity(), "",
      "Per vertex of the other mesh: the descriptor distance to the pick", enabled=_both),
    A("exp_nn", "Nearest-neighbour matches A→B (CSV)…",
      lambda w: w.controller.export_matches(), "",
      "source,target,distance: each vertex of A's nearest vertex of B in descriptor space",
      enabled=_both),
    A("exp_fmap", "Correspondence map A→B (CSV)…",
      lambda w: w.controller.export_correspondence(), "",
      "source,target,distance of the functional map (see README)",
      enabled=lambda c: c.model.correspondence is not None),
    A("fig_a", "View A as PNG…", lambda w: w.export_view("A"), "",
      "View A at a chosen size, optionally on a transparent background", enabled=_has("A")),
    A("fig_b", "View B as PNG…", lambda w: w.export_view("B"), "",
      "View B at a chosen size, optionally on a transparent background", enabled=_has("B")),
    A("fig_sweep", "δ sweep animation (GIF/MP4)…", lambda w: w.export_sweep(), "",
      "Both views side by side, one frame per scale", enabled=_sweepable),
    A("fig_plot", "Plot as PNG/SVG…", lambda w: w.export_plot(), "",
      "The descriptor plot (or the map's error curve)"),
    A("shot", "Screenshot (PNG)…", lambda w: w.save_screenshot(), "Ctrl+S",
      "The whole window as PNG"),
    A("quit", "Quit", lambda w: w.close(), "Ctrl+Q", "Close the viewer"),
    A("link", "Link cameras", lambda w, on: w.set_linked_cameras(on), "Ctrl+L",
      "Rotate and zoom both views together (each shape stays framed)", checkable=True),
    A("reset", "Reset view", lambda w: w.reset_views(), "R",
      "Both shapes whole, seen from the same direction, up axis upward"),
    A("look_pick", "Look at pick", lambda w: w.look_at("pick"), "P",
      "Turn the picked vertex's view so it faces the camera",
      enabled=lambda c: c.model.pick is not None),
    A("look_best", "Look at best match", lambda w: w.look_at("best"), "B",
      "Turn the other view so the best match faces the camera",
      enabled=lambda c: c.model.best_match() is not None),
    A("look_truth", "Look at true match", lambda w: w.look_at("truth"), "T",
      "Turn the other view so the true match faces the camera",
      enabled=lambda c: c.model.true_match() is not None),
    A("clear_pick", "Clear pick", lambda w: w.controller.pick(None), "Esc",
      "Forget the picked vertex", enabled=lambda c: c.model.pick is not None),
    A("params", "Parameters…", lambda w: w.edit_parameters(), "Ctrl+P",
      "Scales, c, geodesics and the matching normalisation"),
    A("params_reset", "Reset parameters to defaults", lambda w: w.reset_parameters(), "",
      "The paper's parameters (docs/SPEC.md §1)",
      enabled=lambda c: bool(c.model.params.differences())),
    A("compute", "Compute descriptors", lambda w: w.controller.compute_missing(), "F5",
      "Compute the current descriptor where it is missing"),
    A("fmap", "Compute correspondence", lambda w: w.controller.compute_correspondence(), "F6",
      "Dense map A → B by a functional map from the computed descriptors "
      "(dep_core.compute_correspondence)",
      enabled=lambda c: c.model.can_compute_correspondence() and not c.map_busy),
    A("polyscope", "Inspect in Polyscope", lambda w: w.inspect_in_polyscope(), "Ctrl+I",
      "Both meshes, every scale, the heatmap and the matches in a polyscope window",
      enabled=_both),
    A("show_map", "Show correspondence", lambda w, on: w.model.set_show_map(on), "M",
      "A's checkerboard pattern on A and carried to B by the map", checkable=True,
      enabled=lambda c: c.model.correspondence is not None,
      checked=lambda c: c.model.show_map),
    A("map_error", "Map error on A", lambda w, on: w.controller.set_map_error(on), "E",
      "A coloured by each vertex's geodesic error of the map (needs a ground truth) instead "
      "of its source pattern", checkable=True, enabled=lambda c: c.model.show_map,
      checked=lambda c: c.model.map_view == "error"),
    A("pairs", "Matched pairs (lines)…", lambda w: w.show_matched_pairs(), "",
      "A and B side by side with lines between a sample of matched vertex pairs",
      enabled=lambda c: c.model.correspondence is not None or _both(c)),
    A("colour", "Colour range…", lambda w: w.ask_colour_range(), "",
      "Percentile clip, manual minimum and maximum, log scale, lock across δ"),
    A("landmark_add", "Add pick as landmark", lambda w: w.add_landmark(), "L",
      "Keep the picked vertex in the landmark list",
      enabled=lambda c: c.model.pick is not None),
    A("goto", "Go to vertex…", lambda w: w.ask_go_to_vertex(), "G", "Pick a vertex by its id"),
    A("landmarks_save", "Save landmarks (CSV)…", lambda w: w.controller.save_landmarks(), "",
      "slot,vertex rows", enabled=lambda c: bool(c.model.landmarks)),
    A("landmarks_load", "Load landmarks (CSV)…", lambda w: w.ask_load_landmarks(), "",
      "slot,vertex rows"),
    A("landmarks_clear", "Clear landmarks", lambda w: w.model.clear_landmarks(), "",
      "Remove every landmark", enabled=lambda c: bool(c.model.landmarks)),
    A("flat", "Flat shading", lambda w, on: w.controller.set_rendering(flat=on), "",
      "One colour per triangle's lighting (shows the tessellation)", checkable=True,
      checked=lambda c: c.rendering.flat),
    A("backface", "Colour back faces", lambda w, on: w.controller.set_rendering(backface=on),
      "", "The inside of open or cut surfaces in lilac, so holes read as holes",
      checkable=True, checked=lambda c: c.rendering.backface),
    A("style_next", "Next rendering style", lambda w: w.controller.next_style(), "W",
      "Surface → surface with edges → wireframe"),
    A("shortcuts", "Keyboard shortcuts", lambda w: w.show_shortcuts(), "F1",
      "Every key and mouse action"),
    A("about", "About DEP Viewer", lambda w: w.show_about(), "", "Version and the paper to cite"),
)

#: Where the actions sit: menu -> entries (an action key, None for a separator, or
#: (submenu title, entries)); the window adds the generated groups (recent files, up axis,
#: colour map, rendering styles) at the places named '@...'.
MENUS: dict[str, list] = {
    "&File": ["open_a", "open_b", "@recent", None, "session_open", "session_save", None,
              ("Load correspondence", ["gt_identity", "gt_vts", "gt_map", None, "gt_clear",
                                       None, "@truth"]),
              ("Landmarks", ["landmark_add", "goto", "landmarks_save", "landmarks_load",
                             "landmarks_clear"]),
              ("Export", ["exp_a", "exp_b", "exp_map", "exp_nn", "exp_fmap"]),
              ("Figures", ["fig_a", "fig_b", "fig_sweep", "fig_plot"]),
              "shot", None, "quit"],
    "&View": ["link", "reset", "look_pick", "look_best", "look_truth", "clear_pick", "@up",
              None, "show_map", "map_error", "pairs", None, "colour", "@colormap",
              ("Rendering", ["@styles", None, "style_next", "flat", "backface"])],
    "&Tools": ["params", "params_reset", "compute", "fmap", "polyscope"],
    "&Help": ["shortcuts", "about"],
}
TOOLBAR = ("open_a", "open_b", None, "link", "reset", None, "params", "polyscope", None, "shot")

#: What the look buttons of the panel run (and their enabled-when): the same as the actions.
LOOK_BUTTONS = (("pick", "Pick", "look_pick"), ("best", "Best match", "look_best"),
                ("truth", "True match", "look_truth"))


def by_key() -> dict[str, ActionSpec]:
    return {a.key: a for a in ACTIONS}


__all__ = ["ACTIONS", "LOOK_BUTTONS", "MENUS", "TOOLBAR", "ActionSpec", "by_key"]
