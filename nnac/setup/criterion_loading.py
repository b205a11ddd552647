"""A user's own criterion named in a scenario: found, built for the arm, and checked before any run.

A scenario names a :class:`~nnac.tasks.criteria.RedundancyCriterion` subclass of its own as

* ``"package.module:Class"``: a module importable from Python's path (``PYTHONPATH``);
* ``"path/to/file.py:Class"``: a Python file, executed as Python code like any import (so only
  name a file you trust); a relative path in a scenario file is taken relative to the file's
  folder (:func:`resolved_spec`), on the command line relative to the working directory;
* a table with its parameters, ``{name = "my_criteria.py:ElbowAt", target = 1.2}``: the
  parameters become keyword arguments of the class.

Where the class defines a classmethod ``for_arm(robot, q0, **parameters)``, that builds it instead,
so that a criterion can read the arm (its limits, n) and the start posture q0 [rad], (n,).
Whatever the user's code raises while it is loaded, built or checked
(:mod:`nnac.setup.criterion_check`) becomes one :class:`~nnac.exceptions.ConfigurationError` line
that names the spec, the error's type and its message.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from pathlib import Path

import numpy as np

from nnac.checks import SHOWN_CHARS, checked_path, label, one_line, shown
from nnac.exceptions import ConfigurationError
from nnac.tasks.criteria import RedundancyCriterion

#: Where a criterion's errors are reported.
WHERE = "strategy.criterion"
#: Modules executed from criterion files, by (path, modification time, size): a file is executed
#: once per process, again only where it changed.
_FILES: dict[tuple[str, int, int], object] = {}


def user_error(error: BaseException) -> str:
    """``Type: message`` of an exception raised by a user's code, on one line, truncated."""
    text = one_line(" ".join(str(error).split()), SHOWN_CHARS)
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def split_spec(spec) -> tuple[str, dict]:
    """A criterion entry's name and parameters: ``"name"`` → (name, {}); a table → (its ``name``,
    its other keys).

    Raises:
        ConfigurationError: anything but a string or a table with a string ``name``.
    """
    if isinstance(spec, str):
        return spec, {}
    if isinstance(spec, dict) and isinstance(spec.get("name"), str):
        return spec["name"], {key: value for key, value in spec.items() if key != "name"}
    raise ConfigurationError(
        WHERE,
        'must be a name ("rest_posture", "module:Class", "file.py:Class") or a table '
        f'{{name = "...", parameter = value, ...}}, got {shown(spec)}',
    )


def is_user_name(name: str) -> bool:
    """Whether a criterion name points at a user's class (``where:Class``), not a built-in one."""
    where, _, attribute = name.rpartition(":")
    return bool(where) and bool(attribute)


def _is_file(where: str) -> bool:
    return where.endswith(".py")


def resolved_spec(spec, folder: str | Path):
    """``spec`` (a criterion entry: a name, a table, a ``"a+b"`` sum or a list of terms) with each
    relative ``file.py:Class`` path made absolute against ``folder``; anything else unchanged (its
    errors are reported where it is used)."""
    if isinstance(spec, list):
        return [resolved_spec(term, folder) for term in spec]
    if isinstance(spec, str) and "+" in spec and ".py:" in spec:
        return "+".join(_resolved_term(part, folder) for part in spec.split("+"))
    return _resolved_term(spec, folder)


def _resolved_term(spec, folder: str | Path):
    name = spec.get("name") if isinstance(spec, dict) else spec
    if not isinstance(name, str) or not is_user_name(name):
        return spec
    where, _, attribute = name.rpartition(":")
    if not _is_file(where) or checked_path(where, WHERE).is_absolute():
        return spec
    absolute = f"{(Path(folder) / where).resolve()}:{attribute}"
    return {**spec, "name": absolute} if isinstance(spec, dict) else absolute


def _module_from_file(path: Path, name: str):
    if not path.is_file():
        raise ConfigurationError(WHERE, f"{label(name)}: no such file")
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key in _FILES:
        return _FILES[key]
    module_name = "nnac_criterion_" + hashlib.sha256(key[0].encode()).hexdigest()[:16]
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ConfigurationError(
            WHERE, f"{label(name)}: {shown(str(path))} cannot be loaded as Python"
        )
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module  # dataclasses and pickle look classes up there
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as error:
        sys.modules.pop(module_name, None)
        raise ConfigurationError(
            WHERE, f"{label(name)}: executing {label(path.name)} raised {user_error(error)}"
        ) from None
    _FILES[key] = module
    return module


