"""A run's results folder: taken by one run at a time, written atomically, never lost.

* :class:`ResultsFolder` creates the folder and holds an exclusive lock on it (``.nnac.lock``) for
  the run: a second nnac run into the same folder is refused instead of mixing its files in.
* :func:`write_results` removes the figures an earlier run left there (a run without figures must
  not sit beside stale ones), writes the log and its summary, then the figures, every file through
  :class:`~nnac.atomic.AtomicFile`. If the log cannot be written where asked (disk full, the folder
  replaced by a file), it is written to a fresh temporary folder instead, and the warning names it.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import warnings
from pathlib import Path

from nnac.exceptions import ConfigurationError, NnacWarning

#: Every figure a run writes into its folder (removed before a run writes its own).
FIGURE_NAMES = ("tool_path.png", "configurations.png", "tracking_error.png", "h.png",
                "omega_comparison.png")  # fmt: skip
LOCK_NAME = ".nnac.lock"


class ResultsFolder:
    """``with ResultsFolder(path) as folder:`` — the folder, created, locked for this run.

    Raises:
        ConfigurationError: if the path exists and is not a folder, cannot be created, or another
            nnac run holds it.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._handle = None

    def __enter__(self) -> Path:
        import fcntl

        try:
            self.path.mkdir(parents=True, exist_ok=True)
            handle = open(self.path / LOCK_NAME, "a+")
        except OSError as error:
            raise ConfigurationError(
                "--out", f"cannot use {self.path} as a results folder: {error.strerror}"
            ) from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            owner = handle.read().strip() or "?"
            handle.close()
            raise ConfigurationError(
                "--out", f"{self.path} is in use by another nnac run (pid {owner}): choose another "
                "folder, or wait for that run to end",
            ) from None  # fmt: skip
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        self._handle = handle
        return self.path

    def __exit__(self, *exc) -> None:
        with contextlib.suppress(OSError):
            os.unlink(self.path / LOCK_NAME)
        self._handle.close()  # closing releases the lock


def remove_stale_figures(folder: Path) -> None:
    """Delete the figures an earlier run left in ``folder`` (only nnac's own file names)."""
    for name in FIGURE_NAMES:
        with contextlib.suppress(FileNotFoundError):
            (folder / name).unlink()


def save_log(log, folder: Path) -> tuple[Path, Path]:
    """``log.save(folder / "log")``, or, if that fails, into a new temporary folder (with a warning
    naming both). Returns the two files written."""
    try:
        return log.save(Path(folder) / "log")
    except OSError as error:
        rescue = Path(tempfile.mkdtemp(prefix="nnac-rescue-"))
        paths = log.save(rescue / "log")
        warnings.warn(
            f"could not write the log into {folder} ({error.strerror or error}); it is saved in "
            f"{rescue}/ instead",
            NnacWarning,
            stacklevel=2,
        )
        return paths


def write_results(log, robot, folder: Path, figures: bool) -> list[Path]:
    """Write the log, its summary and (optionally) the figures into ``folder``; return the files.

    The figures of an earlier run in the folder are removed first; the log is saved before any
    figure (and saved elsewhere if it cannot be saved here: see :func:`save_log`).
    """
    from nnac.output import plots

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    remove_stale_figures(folder)
    npz, summary = save_log(log, folder)
    written = [npz, summary]
    if figures and log.t.size > 1 and npz.parent == folder:
        written += [
            plots.plot_tool_path(log, folder / "tool_path.png"),
            plots.plot_configurations(log, robot, folder / "configurations.png"),
            plots.plot_tracking_error(log, folder / "tracking_error.png"),
        ]
        if log.h is not None:
            written.append(plots.plot_h(log, folder / "h.png"))
    return written
