"""The colour range of the views, without Qt: percentile clip, manual range, log scale, lock.

:class:`ColourSettings` is what View ▸ Colour range sets; :func:`colour_range` turns values into
the range a view shows:

* ``mode='percentile'`` (default, 1–99 %): a thin tail of outliers no longer makes the whole mesh
  one colour (an HKS column spans 0.37–23.6 with most values below 2);
* ``mode='minmax'``: the finite minimum and maximum;
* ``mode='manual'``: ``vmin`` and ``vmax`` as typed;
* ``log``: a log10 colour scale (the range is then clipped to positive values);
* ``lock``: the range is taken over every scale of the descriptor at once, so it does not move
  while δ is stepped (the window passes all columns).

* a **shared** range is given up for per-mesh ranges when one range would squeeze a mesh into
  a small part of the colours (:func:`too_far_apart`: a fandisk beside foot bones came out all
  purple); :func:`split_note` says so.

:func:`tick_format` gives the colour bar labels a printf format with as many decimals as the
range needs ("197", "0.0123", "1.5e-05", never "197.").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

MODES = ("percentile", "minmax", "manual")


@dataclass(frozen=True)
class ColourSettings:
    """How the colour range is chosen (see the module docstring)."""

    mode: str = "percentile"
    low_pct: float = 1.0
    high_pct: float = 99.0
    vmin: float | None = None
    vmax: float | None = None
    log: bool = False
    lock: bool = False

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"unknown colour range mode {self.mode!r}; choose one of "
                             f"{', '.join(MODES)}")
        if not (0.0 <= self.low_pct < self.high_pct <= 100.0):
            raise ValueError(f"percentiles must satisfy 0 <= low < high <= 100, got "
                             f"{self.low_pct:g} and {self.high_pct:g}")
        if self.mode == "manual":
            if self.vmin is None or self.vmax is None or not (
                    math.isfinite(self.vmin) and math.isfinite(self.vmax)):
                raise ValueError("a manual range needs a finite minimum and maximum")
            if not self.vmax > self.vmin:
                raise ValueError(f"the maximum ({self.vmax:g}) must be above the minimum "
                                 f"({self.vmin:g})")
            if self.log and self.vmin <= 0:
                raise ValueError("a log scale needs a positive minimum")

    def describe(self) -> str:
        """A short label for the status line and the controls.

        Examples
        --------
        >>> ColourSettings().describe()
        'range 1–99 %'
        >>> ColourSettings(mode="manual", vmin=0, vmax=2.5, lock=True).describe()
        'range 0–2.5, locked'
        """
        if self.mode == "percentile":
            text = f"range {self.low_pct:g}–{self.high_pct:g} %"
        elif self.mode == "minmax":
            text = "range min–max"
        else:
            text = f"range {self.vmin:g}–{self.vmax:g}"
        return text + (", log" if self.log else "") + (", locked" if self.lock else "")

    def with_(self, **changes) -> ColourSettings:
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return {"mode": self.mode, "low_pct": self.low_pct, "high_pct": self.high_pct,
                "vmin": self.vmin, "vmax": self.vmax, "log": self.log, "lock": self.lock}

    @classmethod
    def from_dict(cls, d: dict) -> ColourSettings:
        """From :meth:`to_dict`'s form; ValueError naming the bad entry."""
        if not isinstance(d, dict):
            raise ValueError("the colour settings must be an object")
        known = set(cls().to_dict())
        extra = set(d) - known
        if extra:
            raise ValueError(f"unknown colour setting(s): {', '.join(sorted(extra))}")
        kw = {}
        for k, v in d.items():
            if k in ("log", "lock"):
                if not isinstance(v, bool):
                    raise ValueError(f"colour setting {k!r} must be true or false")
            elif k == "mode":
                if not isinstance(v, str):
                    raise ValueError("colour setting 'mode' must be a string")
            elif v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ValueError(f"colour setting {k!r} must be a number")
            kw[k] = v
        return cls(**kw)


def colour_range(values: np.ndarray | None, settings: ColourSettings
                 ) -> tuple[float, float] | None:
    """The range a view shows for ``values`` (NaN and infinities ignored), or None.

    Examples
    --------
    >>> v = np.r_[np.linspace(0, 1, 999), 1000.0]
    >>> colour_range(v, ColourSettings(mode="minmax"))
    (0.0, 1000.0)
    >>> lo, hi = colour_range(v, ColourSettings())
    >>> round(lo, 2), round(hi, 2)
    (0.01, 0.99)
    >>> colour_range(v, ColourSettings(mode="manual", vmin=0.2, vmax=0.4))
    (0.2, 0.4)
    """
    if settings.mode == "manual":
        return float(settings.vmin), float(settings.vmax)
    if values is None:
        return None
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    if settings.log:
        v = v[v > 0]
    if v.size == 0:
        return None
    if settings.mode == "minmax":
        return float(v.min()), float(v.max())
    lo, hi = np.percentile(v, [settings.low_pct, settings.high_pct])
    lo, hi = float(lo), float(hi)
    if not hi > lo:  # a near-constant field: fall back to its whole range
        lo, hi = float(v.min()), float(v.max())
    return lo, hi


