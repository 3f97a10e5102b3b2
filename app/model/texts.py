"""What the window's status line and descriptor plot say, without Qt.

The texts are derived from the :class:`~app.model.ViewerModel` alone (plus what only the views
know: which markers the surface hides, what a display mesh is), so a journey test reads the same
line the user reads. Geodesic errors carry one unit everywhere: :data:`ERROR_UNIT`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import KIND_LABELS, SLOTS

#: The unit of every geodesic error the viewer prints (docs/SPEC.md §8).
ERROR_UNIT = "/√area"


def error_text(err: float | None) -> str:
    """'0.0123 /√area', '' for None.

    Examples
    --------
    >>> error_text(0.012345), error_text(None)
    ('0.0123 /√area', '')
    """
    return "" if err is None else f"{err:.3g} {ERROR_UNIT}"


def map_status(model) -> str:
    """The correspondence's line: how it was made and its mean error, when known."""
    errors = model.map_errors()
    text = f"Correspondence A → B ({model.correspondence.inputs.label})"
    if errors is not None:
        plain, sym, flipped = errors
        text += f": mean geodesic error <b>{error_text(plain)}</b>"
        if sym is not None:
            text += (f", {error_text(sym)} with the symmetric truth"
                     + (" — a left-right flip" if flipped else ""))
    elif model.ground_truth is None:
        text += ": load a ground truth for its error"
    return text


def pick_status(model, hidden: dict | None = None, notes: dict | None = None,
                no_truth: str = "no ground truth for this vertex") -> str:
    """The line about the pick: where it is, its value, best and true match, the error, the
    markers the surface hides (``hidden``: slot -> names) and the views' notes; ``no_truth``
    is said of a pick without a ground-truth match."""
    hidden, notes = hidden or {}, notes or {}
    slot, i = model.pick
    p = model.meshes[slot].vertices[i]
    vals = model.values(slot)
    parts = [f"<b>{slot}:{i}</b>", f"({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})"]
    q = model.scale_index
    if vals is not None and q < vals.shape[1] and np.isfinite(vals[i, q]):
        at = f"DEP at {model.scale_label()}" if model.kind == "dep" else \
            model.scale_label(slot=slot)
        parts.append(f"{at}: {vals[i, q]:.6g}")
        res = model.result(slot)
        if res is not None and res.proxy_size:
            parts.append(f"(on a proxy of {res.proxy_size} vertices)")
    else:
        parts.append(f"{KIND_LABELS[model.kind]} of {slot} not computed yet")
    best, truth = model.best_match(), model.true_match()
    if best is not None:
        parts.append(f"best match {best[0]}:{best[1]} (distance {best[2]:.4g})")
    if truth is not None:
        err = model.match_error()
        verdict = "" if err is None else f" — geodesic error <b>{error_text(err)}</b>"
        parts.append(f"true match {truth[0]}:{truth[1]}{verdict}")
    elif model.ground_truth is not None:
        parts.append(no_truth)
    parts += [f"{sl}: {', '.join(hidden[sl])} hidden" for sl in SLOTS if hidden.get(sl)]
    if model.show_map:
        parts.append(map_status(model))
    parts += [f"{sl} {notes[sl]}" for sl in SLOTS if notes.get(sl)]
    return "  ·  ".join(parts)


def idle_status(model) -> str:
    """The line with nothing picked."""
    if model.show_map and model.correspondence is not None:
        return map_status(model)
    gt = f"Ground truth: {model.gt_label}. " if model.ground_truth is not None else ""
    return f"{gt}Click a vertex to see its descriptor distances."


@dataclass(frozen=True)
class PlotContent:
    """What the descriptor plot draws: ``mode`` 'empty', 'message', 'curves' or 'error'."""

    mode: str
    message: str = ""
    x: tuple = ()
    picked: np.ndarray | None = None
    best: np.ndarray | None = None
    truth: np.ndarray | None = None
    xlabel: str = ""
    ylabel: str = ""
    labels: tuple = ("", "", "")
    current: float | None = None
    logx: bool = False
    curve: tuple | None = None       # (thresholds, fraction) of the map's error
    mean: float | None = None


def plot_content(model, computing: bool = False) -> PlotContent:
    """The plot of the pick's descriptor across scales (and its matches'), or the map's
    cumulative error curve while the map is shown, or a line saying what is missing."""
    curve = model.map_error_curve() if model.show_map else None
    if curve is not None:
        return PlotContent("error", curve=curve, mean=model.map_mean_error())
    if model.pick is None:
        return PlotContent("empty")
    slot, i = model.pick
    vals = model.values(slot)
    kind = model.kind
    if vals is None or not np.isfinite(vals[i]).any():
        return PlotContent("message", f"{KIND_LABELS[kind]} of {slot} is not computed yet"
                           + (" (computing…)" if computing else " (F5)"))
    best, truth = model.best_match(), model.true_match()
    x = tuple(model.scales()) if kind == "dep" else tuple(range(1, model.n_columns() + 1))
    bvals = model.values(best[0])[best[1]] if best else None
    tv = model.values(truth[0]) if truth else None
    q = model.scale_index
    return PlotContent(
        "curves", x=x, picked=vals[i], best=bvals, truth=None if tv is None else tv[truth[1]],
        xlabel="δ" if kind == "dep" else ("time index (log-spaced)" if kind == "hks"
                                          else "energy index"),
        ylabel=KIND_LABELS[kind],
        labels=(f"picked {slot}:{i}", f"best match {best[0]}:{best[1]}" if best else "",
                f"true match {truth[0]}:{truth[1]}" if truth else ""),
        current=x[q] if q < len(x) else None, logx=kind == "dep")


__all__ = ["ERROR_UNIT", "PlotContent", "error_text", "idle_status", "map_status",
           "pick_status", "plot_content"]
