"""A rerun reads the earlier results.csv defensively: a table that is not what nnac wrote for the SPEC
is refused in one line naming the file and what is wrong, the file is left byte for byte, and
nothing is merged. (Every refusal comes before a cluster starts: these tests start none.)"""

from __future__ import annotations

import csv
import io
import subprocess
import sys
from pathlib import Path

import pytest

from nnac.exceptions import ConfigurationError
from nnac.sweep.report import write_rows
from nnac.sweep.resume import MAX_LINE_BYTES
from nnac.sweep.run import run_sweep
from nnac.sweep.spec import load_spec, spec_from_tables

SHORT = {"simulation": {"duration": 0.3}}
SWEEP = {"controller.seed": [0, 1, 2]}
NNAC = [sys.executable, "-m", "nnac.app.cli"]


def _rows(spec) -> list[dict]:
    """Rows as a finished sweep has them (the figures made up: only their form matters here)."""
    return [
        {"case": case.index, "case_key": case.key, **case.values, "status": "complete",
         "rms_error_last_5s_m": 0.004 + case.index * 1e-4, "peak_error_m": 0.02,
         "peak_torque_Nm": float("nan"), "saturated_steps": 0, "message": "", "warnings": "",
         "wall_time_s": 1.25}
        for case in spec.cases
    ]  # fmt: skip


@pytest.fixture
def written(tmp_path):
    """A spec, and a folder holding the results.csv nnac writes for it."""
    spec = spec_from_tables(SHORT, SWEEP)
    folder = tmp_path / "out"
    folder.mkdir()
    write_rows(folder / "results.csv", spec.keys, _rows(spec))
    return spec, folder


def _table(data: bytes) -> list[list[str]]:
    return list(csv.reader(io.StringIO(data.decode())))


def _csv(table: list[list[str]]) -> bytes:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(table)
    return out.getvalue().encode()


def _without(column: str):
    def change(data: bytes) -> bytes:
        table = _table(data)
        at = table[0].index(column)
        return _csv([line[:at] + line[at + 1 :] for line in table])

    return change


def _set(line: int, column: str, value: str):
    def change(data: bytes) -> bytes:
        table = _table(data)
        table[line][table[0].index(column)] = value
        return _csv(table)

    return change


def _append(text: bytes):
    return lambda data: data + text


def _repeat(line: int, column: str | None = None, value: str = ""):
    def change(data: bytes) -> bytes:
        table = _table(data)
        copy = list(table[line])
        if column is not None:
            copy[table[0].index(column)] = value
        return _csv([*table, copy])

    return change


TAMPERED = {
    "no case_key column": (_without("case_key"), "has no column 'case_key'"),
    "no status column": (_without("status"), "has no column 'status'"),
    "no swept column": (_without("controller.seed"), "has no column 'controller.seed'"),
    "an extra column": (lambda d: _csv([[*line, "x"] for line in _table(d)]),
                        "has a column 'x' nnac does not write"),
    "columns swapped": (lambda d: _csv([[line[1], line[0], *line[2:]] for line in _table(d)]),
                        "has its columns out of order or repeated"),
    "binary garbage": (lambda d: b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe",
                       "is not text: byte 0 is not UTF-8"),
    "garbage after the rows": (_append(b"\xff\xfe\xfd\n"), "is not text: byte"),
    "a NUL in a row": (_set(1, "message", "a\x00b"), "has a NUL byte at byte"),
    "an unclosed quote": (_append(b'"2,unclosed\n'), "does not parse as CSV"),
    "an empty file": (lambda d: b"", "is empty"),
    "a duplicated row": (_repeat(1), "is on lines 2 and 5: the SPEC has it 1 time(s)"),
    "a conflicting row": (_repeat(2, "status", "diverged"),
                          "is on lines 3 and 5: the SPEC has it 1 time(s)"),
    "a short row": (_append(b"3,abc\n"), "line 5 has 2 fields, the header"),
    "no status": (_set(2, "status", ""), "line 3: status '' is not one of complete"),
    "an unknown status": (_set(2, "status", "fine"), "line 3: status 'fine' is not one of"),
    "a case that is no number": (_set(3, "case", "two"), "line 4: case 'two' is not a case number"),
    "a swept value changed": (_set(2, "controller.seed", "7"),
                              "line 3: controller.seed is '7' but case"),
    "a figure that is no number": (_set(1, "rms_error_last_5s_m", "4 mm"),
                                   "line 2: rms_error_last_5s_m is '4 mm', not a number"),
    "a line of 2 MB": (_append(b"x" * (2 * MAX_LINE_BYTES) + b"\n"),
                       f"has a line longer than {MAX_LINE_BYTES} bytes"),
    "a case of another SPEC": (_repeat(1, "case_key", "0123456789abcdef"),
                               "holds 1 case(s) this SPEC does not have"),
}  # fmt: skip


