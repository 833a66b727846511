"""The console scripts: one module per command (``pcdp-train``, ``pcdp-eval``, ``pcdp-explore``,
``pcdp-demos``, ``pcdp-figure``), each with ``parse_args`` and ``main``; the work they start lives
in the library modules beside this package."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any


def command_parser(prog: str, doc: str | None) -> argparse.ArgumentParser:
    """The parser of console script ``prog``: the first paragraph of its module docstring ``doc``
    as the description, every option's default in ``--help``."""
    return argparse.ArgumentParser(
        prog=prog,
        description=(doc or "").split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )


def add_maps_or_generate(p: argparse.ArgumentParser, maps_help: str, generate_help: str) -> None:
    """The required choice ``--maps DIR | --generate N`` of the commands that run many maps."""
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--maps", type=str, help=maps_help)
    src.add_argument("--generate", type=int, help=generate_help)


def print_json_result(prog: str, run: Callable[[argparse.Namespace], Any], args: argparse.Namespace) -> int:
    """``run(args)`` printed as JSON (exit status 0), or a bad input or file as one line
    ``prog: message`` on stderr (exit status 2)."""
    try:
        result = run(args)
    except (OSError, ValueError) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    print(json.dumps(result, indent=2))
    return 0
