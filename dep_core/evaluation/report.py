"""The outputs of both evaluations: markdown tables, JSON, PNG plots (docs/SPEC.md §8.7, §8.9).

* the descriptor evaluation writes ``results.md``, ``results.json`` and ``roc_<row>.png`` /
  ``geoerr_<row>.png`` (:func:`write_results`);
* the map evaluation writes ``maps.md``, ``maps.json``, ``fig9.png`` and ``fig11.png``
  (:func:`write_map_results`).

The markdown and JSON files are written atomically; matplotlib (Agg) is imported only to plot.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .datasets import TITLES
from .metrics import FLIP_PLAIN, TAUS, roc_curve
from .protocol import GLOBAL_NEGATIVES, MAIN_NAMES

#: The paper's Table 2 (AUC of ROC curves), the columns we can compare.
PAPER_TABLE2 = {
    "FAUST": {"HKS100": 0.8387, "WKS100": 0.8736, "DEP100": 0.9577},
    "FAUST intra": {"HKS100": 0.9258, "WKS100": 0.9176, "DEP100": 0.9635},
    "FAUST extra": {"HKS100": 0.8300, "WKS100": 0.8692, "DEP100": 0.9572},
    "MEAN (6 rows)": {"HKS100": 0.8132, "WKS100": 0.8645, "DEP100": 0.9385},
}
#: Result rows of the descriptor evaluation as titled in its tables and plots.
ROW_TITLES = {"faust": "FAUST_orig (all pairs)", "faust:intra": "FAUST_orig intra",
              "faust:inter": "FAUST_orig inter (paper: extra)", "faust5k": "FAUST_5k",
              "faust5k:intra": "FAUST_5k intra", "faust5k:inter": "FAUST_5k inter",
              "tosca": "TOSCA_Isometric_5k", "catlion": "cat-lion (non-isometric)",
              "shrec16": "SHREC'16 cuts (partial)"}
#: Rows of the map evaluation as titled in its tables and figures.
MAP_ROW_TITLES = {"faust5k:mix": "FAUST 10% intra + 90% inter", "faust5k:intra": "FAUST intra",
                  "faust5k:inter": "FAUST inter",
                  "tosca": "TOSCA isometric", "catlion": "cat/lion"}
#: Line colour and style of each variant in the ROC and geodesic-error plots.
STYLES = {"DEP16": ("C0", "-"), "DEP100": ("C1", "-"), "HKS100": ("C2", "-"),
          "WKS100": ("C3", "-"), "HKS100 unscaled": ("C2", ":"),
          "WKS100 unscaled": ("C3", ":"), "1-step16": ("C4", "--"),
          "AGD16": ("C5", "--"), "D16": ("C7", "--"), "DEP16+WKS100": ("C8", "-."),
          "DEP16+HKS100+WKS100": ("C9", "-.")}
#: The map evaluation's figures: (figure, table title, plot title).
MAP_FIGURES = (("fig9", "Fig. 9: descriptor constraints (6 columns, LBO, ICP)",
                "descriptor constraints (6 columns each), LBO, ICP"),
               ("fig11", "Fig. 11: commutativity operators (HKS + WKS, ICP)",
                "commutativity operators, HKS + WKS, ICP"),
               ("pipeline", "Our pipeline (`fmap_match` defaults)", None))


def _fmt(x, digits=4) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def _pairs_of(entries: dict) -> int:
    """The pair count of a row (every variant of a row has the same)."""
    return next(iter(entries.values()))["pairs"]


# ---------------------------------------------------------------------------------------------
# the descriptor evaluation: tables
# ---------------------------------------------------------------------------------------------

def _metric_table(res: dict, names: list, metric: str, title: str, digits: int = 4) -> list:
    """One table: a row per result row, a column per variant, and the mean over datasets."""
    rows, table = res["rows"], res["table"]
    main_rows = [r for r in rows if ":" not in r]
    out = [f"### {title}\n", "| dataset | pairs | " + " | ".join(names) + " |",
           "|---|---:|" + "---:|" * len(names)]
    for r in rows:
        cells = [ROW_TITLES.get(r, r), str(_pairs_of(table[r]))]
        cells += [_fmt(table[r].get(n, {}).get(metric), digits) for n in names]
        out.append("| " + " | ".join(cells) + " |")
    cells = [f"MEAN ({len(main_rows)} datasets)", ""]
    for n in names:
        vals = [table[r][n][metric] for r in main_rows if metric in table[r].get(n, {})]
        cells.append(_fmt(float(np.mean(vals)), digits) if len(vals) == len(main_rows)
                     else "—")
    out += ["| " + " | ".join(cells) + " |", ""]
    return out


def markdown_tables(res: dict) -> str:
    """The Table-2-style tables (AUC, pooled-threshold AUC, mean geodesic error) as markdown."""
    names = [n for n in MAIN_NAMES if any(n in res["table"][r] for r in res["rows"])]
    out = []
    for metric, title in (
            ("auc", "AUC (docs/SPEC.md §8: per-source ranking, ties 1/2)"),
            ("mean_error", ("Mean geodesic error of nearest-neighbour matches (units of "
                            "sqrt(area))")),
            ("frac_le_0.05", "Share of nearest-neighbour matches with geodesic error <= 0.05"),
            ("auc_pooled_threshold", ("Diagnostic: AUC with one distance threshold for all "
                                      f"pairs (positives vs the first {GLOBAL_NEGATIVES} "
                                      "negatives of each source)"))):
        out += _metric_table(res, names, metric, title)
    return "\n".join(out)


def paper_comparison(res: dict) -> str:
    """Our AUC beside the paper's Table 2 on the comparable rows."""
    t = res["table"]
    link = {"FAUST": "faust", "FAUST intra": "faust:intra", "FAUST extra": "faust:inter"}
    cols = ("HKS100", "WKS100", "DEP100")
    out = ["| row | " + " | ".join(f"{c} paper | {c} ours" for c in cols)
           + " | DEP16 ours | HKS100 unscaled ours | WKS100 unscaled ours |",
           "|---|" + "---:|" * (2 * len(cols) + 3)]
    for row, key in link.items():
        if key not in t:
            continue
        cells = [row]
        for c in cols:
            cells += [_fmt(PAPER_TABLE2[row][c]), _fmt(t[key].get(c, {}).get("auc"))]
        cells += [_fmt(t[key].get(n, {}).get("auc"))
                  for n in ("DEP16", "HKS100 unscaled", "WKS100 unscaled")]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def sweep_table(res: dict) -> str:
    """The normalisation sweep: AUC and mean error per variant and dataset."""
    sweep = res.get("sweep") or {}
    if not sweep:
        return ""
    keys = list(sweep)
    names = list(dict.fromkeys(n for k in keys for n in sweep[k]))
    out = ["| variant | " + " | ".join(f"{TITLES.get(k, k)} AUC | err" for k in keys) + " |",
           "|---|" + "---:|---:|" * len(keys)]
    for n in names:
        cells = [n]
        for k in keys:
            s = sweep[k].get(n, {})
            cells += [_fmt(s.get("auc")), _fmt(s.get("mean_error"), 3)]
        out.append("| " + " | ".join(cells) + " |")
    pairs = ", ".join(f"{TITLES.get(k, k)}: {_pairs_of(sweep[k])}" for k in keys)
    return f"Pairs: {pairs}.\n\n" + "\n".join(out) + "\n"


