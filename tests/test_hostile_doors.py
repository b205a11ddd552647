"""Hostile input at every door (issue #30): the command line through its real entry point, scenario
files, sweep SPECs and their results.csv, the Python API. Each case must end in a non-zero exit
status or the right NnacError subclass, one line (no traceback) under 1000 characters, and leave
nothing half-written. The API's own doors are in tests/test_hostile_api.py, outputs that cannot be
written in tests/test_hostile_outputs.py.

Every case runs under a 60 s alarm (tests/hostile.py), so that a hang fails it instead of blocking
the suite; none starts a process or a cluster (each refusal comes before one would start).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hostile import CONTROL, LINE, LONG, alarm, one_error, refused, spec_file  # noqa: F401 (alarm)

from nnac.checks import shown
from nnac.exceptions import ConfigurationError
from nnac.sweep.report import write_rows
from nnac.sweep.run import run_sweep
from nnac.sweep.spec import load_spec


def _run(tmp_path, *arguments) -> list[str]:
    return ["run", *arguments, "--duration", "0.2", "--no-figures", "--quiet"]


# ---------------------------------------------------------------- long arguments (100,000 chars)

LONG_OPTIONS = {
    "--tool": (["--tool", LONG], 600), "--out": (["--out", LONG], 600),
    "--scenario": (["--scenario", LONG], 600), "--urdf": (["--urdf", LONG], 600),
    "--robot": (["--robot", LONG], 600), "--lock": (["--lock", LONG + "=0.1"], 600),
    "--q0": (["--q0", LONG], 600), "--axes": (["--axes", LONG], 600),
    "--criterion": (["--criterion", LONG], LINE), "--obstacle": (["--obstacle", LONG], 600),
    "--export-html": (["--export-html", LONG], 600), "--duration": (["--duration", LONG], 600),
    "--trajectory": (["--trajectory", LONG], 600),
}  # fmt: skip


@pytest.mark.parametrize("option", list(LONG_OPTIONS))
def test_a_long_option_is_cut_in_its_message(option, capsys, tmp_path):
    arguments, bound = LONG_OPTIONS[option]
    out = ["--out", str(tmp_path / "out")] if option != "--out" else []
    err = refused(capsys, _run(tmp_path, *out, *arguments))
    assert len(err) < bound and re.search(r"\b100\d{3} characters", err), err
    assert not (tmp_path / "out").exists()  # refused before the results folder is made


@pytest.mark.parametrize("command", ["sweep", "replay", "info", "compare"])
def test_a_long_argument_of_another_command_is_cut(command, capsys, tmp_path):
    arguments = {"sweep": ["sweep", LONG], "replay": ["replay", LONG], "info": ["info", LONG],
                 "compare": ["compare", "--scenario", LONG]}[command]  # fmt: skip
    err = refused(capsys, arguments)
    assert len(err) < 600 and "100000 characters" in err, err


# ------------------------------------------------------- control characters in paths, any door


@pytest.mark.parametrize("kind", list(CONTROL))
@pytest.mark.parametrize("option", ["--out", "--scenario", "--urdf", "--robot", "--export-html"])
def test_a_control_character_in_a_path_option_is_refused_by_name(option, kind, capsys, tmp_path):
    path = f"{tmp_path}/a{CONTROL[kind]}b"
    err = refused(capsys, _run(tmp_path, "--out", str(tmp_path / "out"), option, path))
    position = len(str(tmp_path)) + 2
    assert f"error: {option}: holds " in err and f"at position {position}:" in err, err
    assert not any(tmp_path.iterdir())  # no folder, no file: refused before anything starts


@pytest.mark.parametrize(
    "arguments, name",
    [(["replay", "log\x00.npz"], "LOG"), (["sweep", "spec\x1b.toml"], "SPEC"),
     (["sweep", "spec.toml", "--out", "out\n"], "--out"), (["compare", "--out", "c\x00"], "--out"),
     (["info", "arm\x00.urdf"], "ROBOT"), (["replay", "x.npz", "--export-html", "p\x00.html"],
      "--export-html"), (["run", "--criterion", "crit\x00.py:Elbow"], "argument --criterion")],
)  # fmt: skip
def test_a_control_character_in_any_command_s_path_is_refused(arguments, name, capsys):
    err = refused(capsys, arguments)
    assert f"error: {name}: holds a control character" in err, err


SCENARIO_PATHS = {
    "urdf": ('[robot]\nurdf = "arm\\u0000.urdf"\n', "robot.urdf: holds a control character"),
    "name": ('[robot]\nname = "arm\\u001b.urdf"\n', "robot.name: holds a control character"),
    "criterion file": ('[strategy]\nkind = "augmented"\ncriterion = "c\\u0000.py:Elbow"\n',
                       "strategy.criterion: holds a control character"),
    "criterion table": ('[strategy]\nkind = "augmented"\ncriterion = { name = "c\\n.py:E" }\n',
                        "strategy.criterion: holds a control character"),
    "criterion list": ('[strategy]\nkind = "augmented"\ncriterion = ["rest_posture", '
                       '"c\\u0000.py:E"]\n', "strategy.criterion: holds a control character"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(SCENARIO_PATHS))
def test_a_control_character_in_a_scenario_file_s_path_is_refused(case, capsys, tmp_path):
    text, words = SCENARIO_PATHS[case]
    (tmp_path / "s.toml").write_text(text)
    err = refused(capsys, _run(tmp_path, "--scenario", str(tmp_path / "s.toml"), "--out",
                               str(tmp_path / "out")))  # fmt: skip
    assert words in err and not (tmp_path / "out").exists(), err


@pytest.mark.parametrize(
    "sweep, words",
    [('"robot.name" = ["planar3r", "arm\\u0000.urdf"]', "sweep case 1 (robot.name = 'arm\\x00"),
     ('"strategy.criterion" = ["c\\u0007.py:Elbow"]', "strategy.criterion: holds a control"),
     ('"robot.urdf" = ["a\\u2028.urdf"]', "robot.urdf: holds a line separator")],
)  # fmt: skip
def test_a_control_character_in_a_spec_is_refused(sweep, words, capsys, tmp_path):
    (tmp_path / "spec.toml").write_text(f"[sweep]\n{sweep}\n")
    err = refused(capsys, ["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out")])
    assert words in err and not (tmp_path / "out").exists(), err


# -------------------------------------------------------------------- scheduler addresses

ADDRESSES = ["notaurl", "tcp://host", "tcp://host:99999", "tcp://host:0", "tls://host:8786",
             "tcp://ho st:8786", "tcp://\x00:8786", "tcp://" + LONG + ":8786", ""]  # fmt: skip


@pytest.mark.parametrize("address", ADDRESSES, ids=lambda a: shown(a, 20))
def test_a_bad_scheduler_address_is_one_line_before_anything_starts(address, capsys, tmp_path):
    out, absent = tmp_path / "out", tmp_path / "absent.toml"  # refused before the SPEC is read
    err = refused(capsys, ["sweep", str(absent), "--scheduler", address, "--out", str(out)])
    assert "error: --scheduler: " in err and not out.exists(), err


def test_a_bad_scheduler_address_at_the_api(tmp_path):
    text = one_error(ConfigurationError, lambda: run_sweep(load_spec(spec_file(tmp_path)),
                                                           tmp_path / "out", scheduler="notaurl"))  # fmt: skip
    assert text.startswith("--scheduler: ") and not (tmp_path / "out").exists()


# ------------------------------------------------------------------- a tampered results.csv


def _tampered(folder: Path, spec, change) -> bytes:
    rows = [{"case": c.index, "case_key": c.key, **c.values, "status": "complete",
             "rms_error_last_5s_m": 0.004, "wall_time_s": 1.0} for c in spec.cases]  # fmt: skip
    folder.mkdir()
    write_rows(folder / "results.csv", spec.keys, rows)
    data = change((folder / "results.csv").read_bytes())
    (folder / "results.csv").write_bytes(data)
    return data


def _drop_column(data: bytes) -> bytes:
    lines = data.decode().splitlines()
    return "\n".join(",".join(line.split(",")[:1] + line.split(",")[2:]) for line in lines).encode()


def _foreign(data: bytes) -> bytes:
    lines = data.split(b"\n")
    fields = lines[1].split(b",")
    lines[1] = b",".join([fields[0], b"feedfacefeedface", *fields[2:]])
    return b"\n".join(lines)


TAMPERED = {
    "a removed column": (_drop_column, "has no column 'case_key'"),
    "binary garbage": (lambda data: b"\x00\xff\xfe" * 300, "results.csv"),
    "a duplicated row": (lambda data: data + data.splitlines(keepends=True)[1], "is on lines"),
    "a row of another length": (lambda data: data + b"1,2\n", "results.csv"),
    "an unknown status": (lambda data: data.replace(b",complete,", b",splendid,", 1), "splendid"),
    "a case of another spec": (_foreign, "this SPEC does not have"),
    "a line of 100,000 characters": (lambda data: data + b"x" * 100_000 + b"\n", "results.csv"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(TAMPERED))
def test_a_tampered_results_table_is_refused_and_left_as_it_is(case, capsys, tmp_path):
    change, words = TAMPERED[case]
    spec_path = spec_file(tmp_path)
    data = _tampered(tmp_path / "out", load_spec(spec_path), change)
    err = refused(capsys, ["sweep", str(spec_path), "--out", str(tmp_path / "out"), "--quiet"])
    assert words in err, err
    assert (tmp_path / "out" / "results.csv").read_bytes() == data  # byte for byte
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["results.csv"]


def test_a_tampered_table_deep_in_long_folders_is_named_in_a_short_line(capsys, tmp_path):
    out = tmp_path.joinpath(*["d" * 250] * 5, "out")  # a path of 1300 characters
    out.parent.mkdir(parents=True)
    data = _tampered(out, load_spec(spec_file(tmp_path)), lambda data: b"\xff" * 10)
    err = refused(capsys, ["sweep", str(tmp_path / "spec.toml"), "--out", str(out), "--quiet"])
    assert "characters) is not text: byte 0 is not UTF-8" in err and "out/results.csv" in err
    assert (out / "results.csv").read_bytes() == data


# ------------------------------------------- new doors: obstacles, criterion sums and lists

OBSTACLE_TEXTS = ["sphere", "sphere:", "sphere:1,2,3", "sphere:0.4,0,0.5,-1", "cube:0,0,0,1",
                  "box:0,0,0,1,1", "capsule:0,0,0,0.1,0.2,0,0,0", "sphere:nan,0,0,0.1",
                  "sphere:1e400,0,0,0.1", "sphere:0,0,0,0.1\x00", "sphere:" + "1," * 50_000]  # fmt: skip


@pytest.mark.parametrize("text", OBSTACLE_TEXTS, ids=lambda t: shown(t, 24))
def test_a_bad_obstacle_text_is_one_line(text, capsys, tmp_path):
    err = refused(capsys, _run(tmp_path, "--obstacle", text, "--out", str(tmp_path / "out")))
    assert "--obstacle" in err and not (tmp_path / "out").exists(), err


OBSTACLE_TABLES = {
    "no shape": "[[obstacles]]\ncenter = [0, 0, 0]\nradius = 0.1\n",
    "a shape as a number": "[[obstacles]]\nshape = 5\n",
    "a radius as text": '[[obstacles]]\nshape = "sphere"\ncenter = [0, 0, 0]\nradius = "0.1"\n',
    "a centre of two": '[[obstacles]]\nshape = "sphere"\ncenter = [0, 0]\nradius = 0.1\n',
    "a key of another shape": '[[obstacles]]\nshape = "box"\ncenter = [0, 0, 0]\nradius = 1\n',
    "a table, not an array": '[obstacles]\nshape = "sphere"\n',
    "a long name": '[[obstacles]]\nshape = "sphere"\ncenter = [0, 0, 0]\nradius = 0.1\n'
                   f'name = "{"n" * 100_000}"\n',
}  # fmt: skip


@pytest.mark.parametrize("case", list(OBSTACLE_TABLES))
def test_a_bad_obstacles_table_is_one_line(case, capsys, tmp_path):
    (tmp_path / "s.toml").write_text(OBSTACLE_TABLES[case])
    err = refused(capsys, _run(tmp_path, "--scenario", str(tmp_path / "s.toml"), "--out",
                               str(tmp_path / "out")))  # fmt: skip
    assert "obstacle" in err and not (tmp_path / "out").exists(), err


CRITERIA = {
    "an unknown term": ("rest_posture+nosuch", "nosuch"),
    "an empty term": ("rest_posture+", "criterion"),
    "only a plus": ("+", "criterion"),
    "a missing file in a sum": ("rest_posture+absent.py:Elbow", "no such file"),
    "a long sum": ("+".join(["rest_posture"] * 20_000), "criterion"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(CRITERIA))
def test_a_bad_criterion_sum_is_one_line(case, capsys, tmp_path):
    text, words = CRITERIA[case]
    out = ["--out", str(tmp_path / "out")]
    err = refused(capsys, _run(tmp_path, "--strategy", "augmented", "--criterion", text, *out))
    assert words in err and not (tmp_path / "out").exists(), err


CRITERION_LISTS = {
    "an empty list": "[]", "a number in it": '["rest_posture", 5]', "an unknown name": '["nosuch"]',
    "a table without a name": '[{ weight = 2 }]', "a negative weight": '[{ name = "rest_posture", '
    'weight = -1 }]', "a list of lists": '[["rest_posture"]]',
}  # fmt: skip


@pytest.mark.parametrize("case", list(CRITERION_LISTS))
def test_a_bad_criterion_list_in_a_scenario_file_is_one_line(case, capsys, tmp_path):
    text = f'[strategy]\nkind = "augmented"\ncriterion = {CRITERION_LISTS[case]}\n'
    (tmp_path / "s.toml").write_text(text)
    err = refused(capsys, _run(tmp_path, "--scenario", str(tmp_path / "s.toml"), "--out",
                               str(tmp_path / "out")))  # fmt: skip
    assert "strategy.criterion" in err and not (tmp_path / "out").exists(), err
