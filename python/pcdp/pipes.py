"""Console scripts end quietly when their stdout is closed (``pcdp-explore ... | head -c 1``),
as Unix tools do: exit status 141 (128 + SIGPIPE) and no ``BrokenPipeError`` traceback."""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import Any

#: Exit status after stdout was closed: what a shell reports for a tool the closed pipe stopped.
EXIT_BROKEN_PIPE = 141


def quiet_broken_pipe(main: Callable[..., int]) -> Callable[..., int]:
    """Wraps a console script's ``main``: a write into a closed stdout ends it with
    :data:`EXIT_BROKEN_PIPE` instead of a traceback (stdout is pointed at ``/dev/null`` so the
    interpreter's final flush stays quiet too)."""

    @functools.wraps(main)
    def run(*args: Any, **kwargs: Any) -> int:
        try:
            status = main(*args, **kwargs)
            sys.stdout.flush()
            return status
        except BrokenPipeError:
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, sys.stdout.fileno())
                os.close(devnull)
            except (OSError, ValueError):  # stdout without a file descriptor (captured)
                pass
            return EXIT_BROKEN_PIPE

    return run