#: A shared colour range is kept only while every mesh's own range spans at least this part of
#: it; below, the views get per-mesh ranges (one mesh would be a few colours of the map).
SHARE_MIN_SPAN = 1.0 / 3.0


def _span(r: tuple[float, float], log: bool) -> float:
    lo, hi = (math.log10(r[0]), math.log10(r[1])) if log and r[0] > 0 else r
    return float(hi - lo)


def too_far_apart(ranges, log: bool = False) -> bool:
    """Whether one colour range over all of ``ranges`` (each mesh's own (lo, hi)) would give
    some mesh less than :data:`SHARE_MIN_SPAN` of the colours.

    Examples
    --------
    >>> too_far_apart([(1.0, 1.1), (1.0, 1.5)])     # the first: a fifth of the colours
    True
    >>> too_far_apart([(1.0, 1.4), (1.1, 1.5)])
    False
    >>> too_far_apart([(2.0, 2.0), (2.0, 2.0)])     # constant fields: nothing to gain
    False
    """
    rs = [r for r in ranges if r is not None]
    if len(rs) < 2:
        return False
    union = (min(r[0] for r in rs), max(r[1] for r in rs))
    whole = _span(union, log)
    if not whole > 0:
        return False
    return min(_span(r, log) for r in rs) < SHARE_MIN_SPAN * whole


#: The short form of :func:`split_note`, beside the range box.
SPLIT_LABEL = "Colours: per-mesh ranges (too far apart to share)"


def split_note(ranges: dict) -> str:
    """What the window says when :func:`too_far_apart` split a shared range.

    Examples
    --------
    >>> split_note({"A": (1.0, 1.1), "B": (1.0, 1.5)})
    'per-mesh ranges: A 1–1.1 and B 1–1.5 are too far apart to share one'
    """
    parts = [f"{slot} {r[0]:.3g}–{r[1]:.3g}" for slot, r in ranges.items() if r is not None]
    return f"per-mesh ranges: {' and '.join(parts)} are too far apart to share one"


def tick_format(lo: float, hi: float, log: bool = False) -> str:
    """A printf format for colour-bar labels over ``[lo, hi]`` (five labels).

    Fixed decimals, as many as the label spacing needs, for ranges of ordinary size;
    exponent notation for very small or large ones.

    Examples
    --------
    >>> tick_format(0.37, 23.6), tick_format(0, 197.3), tick_format(0.001, 0.012)
    ('%.1f', '%.0f', '%.4f')
    >>> tick_format(0.2, 0.8)
    '%.2f'
    >>> tick_format(1e-7, 3e-6), tick_format(0, 2e6)
    ('%.2e', '%.2e')
    >>> tick_format(0.01, 100, log=True)
    '%.3g'
    >>> tick_format(1.098, 1.102, log=True)     # %.3g would label every tick "1.1"
    '%.4g'
    """
    if log:
        return _distinct_log_format(float(lo), float(hi))
    lo, hi = float(lo), float(hi)
    big = max(abs(lo), abs(hi))
    if big == 0 or not math.isfinite(big):
        return "%.3g"
    if big >= 1e5 or big < 1e-3:
        return "%.2e"
    step = (hi - lo) / 4.0 if hi > lo else big
    decimals = max(0, 1 - math.floor(math.log10(step))) if step > 0 else 3
    return f"%.{min(decimals, 6)}f"


def _distinct_log_format(lo: float, hi: float, n_labels: int = 5) -> str:
    """The shortest '%.Ng' (N >= 3) that prints the log-spaced labels of [lo, hi] apart."""
    if not (lo > 0 and hi > lo and math.isfinite(hi)):
        return "%.3g"
    ticks = [lo * (hi / lo) ** (k / (n_labels - 1)) for k in range(n_labels)]
    for digits in range(3, 8):
        if len({f"{t:.{digits}g}" for t in ticks}) == n_labels:
            return f"%.{digits}g"
    return "%.8g"


__all__ = ["MODES", "SHARE_MIN_SPAN", "SPLIT_LABEL", "ColourSettings", "colour_range", "split_note",
           "tick_format", "too_far_apart"]
