"""OFF reader (ASCII OFF, COFF, NOFF, STOFF; binary and 4D variants are refused by name): header,
counts checked against the file size, vectorised vertex and face tables.

Tolerated (docs/SPEC.md §4): counts on the keyword line, also glued to it (``OFF8 6 12``);
comments and blank lines anywhere; leading whitespace; a record (a vertex's x y z, a face's
count and indices) wrapped over several lines, as long as the wrapped record ends where its last
line ends (libigl reads such faces); values after x y z on a vertex line and after the indices on
a face line (colours, normals) are ignored.
"""
from __future__ import annotations

import re

import numpy as np

from ..core.errors import MeshError
from ._parsing import (
    HEADER_SCAN,
    LineMap,
    Parsed,
    check_size,
    floats,
    gather,
    ints,
    is_int,
    ranges,
    text_lines,
    tokens_per_line,
    with_lf,
)

#: The header keyword, optionally followed by the counts without a space (``OFF8 6 12``).
KEYWORD = re.compile(rb"((?:ST)?C?N?4?n?OFF(?:BINARY)?)(\d*)")


def parse(data: bytes, src: str, ext: str) -> Parsed:
    data = with_lf(data.lstrip(b"\xef\xbb\xbf"))  # lines may end in CR alone
    head = data[:HEADER_SCAN]
    # Header: keyword, then "nv nf [ne]" on the same line or the next non-comment line.
    pos, lineno, counts, keyword = 0, 0, None, None
    while pos < len(head) and counts is None:
        end = head.find(b"\n", pos)
        end = len(head) if end < 0 else end
        line = head[pos:end].split(b"#", 1)[0].split()
        pos = end + 1
        lineno += 1
        if not line:
            continue
        if keyword is None:
            m = KEYWORD.fullmatch(line[0])
            if m is None:
                raise MeshError(src, f"unparsable OFF header on line {lineno}: expected the "
                                f"keyword OFF, got {line[0][:40]!r}")
            keyword, line = m.group(1), ([m.group(2)] if m.group(2) else []) + line[1:]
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
        raise MeshError(src, f"unparsable OFF header on line {lineno}: expected 'vertices faces "
                        f"edges' counts, got {b' '.join(counts)[:60]!r}")
    nv, nf = (int(c) if is_int(c) else None for c in counts[:2])
    if nv is None or nf is None:
        raise MeshError(src, f"unparsable OFF header on line {lineno}: the counts "
                        f"{b' '.join(counts[:3])[:60]!r} are not integers")
    if nv < 0 or nf < 0:
        raise MeshError(src, f"OFF header declares negative counts ({nv} vertices, {nf} faces)")
    body = data[pos:]
    # Each vertex needs >= 3 tokens, each face >= 1 (its count), each token >= 2 bytes with
    # its separator (the very last may lack one).
    check_size(src, f"{nv} vertices and {nf} faces", 2 * (3 * nv + nf) - 1, len(body))
    lines, numbers = _content_lines(body, src, first=lineno + 1)
    if len(lines) < nv:
        raise MeshError(src, f"truncated OFF: the header declares {nv} vertices but the file "
                        f"has {len(lines)} vertex lines")
    vertices, used = _off_vertices(lines, numbers, nv, src)
    if len(lines) - used < nf:
        raise MeshError(src, f"truncated OFF: the header declares {nf} faces but the file ends "
                        f"after {len(lines) - used}")
    corners, sizes, used_f = _off_faces(lines[used:], numbers[used:], nf, src)
    warnings = []
    rest = len(lines) - used - used_f
    if rest > 0:
        warnings.append(f"{rest} lines after the last declared face ignored")
    return Parsed(vertices, corners, sizes, "off", warnings)


def _content_lines(body: bytes, src: str, first: int) -> tuple[list[bytes], np.ndarray]:
    """The body's lines without comments and blank lines, and their file line numbers."""
    lines = text_lines(body, src, "OFF")
    numbers = None
    if b"#" in body:
        lines = [ln.split(b"#", 1)[0] for ln in lines]
        keep = [i for i, ln in enumerate(lines) if ln.strip()]
    else:
        while lines and not lines[-1].strip():
            lines.pop()
        keep = None
        if re.search(rb"(^|\n)[ \t\r\x0b\x0c]*\n", body.rstrip()):  # blank lines inside
            keep = [i for i, ln in enumerate(lines) if ln.strip()]
    if keep is not None:
        lines = [lines[i] for i in keep]
        numbers = np.asarray(keep, np.int64) + first
    else:
        numbers = np.arange(first, first + len(lines), dtype=np.int64)
    return lines, numbers


