"""``python -m pcdp`` (and the wheel's ``pcdp`` console script): the Rust ``pcdp`` command line
(``maps``, ``run``, ``demos``, ``eval``, ``bench``), run inside the extension, so a ``pip
install`` of the wheel has the whole tool without a Rust toolchain; ``pcdp eval`` with a Python
method (``py:MODULE:ATTR``, :mod:`pcdp.user`) runs in ``pcdp-eval``'s harness. Model names refer to the
models :func:`pcdp.runtime.models_dir` finds (the wheel's own unless ``$PCDP_MODELS`` is set)."""

from __future__ import annotations

import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``pcdp`` with ``argv`` (default: the process arguments); returns its exit status."""
    import os

    from . import _core
    from .runtime import models_dir

    os.environ.setdefault("PCDP_MODELS", str(models_dir()))
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["eval"] and any("py:" in a for a in args[1:]):
        # A Python method (pcdp.user) runs in Python worker processes: pcdp-eval's harness,
        # which takes the arguments of `pcdp eval`.
        from .cli.eval import main as pcdp_eval

        return pcdp_eval(args[1:])
    sys.stdout.flush()
    return _core.cli(args)


if __name__ == "__main__":
    raise SystemExit(main())
