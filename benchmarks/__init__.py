"""Scripts that print figures (docs/benchmarks.md). Each runs from the project root as a module:

    python -m benchmarks.<name> [options] [key=value ...]

(``benchmarks`` is a package beside ``stages``: run so, both import with the editable install alone, no path set).
A script that reads the configuration composes it as a stage does (``stages.cli.compose_config``), with the Hydra
overrides given on its command line (``key=value``, ``+group=option``, ``~key``, ``method=x`` for ``+method=x``).

Nothing heavy is imported here: a script may set thread counts before numpy is imported (``sift_speed``).
"""

from __future__ import annotations

import argparse
import sys


def add_overrides(parser: argparse.ArgumentParser) -> None:
    """The positional Hydra overrides a script composes its configuration with (``args.overrides``)."""
    parser.add_argument("overrides", nargs="*", default=[], metavar="key=value",
                        help="Hydra overrides of conf/, as the stages take them (e.g. rectify.width=320)")


def _is_override(word: str) -> bool:
    return not word.startswith("-") and ("=" in word or word.startswith("~"))


def parse_args(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> argparse.Namespace:
    """The options, with the overrides anywhere among them (after a list option too: ``--methods a b key=value``);
    the value of an option that takes one (``--grid key=v1,v2``) stays the option's. A word that is no override
    where the overrides go is refused in one line."""
    argv = sys.argv[1:] if argv is None else list(argv)
    by_name = {name: action for action in parser._actions for name in action.option_strings}
    words, overrides, values = [], [], 0
    for i, word in enumerate(argv):
        if word == "--":
            words += argv[i:]
            break
        if values:  # the value of the option before
            values -= 1
            words.append(word)
        elif word.startswith("-") and word in by_name:
            nargs = by_name[word].nargs
            values = 1 if nargs is None else nargs if isinstance(nargs, int) else 0
            words.append(word)
        elif _is_override(word):
            overrides.append(word)
        else:
            words.append(word)
    args = parser.parse_intermixed_args(words)
    args.overrides = [*overrides, *getattr(args, "overrides", [])]
    bad = [o for o in args.overrides if not _is_override(o)]
    if bad:
        parser.error(f"{bad[0]!r} is not a Hydra override (key=value)")
    return args
