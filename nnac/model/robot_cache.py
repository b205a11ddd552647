"""The arms a process has loaded, kept for reuse, with the warnings each load gave.

A sweep's worker runs many cases on the same arm: reading and checking its URDF and choosing its
start posture once per process saves that time on every later case. The load's warnings (about
the URDF's inertias, friction, limits) are kept with the arm and given again at each use, so that
every case reports them, whichever cases its process ran before. They go through a registry of
their own, so that Python's default action (each warning once per place) still shows each once
in a plain run, and under the module they came from, so that a filter on that module holds.
"""

from __future__ import annotations

import functools
import sys
import warnings
from dataclasses import dataclass

from nnac.model.robot import Robot

#: Distinct loads kept per process.
CACHED_LOADS = 16


@dataclass(frozen=True)
class _Given:
    """A warning a load gave: what :func:`warnings.warn_explicit` needs to give it again."""

    message: Warning
    filename: str
    lineno: int
    module: str | None


def load_robot(
    name: str, tool: str | None, axes: str | None, locked: tuple | None, orientation: str
) -> Robot:
    """The arm of :meth:`Robot.load` with these arguments (``locked`` as sorted (joint, angle
    [rad]) pairs), loaded once per process; the load's warnings are given at every call.

    Raises:
        Whatever :meth:`Robot.load` raises, after the warnings the load gave up to then.
    """
    robot, given, registry = _loaded(name, tool, axes, locked, orientation)
    _give(given, registry)
    return robot


@functools.lru_cache(maxsize=CACHED_LOADS)
def _loaded(name, tool, axes, locked, orientation) -> tuple[Robot, tuple[_Given, ...], dict]:
    # catch_warnings is process-wide: another thread's warning during the load would be kept too.
    # A sweep's worker runs one case at a time, in one thread.
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            robot = Robot.load(
                name, tool, axes, None if locked is None else dict(locked), orientation=orientation
            )
    except Exception:  # not cached: the next call loads again, and warns again
        _give(_kept(caught), {})
        raise
    return robot, _kept(caught), {}


def _kept(caught: list[warnings.WarningMessage]) -> tuple[_Given, ...]:
    modules = _modules_by_file()
    return tuple(_Given(w.message, w.filename, w.lineno, modules.get(w.filename)) for w in caught)


def _modules_by_file() -> dict[str, str]:
    """Each imported module's dotted name by its file (where Python's warn took the name from)."""
    return {getattr(module, "__file__", None): name for name, module in list(sys.modules.items())}


def _give(given: tuple[_Given, ...], registry: dict) -> None:
    for warning in given:
        # module=None would drop the warning unseen: without it, Python names it by the file
        named = {} if warning.module is None else {"module": warning.module}
        warnings.warn_explicit(warning.message, type(warning.message), warning.filename,
                               warning.lineno, registry=registry, **named)  # fmt: skip


def cached_loads() -> int:
    """How many distinct loads this process keeps now."""
    return _loaded.cache_info().currsize
