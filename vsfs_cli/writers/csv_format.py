"""Fixed-point CSV text for numeric columns, built with integer numpy operations.

A value with d decimals is n = rint(v * 10**d) as int64, written as its integer part, "." and d
fraction digits ("-" only when n < 0, so nothing is ever written as "-0.000000"). Integer columns
(d = 0) are written exactly. NaN is `nan`, infinities `inf`/`-inf`; finite floats with |v| >= 1e12
(1e14 with 4: beyond the int64 path) are formatted by Python, f"{v:.{d}f}".

How: per chunk of rows every field is a few 4-byte words, each gathered from a 10000-entry table of
4-digit groups (digits, or digits with the leading zeros as 0 bytes, or "." and 3 digits, ...). The
words of a chunk form a (rows, words) uint32 matrix whose 0 bytes are blanks: dropping them with one
boolean compress leaves the chunk's text. numpy releases the GIL in all of this, so chunks are
formatted on a 2-thread pool.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

# |v| from 10**(18 - decimals) on (1e12 with 6 decimals) is formatted by Python: v * 10**decimals
# must stay within int64 (9.2e18)
_INT_DIGITS = 18
_CHUNK_ROWS = 4096  # rows per chunk: its ~1.5 MB word matrix stays in cache
_IN_FLIGHT = 8  # chunks formatted ahead of the consumer (bounds memory on long logs)
_G = 10_000  # entries per table: one 4-digit group


def _words(chars: np.ndarray) -> np.ndarray:
    """(n, 4) byte values -> n uint32 words holding those bytes in memory order."""
    return np.ascontiguousarray(chars, dtype=np.uint8).view(np.uint32).ravel()


_X = np.arange(_G)
_DIG = np.stack([_X // 1000 % 10, _X // 100 % 10, _X // 10 % 10, _X % 10], axis=1) + ord("0")
_SHOWN = np.arange(4) >= 4 - (1 + (_X >= 10) + (_X >= 100) + (_X >= 1000))[:, None]
_FULL = _words(_DIG)  # "0042"
_UNIT = _words(np.where(_SHOWN, _DIG, 0))  # "  42", 0 as "   0": the units word with nothing above
_TOP = _UNIT.copy()
_TOP[0] = 0  # a higher word with nothing above: "  42", 0 as blanks
# "- 42"-style units words for negatives below 1000 (no room for the sign in "1234")
_SIGN_AT = np.roll(_SHOWN, -1, axis=1) & ~_SHOWN
_UNIT_NEG = _words(np.where(_SIGN_AT, ord("-"), np.where(_SHOWN, _DIG, 0)))
# units word, indexed by group + _G * inline sign + 2 * _G * (digits above)
_UNITS = np.concatenate([_UNIT, _UNIT_NEG, _FULL])
_HIGHER = np.concatenate([_TOP, _FULL])  # indexed by group + _G * (digits above)
_DOT3 = _words(np.concatenate([np.full((_G, 1), ord(".")), _DIG[:, 1:]], axis=1))  # ".042"


def _tail_table(m: int, sep: bytes) -> np.ndarray:
    """The field's last word: the last m (0-3) digits of x, then the separator."""
    chars = np.zeros((10**m, 4), dtype=np.uint8)
    chars[:, :m] = _DIG[: 10**m, 4 - m :]
    chars[:, m] = sep[0]
    return _words(chars)


_TAILS = {(m, sep): _tail_table(m, sep) for m in range(4) for sep in (b",", b"\n")}


def _small_table(sep: bytes) -> np.ndarray:
    """A whole field in one word for integers 0-999 (the 0/1 flags): " 1,"."""
    chars = np.zeros((1000, 4), dtype=np.uint8)
    chars[:, :3] = np.where(_SHOWN, _DIG, 0)[:1000, 1:]
    chars[:, 3] = sep[0]
    return _words(chars)


_SMALL = {sep: _small_table(sep) for sep in (b",", b"\n")}


def format_rows(columns: Sequence[tuple[np.ndarray, int]]) -> Iterator[np.ndarray]:
    """CSV lines (no header) of equally long columns, as uint8 arrays in row order, chunk by chunk.

    Each column is (values, decimals), decimals 0 or at least 3 (the fraction's first word is "."
    and 3 digits): floats are rounded to that many decimals; integers are exact, in units of
    10**-decimals (time_s from integer nanoseconds)."""
    for values, decimals in columns:
        assert values.dtype.kind in "if", values.dtype
        assert decimals == 0 or decimals >= 3, decimals
    n = len(columns[0][0]) if columns else 0
    starts = list(range(0, n, _CHUNK_ROWS))

    def render(start: int) -> np.ndarray:
        return format_chunk([(v[start : start + _CHUNK_ROWS], d) for v, d in columns])

    if len(starts) <= 1:
        yield from map(render, starts)
        return
    with ThreadPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        pending = [pool.submit(render, s) for s in starts[:_IN_FLIGHT]]
        for s in starts[_IN_FLIGHT:]:
            yield pending.pop(0).result()
            pending.append(pool.submit(render, s))
        for fut in pending:
            yield fut.result()


