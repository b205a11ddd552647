"""Where a benchmark's figures came from: one line that every benchmark prints and every table carries.

The derived start postures and gains depend on nothing but the URDF and the code, but timings and
closed-loop figures depend on the machine, and a table without its environment cannot be checked:
the line names the commit (``+changes`` where the code that computes the figures differs from it:
:data:`CODE`; a table or figure that an earlier benchmark of the same run wrote does not count),
Python, Pinocchio,
NumPy, numba, example-robot-data, the machine's core count, and the OpenBLAS kernel where one is
forced (``OPENBLAS_CORETYPE``).
"""

from __future__ import annotations

import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

#: The packages whose versions the line names, as PyPI spells them.
PACKAGES = ("pin", "numpy", "numba", "example-robot-data")


#: What the figures are computed by, as paths of the checkout: a change there marks the commit.
CODE = ("nnac", "robots", "benchmarks", "examples", "pyproject.toml")


def _commit() -> str:
    """The checkout's commit, short, with ``+changes`` where :data:`CODE` differs; else unknown."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here,
                                capture_output=True, text=True, timeout=10, check=True)  # fmt: skip
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=here,
                             capture_output=True, text=True, timeout=10, check=True)  # fmt: skip
        changes = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                  *CODE], cwd=top.stdout.strip(), capture_output=True, text=True,
                                 timeout=10)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit.stdout.strip() + ("+changes" if changes.stdout.strip() else "")


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "absent"


def environment_line() -> str:
    """The environment, on one line: ``commit …, Python …, pin …, numpy …, … cores``."""
    versions = ", ".join(f"{package} {_version(package)}" for package in PACKAGES)
    line = (
        f"commit {_commit()}, Python {platform.python_version()}, {versions}, "
        f"{os.cpu_count()} cores"
    )
    kernel = os.environ.get("OPENBLAS_CORETYPE")
    return line + (f", OPENBLAS_CORETYPE={kernel}" if kernel else "")


def table_header() -> list[str]:
    """The lines a markdown table in ``docs/`` starts with: where it came from, then a blank."""
    return [f"Environment: {environment_line()}.", ""]
