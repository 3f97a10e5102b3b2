"""The on-disk descriptor cache (docs/SPEC.md §6): hits, misses, keys, corruption, eviction."""
from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from dep_core.core import descriptors
from dep_core.core.descriptors import DescriptorSpec, cache_key, compute_descriptor
from dep_core.core.errors import ParameterError
from dep_core.core.mesh import mesh_from_arrays
from dep_core.io.cache import CacheWarning, DescriptorCache, default_cache, key_digest


@pytest.fixture(autouse=True)
def isolated_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("DEP_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("DEP_CACHE_MAX", raising=False)


def octahedron(shift=0.0):
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    f = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
    return mesh_from_arrays(v + shift, f, name="octa")


def key(**over):
    k = {"mesh": "m0", "spec": {"kind": "dep", "scales": [0.5, 1.0], "c": 0.1},
         "mode": "exact", "version": "0.1.0"}
    k.update(over)
    return k


def values(n=6, d=2, seed=0):
    return np.random.default_rng(seed).random((n, d)) + 1.0


def entry_files(cache):
    return sorted(p for p in os.listdir(cache.directory) if p.endswith(".npy"))


def test_default_directory_from_env(tmp_path):
    cache = default_cache()
    assert cache.directory == tmp_path / "cache"
    assert cache.max_bytes == 2 * 1024**3
    assert not cache.directory.exists()  # created on first put only
    assert cache.info() == {"directory": str(tmp_path / "cache"), "entries": 0,
                            "total_bytes": 0, "max_bytes": 2 * 1024**3, "kinds": {}}


def test_cap_from_env_and_argument(monkeypatch, tmp_path):
    monkeypatch.setenv("DEP_CACHE_MAX", "512M")
    assert default_cache().max_bytes == 512 * 1024**2
    assert DescriptorCache(tmp_path, max_bytes="1K").max_bytes == 1024  # argument wins
    monkeypatch.setenv("DEP_CACHE_MAX", "lots")
    with pytest.raises(ParameterError, match="DEP_CACHE_MAX"):
        default_cache()


def test_miss_then_hit_round_trip(tmp_path):
    cache = DescriptorCache(tmp_path / "c")
    assert cache.get(key()) is None
    v = values()
    cache.put(key(), v)
    got = cache.get(key())
    assert got.dtype == np.float64 and np.array_equal(got, v)
    info = cache.info()
    assert info["entries"] == 1 and info["kinds"] == {"descriptor": 1}
    assert info["total_bytes"] == os.path.getsize(cache.path_for(key()))
    assert [p for p in os.listdir(cache.directory) if p.endswith(".tmp")] == []


def test_key_is_canonical():
    a = {"mesh": "h", "spec": {"c": 0.1, "scales": [0.5, 1.0]}}
    b = {"spec": {"scales": (0.5, 1.0), "c": 0.1}, "mesh": "h"}
    assert key_digest(a) == key_digest(b)


def test_numerics_version_is_in_the_float32_dep_key_only():
    # a change of the float32 DEP values misses their old entries, and only theirs
    mesh = octahedron()
    assert cache_key(mesh, DescriptorSpec())["numerics"] == descriptors.DEP_FLOAT32_NUMERICS
    for spec in (DescriptorSpec(float64=True), DescriptorSpec(kind="onestep"),
                 DescriptorSpec(kind="hks")):
        assert "numerics" not in cache_key(mesh, spec)
    cache = default_cache()
    old = {k: v for k, v in cache_key(mesh, DescriptorSpec()).items() if k != "numerics"}
    cache.put(old, values(6, 16))
    assert compute_descriptor(mesh, cache=cache).from_cache is False


@pytest.mark.parametrize("change", [
    {"mesh": "m1"},
    {"spec": {"kind": "dep", "scales": [0.5, 1.0], "c": 0.2}},
    {"spec": {"kind": "dep", "scales": [0.5, 0.9999999999], "c": 0.1}},
    {"spec": {"kind": "agd", "scales": [0.5, 1.0], "c": 0.1}},
    {"mode": "proxy"},
    {"version": "0.1.1"},
])
def test_changing_any_part_of_the_key_misses(tmp_path, change):
    cache = DescriptorCache(tmp_path)
    cache.put(key(), values())
    assert cache.get(key(**change)) is None
    assert cache.get(key()) is not None


def test_real_cache_keys_differ_for_every_parameter():
    mesh = octahedron()
    base = DescriptorSpec(scales=(0.5, 1.0))
    variants = [DescriptorSpec(scales=(0.5, 1.0), c=0.2),
                DescriptorSpec(scales=(0.25, 1.0)),
                DescriptorSpec(scales=(0.5, 1.0), geodesic="heat"),
                DescriptorSpec(scales=(0.5, 1.0), float64=True),
                DescriptorSpec(kind="onestep", scales=(0.5, 1.0)),
                DescriptorSpec(kind="hks", dim=3), DescriptorSpec(kind="hks", dim=4),
                DescriptorSpec(kind="hks", dim=3, eigs=10)]
    digests = {key_digest(cache_key(mesh, s)) for s in [base] + variants}
    digests.add(key_digest(cache_key(octahedron(shift=1e-9), base)))  # geometry moved
    assert len(digests) == len(variants) + 2


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "object"])
def test_corrupt_entry_is_deleted_and_missed(tmp_path, damage):
    cache = DescriptorCache(tmp_path)
    cache.put(key(), values(n=50, d=4))
    path = cache.path_for(key())
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) - 100])
    elif damage == "garbage":
        path.write_bytes(os.urandom(len(data)))
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a pickled object array must never be unpickled
        with open(path, "wb") as fh:
            np.save(fh, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a corrupt entry is silent: just recomputed
        assert cache.get(key()) is None
    assert not path.exists()
    cache.put(key(), values(n=50, d=4))  # recomputed and stored again
    assert np.array_equal(cache.get(key()), values(n=50, d=4))


def test_wrong_dtype_entry_is_a_miss(tmp_path):
    cache = DescriptorCache(tmp_path)
    cache.put_array("descriptor", key(), np.zeros((3, 2), dtype=np.int32))
    assert cache.get(key()) is None
    assert not cache.path_for(key()).exists()


def test_eviction_oldest_first_under_tiny_cap(tmp_path):
    one = values(n=100, d=4)  # 3200 bytes + 128 header
    size = 100 * 4 * 8 + 128
    cache = DescriptorCache(tmp_path, max_bytes=3 * size + 10)
    for i in range(3):
        cache.put(key(mesh=f"m{i}"), one)
        os.utime(cache.path_for(key(mesh=f"m{i}")), ns=(10**18 + i * 10**9,) * 2)
    assert cache.info()["entries"] == 3
    # a hit refreshes m0: it becomes the newest, m1 is now the oldest
    assert cache.get(key(mesh="m0")) is not None
    cache.put(key(mesh="m3"), one)
    left = {m for m in ("m0", "m1", "m2", "m3") if cache.path_for(key(mesh=m)).exists()}
    assert left == {"m0", "m2", "m3"}
    assert cache.info()["total_bytes"] <= cache.max_bytes


def test_entry_larger_than_cap_is_not_stored(tmp_path):
    cache = DescriptorCache(tmp_path, max_bytes=1000)
    cache.put(key(mesh="small"), values(n=4, d=2))
    cache.put(key(mesh="big"), values(n=1000, d=2))
    assert cache.get(key(mesh="big")) is None
    assert cache.get(key(mesh="small")) is not None


def test_clear_and_info(tmp_path):
    cache = DescriptorCache(tmp_path)
    for i in range(3):
        cache.put(key(mesh=f"m{i}"), values())
    cache.put_array("geodesics", key(), np.zeros((6, 6), np.float32))
    (tmp_path / "user-notes.txt").write_text("not ours")
    info = cache.info()
    assert info["entries"] == 4 and info["kinds"] == {"descriptor": 3, "geodesics": 1}
    assert cache.clear() == 4
    assert cache.info()["entries"] == 0 and cache.info()["total_bytes"] == 0
    assert os.listdir(tmp_path) == ["user-notes.txt"]  # only the cache's own files go


def test_geodesics_array_memory_mapped(tmp_path):
    cache = DescriptorCache(tmp_path)
    g = np.arange(36, dtype=np.float32).reshape(6, 6)
    cache.put_array("geodesics", key(), g)
    got = cache.get_array("geodesics", key(), mmap=True)
    assert isinstance(got, np.memmap) and got.dtype == np.float32
    assert np.array_equal(got, g)
    assert cache.get(key()) is None  # a different kind, a different entry
    with pytest.raises(ValueError):
        cache.path_for(key(), kind="../evil")


def test_unwritable_cache_warns_and_goes_on(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder should be")
    cache = DescriptorCache(blocker / "cache")
    with pytest.warns(CacheWarning, match="cannot store"):
        cache.put(key(), values())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.get(key()) is None  # a plain miss
        assert cache.info()["entries"] == 0 and cache.clear() == 0


def test_stale_temporaries_are_swept(tmp_path):
    cache = DescriptorCache(tmp_path)
    stale = tmp_path / (".descriptor-" + "0" * 40 + ".npy.abc123.tmp")
    stale.write_bytes(b"half")
    os.utime(stale, (1, 1))
    cache.put(key(), values())
    assert not stale.exists()


def test_compute_descriptor_uses_the_cache(tmp_path):
    mesh = octahedron()
    g = dijkstra(mesh.edge_graph, directed=False)
    spec = DescriptorSpec(scales=(0.5, 1.0), float64=True)
    cache = DescriptorCache(tmp_path)
    first = compute_descriptor(mesh, spec, distances=g, cache=cache)
    assert not first.from_cache and cache.info()["entries"] == 1
    second = compute_descriptor(mesh, spec, distances=g, cache=cache)
    assert second.from_cache and np.array_equal(second.values, first.values)
    # corrupt the entry: recomputed, same values
    cache.path_for(cache_key(mesh, spec)).write_bytes(b"\x93NUMPY junk")
    third = compute_descriptor(mesh, spec, distances=g, cache=cache)
    assert not third.from_cache and np.allclose(third.values, first.values, rtol=1e-12)


def test_full_disk_warns_and_leaves_no_temporary(tmp_path, monkeypatch):
    import dep_core.io.cache as cache_mod

    def no_space(fh, arr, allow_pickle=False):
        fh.write(b"\x93NUMPY partial")
        raise OSError(28, "No space left on device")

    cache = DescriptorCache(tmp_path)
    cache.put(key(mesh="old"), values())
    monkeypatch.setattr(cache_mod.np, "save", no_space)
    with pytest.warns(CacheWarning, match="no space left on device"):
        cache.put(key(), values())
    assert os.listdir(tmp_path) == [cache.path_for(key(mesh="old")).name]


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root ignores folder permissions")
def test_read_only_cache_folder(tmp_path):
    cache = DescriptorCache(tmp_path / "ro")
    cache.put(key(mesh="a"), values())
    os.chmod(cache.directory, 0o555)
    try:
        with pytest.warns(CacheWarning):
            cache.put(key(mesh="b"), values())
        assert cache.get(key(mesh="a")) is not None  # reading still works
    finally:
        os.chmod(cache.directory, 0o755)
