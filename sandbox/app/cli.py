"""The ``chute`` command line (also ``python -m sandbox``): parse, run the command,
and turn every expected error into one line on stderr with exit status 2."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ..errors import ConfigError, ResultsError
from . import commands
from .parser import parser as parser_of_commands


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``chute`` with ``argv`` (default: the process's arguments); the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = parser_of_commands()
    args = parser.parse_args(argv)
    command = commands.COMMANDS.get(args.command)
    if command is None:
        parser.print_help()
        return 2
    try:
        return command(args, argv)
    except (ConfigError, ResultsError, ValueError, ArithmeticError) as exc:
        print(f"chute {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"chute {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
