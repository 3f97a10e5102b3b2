"""``%.17g`` text of float64 tables, compiled: the CSV writer's formatter (docs/SPEC.md §5).

Python's ``'%.17g' % x`` costs ~0.3 µs a value and holds the GIL: a DEP100 CSV of FAUST (6890 x
104 values) took 0.19 s of a ``dep compute`` on one core. This kernel writes the same characters
on all cores: 17 significant digits correctly rounded (half to even, as C's printf and Python's
``%`` do: the exact binary value times a power of ten in 128-bit integer arithmetic), then the
``%g`` layout — fixed for decimal exponents -4 to 16, else ``d.ddde-XX`` — without trailing
zeros. Values it does not handle (magnitudes below 1e-11 or from 1e17 up, subnormals) mark their
row, and the caller formats those rows with Python's ``%``; zeros, infinities and NaN it writes.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

#: the widest cell: sign, 17 digits, point, 'e-11', comma or newline
CELL = 24

_POW5 = np.array([5**k for k in range(28)], dtype=np.uint64)  # 5^27 < 2^63


@njit(cache=True, nogil=True, inline="always")
def _mul128(a, b):
    """The 128-bit product of two uint64: (high, low)."""
    m = np.uint64(0xFFFFFFFF)
    s32 = np.uint64(32)
    a0 = a & m
    a1 = a >> s32
    b0 = b & m
    b1 = b >> s32
    p0 = a0 * b0
    p1 = a0 * b1
    p2 = a1 * b0
    p3 = a1 * b1
    mid = (p0 >> s32) + (p1 & m) + (p2 & m)
    lo = (p0 & m) | ((mid & m) << s32)
    hi = p3 + (p1 >> s32) + (p2 >> s32) + (mid >> s32)
    return hi, lo


@njit(cache=True, nogil=True)
def _scaled(mant, e2, s, pow5):
    """round(mant * 2^e2 * 10^s) to an integer, half to even; 0 <= s <= 27. Returns
    (value, ok); not ok if it would not fit 64 bits."""
    one = np.uint64(1)
    zero = np.uint64(0)
    hi, lo = _mul128(mant, pow5[s])  # mant * 5^s; the 2^s joins the binary exponent
    shift = e2 + s
    if shift >= 0:  # an integer already
        if hi != zero or shift >= 64 or (shift > 0 and (lo >> np.uint64(64 - shift)) != zero):
            return zero, False
        return lo << np.uint64(shift), True
    t = -shift
    if t >= 128:
        return zero, True  # below 2^-11 of a unit: rounds to 0 (never the wanted digits)
    if t < 64:
        ut = np.uint64(t)
        if (hi >> ut) != zero:
            return zero, False
        q = (hi << np.uint64(64 - t)) | (lo >> ut)
        r_hi = zero
        r_lo = lo & ((one << ut) - one)
        h_hi = zero
        h_lo = one << np.uint64(t - 1)
    elif t == 64:
        q = hi
        r_hi = zero
        r_lo = lo
        h_hi = zero
        h_lo = one << np.uint64(63)
    else:
        u = np.uint64(t - 64)
        q = hi >> u
        r_hi = hi & ((one << u) - one)
        r_lo = lo
        h_hi = one << np.uint64(t - 65)
        h_lo = zero
    above = r_hi > h_hi or (r_hi == h_hi and r_lo > h_lo)
    tie = r_hi == h_hi and r_lo == h_lo
    if above or (tie and (q & one) == one):
        q += one
    return q, True


@njit(cache=True, nogil=True)
def _put_int(out, k, v, tmp):
    """Write the decimal digits of the non-negative int64 v at out[k:] (``tmp``: 20 bytes of
    scratch); return the new k."""
    if v == 0:
        out[k] = 48
        return k + 1
    m = 0
    while v > 0:
        tmp[m] = 48 + v % 10
        v //= 10
        m += 1
    for a in range(m):
        out[k + a] = tmp[m - 1 - a]
    return k + m


@njit(cache=True, nogil=True)
def _put_g17(out, k, x, bits, pow5, dg):
    """Write ``'%.17g' % x`` at out[k:] (``dg``: 17 bytes of scratch); return (new k, ok).
    Not ok: the caller formats it."""
    expo = np.int64((bits >> np.uint64(52)) & np.uint64(0x7FF))
    frac = bits & np.uint64(0xFFFFFFFFFFFFF)
    neg = (bits >> np.uint64(63)) == np.uint64(1)
    if expo == 0x7FF:  # 'nan' whatever its sign; 'inf', '-inf'
        if frac != np.uint64(0):
            out[k] = 110
            out[k + 1] = 97
            out[k + 2] = 110
            return k + 3, True
        if neg:
            out[k] = 45
            k += 1
        out[k] = 105
        out[k + 1] = 110
        out[k + 2] = 102
        return k + 3, True
    if expo == 0:
        if frac != np.uint64(0):
            return k, False  # subnormal
        if neg:
            out[k] = 45
            k += 1
        out[k] = 48
        return k + 1, True
    ax = abs(x)
    if ax < 1e-11 or ax >= 1e17:
        return k, False
    mant = frac | (np.uint64(1) << np.uint64(52))
    e2 = expo - 1075
    dexp = np.int64(np.floor(np.log10(ax)))
    d = np.uint64(0)
    found = False
    for _ in range(4):  # the log's exponent may be one off; rounding up may carry into 10^17
        s = 16 - dexp
        if s < 0 or s > 27:
            return k, False
        d, ok = _scaled(mant, e2, s, pow5)
        if not ok:
            return k, False
        if d < np.uint64(10**16):
            dexp -= 1
        elif d >= np.uint64(10**17):
            dexp += 1
        else:
            found = True
            break
    if not found:
        return k, False
    top = np.int64(d // np.uint64(100000000))  # two int64 halves of 9 and 8 digits
    low = np.int64(d % np.uint64(100000000))
    for a in range(16, 8, -1):
        dg[a] = 48 + low % 10
        low //= 10
    for a in range(8, -1, -1):
        dg[a] = 48 + top % 10
        top //= 10
    nd = 17
    while nd > 1 and dg[nd - 1] == 48:
        nd -= 1
    if neg:
        out[k] = 45
        k += 1
    if dexp < -4:  # d.ddde-XX (dexp is -5 to -11 here)
        out[k] = dg[0]
        k += 1
        if nd > 1:
            out[k] = 46
            k += 1
            for a in range(1, nd):
                out[k] = dg[a]
                k += 1
        out[k] = 101
        out[k + 1] = 45
        e = -dexp
        out[k + 2] = 48 + e // 10
        out[k + 3] = 48 + e % 10
        return k + 4, True
    if dexp >= 0:
        for a in range(dexp + 1):  # every integer digit, zeros included
            out[k] = dg[a]
            k += 1
        if nd > dexp + 1:
            out[k] = 46
            k += 1
            for a in range(dexp + 1, nd):
                out[k] = dg[a]
                k += 1
        return k, True
    out[k] = 48  # 0.000ddd
    out[k + 1] = 46
    k += 2
    for _ in range(-dexp - 1):
        out[k] = 48
        k += 1
    for a in range(nd):
        out[k] = dg[a]
        k += 1
    return k, True


@njit(cache=True, nogil=True, parallel=True)
def _format_rows(data, bits, int_first, pow5, bad):
    """The text of the rows (cells joined by commas, each row ended by a newline) as ASCII
    bytes; bad[i] if some value of row i must be formatted by Python (its text is then
    partial). Each row is written into a scratch row of its own, then all are packed."""
    n, m = data.shape
    buf = np.empty((n, CELL * m + 1), dtype=np.uint8)
    lengths = np.empty(n, dtype=np.int64)
    for i in prange(n):
        row = buf[i]
        scratch = np.empty(20, dtype=np.uint8)
        k = 0
        ok_row = True
        for j in range(m):
            if j > 0:
                row[k] = 44
                k += 1
            x = data[i, j]
            if j == 0 and int_first:
                if not (x >= 0.0 and x < 9e15 and x == np.floor(x)):
                    ok_row = False
                    break
                k = _put_int(row, k, np.int64(x), scratch)
            else:
                k, ok = _put_g17(row, k, x, bits[i, j], pow5, scratch)
                if not ok:
                    ok_row = False
                    break
        row[k] = 10
        lengths[i] = k + 1
        bad[i] = not ok_row
    starts = np.empty(n, dtype=np.int64)
    total = 0
    for i in range(n):
        starts[i] = total
        total += lengths[i]
    out = np.empty(total, dtype=np.uint8)
    for i in prange(n):
        s = starts[i]
        row = buf[i]
        for a in range(lengths[i]):
            out[s + a] = row[a]
    return out


def format_table(data: np.ndarray, int_first: bool, row_format: str) -> bytes:
    """The CSV lines of the rows of ``data`` (float64, 2-D), ASCII: exactly ``row_format % row``
    for each row (``row_format``: ``'%d,%.17g,...\\n'`` or all ``%.17g``), joined."""
    data = np.ascontiguousarray(data, dtype=np.float64)
    n = data.shape[0]
    if n == 0:
        return b""
    bad = np.empty(n, dtype=np.bool_)
    text = _format_rows(data, data.view(np.uint64), bool(int_first), _POW5, bad).tobytes()
    if not bad.any():
        return text
    lines = text.split(b"\n")  # the rare rows Python formats, in place of theirs
    return b"".join((row_format % tuple(data[i].tolist())).encode("ascii") if bad[i]
                    else lines[i] + b"\n" for i in range(n))