def _off_vertices(lines: list[bytes], numbers: np.ndarray, nv: int,
                  src: str) -> tuple[np.ndarray, int]:
    """The vertex table and the number of lines it took."""
    if nv == 0:
        return np.zeros((0, 3)), 0
    block = b"\n".join(lines[:nv])
    counts = tokens_per_line(block)
    if (counts >= 3).all():
        tokens = block.split()
        where = LineMap(counts, numbers[:nv])
        if (counts == counts[0]).all():  # x y z [colour / normal ...], the same on every line
            return floats(tokens, src, "OFF vertex", where.at()).reshape(
                nv, int(counts[0]))[:, :3].copy(), nv
        starts = np.cumsum(counts) - counts
        idx = (starts[:, None] + np.arange(3)).ravel()
        return floats(gather(tokens, idx), src, "OFF vertex", where.at(idx)).reshape(nv, 3), nv
    records, used = _wrapped_records(lines, numbers, nv, lambda t: 3, src, "vertex")
    rows = [r[0][:3] for r in records]
    where = LineMap(np.full(nv, 3), [r[1] for r in records])
    flat = [t for r in rows for t in r]
    return floats(flat, src, "OFF vertex", where.at()).reshape(nv, 3), used


def _off_faces(lines: list[bytes], numbers: np.ndarray, nf: int,
               src: str) -> tuple[np.ndarray, np.ndarray, int]:
    """Flat corners, corners per face, and the number of lines the faces took."""
    if nf == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), 0
    block = b"\n".join(lines[:nf])
    tokens = block.split()
    counts = tokens_per_line(block)
    where = LineMap(counts, numbers[:nf])
    if (counts == 4).all() and all(t == b"3" for t in tokens[::4]):  # triangles, no extras
        table = ints(tokens, src, "OFF face", where.at()).reshape(nf, 4)
        return table[:, 1:].ravel(), np.full(nf, 3, np.int64), nf
    starts = np.cumsum(counts) - counts
    ks = ints(gather(tokens, starts), src, "OFF face vertex count", where.at(starts))
    if (ks >= 0).all() and (counts >= ks + 1).all():
        # anything after the indices on a face line is a face colour: ignored
        idx = ranges(starts + 1, ks)
        return ints(gather(tokens, idx), src, "OFF face", where.at(idx)), ks, nf
    bad = int(np.flatnonzero((ks < 0) | (counts < ks + 1))[0])
    if ks[bad] < 0:
        raise MeshError(src, f"OFF face {bad} on line {int(numbers[bad])} declares {int(ks[bad])} "
                        "vertices")

    def need(first_tokens: list) -> int:
        if not is_int(first_tokens[0]) or int(first_tokens[0]) < 0:
            raise MeshError(src, f"unparsable OFF face vertex count {first_tokens[0][:40]!r}")
        return 1 + int(first_tokens[0])

    records, used = _wrapped_records(lines, numbers, nf, need, src, "face")
    sizes = np.array([need(r[0]) - 1 for r in records], np.int64)
    flat = [t for r, k in zip(records, sizes) for t in r[0][1:1 + k]]
    where = LineMap(sizes, [r[1] for r in records])
    return ints(flat, src, "OFF face", where.at()), sizes, used


def _wrapped_records(lines, numbers, n, need, src, what) -> tuple[list, int]:
    """``n`` records, each from one line or, when a line holds fewer tokens than the record
    needs (``need(tokens)``), from as many following lines as complete it exactly.

    Returns ``[(tokens, line number), ...]`` and the number of lines used.
    """
    out, i, total = [], 0, len(lines)
    while len(out) < n:
        if i >= total:
            plural = "vertices" if what == "vertex" else "faces"
            raise MeshError(src, f"truncated OFF: the header declares {n} {plural} but the file "
                            f"ends after {len(out)}")
        tokens = lines[i].split()
        start, i = i, i + 1
        k = need(tokens)
        own = len(tokens)
        while len(tokens) < k and i < total:
            tokens = tokens + lines[i].split()
            i += 1
        if len(tokens) < k or (i - start > 1 and len(tokens) != k):
            where = f"OFF {what} {len(out)} on line {int(numbers[start])}"
            said = (f"{where} has {own} coordinates, expected 3" if what == "vertex" else
                    f"{where} declares {k - 1} vertices but lists {own - 1}")
            raise MeshError(src, said + (" (truncated file?)" if len(tokens) < k else ""))
        out.append((tokens, int(numbers[start])))
    return out, i
