"""
``dep batch`` on a folder
=========================

``dep batch`` computes descriptors for every mesh of a folder on a Dask cluster (:doc:`/BATCH`):
one task per mesh, outputs written as they finish, and a ``manifest.csv`` with one row per
mesh and descriptor. Here: the demo pair copied into a folder, DEP16 and WKS, on a local
cluster of one worker; then a second run, which finds everything up to date and starts no
cluster at all.
"""
import csv
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
from _demo import RESOURCES, demo_pair, draw, mesh_axes

import dep_core

work = Path(tempfile.mkdtemp(prefix="dep-batch-"))
meshes = work / "meshes"
meshes.mkdir()
for name in ("demo_a.ply", "demo_b.ply"):
    shutil.copy(RESOURCES / name, meshes / name)

# the same as typing: dep batch meshes -o out --descriptor dep,wks --workers 1 --no-cache
command = [sys.executable, "-m", "dep_core", "batch", str(meshes), "-o", str(work / "out"),
           "--descriptor", "dep,wks", "--workers", "1", "--no-cache"]


def dep_batch() -> None:
    """Run the command; print its messages and the manifest it wrote."""
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    print(f"exit status {done.returncode}")
    # its own messages start with "dep:" (Dask's log lines, if any, are left out here)
    print("\n".join(line for line in done.stderr.splitlines() if line.startswith("dep:")))
    with open(work / "out" / "manifest.csv", newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            print(f"  {Path(row['input']).name:11} {row['kind']:4} {row['status']:8} "
                  f"{Path(row['output']).name}")


dep_batch()

# %%
# What it wrote: per mesh and kind a CSV (one row per vertex) with its provenance JSON.
print(sorted(p.name for p in (work / "out").iterdir()))

# %%
# A second run does only what is missing: here nothing, so every row is ``skipped``.
dep_batch()

# %%
# The outputs read back (:func:`dep_core.read_descriptor_file`), DEP at δ = 0.1 on both poses.
fig = plt.figure(figsize=(7, 4.5))
q = dep_core.PAPER_SCALES.index(0.1)          # the default scales are the paper's 16
for i, mesh in enumerate(demo_pair()):
    stem = Path(mesh.name).stem
    values, columns, _ = dep_core.read_descriptor_file(work / "out" / f"{stem}.dep.csv")
    draw(mesh_axes(fig, 1, 2, i + 1), mesh, values[:, q], f"{stem}.dep.csv: {columns[q]}")
fig.subplots_adjust(left=0, right=1, bottom=0, top=0.92, wspace=0)
shutil.rmtree(work)

plt.show()
