"""The console scripts: one module per command (``pcdp-train``, ``pcdp-eval``, ``pcdp-explore``,
``pcdp-demos``, ``pcdp-figure``), each with ``parse_args`` and ``main``; the work they start lives
in the library modules beside this package."""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from collections.abc import Callable
from typing import Any

from ..constants import (  # noqa: F401  (re-exported: the commands' bounds)
    MAX_AGENTS,
    MAX_EPISODES_PER_PLANNER,
    MAX_MAPS,
    MAX_ROTATE_MB,
    MAX_STEPS,
    MAX_THREADS,
)


class ReadableDefaultsFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` with each default shown once and readably: ``(default: X)`` is added only where
    it tells something, not for a required option, a flag (default False), an option without a
    default (None or ``""``) or one whose help text already speaks of its default; a list or tuple
    default reads ``a, b``, not as a Python repr. The description and the
    examples at the end keep their line breaks."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (
            action.required
            or default is None
            or default is False
            or default == ""
            or default is argparse.SUPPRESS
            or not action.option_strings
            or "default" in text
        ):
            return text
        if isinstance(default, (list, tuple)):
            default = ", ".join(str(v) for v in default)
        elif isinstance(default, str) and "," in default and " " not in default:
            default = ", ".join(default.split(","))  # a name list, wrapped between names
        return f"{text} (default: {str(default).replace('%', '%%')})"

    def _split_lines(self, text: str, width: int) -> list[str]:
        """Help text wrapped between words, never inside a hyphenated name (``dare-rerank``)."""
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)


def examples(prog: str, doc: str | None) -> list[str]:
    """The example command lines of a module docstring ``doc``: its indented lines that start with
    ``prog``, each with the continuation lines after a trailing backslash."""
    lines, out, going_on = (doc or "").splitlines(), [], False
    for line in lines:
        text = line.strip()
        if line.startswith("    ") and (text.startswith(prog + " ") or going_on):
            out.append(line[4:].rstrip())
            going_on = text.endswith("\\")
        else:
            going_on = False
    return out


def command_parser(prog: str, doc: str | None, readable_defaults: bool = True) -> argparse.ArgumentParser:
    """The parser of console script ``prog``: the first paragraph of its module docstring ``doc``
    as the description and the docstring's examples (:func:`examples`, at least one) at the end
    of ``--help``, each default once (:class:`ReadableDefaultsFormatter`; ``readable_defaults``
    False: argparse's own ``(default: X)`` after every option)."""
    found = examples(prog, doc)
    if not found:
        raise ValueError(f"{prog}: the module docstring has no example command line")
    formatter = ReadableDefaultsFormatter if readable_defaults else argparse.ArgumentDefaultsHelpFormatter
    return argparse.ArgumentParser(
        prog=prog,
        description=(doc or "").split("\n\n")[0],
        epilog="examples:\n" + "\n".join("  " + line for line in found),
        formatter_class=formatter,
    )


#: Seeds are unsigned 64-bit integers (the simulator's and torch's).
MAX_SEED = 2**64 - 1


def int_range(low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse ``type``: a decimal integer in ``low..=high`` (no upper end if None); anything
    else is an argparse error (exit status 2) naming the option, the value and the range."""

    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low or (high is not None and value > high):
            where = f"at least {low}" if high is None else f"in {low}..={high}"
            raise argparse.ArgumentTypeError(f"must be {where}, got {value}")
        return value

    parse.__name__ = "integer"
    parse.__doc__ = f"An integer in {low}..={'' if high is None else high} (argparse ``type``)."
    return parse


#: Argument types: a seed (0..=2^64-1), a count of at least 1, a count that may be 0, an agent
#: count, a decision limit, a thread count.
SEED = int_range(0, MAX_SEED)
POSITIVE = int_range(1)
NON_NEGATIVE = int_range(0)
AGENTS = int_range(1, MAX_AGENTS)
STEPS = int_range(1, MAX_STEPS)
THREADS = int_range(1, MAX_THREADS)


def check_seed_range(p: argparse.ArgumentParser, seed: int, count: int, what: str) -> None:
    """An argparse error unless the ``count`` seeds ``seed, seed + 1, ...`` are all seeds."""
    if count > 0 and seed + count - 1 > MAX_SEED:
        p.error(f"--seed {seed} with {count} {what}: seeds past {MAX_SEED} (2^64 - 1)")


def add_maps_or_generate(p: argparse.ArgumentParser, maps_help: str, generate_help: str) -> None:
    """The required choice ``--maps DIR | --generate N`` of the commands that run many maps."""
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--maps", type=str, help=maps_help)
    src.add_argument("--generate", type=int_range(1, MAX_MAPS), metavar="N", help=generate_help)


def print_json_result(
    prog: str,
    run: Callable[[argparse.Namespace], Any],
    args: argparse.Namespace,
    show: Callable[[Any], str] | None = None,
) -> int:
    """``run(args)`` printed as JSON, or as ``show(result)`` where given (exit status 0), or a bad
    input or file as one line ``prog: message`` on stderr (exit status 2)."""
    try:
        result = run(args)
    except (OSError, ValueError) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    print(json.dumps(result, indent=2) if show is None else show(result))
    return 0
