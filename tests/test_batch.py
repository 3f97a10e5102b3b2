"""``dep batch`` on a real Dask engine (docs/SPEC.md §10): a local cluster of worker
processes, and a scheduler with two workers over TCP of which one is killed mid-batch."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from meshgen import bumpy_sphere, human, icosphere, write_off

import dep_core
from dep_core.batch import engine
from dep_core.batch.inputs import expand_inputs
from dep_core.batch.run import MANIFEST_COLUMNS, read_manifest
from dep_core.cli import main as dep_main
from dep_core.core.errors import DepError

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


@pytest.fixture
def quiet_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _meshes(folder: Path, n: int, level: int = 2) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i in range(n):
        v, f = bumpy_sphere(level)
        v = v * (1.0 + 0.1 * i) + 0.01 * i * v[:, [1, 2, 0]]   # every mesh different
        out.append(write_off(folder / f"m{i:02d}.off", v, f))
    return out


def _reference(path: Path, kind: str, fmt: str, tmp: Path, *options: str) -> Path:
    """What ``dep compute PATH --descriptor KIND [OPTIONS]`` writes, without the cache."""
    out = tmp / f"ref_{path.stem}.{kind}.{fmt}"
    assert dep_main(["compute", str(path), "-o", str(out), "--descriptor", kind,
                     *options, "--no-cache"]) == 0
    return out


def _same_output(a: Path, b: Path) -> None:
    """The same file as ``dep compute`` writes: header and coordinates exactly, values to
    1e-9 (docs/SPEC.md §1: a worker's BLAS may sum in another order on fewer threads)."""
    if a.suffix == ".csv":
        ha, hb = (p.read_text().split("\n", 1)[0] for p in (a, b))
        assert ha == hb
        x, y = (np.loadtxt(p, delimiter=",", skiprows=1) for p in (a, b))
        np.testing.assert_array_equal(x[:, :4], y[:, :4])
        np.testing.assert_allclose(x[:, 4:], y[:, 4:], rtol=1e-9, atol=0)
    else:
        with np.load(a) as x, np.load(b) as y:
            assert list(x["columns"]) == list(y["columns"])
            np.testing.assert_array_equal(x["vertices"], y["vertices"])
            np.testing.assert_allclose(x["values"], y["values"], rtol=1e-9, atol=0)


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


# ------------------------------------------------------------------------------ inputs

def test_inputs_folders_patterns_and_colliding_stems(tmp_path):
    (tmp_path / "d").mkdir()
    for name in ("b.off", "a.ply", "c.stl", "notes.txt"):
        (tmp_path / "d" / name).write_text("x")
    assert [p.name for p in expand_inputs([str(tmp_path / "d")])] == ["a.ply", "b.off", "c.stl"]
    assert [p.name for p in expand_inputs([str(tmp_path / "d" / "*.o*")])] == ["b.off"]
    # the same file twice counts once; two files with one stem are refused, naming both
    assert len(expand_inputs([str(tmp_path / "d" / "a.ply")] * 2)) == 1
    (tmp_path / "e").mkdir()
    (tmp_path / "e" / "a.off").write_text("x")
    with pytest.raises(DepError, match=r"d/a\.ply and .*e/a\.off have the same stem 'a'"):
        expand_inputs([str(tmp_path / "d"), str(tmp_path / "e" / "a.off")])
    with pytest.raises(DepError, match="no such file"):
        expand_inputs([str(tmp_path / "missing.off")])
    with pytest.raises(DepError, match="matches no file"):
        expand_inputs([str(tmp_path / "*.obj")])


def test_same_stem_exits_2_before_any_work(tmp_path, capsys):
    a, b = tmp_path / "x", tmp_path / "y"
    _meshes(a, 1)
    _meshes(b, 1)
    code = dep_main(["batch", str(a), str(b), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "have the same stem 'm00'" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_library_errors_name_no_command_line_option(tmp_path):
    """The engine, the batch driver and the proxy choice speak of what they are given
    (the CLI's parser refuses these before they are reached)."""
    from dep_core.batch.run import BatchOptions, run_batch
    from dep_core.core.errors import ParameterError
    from dep_core.core.proxy import choose_proxy

    with pytest.raises(ParameterError, match=r"^a local cluster needs at least 1 worker, got 0"):
        engine.local_layout(workers=0, cores=2, memory=2**30, budget=2**20)
    with pytest.raises(ParameterError, match=r"^a local cluster's workers and a running sch"):
        engine.Engine(workers=1, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(DepError, match=r"^unknown output format 'vtk'; choose one of csv, npz"):
        run_batch([], BatchOptions(tmp_path, (dep_core.DescriptorSpec(),), fmt="vtk"))
    with pytest.raises(ParameterError, match=r"^the exact path and a proxy exclude each other"):
        choose_proxy(1000, exact=True, proxy=10)


def test_an_interrupted_run_marks_its_unfinished_rows_failed(tmp_path, quiet_cache,
                                                             monkeypatch):
    """Ctrl-C before the tasks finish: what was up to date stays 'skipped', everything else is
    'failed' ("interrupted before it finished", no output) — never 'skipped', which would say
    it is up to date — in the report and in manifest.csv."""
    from dep_core.batch.run import BatchOptions, run_batch
    from dep_core.io.export import export_descriptors

    files = _meshes(tmp_path / "in", 3, level=1)
    out = tmp_path / "out"
    spec = dep_core.DescriptorSpec(scales=(0.5, 1.0))
    options = BatchOptions(out, (spec,))
    done = options.output(files[0], "dep")            # made by an earlier run
    mesh = dep_core.load_mesh(files[0])
    sha1 = __import__("hashlib").sha1(files[0].read_bytes()).hexdigest()
    out.mkdir()
    export_descriptors(done, mesh, dep_core.compute_descriptor(mesh, spec),
                       extra={"input_sha1": sha1})

    def interrupted(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(engine.Engine, "__enter__", interrupted)
    report = run_batch(files, options, note=lambda _msg: None)
    assert report.interrupted and report.failed == 2 and report.count("skipped") == 1
    rows = {Path(r["input"]).name: r for r in read_manifest(out / "manifest.csv")}
    assert rows[files[0].name]["status"] == "skipped"
    assert rows[files[0].name]["output"] == str(done)
    for f in files[1:]:
        assert rows[f.name]["status"] == "failed", rows[f.name]
        assert rows[f.name]["message"] == "interrupted before it finished"
        assert rows[f.name]["output"] == "" and not options.output(f, "dep").exists()
    assert [r.status for r in report.rows] == ["skipped", "failed", "failed"]


def test_local_layout_respects_cores_and_memory():
    lay = engine.local_layout(cores=2, memory=24 * 2**30, budget=4 * 2**30)
    assert (lay.workers, lay.threads) == (2, 1)
    lay = engine.local_layout(cores=16, memory=9 * 2**30, budget=4 * 2**30)
    assert lay.workers == 1 and lay.threads == 16       # memory-bound: one worker, all cores
    lay = engine.local_layout(workers=3, cores=8, memory=24 * 2**30, budget=4 * 2**30)
    assert lay.workers * lay.threads <= 8


# ------------------------------------------------------------------------------ local cluster

def test_local_cluster_outputs_manifest_rerun_and_a_broken_file(tmp_path, quiet_cache,
                                                                capsys):
    files = _meshes(tmp_path / "in", 3)
    bad = tmp_path / "in" / "broken.off"
    bad.write_text("OFF\n9 9 0\n0 0 0\n")
    out = tmp_path / "out"
    args = ["batch", str(tmp_path / "in"), "-o", str(out), "--descriptor", "dep,wks",
            "--workers", "2"]
    assert dep_main(args) == 2                     # a failed row: exit 2, the others done
    err = capsys.readouterr().err
    assert "local Dask cluster: 2 worker processes" in err
    assert "3 ok" not in err and "6 ok, 0 skipped, 2 failed" in err
    rows = read_manifest(out / "manifest.csv")
    assert list(rows[0]) == list(MANIFEST_COLUMNS)
    assert len(rows) == 8 and {r["kind"] for r in rows} == {"dep", "wks"}
    by = {(Path(r["input"]).name, r["kind"]): r for r in rows}
    for kind in ("dep", "wks"):
        row = by[("broken.off", kind)]
        assert row["status"] == "failed" and "broken.off" in row["message"]
        assert "header declares 9 vertices" in row["message"]
        for f in files:
            r = by[(f.name, kind)]
            assert r["status"] == "ok" and float(r["seconds"]) > 0
            got = Path(r["output"])
            assert got == out / f"{f.stem}.{kind}.csv"
            _same_output(got, _reference(f, kind, "csv", tmp_path))
            meta = json.loads(got.with_suffix(".json").read_text())
            assert meta["parameters"] == dep_core.DescriptorSpec(kind=kind).to_dict()
            assert meta["extra"]["command"] == "batch" and meta["mesh"]["vertices"] == 162
    assert not [p for p in out.iterdir() if p.name.startswith(".")]   # no temporary left
    # a rerun does only what is missing: one output removed, the broken file fixed
    removed = out / f"{files[1].stem}.wks.csv"
    removed.unlink()
    v, f = icosphere(1)
    write_off(bad, v, f)
    stamp = (out / f"{files[0].stem}.dep.csv").stat().st_mtime_ns
    assert dep_main(args) == 0
    assert "3 ok, 5 skipped, 0 failed" in capsys.readouterr().err
    rows = {(Path(r["input"]).name, r["kind"]): r["status"]
            for r in read_manifest(out / "manifest.csv")}
    assert rows[(files[1].name, "wks")] == "ok" and rows[("broken.off", "dep")] == "ok"
    assert rows[(files[0].name, "dep")] == "skipped"
    assert (out / f"{files[0].stem}.dep.csv").stat().st_mtime_ns == stamp
    _same_output(removed, _reference(files[1], "wks", "csv", tmp_path))
    # other parameters are other outputs: c changes DEP only, so WKS stays up to date
    assert dep_main(args + ["--c", "0.2"]) == 0
    assert "4 ok, 4 skipped, 0 failed" in capsys.readouterr().err


def test_npz_format_and_a_proxy(tmp_path, quiet_cache, capsys, monkeypatch):
    files = _meshes(tmp_path / "in", 2, level=3)
    out = tmp_path / "out"
    assert dep_main(["batch", *map(str, files), "-o", str(out), "--format", "npz",
                     "--workers", "1", "--proxy", "200"]) == 0
    for f in files:
        got = out / f"{f.stem}.dep.npz"
        _same_output(got, _reference(f, "dep", "npz", tmp_path, "--proxy", "200"))
        assert json.loads(got.with_suffix(".json").read_text())["proxy_size"] is not None
    rows = read_manifest(out / "manifest.csv")
    assert all("computed on a proxy of" in r["message"] for r in rows)


def test_over_the_budget_dep_is_the_hybrid_of_dep_compute(tmp_path, quiet_cache, monkeypatch):
    """Over the memory budget, DEP's small scales are exact in a batch too (the hybrid of
    ``dep compute``, docs/SPEC.md §5.11), and WKS of the same task stays on the proxy."""
    monkeypatch.setenv("DEP_MEMORY_BUDGET", "24M")   # 2316 vertices: the dense path needs 30.7 MiB
    (tmp_path / "in").mkdir()
    mesh = write_off(tmp_path / "in" / "man.off", *human(8))
    out = tmp_path / "out"
    assert dep_main(["batch", str(mesh), "-o", str(out), "--format", "npz", "--workers", "1",
                     "--descriptor", "dep,wks"]) == 0
    got = out / "man.dep.npz"
    _same_output(got, _reference(mesh, "dep", "npz", tmp_path))
    meta = json.loads(got.with_suffix(".json").read_text())
    assert meta["path"] == "hybrid" and 0.01 <= meta["delta_star"] < 1.0
    rows = {r["kind"]: r["message"] for r in read_manifest(out / "manifest.csv")}
    assert rows["dep"].startswith(f"δ <= {meta['delta_star']:g} exact, the other ")
    assert rows["wks"].startswith("computed on a proxy of ")


def test_unreachable_scheduler_exits_2_naming_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", "2s")
    _meshes(tmp_path / "in", 1)
    with socket.socket() as s:             # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    t0 = time.monotonic()
    code = dep_main(["batch", str(tmp_path / "in"), "-o", str(tmp_path / "out"),
                     "--scheduler", address])
    err = capsys.readouterr().err
    assert code == 2 and time.monotonic() - t0 < 30
    assert f"{address}: cannot reach the Dask scheduler" in err and err.count("\n") == 1


# ------------------------------------------------------------------------------ faults

def _dask(*args, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dask", *args], env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kw)


def _wait_for(cond, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = cond()
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def test_tcp_cluster_survives_a_killed_worker(tmp_path, quiet_cache):
    """A scheduler and two workers over TCP; one worker is SIGKILLed while the batch runs:
    its task runs again on the other, and every output is there, complete and correct."""
    sched_file = tmp_path / "scheduler.json"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", "0",
                   "--no-dashboard", "--scheduler-file", str(sched_file))]
    try:
        address = _wait_for(lambda: sched_file.exists() and
                            json.loads(sched_file.read_text() or "{}").get("address"),
                            60, "the scheduler")
        for name in ("w1", "w2"):
            procs.append(_dask("worker", address, "--nthreads", "1", "--no-nanny",
                               "--name", name, "--no-dashboard"))
        from distributed import Client

        client = Client(address, timeout="30s")
        client.wait_for_workers(2, timeout=60)
        victim = next(a for a, w in client.scheduler_info()["workers"].items()
                      if w["name"] == "w1")
        files = _meshes(tmp_path / "in", 8, level=3)
        out = tmp_path / "out"
        batch = subprocess.Popen(
            [sys.executable, "-m", "dep_core", "batch", str(tmp_path / "in"), "-o", str(out),
             "--scheduler", address, "--num-scales", "100", "--no-cache"],
            env=_env(), stderr=subprocess.PIPE, text=True)
        _wait_for(lambda: list(out.glob("*.dep.csv")), 120, "the first output")
        running = _wait_for(lambda: client.processing(workers=[victim]).get(victim), 60,
                            "a task on w1")
        os.kill(procs[1].pid, signal.SIGKILL)                 # worker w1, mid-task
        client.close()
        _, err = batch.communicate(timeout=300)
        assert batch.returncode == 0, err
        rows = read_manifest(out / "manifest.csv")
        assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)
        workers = set()
        for f in files:
            got = out / f"{f.stem}.dep.csv"
            _same_output(got, _reference(f, "dep", "csv", tmp_path, "--num-scales", "100"))
            workers.add(json.loads(got.with_suffix(".json").read_text())["extra"]["worker"])
        assert len(list(out.glob("*.dep.csv"))) == 8            # none doubled
        assert not [p for p in out.iterdir() if p.name.startswith(".")]
        assert running and workers - {victim}       # the survivor did the lost task too
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=30)


def test_ctrl_c_keeps_finished_outputs_and_stops_the_cluster(tmp_path, quiet_cache):
    import psutil

    _meshes(tmp_path / "in", 10, level=3)
    out = tmp_path / "out"
    env = _env()
    env["DEP_CACHE_DIR"] = str(quiet_cache)
    batch = subprocess.Popen(
        [sys.executable, "-m", "dep_core", "batch", str(tmp_path / "in"), "-o", str(out),
         "--workers", "2", "--num-scales", "100"],
        env=env, stderr=subprocess.PIPE, text=True)
    _wait_for(lambda: list(out.glob("*.dep.csv")), 120, "the first output")
    children = psutil.Process(batch.pid).children(recursive=True)
    batch.send_signal(signal.SIGINT)
    _, err = batch.communicate(timeout=120)
    assert batch.returncode == 130, err
    assert "interrupted; finished outputs kept" in err and "Traceback" not in err
    rows = read_manifest(out / "manifest.csv")
    done = [r for r in rows if r["status"] == "ok"]
    assert done and len(done) < 10
    for r in rows:                                   # the rest: failed, never "up to date"
        if r["status"] != "ok":
            assert (r["status"], r["message"], r["output"]) == \
                ("failed", "interrupted before it finished", ""), r
    for r in done:                                   # each finished output is complete
        assert len(Path(r["output"]).read_text().splitlines()) == 643
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    _wait_for(lambda: not [c for c in children if c.is_running() and
                           c.status() != psutil.STATUS_ZOMBIE], 30, "the workers to stop")
