"""OFF reader (ASCII OFF, COFF, NOFF, STOFF; binary and 4D variants are refused by name): header,
counts checked against the file size, vectorised vertex and face tables."""
from __future__ import annotations

import re

import numpy as np

from ..core.errors import MeshError
from ._parsing import (
    HEADER_SCAN,
    Parsed,
    check_size,
    floats,
    gather,
    ints,
    is_int,
    ranges,
    text_lines,
    tokens_per_line,
)


def parse(data: bytes, src: str, ext: str) -> Parsed:
    data = data.lstrip(b"\xef\xbb\xbf")
    head = data[:HEADER_SCAN]
    # Header: keyword, then "nv nf [ne]" on the same line or the next non-comment line.
    pos, counts, keyword = 0, None, None
    while pos < len(head) and counts is None:
        end = head.find(b"\n", pos)
        end = len(head) if end < 0 else end
        line = head[pos:end].split(b"#", 1)[0].split()
        pos = end + 1
        if not line:
            continue
        if keyword is None:
            keyword, line = line[0], line[1:]
            if b"BINARY" in line or keyword.endswith(b"BINARY"):
                raise MeshError(src, "binary OFF is not supported (save it as ascii OFF, PLY or "
                                "STL)")
            if b"4OFF" in keyword or b"nOFF" in keyword:
                raise MeshError(src, f"OFF variant {keyword.decode('latin-1')!r} (not 3D) is not "
                                "supported")
            if not line:
                continue
        counts = line
    if counts is None:
        raise MeshError(src, "truncated OFF: the header has no vertex and face counts")
    if len(counts) < 2:
        raise MeshError(src, "unparsable OFF header: expected 'vertices faces edges' counts, got "
                        f"{b' '.join(counts)[:60]!r}")
    nv, nf = (int(c) if is_int(c) else None for c in counts[:2])
    if nv is None or nf is None:
        raise MeshError(src, "unparsable OFF header: the counts "
                        f"{b' '.join(counts[:3])[:60]!r} are not integers")
    if nv < 0 or nf < 0:
        raise MeshError(src, f"OFF header declares negative counts ({nv} vertices, {nf} faces)")
    body = data[pos:]
    # Each vertex needs >= 3 tokens, each face >= 1 (its count), each token >= 2 bytes with
    # its separator (the very last may lack one).
    check_size(src, f"{nv} vertices and {nf} faces", 2 * (3 * nv + nf) - 1, len(body))
    lines = text_lines(body, src, "OFF")
    if b"#" in body:
        lines = [ln.split(b"#", 1)[0] for ln in lines]
        lines = [ln for ln in lines if ln.strip()]
    else:
        while lines and not lines[-1].strip():
            lines.pop()
        if re.search(rb"(^|\n)[ \t\r\x0b\x0c]*\n", body.rstrip()):  # blank lines inside
            lines = [ln for ln in lines if ln.strip()]
    if len(lines) < nv:
        raise MeshError(src, f"truncated OFF: the header declares {nv} vertices but the file "
                        f"has {len(lines)} vertex lines")
    if len(lines) < nv + nf:
        raise MeshError(src, f"truncated OFF: the header declares {nf} faces but the file ends "
                        f"after {len(lines) - nv}")
    vertices = _off_vertices(lines[:nv], src)
    corners, sizes = _off_faces(lines[nv:nv + nf], src)
    warnings = []
    if len(lines) > nv + nf:
        warnings.append(f"{len(lines) - nv - nf} lines after the last declared face ignored")
    return Parsed(vertices, corners, sizes, "off", warnings)


def _off_vertices(lines: list[bytes], src: str) -> np.ndarray:
    nv = len(lines)
    if nv == 0:
        return np.zeros((0, 3))
    block = b"\n".join(lines)
    tokens = block.split()
    counts = tokens_per_line(block)
    short = np.flatnonzero(counts < 3)
    if short.size:
        i = int(short[0])
        raise MeshError(src, f"OFF vertex {i} has {int(counts[i])} coordinates, expected 3"
                        + (" (truncated file?)" if i == nv - 1 else ""))
    if (counts == counts[0]).all():  # x y z [colour / normal ...], the same on every line
        return floats(tokens, src, "OFF vertex").reshape(nv, int(counts[0]))[:, :3].copy()
    starts = np.cumsum(counts) - counts
    idx = (starts[:, None] + np.arange(3)).ravel()
    return floats(gather(tokens, idx), src, "OFF vertex").reshape(nv, 3)


def _off_faces(lines: list[bytes], src: str) -> tuple[np.ndarray, np.ndarray]:
    nf = len(lines)
    if nf == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    block = b"\n".join(lines)
    tokens = block.split()
    counts = tokens_per_line(block)
    if (counts == 4).all() and all(t == b"3" for t in tokens[::4]):  # triangles, no extras
        table = ints(tokens, src, "OFF face").reshape(nf, 4)
        return table[:, 1:].ravel(), np.full(nf, 3, np.int64)
    starts = np.cumsum(counts) - counts
    ks = ints(gather(tokens, starts), src, "OFF face vertex count")
    bad = np.flatnonzero((ks < 0) | (counts < ks + 1))
    if bad.size:
        i = int(bad[0])
        raise MeshError(src, f"OFF face {i} declares {int(ks[i])} vertices but lists "
                        f"{int(counts[i]) - 1}" + (" (truncated file?)" if i == nf - 1 else ""))
    # anything after the indices on a face line is a face colour: ignored
    corners = ints(gather(tokens, ranges(starts + 1, ks)), src, "OFF face")
    return corners, ks