def experiment_table(res: dict) -> list[str]:
    """The geodesic-method experiment's section (empty when it did not run)."""
    exp = res.get("geodesic_experiment")
    if not exp:
        return []
    md = ["## Geodesic method (DEP16, 4 FAUST_orig shapes, 6 pairs)\n",
          "| geodesics | AUC | mean error | descriptor seconds |", "|---|---:|---:|---:|"]
    for m, s in exp.items():
        md.append(f"| {m} | {_fmt(s['auc'])} | {_fmt(s['mean_error'], 4)} | "
                  f"{s['descriptor_seconds']:.0f} |")
    return md + [""]


def timing_table(res: dict) -> str:
    t = res["timings"]
    out = ["| stage | seconds |", "|---|---:|"]
    for k in sorted(t, key=lambda k: (not k.startswith("dataset"), k)):
        out.append(f"| {k} | {t[k]:.1f} |")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------------------------
# the descriptor evaluation: plots and files
# ---------------------------------------------------------------------------------------------

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, out_dir: Path, name: str) -> str:
    """Lay out, write ``out_dir/name`` (PNG, 110 dpi) and close a matplotlib figure; its name."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(Path(out_dir) / name, dpi=110)
    plt.close(fig)
    return name


def _plot_roc(plt, row: str, entries: dict, out_dir: Path) -> str:
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for name, s in entries.items():
        if "wins_hist" not in s:
            continue
        fpr, tpr = roc_curve(np.asarray(s["wins_hist"]))
        c, ls = STYLES.get(name, (None, "-"))
        ax.plot(fpr, tpr, color=c, ls=ls, lw=1.4, label=f"{name} ({s['auc']:.3f})")
    ax.plot([0, 1], [0, 1], color="0.8", lw=0.8)
    ax.set(xlabel="false-positive rate", ylabel="true-positive rate",
           title=f"ROC, {ROW_TITLES.get(row, row)} ({_pairs_of(entries)} pairs)",
           xlim=(0, 1), ylim=(0, 1))
    ax.legend(fontsize=7, loc="lower right")
    return save_figure(fig, out_dir, f"roc_{row.replace(':', '_')}.png")


def _plot_errors(plt, row: str, entries: dict, out_dir: Path) -> str:
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for name, s in entries.items():
        if "curve" not in s:
            continue
        c, ls = STYLES.get(name, (None, "-"))
        ax.plot(TAUS, s["curve"], color=c, ls=ls, lw=1.4,
                label=f"{name} (mean {s['mean_error']:.3f})")
    ax.set(xlabel="geodesic error τ (units of sqrt(area))",
           ylabel="share of matches with error ≤ τ", xlim=(0, 0.25), ylim=(0, 1),
           title=f"Nearest-neighbour matches, {ROW_TITLES.get(row, row)}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    return save_figure(fig, out_dir, f"geoerr_{row.replace(':', '_')}.png")


def plot_curves(res: dict, out_dir: Path) -> list[str]:
    """One ROC and one geodesic-error PNG per result row (matplotlib, Agg)."""
    plt = _pyplot()
    files = []
    for row in res["rows"]:
        entries = res["table"][row]
        files.append(_plot_roc(plt, row, entries, out_dir))
        if any("curve" in s for s in entries.values()):
            files.append(_plot_errors(plt, row, entries, out_dir))
    return files


#: What two runs of one evaluation may differ in: how long each part took and how it was run.
RUN_DETAILS = ("timings", "command", "wall_seconds", "seconds", "seconds_median",
               "descriptor_seconds")


def without_run_details(results, key: str = ""):
    """``results`` (a loaded results.json or maps.json) without :data:`RUN_DETAILS`; a map
    row's per-pair entries lose their last item, their seconds. Two runs of the same
    evaluation, sequential or on the engine, give equal ones.

    Examples
    --------
    >>> without_run_details({"auc": 0.9, "timings": {"DEP": 3.0},
    ...                      "per_pair": [["a->b", 0.1, 0.2, 3.5]]})
    {'auc': 0.9, 'per_pair': [['a->b', 0.1, 0.2]]}
    """
    if isinstance(results, dict):
        return {k: without_run_details(v, k) for k, v in results.items()
                if k not in RUN_DETAILS}
    if isinstance(results, list):
        if key == "per_pair":
            return [without_run_details(v[:-1]) for v in results]
        return [without_run_details(v) for v in results]
    return results


def _json_default(o):
    return o.tolist() if isinstance(o, np.ndarray) else str(o)


def write_results(res: dict, out_dir, command: str, wall: float, plots: bool = True) -> Path:
    """``results.json``, ``results.md`` and the PNGs into ``out_dir``."""
    from ..io.atomic import atomic_open

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pngs = plot_curves(res, out) if plots else []
    # the histograms are kept in the JSON so the plots can be redrawn without a rerun
    with atomic_open(out / "results.json", "w") as fh:
        json.dump({**res, "command": command, "wall_seconds": wall}, fh, indent=1,
                  default=_json_default)
    md = ["# Evaluation results (generated)\n",
          f"Command: `{command}`  \nWall time: {wall:.0f} s ({wall / 60:.1f} min)\n",
          "## Our AUC beside the paper's Table 2\n", paper_comparison(res),
          "## All datasets\n", markdown_tables(res)]
    if res.get("sweep"):
        md += ["## Normalisation sweep (fixed subset of pairs)\n", sweep_table(res)]
    md += experiment_table(res)
    md += ["## Time per stage\n", timing_table(res)]
    if pngs:
        md += ["## Plots\n"] + [f"![{p}]({p})" for p in pngs]
    with atomic_open(out / "results.md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    return out / "results.md"


# ---------------------------------------------------------------------------------------------
# the map evaluation
# ---------------------------------------------------------------------------------------------

def _pairs(n: int) -> str:
    return f"{n} pair" if n == 1 else f"{n} pairs"


def _headline(s: dict) -> float:
    return s["mean_error_sym"] if s["mean_error_sym"] is not None else s["mean_error_plain"]


def _mean_cell(s: dict | None) -> str:
    if s is None:
        return "–"
    if s["mean_error_sym"] is None:
        return f"{s['mean_error_plain']:.4f} (no sym. GT)"
    flips = s.get("flipped")   # results written before flips were counted have none
    return (f"{s['mean_error_sym']:.4f} / {s['mean_error_plain']:.4f}"
            + ("" if flips is None else f", {flips} flipped"))


def _figure_names(res: dict, figure: str) -> list[str]:
    return [n for n, v in res["variants"].items() if v["figure"] == figure]


def _map_table(res: dict, figure: str, title: str, names: list) -> list[str]:
    """One figure's table: a row per variant, a column per result row, the best in bold."""
    rows = res["rows"]
    lines = [f"### {title}\n",
             ("Mean geodesic error / sqrt(area), symmetric GT accepted / not accepted, and "
              "the pairs whose map is a left-right flip (mean plain error > "
              f"{FLIP_PLAIN:g} and at least halved by the symmetric GT; pairs in brackets).\n"),
             "| variant | " + " | ".join(
                 f"{MAP_ROW_TITLES.get(r, r)} ({_pairs_of(res['table'][r])})" for r in rows)
             + " |",
             "|---|" + "---:|" * len(rows)]
    best = [min((_headline(res["table"][r][m]), m) for m in names if m in res["table"][r])[1]
            for r in rows]
    for n in names:
        cells = [_mean_cell(res["table"][r].get(n)) for r in rows]
        cells = [f"**{c}**" if b == n else c for c, b in zip(cells, best)]
        lines.append(f"| {n.split(' ', 1)[-1] if figure != 'pipeline' else n} | "
                     + " | ".join(cells) + " |")
    return lines + [""]


