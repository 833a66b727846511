"""The console scripts: one module per command (``pcdp-train``, ``pcdp-eval``, ``pcdp-explore``,
``pcdp-demos``, ``pcdp-figure``), each with ``parse_args`` and ``main``; the work they start lives
in the library modules beside this package."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any


class ReadableDefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` with each default shown once: ``(default: X)`` is added only where it tells
    something, not for a required option, a flag (default False), an option without a default
    (None) or one whose help text already speaks of its default."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if action.required or action.default is None or action.default is False or "default" in text:
            return text
        return super()._get_help_string(action)


def command_parser(prog: str, doc: str | None, readable_defaults: bool = False) -> argparse.ArgumentParser:
    """The parser of console script ``prog``: the first paragraph of its module docstring ``doc``
    as the description, every option's default in ``--help`` (with ``readable_defaults``, each
    default once, see :class:`ReadableDefaultsFormatter`)."""
    return argparse.ArgumentParser(
        prog=prog,
        description=(doc or "").split("\n\n")[0],
        formatter_class=(
            ReadableDefaultsFormatter if readable_defaults else argparse.ArgumentDefaultsHelpFormatter
        ),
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
