"""The viewer's vocabulary: mesh slots, descriptor kinds, colour maps and the parameters.

Plain values, no Qt: the parameters dialog edits a :class:`Parameters`, the model keeps one and
turns it into the ``dep_core.DescriptorSpec`` of each descriptor kind.
"""
from __future__ import annotations

from dataclasses import dataclass

import dep_core

SLOTS = ("A", "B")
KINDS = ("dep", "hks", "wks")
KIND_LABELS = {"dep": "DEP", "hks": "HKS", "wks": "WKS"}
#: What the scale slider steps, per kind: DEP's δ, HKS's time t, WKS's energy e.
SCALE_SYMBOLS = {"dep": "δ", "hks": "t", "wks": "e"}
COLORMAPS = ("viridis", "inferno", "plasma", "coolwarm", "jet", "turbo", "hot_r", "bone")
NORMALIZATIONS = ("default", "none", "zscore", "minmax")


def proxied_suffix(exact_columns, index: int) -> str:
    """' (proxy)' when column ``index`` of any of the results' ``exact_columns`` (one bool
    array per mesh, None for none) was interpolated from a proxy (docs/SPEC.md §5: the hybrid
    computes only the small scales at full resolution), else ''.

    Examples
    --------
    >>> import numpy as np
    >>> flags = [np.array([True, False]), None]
    >>> proxied_suffix(flags, 0), proxied_suffix(flags, 1)
    ('', ' (proxy)')
    """
    for flags in exact_columns:
        if flags is not None and 0 <= index < len(flags) and not flags[index]:
            return " (proxy)"
    return ""


def other(slot: str) -> str:
    """The other slot.

    Examples
    --------
    >>> other("A"), other("B")
    ('B', 'A')
    """
    return "B" if slot == "A" else "A"


@dataclass(frozen=True)
class Parameters:
    """What the parameters dialog sets; the defaults are ``dep_core``'s (CSV = ``dep compute``).

    ``scales`` None means the paper's 16 scales; ``num_scales`` > 0 means δ_k = k/Q.

    Examples
    --------
    >>> Parameters(num_scales=4).dep_scales()
    (0.25, 0.5, 0.75, 1.0)
    >>> Parameters().spec("hks") == dep_core.DescriptorSpec(kind="hks")
    True
    """

    scales: tuple[float, ...] | None = None
    num_scales: int = 0
    c: float = dep_core.DescriptorSpec().c
    geodesic: str = "dijkstra"
    normalization: str = "default"

    def dep_scales(self) -> tuple[float, ...]:
        """The δ of these parameters, by dep_core's rule (the same as ``dep compute``'s)."""
        return dep_core.chosen_scales(self.scales, self.num_scales)

    def spec(self, kind: str) -> dep_core.DescriptorSpec:
        """The DescriptorSpec for a descriptor kind (raises ParameterError on bad values)."""
        if kind == "dep":
            return dep_core.DescriptorSpec(kind="dep", scales=self.dep_scales(), c=self.c,
                                           geodesic=self.geodesic)
        return dep_core.DescriptorSpec(kind=kind)

    def differences(self) -> list[str]:
        """What differs from the defaults, in words (empty for the defaults).

        Examples
        --------
        >>> Parameters().differences()
        []
        >>> Parameters(scales=(0.05, 0.5, 1.0), c=0.2, geodesic="heat").differences()
        ['3 scales (0.05, 0.5, 1)', 'c = 0.2', 'heat geodesics']
        >>> Parameters(num_scales=100, normalization="zscore").differences()
        ['δ = k/100', 'zscore normalisation']
        """
        d = Parameters()
        out = []
        if self.dep_scales() != d.dep_scales():
            if self.num_scales > 0:
                out.append(f"δ = k/{self.num_scales}")
            else:
                sc = self.dep_scales()
                listed = ", ".join(f"{x:g}" for x in sc[:4]) + (", …" if len(sc) > 4 else "")
                out.append(f"{len(sc)} scales ({listed})")
        if self.c != d.c:
            out.append(f"c = {self.c:g}")
        if self.geodesic != d.geodesic:
            out.append(f"{self.geodesic} geodesics")
        if self.normalization != d.normalization:
            out.append(f"{self.normalization} normalisation")
        return out

    def same_dep(self, other: Parameters) -> bool:
        """Whether both give the same DEP descriptor (only the normalisation may differ)."""
        return (self.dep_scales(), self.c, self.geodesic) == \
            (other.dep_scales(), other.c, other.geodesic)


def normalization_for(kind: str, choice: str) -> str:
    """The normalisation actually used for matching (docs/SPEC.md §3).

    Examples
    --------
    >>> normalization_for("dep", "default"), normalization_for("hks", "default")
    ('none', 'zscore')
    >>> normalization_for("dep", "minmax")
    'minmax'
    """
    if choice != "default":
        return choice
    return dep_core.default_normalization(kind)


def check_slot(slot: str) -> None:
    """ValueError unless ``slot`` is A or B."""
    if slot not in SLOTS:
        raise ValueError(f"unknown mesh slot {slot!r}; choose A or B")


__all__ = [
    "COLORMAPS",
    "KINDS",
    "KIND_LABELS",
    "NORMALIZATIONS",
    "SCALE_SYMBOLS",
    "SLOTS",
    "Parameters",
    "check_slot",
    "normalization_for",
    "other",
]
