"""A lab's data files as named columns: delimited text (dialect sniffed), MATLAB .mat (``.matfiles``) and
LabVIEW .tdms (``.tdmsfiles``). Which column is t, u or x is decided in ``.columns``; the records are made
in ``.sources``.
"""

from __future__ import annotations

import codecs
import csv
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..limits import MAX_RECORD_SAMPLES
from ..names import LAB_SUFFIXES, TEXT_SUFFIXES

__all__ = ["LAB_SUFFIXES", "TEXT_SUFFIXES", "LabFile", "open_lab_file", "read_delimited"]


SAMPLE_CHARS = 1 << 16
"""How much of a text file the dialect is sniffed from."""

_DECIMAL_COMMA = re.compile(r"^\s*[-+]?\d*,\d+(?:[eE][-+]?\d+)?\s*$")
_NUMBER = re.compile(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*$")


@dataclass(frozen=True)
class LabFile:
    """The columns of one data file, in file order (a column's index is its position in ``names``).

    ``load(indices)`` reads those columns as float arrays. ``units`` holds a column's unit where the file gives it
    apart from the name (a TDMS ``unit_string``, a dSPACE ``Unit``); ``times`` the time base of a column that
    carries its own (dSPACE ``X``, a TDMS waveform); ``aliases`` other names a column answers to (``Y(2)``).
    """

    path: Path
    what: str  # how the format calls a column: "column", "variable" or "channel"
    names: list[str]
    load: Callable[[Sequence[int]], list[np.ndarray]]
    units: Mapping[int, str] = field(default_factory=dict)
    times: Mapping[int, np.ndarray] = field(default_factory=dict)
    aliases: Mapping[str, int] = field(default_factory=dict)
    header: bool = True  # False: a text table without a header row (its columns have no names)

    def listing(self, limit: int = 12) -> str:
        """The columns as ``0 'name', 1 'name', ...`` (the first ``limit``), for messages."""
        shown = [f"{i} {n!r}" for i, n in enumerate(self.names[:limit])]
        more = f", ... ({len(self.names)} in all)" if len(self.names) > limit else ""
        return ", ".join(shown) + more


def open_lab_file(path: Path) -> LabFile:
    """The columns of a data file by its suffix: delimited text, MATLAB .mat (v5, v7.3) or LabVIEW .tdms."""
    suffix = path.suffix.lower()
    if suffix == ".mat":
        from .matfiles import read_mat

        return read_mat(path)
    if suffix == ".tdms":
        from .tdmsfiles import read_tdms

        return read_tdms(path)
    return read_delimited(path)


def _encoding(path: Path) -> str:
    """UTF-8 (a byte-order mark skipped) when the file's start decodes as such, else Windows-1252 (what a
    spreadsheet writes by default in many locales: ``Weg [µm]``)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(SAMPLE_CHARS)
    except OSError as e:
        raise DataError(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        codecs.getincrementaldecoder("utf-8")().decode(head, final=False)
        return "utf-8-sig"
    except UnicodeDecodeError:
        return "cp1252"


def _dialect(lines: list[str]) -> type[csv.Dialect] | csv.Dialect:
    """The dialect of a table's first lines by ``csv.Sniffer``, among ``,`` ``;`` and tab (tab, then ``;``
    preferred when several split every line alike: ``0,5;1,2`` is two decimal-comma values)."""
    sniffer = csv.Sniffer()
    sniffer.preferred = ["\t", ";", ","]
    try:
        return sniffer.sniff("\n".join(lines), delimiters="\t;,")
    except csv.Error:
        return csv.excel  # one column, or nothing to tell: commas


def _decimal_comma(dialect: type[csv.Dialect] | csv.Dialect, rows: list[list[str]]) -> bool:
    """Whether a ``;`` or tab table writes its numbers with a decimal comma (``0,001``) rather than a point."""
    if dialect.delimiter == ",":
        return False
    cells = [c for r in rows for c in r]
    return any(_DECIMAL_COMMA.match(c) for c in cells) and not any("." in c and _NUMBER.match(c) for c in cells)


@dataclass(frozen=True)
class _TextTable:
    encoding: str
    dialect: type[csv.Dialect] | csv.Dialect
    skip: int  # lines before the header (an Excel ``sep=;`` line)
    decimal_comma: bool
    header: bool


def _sniff(path: Path) -> tuple[_TextTable, list[str]]:
    """How a text table is written, and its column names."""
    encoding = _encoding(path)
    try:
        with open(path, newline="", encoding=encoding) as fh:
            sample = fh.read(SAMPLE_CHARS)
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(f"{path}: cannot read as text ({e})") from None
    lines = sample.splitlines()
    if len(sample) == SAMPLE_CHARS and len(lines) > 1:
        lines = lines[:-1]  # the last line of a sample may be cut short
    skip, forced = 0, None
    if lines and re.fullmatch(r"sep=(.)", lines[0].strip()):
        skip, forced = 1, lines[0].strip()[4]
    lines = [ln for ln in lines[skip:] if ln.strip()][:50]
    if not lines:
        raise DataError(f"{path}: is empty; needs a header row and data rows")
    dialect = _dialect(lines)
    if forced is not None:
        dialect = type("Given", (csv.excel,), {"delimiter": forced})
    try:
        rows = list(csv.reader(lines, dialect))
    except csv.Error as e:
        raise DataError(f"{path}: cannot read as a table ({e})") from None
    header = [h.strip() for h in rows[0]]
    comma = _decimal_comma(dialect, rows[1:] or rows)
    numeric = all(_NUMBER.match(h.replace(",", ".") if comma else h) for h in header if h)
    table = _TextTable(encoding, dialect, skip, comma, not numeric)
    return table, header if table.header else [""] * len(header)


def read_delimited(path: Path) -> LabFile:
    """A delimited text table: ``,`` ``;`` or tab (sniffed), a decimal comma with ``;`` or tab, a byte-order mark,
    an Excel ``sep=`` line; a header row of names (units in them: ``Time (s)``, ``x [mm]``, ``u_kV``), or none
    (columns then by index only)."""
    table, names = _sniff(path)
    return LabFile(path, "column", names, lambda idx: _read_columns(path, table, len(names), idx), header=table.header)


def _read_columns(path: Path, table: _TextTable, width: int, idx: Sequence[int]) -> list[np.ndarray]:
    """Columns ``idx`` of a text table as numbers; blank lines skipped. A short row, a value that is not a number
    or over 10 million rows is one DataError naming the file and the line."""
    rows: list[list[float]] = []
    comma = table.decimal_comma
    try:
        with open(path, newline="", encoding=table.encoding) as fh:
            for _ in range(table.skip):
                fh.readline()
            reader = csv.reader(fh, table.dialect)
            if table.header:
                next(reader, None)
            for r in reader:
                if not any(v.strip() for v in r):
                    continue
                if len(rows) >= MAX_RECORD_SAMPLES:
                    raise DataError(f"{path}: more than {MAX_RECORD_SAMPLES:.3g} rows; split the record")
                line = reader.line_num + table.skip
                if len(r) < width:
                    raise DataError(f"{path}: line {line} has {len(r)} values, the header {width}")
                try:
                    rows.append([float(r[j].replace(",", ".") if comma else r[j]) for j in idx])
                except ValueError as e:
                    raise DataError(f"{path}: line {line}: not a number ({e})") from None
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise DataError(f"{path}: cannot read as CSV text ({e})") from None
    if not rows:
        raise DataError(f"{path}: needs a header row and at least 1 data row(s)")
    data = np.array(rows, dtype=float).reshape(len(rows), len(idx))
    return [data[:, k] for k in range(len(idx))]
