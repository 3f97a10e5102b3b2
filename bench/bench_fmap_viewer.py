"""The viewer's dense correspondence through its controller, without Qt (issue 19 item 2).

    python bench/bench_fmap_viewer.py A.ply B.ply [--save TARGET.npy]

Opens A then B (each mesh's DEP job runs as it opens, as in the window, then the follow-up that
makes its basis for the map from the DEP job's geodesics), computes WKS on both, then Tools ▸
Compute correspondence, all on the synchronous runner (:class:`app.model.runner.SyncRunner`)
with a fresh descriptor cache: the wall and CPU seconds of each step; within each open, when
the DEP result was delivered (in the model, on screen) and what came after it in that step
(the follow-up; nothing on code that made the basis inside the DEP job); the map's mean
geodesic error against the identity (A's vertex i is B's vertex i, as for
``bench/make_large.py --split``'s pairs), and when each progress stage of the map job began.
Compare with ``DEP_CACHE_DIR=$(mktemp -d) /usr/bin/time python -m dep_core match A B --method
fmap -o /tmp/m.csv`` in the same run (the viewer stacks DEP before WKS, the command line WKS
before DEP, so their maps may differ a little). Old against new, interleaved (this file runs on
a tree whose DEP job made the basis itself, too)::

    git worktree add --detach /tmp/old main && cp bench/bench_fmap_viewer.py /tmp/old/bench/
    for i in 1 2; do for t in /tmp/old $PWD; do (cd $t && PYTHONPATH=$t /usr/bin/time -v \
        python bench/bench_fmap_viewer.py A.ply B.ply); done; done
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import dep_core  # noqa: E402
from app.model.controller import ViewerController  # noqa: E402
from app.model.runner import SyncRunner  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--save", help="write the map's targets here (.npy)")
    args = p.parse_args(argv)
    c = ViewerController(SyncRunner(), SyncRunner(),
                         cache=dep_core.DescriptorCache(tempfile.mkdtemp()))
    progress = []
    c.events.progress.connect(lambda pr: progress.append((time.perf_counter(), pr)))
    steps = {}
    delivered = {}    # slot -> (wall, cpu) when its DEP result reached the model
    clock = {}

    def on_descriptor(slot, kind, *_a):
        if kind == "dep" and slot not in delivered and c.model.result(slot) is not None:
            delivered[slot] = (time.perf_counter() - clock["wall"],
                               time.process_time() - clock["cpu"])
    c.model.events.descriptor.connect(on_descriptor)

    def step(label, fn):
        clock["wall"], clock["cpu"] = time.perf_counter(), time.process_time()
        out = fn()
        steps[label] = (time.perf_counter() - clock["wall"],
                        time.process_time() - clock["cpu"])
        return out

    step("open A + DEP A", lambda: c.open_mesh("A", args.a))
    step("open B + DEP B", lambda: c.open_mesh("B", args.b))
    step("WKS A + B", lambda: c.set_kind("wks"))
    first = len(progress)
    start = time.perf_counter()
    if not step("map job", c.compute_correspondence):
        raise SystemExit("the correspondence could not be computed")
    m = c.model.correspondence
    err = dep_core.geodesic_error(c.model.meshes["B"], m.target, np.arange(len(m.target)))
    for label, (wall, cpu) in steps.items():
        print(f"{label:16s} wall {wall:7.2f} s  cpu {cpu:7.2f} s")
        slot = label[5] if label.startswith("open ") else None
        if slot in delivered:
            dw, dc = delivered[slot]
            print(f"  {slot}: DEP delivered   wall {dw:7.2f} s  cpu {dc:7.2f} s")
            print(f"  {slot}: then follow-up  wall {wall - dw:7.2f} s  cpu {cpu - dc:7.2f} s"
                  f"  (basis kept: {_kept(c, slot)})")
    print(f"{'total':16s} wall {sum(w for w, _ in steps.values()):7.2f} s  "
          f"cpu {sum(c for _, c in steps.values()):7.2f} s")
    print(f"map from {' + '.join(m.kinds)}, operator {m.correspondence.operator}, "
          f"mean error {err.mean():.6f}")
    last = None
    for t, pr in progress[first:]:
        stage = None if pr is None else pr.stage.split(" k = ")[0]
        if stage is not None and stage != last:
            print(f"  {t - start:7.2f} s  {pr.fraction:5.3f}  {pr.stage}")
            last = stage
    if args.save:
        np.save(args.save, m.target)
    return 0


def _kept(c, slot: str) -> bool:
    """Whether the controller kept a map basis for the slot (either code's model)."""
    m = c.model
    if hasattr(m, "map_basis"):
        return m.map_basis(slot) is not None
    return m._map_bases.get(slot) is not None     # the code that made it inside the DEP job


if __name__ == "__main__":
    raise SystemExit(main())
