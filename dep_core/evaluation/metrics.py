"""The numbers of docs/SPEC.md §8: the AUC sample, AUC from wins, ROC curves, geodesic-error
curves, and their accumulation over the pairs of a result row.

* **AUC** (§8.5) — sources: 1000 vertices drawn with ``numpy.random.default_rng(0).choice(...,
  replace=False)`` from the sorted distinct source vertices that have ground truth (all of them,
  in that order, if there are fewer); for each source 200 target vertices drawn with
  ``default_rng(1).integers(0, N_B, (n_sources, 200))``. AUC = P(d(x, gt(x)) < d(x, y)) pooled
  over all (source, y) of all pairs, **ties counted as 1/2**. The ROC curve drawn is the
  per-source ROC averaged vertically (its area is exactly this AUC).
* **Geodesic error curves** (§8.6) — the share of errors <= τ on the grid
  :data:`TAUS`; ``inf`` never counts.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..correspondence.ground_truth import FLIP_PLAIN, is_map_flipped  # noqa: F401 (used here too)
from .protocol import (
    GLOBAL_NEGATIVES,
    N_NEGATIVES,
    N_SOURCES,
    NEGATIVE_SEED,
    SOURCE_SEED,
    TAUS_GRID,
)

#: τ grid of the cumulative geodesic-error curves (docs/SPEC.md §8.6).
TAUS = np.linspace(*TAUS_GRID)

# ---------------------------------------------------------------------------------------------
# the AUC
# ---------------------------------------------------------------------------------------------

def sample_auc(src_with_gt, n_target: int, n_sources: int = N_SOURCES,
               n_negatives: int = N_NEGATIVES) -> tuple[np.ndarray, np.ndarray]:
    """The AUC sample of docs/SPEC.md §8: sources and, per source, random target vertices.

    Parameters
    ----------
    src_with_gt : int array
        Source vertices that have ground truth (repeats allowed; the sorted distinct ones are
        drawn from).
    n_target : int
        Vertices of the target mesh.

    Returns
    -------
    sources : (S,) int64
        ``default_rng(0).choice(distinct, n_sources, replace=False)``, or all distinct ones
        (sorted) if there are at most ``n_sources``.
    negatives : (S, n_negatives) int64
        ``default_rng(1).integers(0, n_target, (S, n_negatives))``.

    Examples
    --------
    >>> s, y = sample_auc(np.arange(5000), 4000)
    >>> s.shape, y.shape, s[:3].tolist() == np.random.default_rng(0).choice(
    ...     np.arange(5000), 1000, replace=False)[:3].tolist()
    ((1000,), (1000, 200), True)
    """
    cand = np.unique(np.asarray(src_with_gt, dtype=np.int64))
    if cand.size > n_sources:
        sources = np.random.default_rng(SOURCE_SEED).choice(cand, n_sources, replace=False)
    else:
        sources = cand
    negatives = np.random.default_rng(NEGATIVE_SEED).integers(0, int(n_target),
                                                             (sources.size, n_negatives))
    return sources.astype(np.int64), negatives.astype(np.int64)


def auc_wins(fa: np.ndarray, fb: np.ndarray, sources, positives, negatives
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per source: twice the number of negatives farther than the true match, plus the ties.

    ``wins2[x] = 2 #{y : d(x, gt(x)) < d(x, y)} + #{y : d(x, gt(x)) = d(x, y)}``, so the
    source's AUC is ``wins2 / (2 n_negatives)`` (ties count 1/2).

    Returns
    -------
    wins2 : (S,) int64
    d_pos : (S,) float64, d(x, gt(x))
    d_neg : (S, n_negatives) float64, d(x, y)

    Examples
    --------
    >>> fa = np.array([[0.0], [1.0]]); fb = np.array([[0.0], [1.0], [3.0]])
    >>> w, _, _ = auc_wins(fa, fb, [0, 1], [0, 1], np.array([[2, 1], [1, 0]]))
    >>> w.tolist()          # source 1: a tie with its own match (1/2) and a win
    [4, 3]
    """
    from ._pair_distances import pair_distances

    s = np.asarray(sources, dtype=np.int64)
    neg = np.asarray(negatives, dtype=np.int64).reshape(s.size, -1)
    pos = np.asarray(positives, dtype=np.int64)
    # d(x, gt(x)) and d(x, y) by the same loop, so a negative that is the true match itself
    # ties exactly; only these 201 distances per source are computed, by direct differences
    d = pair_distances(fa[s], fb, np.concatenate([pos[:, None], neg], axis=1))
    d_pos, d_neg = d[:, 0], d[:, 1:]
    wins2 = 2 * (d_pos[:, None] < d_neg).sum(1) + (d_pos[:, None] == d_neg).sum(1)
    return wins2.astype(np.int64), d_pos, d_neg


