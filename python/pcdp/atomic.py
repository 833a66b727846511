"""Files written whole or not at all: :func:`replacing` writes one or more files to temporary
files beside them and renames them over their paths only when every write succeeded.

The temporary files are created exclusively (``O_EXCL``: a planted file or link at their name is
never followed) under short names of their own (``.NAME.XXXXXXXX.tmp``, ``NAME`` cut to 64
characters), so a long path name cannot make the temporary name too long. On any error every
temporary file is removed and the paths keep what they held.

    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> a, b = os.path.join(d, "a"), os.path.join(d, "b")
    >>> with replacing(a, b) as (fa, fb):
    ...     _ = fa.write(b"one"), fb.write(b"two")
    >>> sorted(os.listdir(d)), open(b, "rb").read()
    (['a', 'b'], b'two')
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


@contextmanager
def replacing(*paths: str | os.PathLike) -> Iterator[list[BinaryIO]]:
    """One binary file open for writing per path; on a clean exit each is flushed to disk and
    renamed over its path, in the order given; on an error none is and all are removed."""
    targets = [Path(p) for p in paths]
    umask = os.umask(0)
    os.umask(umask)
    mode = 0o666 & ~umask
    files: list[BinaryIO] = []
    temps: list[Path] = []
    try:
        for path in targets:
            fd, name = tempfile.mkstemp(prefix=f".{path.name[:64]}.", suffix=".tmp", dir=path.parent)
            temps.append(Path(name))
            os.fchmod(fd, mode)  # as an ordinary new file (mkstemp's are private)
            files.append(os.fdopen(fd, "wb"))
        yield files
        for f in files:
            f.flush()
            os.fsync(f.fileno())
            f.close()
        for tmp, path in zip(temps, targets, strict=True):
            os.replace(tmp, path)
    finally:
        for f in files:
            f.close()
        for tmp in temps:
            tmp.unlink(missing_ok=True)
