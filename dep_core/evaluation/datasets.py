"""Where the data are and what is paired: dataset layouts, readers, pairs, ground truth.

The five datasets of docs/SPEC.md §8.2 live as sub-folders of one data folder, under the names
of :data:`TITLES` (docs/DATASETS.md says where each comes from and what it holds):

* FAUST_orig_6890: all unordered pairs of its shapes, ``tr_reg_i -> tr_reg_j`` for ``i < j``
  (intra = same subject ``index // 10``, inter = the rest), identity ground truth;
* FAUST_5k_BCICP and TOSCA_Isometric_5k_BCICP: the pairs of ``test_pairs.txt`` whose two shapes
  are present, in the listed direction, ``.vts`` ground truth with the symmetric ``.sym.vts``;
* cat_lion_pyFM: lion -> cat through ``lion2cat``;
* SHREC16_cuts_sample_DPFM: partial -> full through the ``.map``.

A missing folder or file is a :class:`~dep_core.core.errors.DepError` naming the path.
"""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..core.errors import DepError, ParameterError
from .protocol import MAP_DATASETS, QUICK_FAUST, SWEEP_FAUST

if TYPE_CHECKING:     # the command line imports this module to parse: numpy when it runs
    import numpy as np

DATASETS = ("faust", "faust5k", "tosca", "catlion", "shrec16")
#: Dataset key -> its folder under the data folder.
TITLES = {"faust": "FAUST_orig_6890", "faust5k": "FAUST_5k_BCICP",
          "tosca": "TOSCA_Isometric_5k_BCICP", "catlion": "cat_lion_pyFM",
          "shrec16": "SHREC16_cuts_sample_DPFM"}


@dataclass(frozen=True)
class Pair:
    """One source -> target pair with the files of its ground truth.

    ``gt`` is ``('identity',)``, ``('vts', a.vts, b.vts, b.sym.vts or None)`` or
    ``('map', file)``.
    """

    dataset: str
    source: str
    target: str
    gt: tuple
    group: str | None = None   # 'intra' / 'inter' for FAUST

    @property
    def row(self) -> str:
        """The result row of its group (``faust5k:intra``), else of its dataset."""
        return f"{self.dataset}:{self.group}" if self.group else self.dataset


@dataclass
class Dataset:
    key: str
    title: str
    shapes: dict            # name -> mesh path
    pairs: list
    ablations: bool = True

    def groups(self) -> list[str]:
        """Result rows: the dataset, then its intra/inter split if it has one."""
        out = [self.key]
        for g in ("intra", "inter"):
            if any(p.group == g for p in self.pairs):
                out.append(f"{self.key}:{g}")
        return out

    def keep_used_shapes(self) -> None:
        """Forget the shapes that no pair uses."""
        used = {p.source for p in self.pairs} | {p.target for p in self.pairs}
        self.shapes = {n: path for n, path in self.shapes.items() if n in used}


# ---------------------------------------------------------------------------------------------
# which folders a run needs
# ---------------------------------------------------------------------------------------------

def needed_datasets(keys: Sequence[str], quick: bool = False) -> list[str]:
    """The dataset keys a run over ``keys`` reads (``--quick`` skips SHREC'16).

    Examples
    --------
    >>> needed_datasets(DATASETS, quick=True)
    ['faust', 'faust5k', 'tosca', 'catlion']
    """
    return [k for k in keys if not (quick and k == "shrec16")]


def layout_text(keys: Sequence[str]) -> str:
    """The folders of ``keys`` under the data folder, for messages.

    Examples
    --------
    >>> layout_text(["faust", "catlion"])
    'DIR/FAUST_orig_6890/, DIR/cat_lion_pyFM/'
    """
    return ", ".join(f"DIR/{TITLES[k]}/" for k in keys)


def _need(path: Path) -> Path:
    if not path.exists():
        raise DepError(f"{path}: not found (the data folder holds the datasets as "
                       "docs/DATASETS.md lays them out)")
    return path


# ---------------------------------------------------------------------------------------------
# readers
# ---------------------------------------------------------------------------------------------

def _faust_index(name: str) -> int:
    return int(name.rsplit("_", 1)[1])


def _faust_group(a: str, b: str) -> str:
    return "intra" if _faust_index(a) // 10 == _faust_index(b) // 10 else "inter"