def auc_from_wins(wins2_hist: np.ndarray) -> float:
    """AUC from the histogram of ``wins2`` (index k = 0..2M counts the sources with wins2 = k).

    Examples
    --------
    >>> auc_from_wins(np.array([0, 0, 1]))     # one source beating its only negative
    1.0
    """
    h = np.asarray(wins2_hist, dtype=np.float64)
    total = h.sum()
    if total == 0:
        return float("nan")
    k = np.arange(h.size)
    return float((h * k).sum() / (total * (h.size - 1)))


def roc_curve(wins2_hist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The per-source ROC averaged vertically: (false-positive rate, true-positive rate).

    A source whose true match beats a share ``w`` of its negatives is detected from a
    false-positive rate of ``1 - w`` on; the curve is the fraction of sources detected at each
    rate, so its area is :func:`auc_from_wins`.
    """
    h = np.asarray(wins2_hist, dtype=np.float64)
    m2 = h.size - 1
    fpr = 1.0 - np.arange(m2, -1, -1) / m2          # k = m2 .. 0
    tpr = np.cumsum(h[::-1]) / max(h.sum(), 1.0)
    return np.concatenate([[0.0], fpr]), np.concatenate([[0.0], tpr])


def pooled_threshold_auc(d_pos: np.ndarray, d_neg: np.ndarray) -> float:
    """AUC with ONE threshold for all pairs (positives vs negatives pooled), ties 1/2.

    A diagnostic: a global threshold also penalises descriptors whose distance scale varies
    between pairs, which the per-source AUC of docs/SPEC.md §8 does not.

    Examples
    --------
    >>> pooled_threshold_auc(np.array([0.0, 1.0]), np.array([1.0, 2.0]))
    0.875
    """
    neg = np.sort(np.asarray(d_neg, dtype=np.float64).ravel())
    pos = np.asarray(d_pos, dtype=np.float64).ravel()
    if neg.size == 0 or pos.size == 0:
        return float("nan")
    lo = np.searchsorted(neg, pos, side="left")
    hi = np.searchsorted(neg, pos, side="right")
    wins = (neg.size - hi) + 0.5 * (hi - lo)
    return float(wins.sum() / (pos.size * neg.size))


# ---------------------------------------------------------------------------------------------
# geodesic errors
# ---------------------------------------------------------------------------------------------

def error_curve(errors: np.ndarray, taus: np.ndarray = TAUS) -> np.ndarray:
    """Fraction of the errors that are <= τ, for every τ (``inf`` never counts).

    Examples
    --------
    >>> error_curve(np.array([0.0, 0.1, np.inf]), np.array([0.0, 0.05, 0.2])).tolist()
    [0.3333333333333333, 0.3333333333333333, 0.6666666666666666]
    """
    e = np.sort(np.asarray(errors, dtype=np.float64))
    if e.size == 0:
        return np.zeros(len(taus))
    return np.searchsorted(e, taus, side="right") / e.size


def finite_mean(values: np.ndarray) -> float:
    """The mean of the finite entries.

    Examples
    --------
    >>> finite_mean(np.array([1.0, np.inf, 3.0]))
    2.0
    """
    return float(values[np.isfinite(values)].mean())


# ---------------------------------------------------------------------------------------------
# accumulating over the pairs of a row
# ---------------------------------------------------------------------------------------------

@dataclass
class Stats:
    """Pooled results of one (row, variant) of the descriptor evaluation."""

    n_pairs: int = 0
    wins_hist: np.ndarray = field(default_factory=lambda: np.zeros(2 * N_NEGATIVES + 1))
    curve_counts: np.ndarray = field(default_factory=lambda: np.zeros(len(TAUS)))
    err_sum: float = 0.0
    n_points: int = 0
    n_inf: int = 0
    d_pos: list = field(default_factory=list)
    d_neg: list = field(default_factory=list)

    def add_auc(self, wins2, d_pos, d_neg) -> None:
        self.n_pairs += 1
        self.wins_hist += np.bincount(wins2, minlength=self.wins_hist.size)
        self.d_pos.append(d_pos.astype(np.float32))
        self.d_neg.append(d_neg[:, :GLOBAL_NEGATIVES].astype(np.float32))

    def add_errors(self, err: np.ndarray) -> None:
        finite = np.isfinite(err)
        self.curve_counts += error_curve(err) * err.size
        self.err_sum += float(err[finite].sum())
        self.n_points += int(err.size)
        self.n_inf += int((~finite).sum())

    def summary(self) -> dict:
        out = {"pairs": self.n_pairs, "auc": auc_from_wins(self.wins_hist)}
        if self.d_pos:
            out["auc_pooled_threshold"] = pooled_threshold_auc(np.concatenate(self.d_pos),
                                                               np.concatenate(self.d_neg))
        if self.n_points:
            out.update(self._error_summary())
        return out

    def _error_summary(self) -> dict:
        curve = self.curve_counts / self.n_points
        return {"mean_error": self.err_sum / max(self.n_points - self.n_inf, 1),
                "points": self.n_points, "unreachable": self.n_inf, "curve": curve.tolist(),
                "frac_le_0.05": float(np.interp(0.05, TAUS, curve)),
                "frac_le_0.10": float(np.interp(0.10, TAUS, curve))}


@dataclass
class MapStats:
    """Errors of one map variant over the pairs of one row, pooled over ground-truth points."""

    counts_plain: np.ndarray = field(default_factory=lambda: np.zeros(TAUS.size))
    counts_sym: np.ndarray = field(default_factory=lambda: np.zeros(TAUS.size))
    points: int = 0
    sum_plain: float = 0.0
    sum_sym: float = 0.0
    unreached: int = 0
    has_sym: bool = True
    pairs: list = field(default_factory=list)      # (label, mean plain, mean sym, seconds)

    def add(self, label: str, plain: np.ndarray, sym: np.ndarray | None, seconds: float):
        sym_ = plain if sym is None else sym
        self.has_sym &= sym is not None
        self.counts_plain += error_curve(plain) * plain.size
        self.counts_sym += error_curve(sym_) * plain.size
        self.points += plain.size
        finite = np.isfinite(plain)
        self.unreached += int((~finite).sum())
        self.sum_plain += float(plain[finite].sum())
        self.sum_sym += float(sym_[np.isfinite(sym_)].sum())
        self.pairs.append((label, finite_mean(plain), finite_mean(sym_), seconds))

    def summary(self) -> dict:
        n = max(self.points - self.unreached, 1)
        return {"pairs": len(self.pairs), "points": self.points,
                "mean_error_plain": self.sum_plain / n,
                "mean_error_sym": self.sum_sym / n if self.has_sym else None,
                "curve_plain": (self.counts_plain / max(self.points, 1)).tolist(),
                "curve_sym": (self.counts_sym / max(self.points, 1)).tolist()
                if self.has_sym else None,
                "unreached": self.unreached,
                "flipped": sum(bool(is_map_flipped(p[1], p[2])) for p in self.pairs)
                if self.has_sym else None,
                "seconds_median": float(np.median([p[3] for p in self.pairs])),
                "per_pair": self.pairs}


def weighted_rows(rows: dict, weights: dict) -> dict:
    """Map-evaluation summaries of several rows mixed with ``weights`` (row -> weight): the
    curves and means weighted, counts summed, per variant present in every row.

    Examples
    --------
    >>> s = lambda e: {"v": {"pairs": 1, "points": 2, "mean_error_plain": e, "mean_error_sym":
    ...                None, "curve_plain": [e], "curve_sym": None, "unreached": 0}}
    >>> weighted_rows({"a": s(1.0), "b": s(3.0)}, {"a": 0.5, "b": 0.5})["v"]["curve_plain"]
    [2.0]
    """
    mix = {}
    for name in set.intersection(*(set(t) for t in rows.values())):
        parts = [(w, rows[r][name]) for r, w in weights.items()]
        mix[name] = {"pairs": sum(s["pairs"] for _, s in parts),
                     "points": sum(s["points"] for _, s in parts),
                     "weights": dict(weights),
                     **{k: _weighted(parts, k) for k in ("mean_error_plain", "mean_error_sym",
                                                         "curve_plain", "curve_sym")},
                     "unreached": sum(s["unreached"] for _, s in parts),
                     "flipped": None if any(s.get("flipped") is None for _, s in parts)
                     else sum(s["flipped"] for _, s in parts),
                     "seconds_median": None, "per_pair": []}
    return mix


def _weighted(parts: list, key: str):
    if any(s[key] is None for _, s in parts):
        return None
    vals = [np.asarray(s[key], dtype=float) for _, s in parts]
    out = sum(w * v for (w, _), v in zip(parts, vals))
    return out.tolist() if out.ndim else float(out)
