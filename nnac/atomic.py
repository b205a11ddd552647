"""Files that appear whole or not at all: written beside their final name, then renamed onto it."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


class AtomicFile:
    """Open a temporary file beside ``path``; rename it onto ``path`` only once fully written.

    Use as ``with AtomicFile(path, "wb") as handle: ...``: an exception (or a signal) inside the
    block, or a failed rename, leaves ``path`` as it was and no temporary file behind.

    Args:
        path: The final file.  mode: ``"w"`` or ``"wb"``.  encoding: For text mode.
    """

    def __init__(self, path: str | Path, mode: str, encoding: str | None = None):
        self.path, self.mode, self.encoding = Path(path), mode, encoding

    def __enter__(self):
        fd, self.tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.")
        self.handle = os.fdopen(fd, self.mode, encoding=self.encoding)
        return self.handle

    def __exit__(self, kind, value, traceback):
        try:
            self.handle.close()
            if kind is None:
                os.chmod(self.tmp, 0o644)  # mkstemp makes it private; results are ordinary files
                os.replace(self.tmp, self.path)
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.tmp)  # gone after a successful rename; removed after a failure
        return False
