"""One writer per output: an exclusive ``flock`` on a lock file in the output folder, holding the
holder's process id, released by the OS when the process ends or dies. It is the lock the Rust
writers take (``pcdp demos``, ``pcdp eval`` and so ``pcdp-eval``, whose ``_core.Evaluation``
holds ``.pcdp.lock``), so Rust and Python writers exclude each other; ``pcdp-train`` holds
``.NAME.lock`` beside the checkpoint ``NAME`` it writes (:func:`for_checkpoint`), removed again
when it lets go."""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

#: The lock file of a folder's single writer (evaluations).
LOCK_FILE = ".pcdp.lock"


class OutputLocked(ValueError):
    """Another process holds the lock."""


class OutputLock:
    """A held lock; :meth:`release` (or the end of the process) lets go of it."""

    def __init__(self, fd: int, path: Path, remove: bool) -> None:
        self._fd: int | None = fd
        self.path = path
        self._remove = remove

    def release(self) -> None:
        """Releases the lock; a lock taken with ``remove`` deletes its file first (while still
        holding it, so a waiting writer re-checks the file it locked)."""
        if self._fd is not None:
            if self._remove:
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> OutputLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def acquire(folder: str | os.PathLike[str], name: str = LOCK_FILE, remove: bool = False) -> OutputLock:
    """Takes the exclusive lock on ``folder/name`` without waiting and writes this process's id
    into it; :class:`OutputLocked` (a ``ValueError``) names the folder and the holder's pid.
    With ``remove`` the file is deleted when the lock is released."""
    path = Path(folder) / name
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise OutputLocked(
                f"{folder}: another run writes into this folder (process {pid}, lock file {path}); "
                "wait for it to finish or choose another folder"
            ) from None
        except OSError:
            os.close(fd)
            raise
        # A holder that removes its file may have done so between our open and lock: then the
        # file we locked is no longer the one at ``path``; try again.
        try:
            current = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            current = False
        if current:
            break
        os.close(fd)
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return OutputLock(fd, path, remove)


def for_checkpoint(out: str | os.PathLike[str]) -> contextlib.AbstractContextManager:
    """The lock of a training run that writes checkpoint ``out``: ``.NAME.lock`` beside it,
    removed on release. None on ``torchrun`` ranks other than 0 (they do not write), nor when the
    folder is missing (``pcdp-train`` reports that itself)."""
    out = Path(out)
    if os.environ.get("RANK", "0") != "0" or not out.parent.is_dir() or out.is_dir():
        return contextlib.nullcontext()
    return acquire(out.parent, f".{out.name}.lock", remove=True)
