"""A run's results folder: taken by one run at a time, written atomically, never lost.

* :class:`ResultsFolder` creates the folder and holds an exclusive lock on it (``.nnac.lock``) for
  the run: a second nnac run into the same folder is refused instead of mixing its files in.
* :func:`write_results` removes the figures an earlier run left there (a run without figures must
  not sit beside stale ones), writes the log and its summary, then the figures, every file through
  :class:`~nnac.atomic.AtomicFile`. If the log cannot be written where asked (disk full, the folder
  replaced by a file), it is written to a fresh temporary folder instead. What it was asked for and
  could not write (that log, a figure matplotlib or the disk refused) it says in
  :attr:`Outputs.missing`, and goes on with the rest: ``nnac run`` then exits with status 4.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from nnac.checks import SHOWN_CHARS, checked_path, label, one_line, shown
from nnac.exceptions import ConfigurationError, NnacError, NnacWarning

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
        self.path = checked_path(path, "--out")
        self._handle = None

    def __enter__(self) -> Path:
        import fcntl

        try:
            self.path.mkdir(parents=True, exist_ok=True)
            handle = open(self.path / LOCK_NAME, "a+")
        except OSError as error:
            raise ConfigurationError(
                "--out", f"cannot use {shown(self.path)} as a results folder: {error.strerror}"
            ) from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            owner = handle.read().strip() or "?"
            handle.close()
            raise ConfigurationError(
                "--out", f"{shown(self.path)} is in use by another nnac run (pid {label(owner)}): choose another "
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


def remove_stale_figures(folder: Path, names: tuple[str, ...] = FIGURE_NAMES) -> None:
    """Delete the figures an earlier run left in ``folder`` (only nnac's own file names)."""
    for name in names:
        # none there, or no folder; a folder of that name is no figure (a figure drawn there fails)
        with contextlib.suppress(FileNotFoundError, NotADirectoryError, IsADirectoryError):
            (folder / name).unlink()


@dataclass
class Outputs:
    """What a run wrote, and what it was asked for but could not write.

    Attributes:
        written: The files written.
        missing: One phrase per output not made, naming it and why (``figure out/h.png not
            written: Is a directory``); empty when everything asked for was written.
    """

    written: list[Path] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)

    def miss(self, what: str, path, error: BaseException | str) -> None:
        """Record that ``what`` (``"figure"``, ``"--export-html"``) at ``path`` was not written."""
        self.missing.append(f"{what} {shown(Path(path))} not written: {reason(error)}")

    def add(self, other: Outputs) -> None:
        self.written += other.written
        self.missing += other.missing


def reason(error: BaseException | str) -> str:
    """Why an output failed, on one line: an OSError's own words (``Is a directory``), another
    error's type and message, cut (a file name or a value it repeats would be whole)."""
    if isinstance(error, str):
        return one_line(error, 2 * SHOWN_CHARS)
    if isinstance(error, FileExistsError) and error.filename and not os.path.isdir(error.filename):
        return f"{shown(Path(error.filename))} is a file, not a folder"  # (mkdir's own words)
    if isinstance(error, OSError) and error.strerror:
        return error.strerror
    if isinstance(error, NnacError):  # its message says what it is
        return one_line(str(error), 2 * SHOWN_CHARS)
    text = one_line(" ".join(str(error).split()), SHOWN_CHARS)
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def _saved_log(log, folder: Path) -> tuple[tuple[Path, Path], str | None]:
    """``log.save(folder / "log")``, or, if that fails, the log saved in a new temporary folder and
    a phrase that says so."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        return log.save(folder / "log"), None
    except OSError as error:
        rescue = Path(tempfile.mkdtemp(prefix="nnac-rescue-"))
        paths = log.save(rescue / "log")
        return paths, (f"could not write the log into {shown(folder)} ({reason(error)}); it is "
                       f"saved in {rescue}/ instead")  # fmt: skip


def save_log(log, folder: Path) -> tuple[Path, Path]:
    """``log.save(folder / "log")``, or, if that fails, into a new temporary folder (with a warning
    naming both). Returns the two files written."""
    paths, problem = _saved_log(log, Path(folder))
    if problem:
        warnings.warn(problem, NnacWarning, stacklevel=2)
    return paths


def write_results(log, robot, folder: Path, figures: bool) -> Outputs:
    """Write the log, its summary and (optionally) the figures into ``folder``.

    The figures of an earlier run in the folder are removed first; the log is saved before any
    figure (and saved elsewhere if it cannot be saved here). Nothing that fails stops the rest:
    each output not made is in the result's :attr:`~Outputs.missing`.
    """
    from nnac.output import plots

    folder = Path(folder)
    outputs = Outputs()
    for name in FIGURE_NAMES:
        try:
            remove_stale_figures(folder, (name,))
        except OSError as error:  # a folder of that name, a read-only folder
            outputs.missing.append(f"a figure an earlier run left, {shown(folder / name)}, "
                                   f"could not be removed: {reason(error)}")  # fmt: skip
    (npz, summary), problem = _saved_log(log, folder)
    outputs.written += [npz, summary]
    if problem:
        outputs.missing.append(problem)
    if not figures or log.t.size <= 1:
        return outputs
    if problem:
        outputs.missing.append(f"the figures were not drawn into {shown(folder)} either")
        return outputs
    drawn = {"tool_path.png": lambda path: plots.plot_tool_path(log, path),
             "configurations.png": lambda path: plots.plot_configurations(log, robot, path),
             "tracking_error.png": lambda path: plots.plot_tracking_error(log, path)}  # fmt: skip
    if log.h is not None:
        drawn["h.png"] = lambda path: plots.plot_h(log, path)
    for name, draw in drawn.items():
        add_figure(outputs, folder / name, draw)
    return outputs


def add_figure(outputs: Outputs, path: Path, draw) -> None:
    """``draw(path)`` into ``outputs``: the path written, or why not. Any error of matplotlib's
    (they are many) or of the disk is caught: the log is already saved, and the other figures
    are still drawn."""
    try:
        outputs.written.append(draw(path))
    except Exception as error:  # matplotlib's errors are many (see above)
        outputs.miss("figure", path, error)
