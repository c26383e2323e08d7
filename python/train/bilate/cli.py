"""The `bilate` command line (DESIGN §9).

Exit codes: 0 success, 2 bad input or usage (one line on stderr, `bilate: error: …`, never a
traceback), 130 interrupted. The subcommands are `bilate.cli_commands`, their options
generated from the config dataclasses (`bilate.cli_options`); subcommands import their heavy
modules (torch) lazily, and add their options only when parsed or asked for help, so that
`bilate --version` and `--help` stay fast.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from bilate import __version__
from bilate.cli_commands import EXIT_OK, UsageError, add_commands

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_OK", "UsageError", "build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage dump) and exit code 2, and whose
    options may be added on first use (`populate`, set by `bilate.cli_commands`)."""

    populate: Callable[[argparse.ArgumentParser], None] | None = None

    def _populated(self) -> None:
        populate, self.populate = self.populate, None
        if populate is not None:
            populate(self)

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        self._populated()
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self._populated()
        return super().format_usage()

    def format_help(self) -> str:
        self._populated()
        return super().format_help()

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _error(message: str) -> int:
    print(f"bilate: error: {' '.join(str(message).split())}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _is_input_error(exc: Exception) -> bool:
    """Errors that mean bad input (one line, exit 2): data set, model folder, training config."""
    for module, name in (
        ("bilate.dataset", "DatasetError"),
        ("bilate.export", "ModelError"),
        ("bilate.train_config", "TrainError"),
        ("bilate.policy", "PolicyError"),
        ("bilate.collect", "CollectError"),
        ("bilate.evaluate", "EvalError"),
        ("bilate.serve", "ServeError"),
        ("bilate.protocol", "ProtocolError"),
        ("bilate.experiment_plan", "ExperimentError"),
        ("bilate.show", "ShowError"),
    ):
        loaded = sys.modules.get(module)
        if loaded is not None and isinstance(exc, getattr(loaded, name)):
            return True
    return False


def build_parser() -> argparse.ArgumentParser:
    """The argument parser: the subcommands of `bilate.cli_commands`."""
    parser = _Parser(
        prog="bilate",
        description="Imitation learning based on bilateral control: data, training, evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"bilate {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    add_commands(sub, _Parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `bilate` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            return _error("no command given (see bilate --help)")
        return args.func(args)
    except UsageError as exc:
        return _error(str(exc))
    except BrokenPipeError:
        # stdout closed early (`bilate ... | head`): not an error of ours; stay quiet.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_OK
    except KeyboardInterrupt:
        print("bilate: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        if _is_input_error(exc):
            return _error(str(exc))
        raise


if __name__ == "__main__":
    sys.exit(main())
