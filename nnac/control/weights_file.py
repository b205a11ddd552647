"""The file a :class:`~nnac.control.loop.ClosedLoop` saves its learnt weights to: an ``.npz`` holding
the controller's state and a JSON description (the controller's kind and network shape, the arm's
joint names, the task rows) that a later load must match."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from nnac.atomic import AtomicFile
from nnac.exceptions import NnacError, WeightsMismatchError

#: The description entries a loaded file must share with the loop that loads it.
MATCHED = ("controller", "joint_names", "task_rows")


def write_weights(path: str | Path, state: np.ndarray, description: dict) -> Path:
    """Write ``state`` (the controller's flat learnt state) and ``description`` to ``path`` with the
    suffix .npz, atomically; returns the file."""
    path = Path(path).with_suffix(".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(description)
    with AtomicFile(path, "wb") as handle:
        np.savez(handle, state=state, description=np.array(text))
    return path


def read_weights(path: str | Path, description: dict) -> np.ndarray:
    """The state saved in ``path`` by :func:`write_weights`, once its description matches
    ``description`` on every :data:`MATCHED` entry.

    Raises:
        NnacError: a missing or unreadable file.
        WeightsMismatchError: weights of another controller, arm or task.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            state, saved = data["state"], json.loads(str(data["description"]))
    except FileNotFoundError:
        raise NnacError(f"{path}: no such weights file") from None
    except Exception as error:  # zip, key and JSON errors all mean the same here
        raise NnacError(f"{path}: not an nnac weights file ({type(error).__name__})") from None
    for key in MATCHED:
        if saved.get(key) != description[key]:
            raise WeightsMismatchError(
                "weights",
                f"{path} holds {key} {saved.get(key)}, this loop has {description[key]}",
                key,
                description[key],
                saved.get(key),
                path,
            )
    return state