@pytest.mark.parametrize("kind", list(TAMPERED))
def test_a_table_nnac_did_not_write_is_refused_and_left_as_it_is(written, kind):
    spec, folder = written
    change, expected = TAMPERED[kind]
    path = folder / "results.csv"
    path.write_bytes(change(path.read_bytes()))
    before = path.read_bytes()
    with pytest.raises(ConfigurationError) as caught:
        run_sweep(spec, folder, workers=1, progress=False)
    text = str(caught.value)
    assert "\n" not in text and len(text) < 1000, text[:2000]
    assert text.startswith(f"--out: {path}") and expected in text, text
    assert path.read_bytes() == before  # byte for byte
    assert [p.name for p in folder.iterdir()] == ["results.csv"]  # nothing written beside it


def test_the_table_nnac_wrote_is_taken_whole(written):
    spec, folder = written
    path = folder / "results.csv"
    before = path.read_bytes()
    result = run_sweep(spec, folder, workers=1, progress=False)  # nothing left to run: no cluster
    assert (result.ran, result.skipped, len(result.rows)) == (0, 3, 3)
    assert path.read_bytes() == before  # rewritten as it was
    assert "# Sweep: 3 of 3 cases finished" in (folder / "summary.md").read_text()


def test_a_spec_whose_lists_were_reordered_keeps_its_rows(written):
    _, folder = written
    reordered = spec_from_tables(SHORT, {"controller.seed": [2, 0, 1]})
    result = run_sweep(reordered, folder, workers=1, progress=False)
    assert (result.ran, result.skipped) == (0, 3)
    by_case = {row["case"]: row["controller.seed"] for row in result.rows}
    assert by_case == {0: "2", 1: "0", 2: "1"}


def test_a_case_the_spec_has_twice_may_have_two_rows_not_three(tmp_path):
    spec = spec_from_tables(SHORT, {"controller.seed": [0, 0]})  # one scenario, two cases
    assert spec.cases[0].key == spec.cases[1].key
    folder = tmp_path / "out"
    folder.mkdir()
    write_rows(folder / "results.csv", spec.keys, _rows(spec))
    result = run_sweep(spec, folder, workers=1, progress=False)
    assert (result.ran, result.skipped, sorted(r["case"] for r in result.rows)) == (0, 2, [0, 1])
    path = folder / "results.csv"
    path.write_bytes(_repeat(1)(path.read_bytes()))
    with pytest.raises(
        ConfigurationError, match="is on lines 2 and 3 and 4: the SPEC has it 2 time"
    ):
        run_sweep(spec, folder, workers=1, progress=False)


def test_the_command_says_so_in_one_line(tmp_path):
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text('[simulation]\nduration = 0.3\n\n[sweep]\n"controller.seed" = [0, 1]\n')
    spec = load_spec(spec_file)
    folder = tmp_path / "out"
    folder.mkdir()
    path = folder / "results.csv"
    write_rows(path, spec.keys, _rows(spec))
    path.write_bytes(_without("case_key")(path.read_bytes()))
    before = path.read_bytes()
    done = subprocess.run([*NNAC, "sweep", str(spec_file), "--out", str(folder)],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1
    assert done.stderr.startswith(f"nnac: error: --out: {path} has no column 'case_key'")
    assert path.read_bytes() == before
    assert Path(folder / "summary.md").exists() is False