def format_chunk(columns: Sequence[tuple[np.ndarray, int]]) -> np.ndarray:
    """The text of one chunk of rows: every field's words side by side, blanks (0 bytes) dropped.

    Columns of one dtype and precision are formatted together as one 2-D array: a few numpy calls
    per group instead of per column (at a few thousand rows a chunk the calls' overhead counts)."""
    last = len(columns) - 1
    groups: dict[tuple[str, int, bool], list[int]] = {}
    for i, (values, decimals) in enumerate(columns):
        groups.setdefault((values.dtype.str, decimals, i == last), []).append(i)
    width = [0] * len(columns)
    placed = []
    for (_, decimals, is_last), members in groups.items():
        words = _field(np.stack([columns[i][0] for i in members]), decimals, b"\n" if is_last else b",")
        for i in members:
            width[i] = len(words)
        placed.append((members, words))
    start = np.cumsum([0, *width])
    matrix = np.empty((len(columns[0][0]), int(start[-1])), dtype=np.uint32)
    for members, words in placed:
        first = start[members]
        for j, w in enumerate(words):
            matrix[:, first + j] = w.T if isinstance(w, np.ndarray) else w
    text = matrix.view(np.uint8)
    return np.asarray(text[text != 0])


def _field(values: np.ndarray, decimals: int, sep: bytes) -> list[np.ndarray | int]:
    """The words of fields of one precision (arrays shaped like values, or an int for a word that is
    the same in every field)."""
    special = _special(values, decimals)
    numeric = values if special is None else np.where(special, 0, values)
    # in place where possible: fresh temporaries cost page faults (~10 % of the time)
    if values.dtype.kind == "f":
        scaled = numeric * float(10**decimals)
        n = np.rint(scaled, out=scaled).astype(np.int64)
    else:
        n = numeric.astype(np.int64)  # a copy: changed in place below
    neg = n < 0
    u = np.abs(n, out=n)
    if decimals:
        q = u // 10**decimals  # (np.divmod is 4x slower than these 3 operations)
        f = np.subtract(u, q * 10**decimals, out=u)
        words = _integer_words(q, neg) + _fraction_words(f, decimals, sep)
    elif u.max(initial=0) < 1000 and not neg.any():
        words = [_SMALL[sep][u]]
    else:
        words = [*_integer_words(u, neg), int(_TAILS[0, sep][0])]
    if special is not None:
        words = _patch(words, values, special, decimals, sep)
    return words


def _special(values: np.ndarray, decimals: int) -> np.ndarray | None:
    """Where the int64 path cannot go: NaN, +-inf and large floats; INT64_MIN (no abs in int64)."""
    if values.dtype.kind == "f":
        large = float(10 ** (_INT_DIGITS - decimals))
        if values.max(initial=0.0) < large and values.min(initial=0.0) > -large:  # False if NaN
            return None
        return np.asarray(~(np.abs(values) < large))
    low = np.iinfo(np.int64).min
    return None if values.min(initial=0) > low else values == low


def _integer_words(q: np.ndarray, neg: np.ndarray) -> list[np.ndarray | int]:
    """Sign and integer digits: 4 digits a word, leading zeros blank, at least "0"."""
    top = int(q.max(initial=0))
    count = max(1, (len(str(top)) + 3) // 4)
    # the sign goes into the units word when there is room ("-999"), else into a word of its own
    own_sign = bool(top >= 1000 and np.any(neg & (q >= 1000)))
    groups: list[np.ndarray] = []
    rest = q
    for _ in range(count - 1):  # 4 digits at a time from the right: one division each
        above = rest // _G
        groups.append(rest - above * _G)
        rest = above
    groups.append(rest)
    words: list[np.ndarray | int] = []
    if own_sign:
        words.append(np.where(neg, np.uint32(ord("-")), np.uint32(0)))
    if count > 1:
        words.append(_TOP[groups[-1]])
    for k in range(count - 2, 0, -1):  # middle words: zeros shown when digits are above them
        words.append(_HIGHER[groups[k] + _G * (q >= 10 ** (4 * (k + 1)))])
    units = groups[0] if own_sign else np.add(groups[0], _G * neg)
    if count > 1:
        units += 2 * _G * (q >= _G)
    words.append(_UNITS[units])
    return words


def _fraction_words(f: np.ndarray, decimals: int, sep: bytes) -> list[np.ndarray | int]:
    """The "." and the decimals digits of f (0 <= f < 10**decimals; used up), then the separator."""
    rest = decimals - 3
    head = f // 10**rest
    words: list[np.ndarray | int] = [_DOT3[head]]
    f -= head * 10**rest
    while rest >= 4:
        rest -= 4
        group = f // 10**rest
        words.append(_FULL[group])
        f -= group * 10**rest
    words.append(_TAILS[rest, sep][f] if rest else int(_TAILS[0, sep][0]))
    return words


def _patch(
    words: list[np.ndarray | int], values: np.ndarray, special: np.ndarray, decimals: int, sep: bytes
) -> list[np.ndarray | int]:
    """Overwrite the special values' fields with Python's text (the fields grow if they must).

    Python formats each distinct value once: a column of NaN costs numpy operations, not a loop."""
    where = np.nonzero(special)
    distinct, which = np.unique(values[where], return_inverse=True)  # all NaNs are one value
    texts = [_python_text(v, decimals).encode() + sep for v in distinct]
    width = max(len(words), max((len(t) + 3) // 4 for t in texts))
    block = np.zeros((*values.shape, width), dtype=np.uint32)  # extra words in front: blank
    for j, w in enumerate(words):
        block[..., width - len(words) + j] = w
    padded = b"".join(t.ljust(4 * width, b"\0") for t in texts)
    block[where] = np.frombuffer(padded, dtype=np.uint32).reshape(len(texts), width)[which]
    return [block[..., j] for j in range(width)]


def _python_text(v: float | int, decimals: int) -> str:
    if isinstance(v, np.integer):
        whole, frac = divmod(abs(int(v)), 10**decimals)
        sign = "-" if v < 0 else ""
        return f"{sign}{whole}.{frac:0{decimals}d}" if decimals else f"{sign}{whole}"
    return "nan" if np.isnan(v) else f"{v:.{decimals}f}"
