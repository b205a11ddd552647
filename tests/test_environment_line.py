"""The line every benchmark prints and every docs/ table starts with: where its figures came from."""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import environment
from environment import environment_line, table_header


def test_the_line_names_the_commit_python_packages_and_cores(monkeypatch):
    monkeypatch.delenv("OPENBLAS_CORETYPE", raising=False)
    line = environment_line()
    assert line.startswith("commit ") and "unknown" not in line.split(",")[0]
    assert f"Python {platform.python_version()}" in line
    for package in ("pin", "numpy", "numba", "example-robot-data"):
        assert f"{package} {metadata.version(package)}" in line
    assert line.endswith(f"{os.cpu_count()} cores")


def test_a_forced_openblas_kernel_is_named(monkeypatch):
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Prescott")
    assert environment_line().endswith("cores, OPENBLAS_CORETYPE=Prescott")


def test_a_table_starts_with_the_line_then_a_blank(monkeypatch):
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    assert table_header() == [f"Environment: {environment_line()}.", ""]


def _git(folder: Path, *args: str) -> None:
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=folder,
                   check=True, capture_output=True)  # fmt: skip


def _commit_field(folder: Path) -> str:
    script = "import environment; print(environment.environment_line().split(',')[0])"
    done = subprocess.run([sys.executable, "-c", script], cwd=folder / "benchmarks",
                          check=True, capture_output=True, text=True)  # fmt: skip
    return done.stdout.strip()


def test_changes_mark_the_commit_where_the_code_changed_not_where_a_table_was_written(tmp_path):
    benchmarks = tmp_path / "benchmarks"
    benchmarks.mkdir()
    shutil.copy(Path(environment.__file__), benchmarks / "environment.py")
    for name in ("nnac/step.py", "docs/table.md"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text("one\n", encoding="utf-8")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-qm", "start")
    assert not _commit_field(tmp_path).endswith("+changes")
    (tmp_path / "docs/table.md").write_text("a table a benchmark wrote\n", encoding="utf-8")
    assert not _commit_field(tmp_path).endswith("+changes")
    (tmp_path / "nnac/step.py").write_text("two\n", encoding="utf-8")
    assert _commit_field(tmp_path).endswith("+changes")