def faust_orig(root, only: Sequence[str] | None = None) -> Dataset:
    """FAUST_orig_6890: every unordered pair ``i < j`` of the shapes present, identity GT.

    Examples
    --------
    >>> ds = faust_orig("DATA/FAUST_orig_6890")                      # doctest: +SKIP
    >>> len(ds.pairs), sum(p.group == "intra" for p in ds.pairs)     # doctest: +SKIP
    (435, 135)
    """
    root = _need(Path(root))
    names = sorted(p.stem for p in root.glob("tr_reg_*.off"))
    if only is not None:
        names = [n for n in names if n in set(only)]
    if not names:
        raise DepError(f"{root}: no tr_reg_*.off meshes")
    pairs = [Pair("faust", a, b, ("identity",), _faust_group(a, b))
             for i, a in enumerate(names) for b in names[i + 1:]]
    return Dataset("faust", TITLES["faust"], {n: root / f"{n}.off" for n in names}, pairs)


def read_test_pairs(path) -> list[tuple[str, str]]:
    """The ``(A, B)`` rows of a BCICP ``test_pairs.txt`` (whitespace-separated, blanks skipped).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "test_pairs.txt")
    >>> _ = open(p, "w").write("cat0\\tcat1\\n\\ncat0 cat2\\n")
    >>> read_test_pairs(p)
    [('cat0', 'cat1'), ('cat0', 'cat2')]
    """
    out = []
    with open(_need(Path(path)), encoding="utf-8") as fh:
        for line_no, line in enumerate(fh, 1):
            parts = line.split()
            if not parts:
                continue
            if len(parts) != 2:
                raise DepError(f"{path}: line {line_no}: expected two shape names")
            out.append((parts[0], parts[1]))
    return out


def bcicp(root, key: str, limit: int | None = None) -> Dataset:
    """A BCICP dataset (FAUST_5k, TOSCA_Isometric_5k): the test pairs whose shapes are present,
    ground truth ``A.vts`` <-> ``B.vts`` with ``B.sym.vts`` as the symmetric one."""
    root = _need(Path(root))
    vtx = root / "vtx_5k"
    corres = vtx / "corres"
    present = {p.stem for p in vtx.glob("*.off")}
    pairs = []
    for a, b in read_test_pairs(root / "test_pairs.txt"):
        if a not in present or b not in present:
            continue
        sym = corres / f"{b}.sym.vts"
        gt = ("vts", str(corres / f"{a}.vts"), str(corres / f"{b}.vts"),
              str(sym) if sym.exists() else None)
        group = _faust_group(a, b) if key == "faust5k" else None
        pairs.append(Pair(key, a, b, gt, group))
    if limit is not None:
        pairs = pairs[:limit]
    names = sorted({p.source for p in pairs} | {p.target for p in pairs})
    return Dataset(key, TITLES[key], {n: vtx / f"{n}.off" for n in names}, pairs)


def cat_lion(root) -> Dataset:
    """cat_lion_pyFM: lion -> cat through ``lion2cat`` (0-based, one line per lion vertex)."""
    root = _need(Path(root))
    _need(root / "lion2cat")
    pairs = [Pair("catlion", "lion-00", "cat-00", ("map", str(root / "lion2cat")))]
    return Dataset("catlion", TITLES["catlion"],
                   {"lion-00": root / "lion-00.off", "cat-00": root / "cat-00.off"}, pairs)


def shrec16(root) -> Dataset:
    """SHREC16_cuts_sample_DPFM: every ``maps/<partial>_<full>.map`` (0-based, -1 = none)."""
    root = _need(Path(root))
    shapes, pairs = {}, []
    for m in sorted((root / "maps").glob("*.map")):
        partial, full = m.stem.split("_", 1)
        shapes[partial] = root / "shapes" / f"{partial}.off"
        shapes[full] = root / "shapes" / f"{full}.off"
        pairs.append(Pair("shrec16", partial, full, ("map", str(m))))
    if not pairs:
        raise DepError(f"{root}/maps: no .map files")
    return Dataset("shrec16", TITLES["shrec16"], shapes, pairs)


# ---------------------------------------------------------------------------------------------
# the datasets of each evaluation
# ---------------------------------------------------------------------------------------------

def load_datasets(data_dir, keys: Sequence[str] = DATASETS, quick: bool = False,
                  ablations_on: Sequence[str] = ("faust", "catlion", "shrec16")) -> list[Dataset]:
    """The datasets of docs/SPEC.md §8 found under ``data_dir`` (``quick``: a few pairs each)."""
    data = Path(data_dir)
    out = []
    for key in needed_datasets(keys, quick):   # SHREC'16's 10000-vertex shape takes a minute cold
        if key == "faust":
            ds = faust_orig(data / TITLES[key], QUICK_FAUST if quick else None)
        elif key in ("faust5k", "tosca"):
            ds = bcicp(data / TITLES[key], key, 1 if quick else None)
        elif key == "catlion":
            ds = cat_lion(data / TITLES[key])
        elif key == "shrec16":
            ds = shrec16(data / TITLES[key])
        else:
            raise ParameterError(f"unknown dataset {key!r}; choose from {DATASETS}")
        ds.ablations = key in ablations_on
        out.append(ds)
    return out


