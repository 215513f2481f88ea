"""The ``chute`` command line (also ``python -m sandbox``): parse, run the command,
and turn every expected error into one line on stderr with exit status 2."""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import matplotlib

from ..errors import ConfigError, ResultsError
from ..model.stop import Terminated
from ..store.run_folder import folder_status
from . import commands
from .parser import parser as parser_of_commands


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``chute`` with ``argv`` (default: the process's arguments); the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    matplotlib.use("Agg")  # the command line draws to files, never to a screen
    parser = parser_of_commands()
    args = parser.parse_args(argv)
    name = args.command or "chute"

    def one_line(message: Warning | str, category: type[Warning], *_: object) -> str:
        return f"chute {name}: warning: {message}\n"

    warnings.formatwarning = one_line  # type: ignore[assignment]
    command = commands.COMMANDS.get(args.command)
    if command is None:
        parser.print_help()
        return 2
    try:
        return command(args, argv)
    except (ConfigError, ResultsError, ValueError, ArithmeticError) as exc:
        print(f"chute {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a read-only or full disk, a path under a file, a dangling link
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"chute {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Terminated) as exc:
        # a stop may come at any moment, also between a command's own handlers
        hint = ""
        if args.command == "run":
            folder = args.resume or args.out
            if folder and folder_status(Path(folder)) == "complete":
                hint = f"; the run had completed: {folder} is whole"
            elif folder:
                hint = f"; continue it with: chute run --resume {folder}"
        elif args.command in ("sweep", "optimize"):
            hint = "; run the same command again to continue"
        print(f"chute {args.command}: interrupted{hint}", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130


if __name__ == "__main__":
    sys.exit(main())
