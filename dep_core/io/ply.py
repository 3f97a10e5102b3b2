"""PLY reader: ASCII and binary (both endians), any element and property layout, vertex
``x y z``, face ``vertex_indices`` (or ``vertex_index``) lists and triangle strips (a
``tristrips`` element's index lists, -1 restarting a strip). Header lines that are not PLY
keywords (free text some exporters write) are skipped with a warning; errors in ASCII data name
the file line."""
from __future__ import annotations

import re
import struct

import numpy as np

from ..core.errors import MeshError
from ._cells import not_surface_warning, strip_triangles
from ._parsing import (
    HEADER_SCAN,
    Parsed,
    check_size,
    cr_line_ends,
    floats,
    is_float,
    is_int,
    line_of_token,
    with_lf,
)

_PLY_TYPES = {
    b"char": "i1", b"int8": "i1", b"uchar": "u1", b"uint8": "u1",
    b"short": "i2", b"int16": "i2", b"ushort": "u2", b"uint16": "u2",
    b"int": "i4", b"int32": "i4", b"uint": "u4", b"uint32": "u4",
    b"float": "f4", b"float32": "f4", b"double": "f8", b"float64": "f8",
}


class _PlyElement:
    def __init__(self, name: bytes, count: int):
        self.name = name
        self.count = count
        self.props: list[tuple] = []  # (name, type) or (name, count_type, item_type)

    @property
    def has_lists(self) -> bool:
        return any(len(p) == 3 for p in self.props)


def parse(data: bytes, src: str, ext: str) -> Parsed:
    fmt, elements, body_start, warnings = _ply_header(data, src)
    if fmt == "ascii":  # all text: its lines may end in CR alone (Rhino)
        data = with_lf(data)
    body = memoryview(data)[body_start:]
    if fmt == "ascii":
        min_item = {e.name: 2 * len(e.props) for e in elements}
        _check_ply_size(elements, min_item, len(body) + 1, src)
        first_line = data.count(b"\n", 0, body_start) + 1
        values = _ply_ascii(bytes(body), elements, src, first_line, warnings)
    else:
        endian = "<" if fmt == "binary_little_endian" else ">"
        min_item = {e.name: sum(np.dtype(p[1]).itemsize for p in e.props) for e in elements}
        _check_ply_size(elements, min_item, len(body), src)
        values = _ply_binary(body, elements, endian, src)
    vertex = next((e for e in elements if e.name == b"vertex"), None)
    if vertex is None:
        raise MeshError(src, "PLY file has no 'vertex' element")
    names = [p[0] for p in vertex.props]
    if not all(c in names for c in (b"x", b"y", b"z")):
        raise MeshError(src, "PLY 'vertex' element lacks x, y, z properties")
    vv = values[b"vertex"]
    vertices = np.stack([np.asarray(vv[c], np.float64) for c in (b"x", b"y", b"z")], axis=1)
    all_corners, all_sizes, info = [], [], {"ply_format": fmt}
    for e in elements:  # faces and strips in the file's element order
        if e.name not in (b"face", b"tristrips") or not e.count:
            continue
        lists = [p[0] for p in e.props if len(p) == 3]
        key = next((n for n in (b"vertex_indices", b"vertex_index") if n in lists),
                   lists[0] if lists else None)
        what = e.name.decode()
        if key is None:
            raise MeshError(src, f"PLY '{what}' element has no list of vertex indices")
        items, ks = values[e.name][key]
        items = _as_index(items, src)
        if e.name == b"tristrips":
            tri = strip_triangles(items, ks, src)
            info["ply_strip_triangles"] = int(tri.shape[0])
            all_corners.append(tri.ravel())
            all_sizes.append(np.full(tri.shape[0], 3, np.int64))
        else:
            all_corners.append(items)
            all_sizes.append(np.asarray(ks, np.int64))
    edges = sum(e.count for e in elements if e.name == b"edge")
    if edges:
        warnings.append(not_surface_warning({"edge": edges}))
    corners = np.concatenate(all_corners) if all_corners else np.zeros(0, np.int64)
    sizes = np.concatenate(all_sizes) if all_sizes else np.zeros(0, np.int64)
    return Parsed(vertices, corners, sizes, "ply", warnings, info)


def _as_index(values: np.ndarray, src: str) -> np.ndarray:
    values = np.asarray(values)
    if values.dtype.kind == "f":
        if not np.all(np.isfinite(values)) or not np.all(values == np.round(values)):
            raise MeshError(src, "PLY face indices must be integers")
        if values.size and np.abs(values).max() > 2 ** 62:
            raise MeshError(src, "PLY face index out of range (too large)")
    return values.astype(np.int64)


