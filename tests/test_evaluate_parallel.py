"""``dep evaluate --workers 2`` (dep_core.evaluation.parallel): the same tables as the
sequential run, on generated meshes and a real local Dask cluster (docs/SPEC.md §10)."""
from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
from meshgen import write_cat_lion, write_off

from dep_core.evaluation import command
from dep_core.evaluation.report import without_run_details

pytestmark = pytest.mark.slow



@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """cat_lion_pyFM (lion -> cat a moved copy) and a TOSCA-style folder of three deformed
    copies with .vts ground truth on 300 points and a (wrong) symmetric one."""
    root = tmp_path_factory.mktemp("data")
    va, fa, _ = write_cat_lion(root, 2)
    to = root / "TOSCA_Isometric_5k_BCICP"
    corres = to / "vtx_5k" / "corres"
    corres.mkdir(parents=True)
    rng = np.random.default_rng(3)
    pts = np.arange(0, len(va), 2)
    for k in range(3):
        v = va * (1.0 + 0.05 * k) + 0.02 * k * np.sin(3 * va[:, [1, 2, 0]])
        write_off(to / "vtx_5k" / f"cat{k}.off", v, fa)
        (corres / f"cat{k}.vts").write_text("\n".join(str(int(i) + 1) for i in pts) + "\n")
        (corres / f"cat{k}.sym.vts").write_text(
            "\n".join(str(int(i) + 1) for i in rng.integers(0, len(va), pts.size)) + "\n")
    (to / "test_pairs.txt").write_text("cat0 cat1\ncat0 cat2\ncat1 cat2\ncat2 cat0\n")
    return root


def _run(data, out, *extra):
    parser = argparse.ArgumentParser()
    command.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["evaluate", "--data", str(data), "--datasets", "tosca,catlion",
                              "--out", str(out), "--no-cache", "--no-plots", *extra])
    assert command.run(args) == 0


def test_descriptor_tables_identical_on_two_workers(data, tmp_path):
    _run(data, tmp_path / "seq", "--quick")
    _run(data, tmp_path / "par", "--quick", "--workers", "2")
    seq = json.loads((tmp_path / "seq" / "results.json").read_text())
    par = json.loads((tmp_path / "par" / "results.json").read_text())
    assert set(seq["table"]) == {"tosca", "catlion"} and seq["pairs"]
    assert without_run_details(par) == without_run_details(seq)
    tables = []
    for d in ("seq", "par"):
        md = (tmp_path / d / "results.md").read_text()
        tables.append(md[md.index("\n## "):].split("## Time per stage")[0])
    assert "| DEP16" in tables[0] and tables[0] == tables[1]      # the same tables


def test_map_tables_identical_on_two_workers(data, tmp_path):
    _run(data, tmp_path / "seq", "--maps", "--quick")
    _run(data, tmp_path / "par", "--maps", "--quick", "--workers", "2")
    seq = json.loads((tmp_path / "seq" / "fmaps" / "maps.json").read_text())
    par = json.loads((tmp_path / "par" / "fmaps" / "maps.json").read_text())
    assert set(seq["table"]) == {"tosca", "catlion"}
    assert without_run_details(par) == without_run_details(seq)