def sweep_pairs(datasets: Sequence[Dataset]) -> set:
    """The fixed subset of pairs for the normalisation sweep."""
    out = set()
    for ds in datasets:
        if ds.key == "faust":
            sel = [p for p in ds.pairs if p.source in SWEEP_FAUST and p.target in SWEEP_FAUST]
        elif ds.key == "faust5k":
            sel = ds.pairs[:5]
        elif ds.key == "tosca":
            sel = ds.pairs[::max(1, len(ds.pairs) // 6)][:6]
        else:
            sel = ds.pairs
        out.update(sel)
    return out


def check_map_datasets(keys: Sequence[str]) -> None:
    """Refuse keys that are not in the map evaluation (docs/SPEC.md §8.9)."""
    for key in keys:
        if key not in MAP_DATASETS:
            raise ParameterError(f"{key!r} is not in the map evaluation; choose "
                                 f"from {','.join(MAP_DATASETS)}")


def map_datasets(data_dir, keys: Sequence[str] = MAP_DATASETS, quick: bool = False
                 ) -> list[Dataset]:
    """The datasets of the map evaluation (``quick``: 2 pairs per row, TOSCA of 2 classes)."""
    check_map_datasets(keys)
    data = Path(data_dir)
    out = []
    for key in keys:
        if key == "catlion":
            ds = cat_lion(data / TITLES[key])
        else:
            ds = bcicp(data / TITLES[key], key)
            if quick:
                ds.pairs = _quick_map_pairs(ds)
        ds.keep_used_shapes()
        out.append(ds)
    return out


def _quick_map_pairs(ds: Dataset) -> list[Pair]:
    if ds.key == "faust5k":
        return ([p for p in ds.pairs if p.group == "intra"][:2]
                + [p for p in ds.pairs if p.group == "inter"][:2])
    return [ds.pairs[0], ds.pairs[len(ds.pairs) // 2]]


# ---------------------------------------------------------------------------------------------
# ground truth and the order of work
# ---------------------------------------------------------------------------------------------

@dataclass
class GroundTruth:
    """K ground-truth points: ``src[k]`` on A corresponds to ``tgt[k]`` (and ``sym[k]``) on B."""

    src: np.ndarray
    tgt: np.ndarray
    sym: np.ndarray | None = None


def pair_ground_truth(pair: Pair, n_a: int, n_b: int) -> GroundTruth:
    """Read a pair's ground truth (checked against the vertex counts)."""
    from ..correspondence.ground_truth import load_correspondence

    kind = pair.gt[0]
    if kind == "identity":
        return GroundTruth(*load_correspondence(None, None, "identity", n_a=n_a, n_b=n_b))
    if kind == "vts":
        return _vts_ground_truth(pair, n_a, n_b)
    src, tgt = load_correspondence(pair.gt[1], None, "map", n_a=n_a, n_b=n_b)
    return GroundTruth(src, tgt)


def _vts_ground_truth(pair: Pair, n_a: int, n_b: int) -> GroundTruth:
    import numpy as np

    from ..correspondence.ground_truth import load_correspondence, load_symmetric

    _, fa, fb, fsym = pair.gt
    src, tgt = load_correspondence(fa, fb, "vts", n_a=n_a, n_b=n_b)
    sym = None
    if fsym is not None:
        s_src, sym = load_symmetric(fa, fsym, n_a=n_a, n_b=n_b)
        if not np.array_equal(s_src, src):
            raise DepError(f"{fsym}: does not follow the lines of {fa}")
    return GroundTruth(src, tgt, sym)


def process_order(ds: Dataset) -> list[str]:
    """Shapes in an order where every pair's source comes before its target (Kahn), so each
    target's geodesics serve its descriptors and its pairs' errors; cycles are broken by name."""
    names = sorted(ds.shapes)
    indeg = dict.fromkeys(names, 0)
    succ = defaultdict(set)
    for p in ds.pairs:
        if p.target not in succ[p.source] and p.source != p.target:
            succ[p.source].add(p.target)
            indeg[p.target] += 1
    order, ready, seen = [], sorted(n for n in names if indeg[n] == 0), set()
    while len(order) < len(names):
        if not ready:  # a cycle: take the first remaining shape
            ready = [next(n for n in names if n not in seen)]
        n = ready.pop(0)
        if n in seen:
            continue
        seen.add(n)
        order.append(n)
        for m in sorted(succ[n]):
            indeg[m] -= 1
            if indeg[m] == 0 and m not in seen:
                ready.append(m)
        ready.sort()
    return order
