"""Bad input from the command line, scenario files and logs: one line naming what is wrong.

Each case runs ``nnac`` in this process under a 60 s alarm (a hang fails the test instead of
blocking the suite) and checks the exit status, that stderr is one line, and what it says.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from hostile import alarm  # noqa: F401 (alarm: autouse, 60 s a case)

from nnac.app.cli import main

CLI_CASES = {
    "negative seed": (["--seed", "-1"], r"seed: must be a whole number >= 0, got -1"),
    "a duration the log cannot hold": (
        ["--duration", "1e12"],
        r"duration: 1e\+15 log rows .* would need .* GiB, over the log's budget of 4 GiB: "
        r"shorten --duration, lengthen --period, or raise --max-log-gb",
    ),
    "a period the log cannot hold": (["--period", "1e-12"], r"over the log's budget of 4 GiB"),
    "an infinite duration": (["--duration", "inf"], r"duration: must be > 0 s, got inf"),
    "a NaN duration": (["--duration", "nan"], r"duration: must be > 0 s, got nan"),
    "a negative duration": (["--duration", "-1"], r"duration: must be > 0 s, got -1"),
    "a zero period": (["--period", "0"], r"period: must be > 0 s, got 0"),
    "a period longer than the run": (
        ["--period", "2", "--duration", "1"],
        r"period: 2.0 s is "
        r"longer than the run \(1.0 s\)",
    ),
    "a port above 65535": (
        ["--viewer", "--port", "99999"],
        r"--port: must be a whole number from 1 to 65535, got 99999",
    ),
    "port 0": (["--viewer", "--port", "0"], r"--port: must be a whole number from 1 to 65535"),
    "no task axes": (["--axes", ""], r"task axes '': give at least one axis"),
    "an unknown axis": (["--axes", "xq"], r"task axes 'xq': unknown axis 'q'"),
    "a repeated axis": (["--axes", "xx"], r"task axes 'xx': an axis is repeated"),
    "an axis the planar arm cannot move along": (
        ["--axes", "xyz"],
        r"the tool cannot move along every task axis",
    ),
    "a NaN lock": (["--lock", "joint1=nan"], r"robot\.lock: must be a table of joint = value"),
    "a lock of a joint that does not exist": (["--lock", "nosuch=0.1"], r"nosuch"),
    "no hidden neurons": (["--hidden", "0"], r"hidden_m: must be a whole number >= 1, got 0"),
    "too many hidden neurons": (["--hidden", "100000"], r"100000 hidden neurons: at most 1000"),
    "a NaN gain": (["--kv", "nan"], r"kv: must be > 0 N·s/m on every row, got nan"),
    "an infinite adaptation gain": (["--gamma", "inf"], r"must be >= 0, got inf"),
    "a q0 of the wrong length": (["--q0", "1,2"], r"q0: expected shape \(3,\), got \(2,\)"),
    "a q0 outside the limits": (["--q0", "9,0.9,0.9"], r"q0.*joint1.*9"),
    "a negative radius": (["--radius", "-1"], r"circle radius: must be > 0 m, got -1"),
    "a circle out of reach": (["--radius", "5"], r"beyond the reach of planar3r"),
    "no log memory": (["--max-log-gb", "0"], r"max_log_gb: must be > 0 GiB, got 0"),
    "no substeps": (["--substeps", "0"], r"substeps: must be a whole number >= 1, got 0"),
    "NaN criterion weights": (
        ["--strategy", "augmented", "--criterion", "rest_posture", "--weights", "nan"],
        r"RestPosture\.weights: must all be > 0",
    ),
    "an unknown robot": (["--robot", "nosuch_arm"], r"nosuch_arm.*planar3r"),
    "a URDF that does not exist": (["--urdf", "/nonexistent/arm.urdf"], r"/nonexistent/arm\.urdf"),
    "a zero viewer speed": (["--speed", "0"], r"--speed: must be > 0"),
    "both strategies in one viewer": (
        ["--strategy", "both", "--viewer"],
        r"--viewer: shows one run",
    ),
}

TOML_CASES = {
    "binary": (b"\x00\x01\xff\xfe binary", r"not a UTF-8 text file"),
    "nested too deeply": (("a = " + "[" * 5000 + "]" * 5000).encode(), r"nested too deeply"),
    "invalid syntax": (b"[simulation\nduration = ", r"invalid TOML"),
    "a gain as a string": (
        b'[controller]\nkv = "20"\n',
        r"controller\.kv: must be a number or a list of numbers, got '20'",
    ),
    "a boolean as a string": (
        b'[trajectory]\nclockwise = "no"\n',
        r"trajectory\.clockwise: must be true or false, got 'no'",
    ),
    "a radius as a string": (
        b'[trajectory]\nradius = "0.1"\n',
        r'trajectory\.radius: must be a number or "auto", got \'0\.1\'',
    ),
    "a count as a string": (
        b'[controller]\nhidden = "5"\n',
        r"controller\.hidden: must be a whole number, got '5'",
    ),
    "a fractional count": (
        b"[simulation]\nsubsteps = 1.5\n",
        r"simulation\.substeps: must be a whole number, got 1\.5",
    ),
    "a duration as a boolean": (
        b"[simulation]\nduration = true\n",
        r"simulation\.duration: must be a number, got True",
    ),
    "a q0 with a string": (b'[robot]\nq0 = [0.3, "a", 0.9]\n', r"robot\.q0: must be a list"),
    "an unknown table": (b"[nosuch]\nx = 1\n", r"nosuch"),
    "an unknown key": (b"[controller]\nnosuch = 1\n", r"nosuch"),
    "a table that is a number": (b"robot = 5\n", r"\[robot\]: must be a table of keys, got 5"),
    "a lock that is a list": (b"[robot]\nlock = [1, 2]\n", r"robot\.lock: must be a table"),
    "an old key": (b'[controller]\nfirst_layer_sign = "paper"\n', r"is now called regressor_sign"),
    "a file too large to be a scenario": (b"#" * 2_000_000, r"more than a scenario file's"),
    "an integer beyond any float": (
        b"[simulation]\nduration = 1" + b"0" * 400 + b"\n",
        r"simulation\.duration: must be a number, got 1000",
    ),
    "an integer beyond any float in a list": (
        b"[robot]\nq0 = [0.3, 1" + b"0" * 400 + b", 0.9]\n",
        r"robot\.q0: must be a list of numbers",
    ),
    "an unknown key of 100,000 characters": (
        b"[controller]\n" + b"k" * 100_000 + b" = 1\n",
        r"\[controller\]: unknown key 'k{199}… \(100000 characters\); valid keys: ",
    ),
    "a gain of 100,000 characters of text": (
        b'[controller]\nkv = "' + b"2" * 100_000 + b'"\n',
        r"controller\.kv: must be a number or a list of numbers, got '2{199}… \(100000 characters\)",
    ),
    "a tool frame of 100,000 characters": (
        b'[robot]\ntool = "' + b"t" * 100_000 + b'"\n',
        r"no frame named 't{199}… \(100000 characters\); frames that exist: 'base_link'",
    ),
    "a criterion of 100,000 characters": (
        b'[strategy]\nkind = "augmented"\ncriterion = "' + b"c" * 100_000 + b'"\n',
        r"strategy\.criterion: unknown 'c{199}… \(100000 characters\)",
    ),
    "a robot name of 100,000 characters": (
        b'[robot]\nname = "' + b"r" * 100_000 + b'"\n',
        r"robot\.name: is 100000 characters long, more than any path \(4096\)",
    ),
    "an integer too long for Python to read": (
        b"[controller]\nkv = 1" + b"0" * 5000 + b"\n",
        r"invalid TOML: Exceeds the limit \(4300 digits\)",
    ),
}


def one_line_error(capsys, arguments: list[str]) -> str:
    """Run ``nnac`` with ``arguments``; check status 2 and one stderr line; return that line."""
    code = main(arguments)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("nnac: error: "), err
    assert "Traceback" not in err and len(err) < 1000, err[:2000]
    return err


@pytest.mark.parametrize("case", list(CLI_CASES))
def test_a_bad_option_is_one_line_naming_it(case, capsys, tmp_path):
    arguments, message = CLI_CASES[case]
    out = ["--out", str(tmp_path / "out"), "--no-figures", "--quiet"]
    if "--duration" not in arguments:
        out += ["--duration", "0.2"]
    err = one_line_error(capsys, ["run", *arguments, *out])
    assert re.search(message, err), err


@pytest.mark.parametrize("case", list(TOML_CASES))
def test_a_bad_scenario_file_is_one_line_naming_it(case, capsys, tmp_path):
    content, message = TOML_CASES[case]
    path = tmp_path / "scenario.toml"
    path.write_bytes(content)
    err = one_line_error(capsys, ["run", "--scenario", str(path), "--out", str(tmp_path / "o")])
    assert re.search(message, err), err


@pytest.fixture(scope="module")
def saved_log(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("base")
    assert main(["run", "--duration", "0.2", "--out", str(folder), "--no-figures", "--quiet"]) == 0
    return folder


def _damaged(saved_log: Path, folder: Path, arrays=None, metadata="keep") -> Path:
    data = dict(np.load(saved_log / "log.npz"))
    if arrays is not None:
        arrays(data)
    folder.mkdir(parents=True, exist_ok=True)
    np.savez(folder / "log.npz", **data)
    document = json.loads((saved_log / "log.json").read_text())
    if metadata != "keep":
        document["metadata"] = metadata
    (folder / "log.json").write_text(json.dumps(document))
    return folder / "log.npz"


def _nan_q(a):
    a["q"] = a["q"].copy()
    a["q"][5, 1] = np.nan


def _empty(a):
    for key in a:
        a[key] = a[key][:0]


def _no_q(a):
    del a["q"]


def _text_t(a):
    a["t"] = a["t"].astype(str)


def _narrow_q(a):
    a["q"] = a["q"][:, :2]


def _backwards(a):
    a["t"] = a["t"][::-1].copy()


LOG_CASES = {
    "a NaN joint position": (_nan_q, "keep", r"q has a non-finite value at row 5"),
    "empty arrays": (_empty, "keep", r"t must be a non-empty 1-D array"),
    "no q array": (_no_q, "keep", r"no q array"),
    "times as text": (_text_t, "keep", r"t holds <U\d+ values, not numbers"),
    "q narrower than qd": (_narrow_q, "keep", r"qd has shape \(201, 3\), expected \(201, 2\)"),
    "times that go backwards": (_backwards, "keep", r"t does not increase"),
    "metadata that is a list": (None, [1, 2, 3], r"not a table with a metadata table"),
    "a robot name that is a number": (None, {"urdf": 5}, r"the log's robot is 5, not a name"),
}


@pytest.mark.parametrize("case", list(LOG_CASES))
def test_a_damaged_log_is_refused_by_replay(case, saved_log, tmp_path, capsys):
    arrays, metadata, message = LOG_CASES[case]
    path = _damaged(saved_log, tmp_path / "bad", arrays, metadata)
    err = one_line_error(capsys, ["replay", str(path), "--export-html", str(tmp_path / "x.html")])
    assert re.search(message, err), err


def test_a_file_that_is_not_a_log(tmp_path, capsys):
    (tmp_path / "log.npz").write_bytes(b"not a zip file")
    err = one_line_error(capsys, ["replay", str(tmp_path / "log.npz")])
    assert "not a readable nnac log" in err
    err = one_line_error(capsys, ["replay", str(tmp_path / "absent.npz")])
    assert "no such log file" in err
