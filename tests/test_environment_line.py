"""The line every benchmark prints and every docs/ table starts with: where its figures came from."""

from __future__ import annotations

import os
import platform
import sys
from importlib import metadata
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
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
