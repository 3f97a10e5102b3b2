"""glTF 2.0 reader (``.gltf`` JSON with embedded or side-by-side buffers, ``.glb`` binary) through
trimesh.

The scene is flattened: every node that instances a mesh contributes that mesh's triangles with
the node's world transform applied, in the order of trimesh's scene graph; the vertices are the
primitives' vertices as stored (glTF splits a vertex wherever its normal or texture coordinate
changes: those copies are kept, and reported as duplicate vertices, as in any other format).
Primitives that are not triangles (points, lines, and triangle fans, which trimesh skips) are
ignored with a warning; geometry compressed by an extension trimesh does not decode (Draco,
meshopt) with no uncompressed fallback is refused, naming the extension, rather than read as
the placeholder zeros trimesh would leave. trimesh's logging is kept off the terminal (docs/SPEC.md §4).
"""
from __future__ import annotations

import io
import json
import os
import struct

import numpy as np

from ..core.errors import MeshError
from ._cells import library_reason, not_surface_warning
from ._parsing import Parsed, quiet_library

#: glTF primitive modes (the spec's numbering).
MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES",
         5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}
#: Extensions that replace the geometry by a compressed form trimesh does not decode.
UNDECODED = {"KHR_draco_mesh_compression": "Draco-compressed geometry",
             "EXT_meshopt_compression": "meshopt-compressed buffers"}


def parse(data: bytes, src: str, ext: str) -> Parsed:
    binary = data[:4] == b"glTF"
    tree = _json_chunk(data, src) if binary else _json_text(data, src)
    if not isinstance(tree, dict) or "asset" not in tree:
        raise MeshError(src, "not a glTF file: the JSON has no 'asset'")
    asset = tree.get("asset")
    version = str(asset.get("version", "")) if isinstance(asset, dict) else ""
    if not version.startswith("2"):
        raise MeshError(src, f"glTF version {version[:10]!r} is not supported (glTF 2.0 is)")
    # an extension only "used" comes with uncompressed fallback data, which trimesh reads; a
    # "required" one has none (and trimesh would leave placeholder zeros)
    required = tree.get("extensionsRequired") or []
    required = {r for r in required if isinstance(r, str)} if isinstance(required, list) else set()
    for name, what in UNDECODED.items():
        if name in required:
            raise MeshError(src, f"the glTF extension {name} ({what}) is not supported: export "
                            "the file without compression")
    skipped = {}
    meshes = tree.get("meshes") or []
    for mesh in meshes if isinstance(meshes, list) else []:
        prims = mesh.get("primitives") if isinstance(mesh, dict) else None
        for prim in prims if isinstance(prims, list) else []:
            mode = prim.get("mode", 4) if isinstance(prim, dict) else 4
            if mode not in (4, 5):
                name = MODES.get(mode, f"mode {mode}") if isinstance(mode, int) else "bad mode"
                skipped[name] = skipped.get(name, 0) + 1
    import trimesh

    failure = None
    with quiet_library("trimesh") as messages:
        try:
            resolver = trimesh.resolvers.FilePathResolver(os.path.dirname(os.path.abspath(src)))
            scene = trimesh.load_scene(io.BytesIO(data), file_type="glb" if binary else "gltf",
                                       resolver=resolver, process=False, skip_materials=True)
            vertices, faces, counts = _flatten(scene, trimesh, _node_order(tree))
        except (Exception, SystemExit) as err:  # noqa: BLE001 (trimesh: KeyError, ValueError, ...)
            failure = err
    if failure is not None:
        missing = str(failure.args[0]) if isinstance(failure, (KeyError, FileNotFoundError)) \
            and failure.args else ""
        if missing and "." in missing[-6:]:
            raise MeshError(src, f"the glTF file refers to '{missing[:80]}', which is not beside "
                            "it (a glTF's .bin buffers must be in its folder)")
        raise MeshError(src, f"unparsable glTF file (trimesh: {library_reason(failure, messages, src)})")
    placeholder = next((m for m in messages if "placeholder" in m), None)
    if placeholder:
        raise MeshError(src, f"glTF geometry trimesh could not decode ({placeholder[:160]})")
    warnings = []
    if skipped:
        warnings.append(not_surface_warning({f"{k} primitive": n for k, n in skipped.items()}))
    warnings.extend(f"trimesh: {m}" for m in messages)
    info = {"reader": "trimesh", "gltf_container": "glb" if binary else "json",
            "gltf_mesh_instances": counts}
    return Parsed(vertices, faces.ravel(), np.full(faces.shape[0], 3, np.int64), "gltf",
                  warnings, info)


def _node_order(tree: dict) -> dict:
    """glTF node name -> its rank in a depth-first walk of the default scene (the file's
    order; trimesh's scene graph has its own)."""
    nodes = tree.get("nodes") if isinstance(tree.get("nodes"), list) else []
    scenes = tree.get("scenes") if isinstance(tree.get("scenes"), list) else []
    pick = tree.get("scene", 0)
    scene = scenes[pick] if isinstance(pick, int) and 0 <= pick < len(scenes) else {}
    roots = scene.get("nodes", []) if isinstance(scene, dict) else []
    order, seen, stack = {}, set(), list(reversed(roots if isinstance(roots, list) else []))
    while stack:
        i = stack.pop()
        if not isinstance(i, int) or not 0 <= i < len(nodes) or i in seen:
            continue
        seen.add(i)
        node = nodes[i] if isinstance(nodes[i], dict) else {}
        name = node.get("name")
        if isinstance(name, str) and name not in order:
            order[name] = len(order)
        children = node.get("children", [])
        stack.extend(reversed(children if isinstance(children, list) else []))
    return order


def _flatten(scene, trimesh, order: dict) -> tuple[np.ndarray, np.ndarray, int]:
    """All triangle meshes of the scene in world coordinates, concatenated in the file's node
    order where the names allow (trimesh's order otherwise)."""
    vs, fs, offset, count = [], [], 0, 0
    names = list(scene.graph.nodes_geometry)
    names.sort(key=lambda n: order.get(n, len(order)))  # stable: unknown names keep their order
    for node in names:
        transform, name = scene.graph[node]
        geom = scene.geometry.get(name)
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        v = np.asarray(geom.vertices, np.float64)
        v = trimesh.transform_points(v, transform) if not np.allclose(transform, np.eye(4),
                                                                       rtol=0, atol=0) else v
        vs.append(v)
        fs.append(np.asarray(geom.faces, np.int64) + offset)
        offset += v.shape[0]
        count += 1
    if not vs:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), 0
    return np.concatenate(vs), np.concatenate(fs), count


def _json_text(data: bytes, src: str):
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as err:
        raise MeshError(src, f"unparsable glTF JSON ({' '.join(str(err).split())[:120]})") \
            from None


def _json_chunk(data: bytes, src: str):
    """The JSON chunk of a GLB: 12-byte header, then (length, type 'JSON', bytes)."""
    if len(data) < 20:
        raise MeshError(src, "truncated GLB: shorter than its 20-byte header")
    version, total = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise MeshError(src, f"GLB container version {version} is not supported (2 is)")
    if total > len(data):
        raise MeshError(src, f"truncated GLB: the header declares {total} bytes but the file "
                        f"has {len(data)}")
    length, kind = struct.unpack_from("<I4s", data, 12)
    if kind != b"JSON" or 20 + length > len(data):
        raise MeshError(src, "unparsable GLB: the first chunk is not a complete JSON chunk")
    return _json_text(data[20:20 + length], src)