def _module(where: str, name: str):
    try:
        return importlib.import_module(where)
    except ModuleNotFoundError as error:
        if error.name is not None and (where + ".").startswith(error.name + "."):
            raise ConfigurationError(
                WHERE,
                f"{label(name)}: no module named {shown(error.name)} on Python's path (PYTHONPATH)",
            ) from None
        raise ConfigurationError(
            WHERE, f"{label(name)}: importing {label(where)} raised {user_error(error)}"
        ) from None
    except (Exception, SystemExit) as error:
        raise ConfigurationError(
            WHERE, f"{label(name)}: importing {label(where)} raised {user_error(error)}"
        ) from None


def load_class(name: str) -> type[RedundancyCriterion]:
    """The class a ``"module:Class"`` or ``"file.py:Class"`` name points at.

    Raises:
        ConfigurationError: a missing file or module, one whose code raises, a missing attribute,
            or an attribute that is not a RedundancyCriterion subclass.
    """
    where, _, attribute = name.rpartition(":")
    if _is_file(where):
        module = _module_from_file(checked_path(where, WHERE), name)
    else:
        module = _module(where, name)
    try:
        found = getattr(module, attribute)
    except AttributeError:
        raise ConfigurationError(
            WHERE, f"{label(name)}: {label(where)} has no attribute {shown(attribute)}"
        ) from None
    except Exception as error:  # a module's own __getattr__
        raise ConfigurationError(
            WHERE, f"{label(name)}: reading {shown(attribute)} raised {user_error(error)}"
        ) from None
    if not (inspect.isclass(found) and issubclass(found, RedundancyCriterion)):
        raise ConfigurationError(
            WHERE, f"{label(name)}: {label(attribute)} is a {type(found).__name__}, not a subclass of "
            "nnac.RedundancyCriterion",
        )  # fmt: skip
    if inspect.isabstract(found):
        missing = ", ".join(sorted(found.__abstractmethods__))
        raise ConfigurationError(
            WHERE, f"{label(name)}: {label(attribute)} does not define {missing}"
        )
    return found


def _builder(cls: type) -> tuple[object, bool]:
    """What builds ``cls`` and whether it takes the arm first: ``for_arm`` where it is defined."""
    for_arm = getattr(cls, "for_arm", None)
    return (for_arm, True) if callable(for_arm) else (cls, False)


def check_parameters(name: str, parameters: dict) -> type[RedundancyCriterion]:
    """Load the class ``name`` points at and check that ``parameters`` fit its constructor (or its
    ``for_arm``), before any arm is loaded: a scenario's wrong key is refused as it is read.

    Raises:
        ConfigurationError: as :func:`load_class`, or parameters the class does not take.
    """
    cls = load_class(name)
    builder, takes_arm = _builder(cls)
    try:
        signature = inspect.signature(builder)
    except (TypeError, ValueError):  # no signature to read: the call itself will tell
        return cls
    try:
        signature.bind(*((None, None) if takes_arm else ()), **parameters)
    except TypeError as error:
        what = f"{cls.__name__}.for_arm" if takes_arm else cls.__name__
        raise ConfigurationError(
            WHERE, f"{label(name)}: wrong parameters for {what}{signature}: {user_error(error)}"
        ) from None
    return cls


def build(name: str, parameters: dict, robot, q0: np.ndarray) -> RedundancyCriterion:
    """The user's criterion ``name`` built with ``parameters`` for ``robot`` at the start q0 [rad],
    (n,): ``Class.for_arm(robot, q0, **parameters)`` where the class defines it, else
    ``Class(**parameters)``. Not yet checked (:func:`nnac.setup.criterion_check.check_criterion`).

    Raises:
        ConfigurationError: as :func:`check_parameters`, whatever the constructor raises, or a
            ``for_arm`` that returns no RedundancyCriterion.
    """
    cls = check_parameters(name, parameters)
    builder, takes_arm = _builder(cls)
    arguments = (robot, np.array(q0, dtype=float)) if takes_arm else ()
    try:
        criterion = builder(*arguments, **parameters)
    except (Exception, SystemExit) as error:
        what = "for_arm" if takes_arm else "building it"
        raise ConfigurationError(
            WHERE, f"{label(name)}: {what} raised {user_error(error)}"
        ) from None
    if not isinstance(criterion, RedundancyCriterion):
        raise ConfigurationError(
            WHERE, f"{label(name)}: for_arm returned a {type(criterion).__name__}, not a criterion"
        )
    return criterion