def map_markdown_tables(res: dict) -> str:
    """The map evaluation's tables: Fig. 9, Fig. 11 and our pipeline."""
    lines = []
    for figure, title, _ in MAP_FIGURES:
        names = _figure_names(res, figure)
        if names:
            lines += _map_table(res, figure, title, names)
    return "\n".join(lines)


def _map_panel(ax, res: dict, row: str, names: list, taus: np.ndarray) -> None:
    entries = res["table"][row]
    for i, n in enumerate(names + ["pipeline"]):
        s = entries.get(n)
        if s is None:
            continue
        curve = s["curve_sym"] if s["curve_sym"] is not None else s["curve_plain"]
        style = ({"color": "0.45", "ls": "--", "lw": 1.0} if n == "pipeline"
                 else {"color": f"C{i}", "lw": 1.5})
        ax.plot(taus, curve, label=f"{n.split(' ', 1)[-1]} ({_headline(s):.3f})", **style)
    some = next(iter(entries.values()))
    sym = " (sym. GT)" if some["curve_sym"] is not None else ""
    ax.set(title=f"{MAP_ROW_TITLES.get(row, row)}, {_pairs(some['pairs'])}{sym}",
           xlabel="geodesic error / sqrt(area)", xlim=(0, taus[-1]), ylim=(0, 1))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")


