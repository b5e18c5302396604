"""One writer per output folder: `with FolderLock(out / ".lock"): ...`.

A second run on a folder another live run is writing is refused with an error naming the folder and
the process; the lock of a run that died (its process is gone, e.g. killed) is taken over, so a killed
run costs nothing but itself. The lock file holds the writer's process id and is removed on exit,
also when the run raises.
"""

from __future__ import annotations

import os
from pathlib import Path

from agrnav.errors import BadArgumentError


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by another user
        return True
    return True


class FolderLock:
    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    def __enter__(self) -> FolderLock:
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    pid = int(self.path.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and pid != os.getpid() and _alive(pid):
                    raise BadArgumentError(f"{self.path.parent}: expected no other run writing this folder, found "
                                           f"one (process {pid}, lock file {self.path.name})") from None
                self.path.unlink(missing_ok=True)  # stale: its run died
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            return self
        raise BadArgumentError(f"{self.path}: expected to take the folder's lock, found it taken twice in a row")

    def __exit__(self, *exc) -> None:
        self.path.unlink(missing_ok=True)