def _ply_header(data: bytes, src: str):
    head = data[:HEADER_SCAN]
    # the header's lines end as its first line does: in LF, CRLF or (Rhino) CR alone
    eol, start = (rb"\r", rb"(^|\r)") if cr_line_ends(head) else (rb"\r?\n", rb"(^|\n)")
    m = re.search(start + rb"end_header[ \t]*" + eol, head)
    if m is None:
        if re.search(start + rb"end_header[ \t]*\r?$", head):
            m_end = len(head)
            body_start = m_end
        else:
            raise MeshError(src, "truncated PLY: the header has no 'end_header' line")
    else:
        body_start = m.end()
    lines = head[:body_start].decode("latin-1").splitlines()
    fmt, elements, skipped = None, [], []
    for n, ln in enumerate(lines[1:], 2):
        t = ln.split()
        if not t or t[0] in ("comment", "obj_info", "end_header"):
            continue
        if t[0] == "format":
            if len(t) < 2 or t[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise MeshError(src, f"unknown PLY format on header line {n}: {ln[:60]!r}")
            fmt = t[1]
        elif t[0] == "element":
            if len(t) != 3 or not t[2].isdigit():
                raise MeshError(src, f"unparsable PLY header line {n}: {ln[:60]!r}")
            elements.append(_PlyElement(t[1].encode(), int(t[2])))
        elif t[0] == "property":
            if not elements:
                raise MeshError(src, f"PLY header line {n} has a property before any element")
            elements[-1].props.append(_ply_property(t, ln, n, src))
        else:  # free text (an old Blender exporter's "Created by ..."): not PLY, skipped
            skipped.append((n, ln))
    if fmt is None:
        raise MeshError(src, "PLY header has no 'format' line")
    warnings = []
    if skipped:
        n, ln = skipped[0]
        more = f" and {len(skipped) - 1} more" if len(skipped) > 1 else ""
        warnings.append(f"PLY header line {n} ({ln.strip()[:60]!r}){more} is not a PLY keyword "
                        "line; ignored")
    return fmt, elements, body_start, warnings


def _ply_property(t: list[str], ln: str, n: int, src: str) -> tuple:
    bt = [x.encode() for x in t]
    if len(bt) == 5 and bt[1] == b"list" and bt[2] in _PLY_TYPES and bt[3] in _PLY_TYPES:
        if _PLY_TYPES[bt[2]][0] == "f":
            raise MeshError(src, f"PLY list count type must be an integer (header line {n}: "
                            f"{ln[:60]!r})")
        return (bt[4], _PLY_TYPES[bt[2]], _PLY_TYPES[bt[3]])
    if len(bt) == 3 and bt[1] in _PLY_TYPES:
        return (bt[2], _PLY_TYPES[bt[1]])
    raise MeshError(src, f"unparsable PLY property on header line {n}: {ln[:60]!r}")


def _check_ply_size(elements, min_item, have, src):
    need = sum(e.count * min_item[e.name] for e in elements if e.props)
    declared = ", ".join(f"{e.count} {e.name.decode('latin-1')}" for e in elements)
    check_size(src, declared, need, have)


def _ply_binary(body: memoryview, elements, endian: str, src: str) -> dict:
    out, off = {}, 0
    for e in elements:
        if not e.props or e.count == 0:
            out[e.name] = _empty(e)
            continue
        if not e.has_lists:
            dt = np.dtype([(f"p{i}", endian + p[1]) for i, p in enumerate(e.props)])
            arr = _frombuffer(body, dt, e.count, off, e, src)
            out[e.name] = {p[0]: arr[f"p{i}"] for i, p in enumerate(e.props)}
            off += dt.itemsize * e.count
            continue
        res = _ply_binary_uniform(body, e, endian, off)
        if res is None:
            res = _ply_binary_walk(body, e, endian, off, src)
        out[e.name], off = res
    return out


def _frombuffer(body, dt, count, off, e, src):
    if off + dt.itemsize * count > len(body):
        raise MeshError(src, f"truncated PLY: the file ends inside element "
                        f"'{e.name.decode('latin-1')}'")
    return np.frombuffer(body, dtype=dt, count=count, offset=off)


def _ply_binary_uniform(body, e, endian, off):
    """Fast path: every list of the element has as many items as in its first record."""
    fields, pos = [], off
    for i, p in enumerate(e.props):
        if len(p) == 2:
            fields.append((f"p{i}", endian + p[1]))
            pos += np.dtype(p[1]).itemsize
            continue
        csize = np.dtype(p[1]).itemsize
        if pos + csize > len(body):
            return None
        k = int(np.frombuffer(body, endian + p[1], 1, pos)[0])
        if k < 0 or k > 1 << 16:
            return None
        fields.append((f"c{i}", endian + p[1]))
        fields.append((f"p{i}", endian + p[2], (k,)) if k else (f"p{i}", endian + p[2], (0,)))
        pos += csize + k * np.dtype(p[2]).itemsize
    dt = np.dtype(fields)
    if dt.itemsize == 0 or off + dt.itemsize * e.count > len(body):
        return None
    arr = np.frombuffer(body, dtype=dt, count=e.count, offset=off)
    vals = {}
    for i, p in enumerate(e.props):
        if len(p) == 2:
            vals[p[0]] = arr[f"p{i}"]
            continue
        k = arr.dtype[f"p{i}"].shape[0] if arr.dtype[f"p{i}"].shape else 0
        if not np.all(arr[f"c{i}"] == k):
            return None
        vals[p[0]] = (arr[f"p{i}"].reshape(-1), np.full(e.count, k, np.int64))
    return vals, off + dt.itemsize * e.count


def _ply_binary_walk(body, e, endian, off, src):
    """General path: records of varying length, read one by one (polygon soups)."""
    n_body = len(body)
    fixed = [(np.dtype(p[1]).itemsize if len(p) == 2 else None) for p in e.props]
    count_fmt = {p[0]: endian + {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i",
                                 "u4": "I"}[p[1]] for p in e.props if len(p) == 3}
    starts = {p[0]: [] for p in e.props}
    counts = {p[0]: [] for p in e.props if len(p) == 3}
    buf = body.obj if isinstance(body, memoryview) else body
    base = len(buf) - n_body  # body is a suffix view of the file bytes
    pos = off
    for _ in range(e.count):
        for p, size in zip(e.props, fixed):
            if size is not None:
                starts[p[0]].append(pos)
                pos += size
                continue
            if pos + struct.calcsize(count_fmt[p[0]]) > n_body:
                raise MeshError(src, f"truncated PLY: the file ends inside element "
                                f"'{e.name.decode('latin-1')}'")
            (k,) = struct.unpack_from(count_fmt[p[0]], buf, base + pos)
            if k < 0:
                raise MeshError(src, f"PLY list with negative length {k}")
            pos += struct.calcsize(count_fmt[p[0]])
            starts[p[0]].append(pos)
            counts[p[0]].append(k)
            pos += k * np.dtype(p[2]).itemsize
        if pos > n_body:
            raise MeshError(src, f"truncated PLY: the file ends inside element "
                            f"'{e.name.decode('latin-1')}'")
    raw = np.frombuffer(body, np.uint8)
    vals = {}
    for p in e.props:
        st = np.array(starts[p[0]], np.int64)
        if len(p) == 2:
            size = np.dtype(p[1]).itemsize
            vals[p[0]] = raw[st[:, None] + np.arange(size)].copy().view(endian + p[1]).ravel()
            continue
        ks = np.array(counts[p[0]], np.int64)
        isize = np.dtype(p[2]).itemsize
        # byte offsets of every list item, in record order
        item_start = np.repeat(st, ks) + isize * (
            np.arange(int(ks.sum())) - np.repeat(np.cumsum(ks) - ks, ks))
        items = raw[item_start[:, None] + np.arange(isize)].copy().view(endian + p[2]).ravel()
        vals[p[0]] = (items, ks)
    return vals, pos


def _ply_ascii(body: bytes, elements, src: str, first_line: int, warnings: list) -> dict:
    if b"\x00" in body:
        raise MeshError(src, "unparsable content: binary data inside an ascii PLY file")
    tokens = body.split()

    def line(token: int) -> int:  # for messages only
        return line_of_token(body, token, first_line)

    out, pos, failure = {}, 0, None
    try:
        for e in elements:
            if not e.props or e.count == 0:
                out[e.name] = _empty(e)
                continue
            res = _ply_ascii_uniform(tokens, e, pos, src, line)
            if res is None:  # lists of different lengths (mixed polygon sizes): record by record
                res = _ply_ascii_walk(tokens, e, pos, src, line)
            out[e.name], pos = res
    except MeshError as err:
        failure = err
    if failure is None and pos == len(tokens):
        return out
    # Some writers put values the header does not declare at the end of a record's line
    # (VCGLIB's texture numbers): then the token stream fails, or ends with values left over.
    # Read one record per line, as trimesh does, if that fits.
    by_line = _ply_ascii_lines(body, elements, first_line)
    if by_line is not None and by_line[1]:
        out, extra = by_line
        warnings.append(f"{extra} PLY records have more values on their line than the header "
                        "declares; read one record per line, the extra values ignored")
        return out
    if failure is not None:
        raise failure
    warnings.append(f"{len(tokens) - pos} values after the last PLY element ignored")
    return out


def _empty(e) -> dict:
    return {p[0]: (np.zeros(0, np.int64), np.zeros(0, np.int64)) if len(p) == 3 else np.zeros(0)
            for p in e.props}


def _ply_ascii_lines(body: bytes, elements, first_line: int):
    """The ASCII body read one record per line, ignoring values after a record on its line:
    ``(values, number of lines with extra values)``, or None if the lines do not fit."""
    lines = [ln.split() for ln in body.split(b"\n") if ln.strip()]
    out, i, extra = {}, 0, 0
    for e in elements:
        if not e.props or e.count == 0:
            out[e.name] = _empty(e)
            continue
        if i + e.count > len(lines):
            return None
        cols = {p[0]: [] for p in e.props}
        counts = {p[0]: [] for p in e.props if len(p) == 3}
        for t in lines[i:i + e.count]:
            pos = 0
            for p in e.props:
                if len(p) == 2:
                    if pos >= len(t):
                        return None
                    cols[p[0]].append(t[pos])
                    pos += 1
                    continue
                if pos >= len(t) or not is_int(t[pos]) or int(t[pos]) < 0:
                    return None
                k = int(t[pos])
                if pos + 1 + k > len(t):
                    return None
                cols[p[0]].extend(t[pos + 1:pos + 1 + k])
                counts[p[0]].append(k)
                pos += 1 + k
            extra += pos < len(t)
        i += e.count
        vals = {}
        for p in e.props:
            if not all(map(is_float, cols[p[0]])):
                return None
            v = np.array(list(map(float, cols[p[0]])), np.float64)
            vals[p[0]] = v if len(p) == 2 else (v, np.array(counts[p[0]], np.int64))
        out[e.name] = vals
    return out, extra


def _ply_ascii_uniform(tokens, e, pos, src, line):
    """Fast path: every list of the element has as many items as in its first record (else
    None, and the caller walks the records)."""
    layout, width = [], 0  # (prop, column of count or None, first column, k)
    for p in e.props:
        if len(p) == 2:
            layout.append((p, None, width, 1))
            width += 1
            continue
        if pos + width >= len(tokens) or not is_int(tokens[pos + width]):
            return None
        k = int(tokens[pos + width])
        if k < 0 or k > 1 << 16:
            return None
        layout.append((p, width, width + 1, k))
        width += 1 + k
    if pos + width * e.count > len(tokens):
        return None
    what = f"PLY {e.name.decode('latin-1')}"
    table = floats(tokens[pos:pos + width * e.count], src, what,
                   lambda i: f" on line {line(pos + i)}").reshape(e.count, width)
    vals = {}
    for p, ccol, first, k in layout:
        if ccol is None:
            vals[p[0]] = table[:, first]
            continue
        if not np.all(table[:, ccol] == k):
            return None
        vals[p[0]] = (table[:, first:first + k].ravel(), np.full(e.count, k, np.int64))
    return vals, pos + width * e.count


def _ply_ascii_walk(tokens, e, pos, src, line):
    n, start = len(tokens), pos
    name = e.name.decode("latin-1")
    cols = {p[0]: [] for p in e.props}
    counts = {p[0]: [] for p in e.props if len(p) == 3}
    for r in range(e.count):
        for p in e.props:
            if pos >= n:
                raise MeshError(src, f"truncated PLY: the file ends inside element '{name}' "
                                f"(record {r} of {e.count})")
            if len(p) == 2:
                cols[p[0]].append(tokens[pos])
                pos += 1
                continue
            if not is_int(tokens[pos]) or int(tokens[pos]) < 0:
                raise MeshError(src, f"unparsable PLY list length {tokens[pos][:40]!r} on line "
                                f"{line(pos)}")
            k = int(tokens[pos])
            if pos + 1 + k > n:
                raise MeshError(src, f"truncated PLY: the file ends inside element '{name}' "
                                f"(record {r} of {e.count}, line {line(pos)})")
            cols[p[0]].extend(tokens[pos + 1:pos + 1 + k])
            counts[p[0]].append(k)
            pos += 1 + k
    what = f"PLY {name}"
    vals = {}
    for p in e.props:
        def where(i, key=p[0]):
            return f" on line {line(_token_of(tokens, e, start, key, i))}"

        v = floats(cols[p[0]], src, what, where)
        vals[p[0]] = v if len(p) == 2 else (v, np.array(counts[p[0]], np.int64))
    return vals, pos


def _token_of(tokens, e, pos, key, i) -> int:
    """The token index of value ``i`` of property ``key`` of element ``e`` starting at token
    ``pos`` (walks the records again: for an error message only)."""
    seen = 0
    for _ in range(e.count):
        for p in e.props:
            k = 1 if len(p) == 2 else int(tokens[pos])
            first = pos if len(p) == 2 else pos + 1
            if p[0] == key and i < seen + k:
                return first + i - seen
            if p[0] == key:
                seen += k
            pos = first + k
    return pos
