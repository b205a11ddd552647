"""An earlier run's ``results.csv`` read back on a rerun into the same folder, defensively.

A rerun keeps the rows an earlier run finished and runs only the rest, so what it reads must be
what nnac wrote for this SPEC, or the sweep's table would mix in rows it cannot vouch for.
:func:`earlier_rows` refuses, in one line naming the file, a table that is not: bytes that are not
UTF-8 text or hold a NUL, a line longer than :data:`MAX_LINE_BYTES`, a row that does not parse as CSV, a header
other than :func:`~nnac.sweep.report.columns` of the SPEC's keys (a missing ``case_key``
included), a row of another length, a case number, status or figure that nnac would not have
written, a row whose swept values are not its case's, a case key more often than the SPEC has that
case (a duplicated row, or two rows that disagree), and rows of cases the SPEC does not have
(rewriting the table would drop them). Nothing is written before the table is accepted: a refused
file stays byte for byte as it was.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

from nnac.checks import shown
from nnac.exceptions import ConfigurationError
from nnac.sweep.case import FIGURES
from nnac.sweep.report import cell, columns
from nnac.sweep.spec import SweepSpec

#: The statuses a case's row can have (:func:`nnac.sweep.case.run_case`, a log's status).
STATUSES = ("complete", "degraded", "diverged", "interrupted", "refused", "error")
#: Columns that hold a number or nothing.
NUMBERS = (*(name for name in FIGURES if name != "status"), "wall_time_s")
#: The longest line read [bytes]: a row nnac writes is a few kB (messages cut to 500 characters).
MAX_LINE_BYTES = 1 << 20


def earlier_rows(path: Path, spec: SweepSpec) -> list[dict]:
    """The rows of an earlier ``results.csv`` at ``path`` ([] if there is none), each with its
    ``case`` set to its case's index in ``spec`` (a SPEC whose lists were reordered keeps them).

    Raises:
        ConfigurationError: naming ``--out``, the file, the line and what is wrong with it (see
            the module docstring). The file is not touched.
    """
    if not path.is_file():
        return []
    header = columns(spec.keys)
    cases = defaultdict(list)  # case key -> the spec's cases of that scenario, in order
    for case in spec.cases:
        cases[case.key].append(case)
    rows, seen, foreign = [], defaultdict(list), 0
    with open(path, "rb") as handle:
        reader = csv.reader(_text_lines(handle, path), strict=True)
        try:
            first = next(reader, None)
            if first is None:
                _refuse(path, "is empty: nnac writes its header first")
            _check_header(path, first, header)
            for fields in reader:
                line = reader.line_num
                if len(fields) != len(header):
                    _refuse(path, f"line {line} has {len(fields)} fields, the header {len(header)}")
                row = dict(zip(header, fields))
                key = row["case_key"]
                if key not in cases:
                    foreign += 1
                    continue
                seen[key].append(line)
                if len(seen[key]) > len(cases[key]):
                    lines = " and ".join(str(n) for n in seen[key])
                    _refuse(path, f"case {shown(key)} is on lines {lines}: the SPEC has it "
                                  f"{len(cases[key])} time(s)")  # fmt: skip
                case = cases[key][len(seen[key]) - 1]
                _check_row(path, line, row, case, spec.keys)
                rows.append({**row, "case": case.index})
        except csv.Error as error:
            _refuse(path, f"line {reader.line_num} does not parse as CSV ({error})")
    if foreign:  # rewriting results.csv for this spec would drop them
        raise ConfigurationError(
            "--out", f"{shown(path)} holds {foreign} case(s) this SPEC does not have: give the sweep its "
            "own folder, or a SPEC that includes them",
        )  # fmt: skip
    return rows


def _refuse(path: Path, what: str):
    raise ConfigurationError(
        "--out", f"{shown(path)} {what}; it is left as it is: move it away, or give the sweep another "
        "folder",
    )  # fmt: skip


def _text_lines(handle, path: Path):
    """The file's lines as text, each at most MAX_LINE_BYTES, strictly UTF-8."""
    offset = 0
    while True:
        raw = handle.readline(MAX_LINE_BYTES + 1)
        if not raw:
            return
        if len(raw) > MAX_LINE_BYTES:
            _refuse(path, f"has a line longer than {MAX_LINE_BYTES} bytes at byte {offset}: not a "
                          "table nnac wrote")  # fmt: skip
        if b"\x00" in raw:
            _refuse(path, f"has a NUL byte at byte {offset + raw.index(0)}: not text nnac wrote")
        try:
            yield raw.decode("utf-8")
        except UnicodeDecodeError as error:
            _refuse(path, f"is not text: byte {offset + error.start} is not UTF-8")
        offset += len(raw)


def _check_header(path: Path, found: list[str], header: list[str]) -> None:
    if found == header:
        return
    missing = [name for name in header if name not in found]
    extra = [name for name in found if name not in header]
    if missing:
        what = f"has no column {shown(missing[0])}"
    elif extra:
        what = f"has a column {shown(extra[0])} nnac does not write"
    else:
        what = "has its columns out of order or repeated"
    _refuse(path, f"{what}: its header is not the one nnac writes for this SPEC")


def _check_row(path: Path, line: int, row: dict, case, keys) -> None:
    number = row["case"]
    if not (number.isascii() and number.isdigit() and len(number) < 10):
        _refuse(path, f"line {line}: case {shown(number)} is not a case number")
    if row["status"] not in STATUSES:
        _refuse(path, f"line {line}: status {shown(row['status'])} is not one of "
                      f"{', '.join(STATUSES)}")  # fmt: skip
    for key in keys:
        if row[key] != cell(case.values[key]):
            _refuse(path, f"line {line}: {key} is {shown(row[key])} but case {shown(case.key)} "
                          f"has {shown(cell(case.values[key]))}")  # fmt: skip
    for name in NUMBERS:
        if row[name] and not _is_number(row[name]):
            _refuse(path, f"line {line}: {name} is {shown(row[name])}, not a number")


def _is_number(text: str) -> bool:
    try:
        float(text)  # nan and inf included: a figure may be either
    except ValueError:
        return False
    return True
