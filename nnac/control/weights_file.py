"""The file a :class:`~nnac.control.loop.ClosedLoop` saves its learnt weights to: an ``.npz`` holding
the controller's state and a JSON description (the controller's kind and network shape, the arm's
joint names, the task rows) that a later load must match."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from nnac.atomic import AtomicFile
from nnac.checks import checked_path, shown
from nnac.exceptions import NnacError, WeightsMismatchError

#: The description entries a loaded file must share with the loop that loads it.
MATCHED = ("controller", "joint_names", "task_rows")
#: The largest state a weights file may hold [bytes]; a network's weights take a few kB to MB.
STATE_BUDGET = 2**30
#: The largest description [bytes of its text array: 4 per character].
DESCRIPTION_BUDGET = 2**20


def weights_description(controller, robot, task) -> dict:
    """What a weights file records of the loop that saved it, and a load must match: the
    controller's kind and network shape, the arm's joint names, the task's rows (tool, all)."""
    kind = {k: v for k, v in controller.to_dict().items() if k in ("kind", "shape")}
    return {
        "controller": kind,
        "joint_names": list(robot.joint_names),
        "task_rows": [task.tool_dimension, task.dimension],
    }


def write_weights(path: str | Path, state: np.ndarray, description: dict) -> Path:
    """Write ``state`` (the controller's flat learnt state) and ``description`` to ``path`` with the
    suffix .npz, atomically; returns the file."""
    path = checked_path(path, "weights file").with_suffix(".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(description)
    with AtomicFile(path, "wb") as handle:
        np.savez(handle, state=state, description=np.array(text))
    return path


def read_weights(path: str | Path, description: dict) -> np.ndarray:
    """The state saved in ``path`` by :func:`write_weights`, once its description matches
    ``description`` on every :data:`MATCHED` entry.

    The file is read no further than its arrays' headers until they are known to be what
    :func:`write_weights` writes: a 1-D float state of at most :data:`STATE_BUDGET` bytes and a
    text description of at most :data:`DESCRIPTION_BUDGET`.

    Raises:
        ConfigurationError: a path that is not a str or path-like, or holds a control character.
        NnacError: a missing or unreadable file, arrays of another kind or size than nnac writes,
            or a description that is not a JSON object with the :data:`MATCHED` entries.
        WeightsMismatchError: weights of another controller, arm or task.
    """
    path = checked_path(path, "weights file")
    try:
        with np.load(path, allow_pickle=False) as data:
            _check_headers(path, data)
            state, text = data["state"], data["description"]
            saved = json.loads(str(text))
    except NnacError:
        raise
    except FileNotFoundError:
        raise NnacError(f"{path}: no such weights file") from None
    except Exception as error:  # zip, key and JSON errors all mean the same here
        raise NnacError(f"{path}: not an nnac weights file ({type(error).__name__})") from None
    if not isinstance(saved, dict):
        raise NnacError(f"{path}: not an nnac weights file (its description is a JSON "
                        f"{type(saved).__name__}, not an object)")  # fmt: skip
    missing = [key for key in MATCHED if key not in saved]
    if missing:
        raise NnacError(f"{path}: not an nnac weights file (its description has no "
                        f"{', '.join(missing)})")  # fmt: skip
    for key in MATCHED:
        if saved[key] != description[key]:
            raise WeightsMismatchError(
                "weights",
                f"{path} holds {key} {shown(saved[key])}, this loop has {description[key]}",
                key,
                description[key],
                saved[key],
                path,
            )
    return state


def _check_headers(path: Path, data) -> None:
    """Refuse, from the .npy headers alone, a state that is not a 1-D float array within
    STATE_BUDGET, or a description that is not a 0-d text array within DESCRIPTION_BUDGET."""
    for name, kinds, dims, budget in (("state", "f", 1, STATE_BUDGET),
                                      ("description", "U", 0, DESCRIPTION_BUDGET)):  # fmt: skip
        if name not in data.files:
            raise NnacError(f"{path}: not an nnac weights file (no {name})")
        with data.zip.open(f"{name}.npy") as member:
            version = np.lib.format.read_magic(member)
            readers = {
                (1, 0): np.lib.format.read_array_header_1_0,
                (2, 0): np.lib.format.read_array_header_2_0,
            }  # what np.savez writes
            if version not in readers:
                raise NnacError(f"{path}: not an nnac weights file (a .npy of version {version})")
            shape, _, dtype = readers[version](member)
        size = dtype.itemsize * math.prod(shape)
        if dtype.kind not in kinds or len(shape) != dims or size > budget:
            raise NnacError(
                f"{path}: not an nnac weights file (its {name} is a {dtype} array of shape "
                f"{shape}: nnac writes {'a 1-D float' if dims else 'a text'} array of at most "
                f"{budget} bytes)"
            )
