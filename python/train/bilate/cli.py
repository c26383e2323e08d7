"""The `bilate` command line (DESIGN §9).

Exit codes: 0 success, 2 bad input or usage (one line on stderr, `bilate: error: …`, never a
traceback), 130 interrupted. Subcommands import their heavy modules (torch) lazily so that
`bilate --version` and `--help` stay fast.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from bilate import __version__

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """Bad command-line input; printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage dump) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _error(message: str) -> int:
    print(f"bilate: error: {' '.join(str(message).split())}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _cmd_dataset_info(args: argparse.Namespace) -> int:
    from bilate.dataset import load_trials

    trials = load_trials(
        args.folder,
        args.method,
        target=args.target,
        all_phases=not args.phase0_only,
        normalization=args.normalization,
        val_fraction=args.val_fraction,
        seed=args.seed,
    )
    json.dump(trials.info(), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (subcommands are added here as they land)."""
    parser = _Parser(
        prog="bilate",
        description="Imitation learning based on bilateral control: data, training, evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"bilate {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    info = sub.add_parser(
        "dataset-info",
        help="load a folder of demonstration MCAPs and print shapes and statistics as JSON",
        description="Load every *.mcap trial of FOLDER as the training data of METHOD and "
        "print the split shapes and the normalisation statistics as JSON.",
    )
    info.add_argument("folder", metavar="FOLDER", help="folder with one MCAP file per trial")
    info.add_argument(
        "--method",
        required=True,
        choices=["sm-4ch", "ss-4ch", "sm-wo-force"],
        help="learning method: input slave state, target master (sm-*) or slave (ss-4ch)",
    )
    info.add_argument(
        "--target",
        default="absolute",
        choices=["absolute", "residual"],
        help="absolute state 20 ms ahead (paper) or residual against the slave (DESIGN §5)",
    )
    info.add_argument(
        "--normalization",
        default="minmax",
        choices=["minmax", "zscore"],
        help="minmax: training data to [-1, 1] per channel; zscore: zero mean, unit std",
    )
    info.add_argument(
        "--phase0-only", action="store_true", help="use phase offset 0 only (no extra sequences)"
    )
    info.add_argument(
        "--val-fraction", type=float, default=0.2, help="fraction of trials for validation"
    )
    info.add_argument("--seed", type=int, default=0, help="seed of the train/validation split")
    info.set_defaults(func=_cmd_dataset_info)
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
        dataset = sys.modules.get("bilate.dataset")
        if dataset is not None and isinstance(exc, dataset.DatasetError):
            return _error(str(exc))
        raise


if __name__ == "__main__":
    sys.exit(main())
