"""The API reference builds from the docstrings with no warning, and docs/architecture.md's list of
public names is ``nnac.__all__``.

CI runs the suite, so this test is the CI build of the reference: the README's pdoc command, run into a
temporary folder.
"""

from __future__ import annotations

import importlib
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from test_architecture import LAYERS

import nnac

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
ARCHITECTURE = ROOT / "docs" / "architecture.md"
#: pdoc's own bug (mitmproxy/pdoc#765, open): a NamedTuple's generated __init__ has no module, so
#: pdoc cannot resolve its postponed annotations and warns. Nothing in our docstrings can fix that.
NAMED_TUPLE_BUG = re.compile(
    r"Error parsing type annotation .* for (nnac(?:\.\w+)+)\.__init__\. Import of \w+ failed"
)


def readme_pdoc_command() -> list[str]:
    """The README's command that builds the reference into docs/api, as arguments (without the
    environment assignments before it: :func:`readme_pdoc_environment`)."""
    return [a for a in _readme_pdoc_words() if not re.fullmatch(r"[A-Z_]+=\S*", a)]


def readme_pdoc_environment() -> dict[str, str]:
    """The ``NAME=value`` assignments the README's pdoc command starts with."""
    words = _readme_pdoc_words()
    leading = words[: next(i for i, w in enumerate(words) if not re.fullmatch(r"[A-Z_]+=\S*", w))]
    return dict(w.split("=", 1) for w in leading)


def _readme_pdoc_words() -> list[str]:
    blocks = re.findall(r"```bash\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    (command,) = [b.strip() for b in blocks if "pdoc" in b]
    return shlex.split(command)


def _is_named_tuple(dotted: str) -> bool:
    module, _, name = dotted.rpartition(".")
    cls = getattr(importlib.import_module(module), name, None)
    return isinstance(cls, type) and issubclass(cls, tuple) and hasattr(cls, "_fields")


def warnings_in(output: str) -> list[str]:
    """pdoc's warnings ("Warn: ..." and Python's "...Warning: ...") but those of its NamedTuple bug."""
    found = []
    for line in output.splitlines():
        if not re.search(r"Warn(ing)?\b", line):
            continue
        bug = NAMED_TUPLE_BUG.search(line)
        if bug and _is_named_tuple(bug.group(1)):
            continue
        found.append(line)
    return found


@pytest.fixture(scope="module")
def api(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("api")
    arguments = readme_pdoc_command()
    assert arguments[:3] == ["python", "-m", "pdoc"] and "docs/api" in arguments
    arguments = [sys.executable, *arguments[1:]]
    arguments[arguments.index("docs/api")] = str(out)
    env = {**os.environ, "MPLBACKEND": "agg", **readme_pdoc_environment()}
    done = subprocess.run(arguments, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    problems = warnings_in(done.stdout + done.stderr)
    assert not problems, "pdoc warns:\n" + "\n".join(problems)
    return out


def test_the_command_documents_every_layer_and_public_module():
    # nnac has __all__, so pdoc documents no submodule of it that is not named on the command line
    documented = {a for a in readme_pdoc_command() if a.startswith("nnac")}
    top_level = {
        f"nnac.{p.stem}" for p in (ROOT / "nnac").glob("*.py") if not p.stem.startswith("_")
    }
    assert documented == {"nnac"} | top_level | {f"nnac.{layer}" for layer in LAYERS if layer}


def test_the_reference_has_a_page_per_module_and_every_public_name(api):
    for page in ["nnac", "nnac/model/robot", "nnac/control/loop", "nnac/sim/simulation",
                 "nnac/tasks/augmented", "nnac/tasks/criteria", "nnac/setup/presets"]:  # fmt: skip
        assert (api / f"{page}.html").is_file(), page
    face = (api / "nnac.html").read_text(encoding="utf-8")
    for name in nnac.__all__:
        assert f'id="{name}"' in face, f"nnac.html documents no {name}"


def test_a_named_tuple_warning_is_forgiven_and_any_other_is_not():
    bug = (
        "Warn: Error parsing type annotation ForwardRef('np.ndarray') for "
        "nnac.trajectories.DesiredSamples.__init__. Import of np failed: name 'np' is not defined"
    )
    assert warnings_in(bug) == []
    assert warnings_in(bug.replace("DesiredSamples", "Trajectory")) != []  # not a NamedTuple
    assert warnings_in("Warn: Couldn't import nnac.viewer.meshcat_viewer") != []
    assert warnings_in("x.py:3: DeprecationWarning: old") != []


def public_names_of_architecture() -> list[str]:
    text = ARCHITECTURE.read_text(encoding="utf-8")
    section = text.split("## The public names", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"^- `(\w+)` — ", section, flags=re.M)


def test_the_architecture_page_lists_exactly_the_public_names():
    listed = public_names_of_architecture()
    assert len(listed) == len(set(listed)), "a name listed twice"
    assert sorted(listed) == sorted(nnac.__all__)


def test_the_architecture_page_lists_the_layers_in_order():
    text = ARCHITECTURE.read_text(encoding="utf-8")
    rows = re.findall(r"^\| `([\w/]+)/`", text, flags=re.M)  # `nnac/` top level, `model/`, ...
    assert ["" if row == "nnac" else row for row in rows] == LAYERS