def plot_map_figures(res: dict, out_dir: Path) -> list[str]:
    """``fig9.png`` and ``fig11.png``: one panel per row, the paper's curves (sym. GT where
    there is one), our pipeline dashed for reference."""
    plt = _pyplot()
    files = []
    rows = res["rows"]
    taus = np.asarray(res["taus"])
    for figure, _, title in MAP_FIGURES[:2]:
        names = _figure_names(res, figure)
        if not names:
            continue
        fig, axes = plt.subplots(1, len(rows), figsize=(4.0 * len(rows), 3.7), squeeze=False)
        for ax, r in zip(axes[0], rows):
            _map_panel(ax, res, r, names, taus)
        axes[0][0].set_ylabel("share of points with error ≤ r")
        fig.suptitle(f"Functional maps: {title}", fontsize=10)
        files.append(save_figure(fig, out_dir, f"{figure}.png"))
    return files


def write_map_results(res: dict, out_dir, command: str, wall: float,
                      plots: bool = True) -> Path:
    """``maps.json``, ``maps.md`` and ``fig9.png`` / ``fig11.png`` into ``out_dir``."""
    from ..io.atomic import atomic_open

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pngs = plot_map_figures(res, out) if plots else []
    with atomic_open(out / "maps.json", "w") as fh:
        json.dump({**res, "command": command, "wall_seconds": wall}, fh, indent=1)
    md = ["# Functional-map evaluation (generated)\n",
          f"Command: `{command}`  \nWall time: {wall:.0f} s ({wall / 60:.1f} min)\n",
          map_markdown_tables(res), "### Time per stage\n", "| stage | seconds |", "|---|---:|"]
    md += [f"| {k} | {v:.0f} |" for k, v in sorted(res["timings"].items(), key=lambda x: -x[1])]
    md.append("")
    if pngs:
        md += ["### Plots\n"] + [f"![{p}]({p})" for p in pngs]
    with atomic_open(out / "maps.md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    return out / "maps.md"
