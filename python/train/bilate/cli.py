"""The `bilate` command line (DESIGN §9).

Exit codes: 0 success, 2 bad input or usage (one line on stderr, `bilate: error: …`, never a
traceback), 130 interrupted. The subcommands are listed here and defined in
`bilate.cli_commands`, their options generated from the config dataclasses
(`bilate.cli_options`). Subcommands import their heavy modules (torch) lazily and add their
options only when parsed or asked for help, so that `bilate --version` and `--help` stay
fast.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from bilate import __version__
from bilate import cli_commands as cmd
from bilate.cli_commands import EXIT_OK, UsageError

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


def _command(
    sub: argparse._SubParsersAction,
    name: str,
    populate: Callable[[argparse.ArgumentParser], None],
    run: Callable[[argparse.Namespace], int],
    **texts: str,
) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, **texts)
    parser.populate = populate  # type: ignore[attr-defined]  # _Parser runs it on first use
    parser.set_defaults(func=run)
    return parser


def _add_commands(sub: argparse._SubParsersAction) -> None:
    """Adds every subcommand to `sub`, its options added on first use (`_Parser.populate`)."""
    _command(
        sub,
        "dataset-info",
        cmd.dataset_info_options,
        cmd.run_dataset_info,
        help="load a folder of demonstration MCAPs and print shapes and statistics as JSON",
        description="Load every *.mcap trial of FOLDER as the training data of METHOD and "
        "print the split shapes and the normalisation statistics as JSON.",
    )
    _command(
        sub,
        "collect",
        cmd.collect_options,
        cmd.run_collect,
        help="record demonstrations of the simulated operator and partner",
        description="Teleoperated trials under 4ch or position-symmetric control, one MCAP per "
        "trial in --out; only successful trials are kept (failures are retried with new "
        "seeds up to --max-attempts-per-food). Writes OUT/collect.json with what was "
        "discarded and why.",
    )
    _command(
        sub,
        "eval",
        cmd.eval_options,
        cmd.run_eval,
        help="evaluate a trained policy in closed loop on the paper's conditions",
        description="Lock-step autonomous trials of the model (policy period and latency "
        "20 ms, emulated) on the 12 conditions of the paper's Table III, or on scenario "
        "files; writes OUT/results.json (every verdict) and OUT/table.md.",
    )
    policy = sub.add_parser("policy", help="the policy host (subcommand: serve)")
    psub = policy.add_subparsers(
        dest="policy_command", metavar="SUBCOMMAND", parser_class=_Parser, required=True
    )
    _command(
        psub,
        "serve",
        cmd.serve_options,
        cmd.run_policy_serve,
        help="answer bilated's state frames with a trained policy over shared memory",
        description="Subscribe to PREFIX/state, answer every frame on PREFIX/command with the "
        "policy's command (LSTM state carried, reset on a new episode). Runs until "
        "SIGTERM/SIGINT (or --max-frames), then prints its counters as JSON. The host is "
        "the Rust binary bilate-policy-host (make policy-host; torch embedded through PyO3), "
        "which replaces this process; --host python runs the Python fallback instead.",
    )
    _command(
        sub,
        "train",
        cmd.train_options,
        cmd.run_train,
        help="train the LSTM policy of METHOD on a folder of demonstrations",
        description="Train the paper's model (2 LSTM layers x 50 + linear; MSE, Adam, batch "
        "100) on every *.mcap trial of --data and write the model folder --out "
        "(model.safetensors, model.json, train_config.json, history.json, loss.png). The "
        "folder appears only when complete. Under torchrun (e.g. `torchrun "
        "--nproc_per_node=2 -m bilate.cli train ...`) it trains with DDP; rank 0 writes.",
    )
    _command(
        sub,
        "experiment",
        cmd.experiment_options,
        cmd.run_experiment,
        help="the paper's comparative experiment end to end (Table III) with a report",
        description="Collect 4ch and position-symmetric demonstrations, train SM-4CH, SS-4CH "
        "and SM-w/o-Force (and the protocol's remedies), evaluate each on the paper's 12 "
        "conditions and the held-out ones, run the replay diagnostics, and write "
        "OUT/report.md, OUT/results.json and OUT/figures. Complete stages are reused: a "
        "re-run after a crash resumes. Prints the Table III-shaped table at the end.",
    )
    _command(
        sub,
        "show",
        cmd.show_options,
        cmd.run_show,
        help="draw what happened in one recorded trial (PNG, or an animated GIF)",
        description="Side and top views of plates A and B and the spoon, fork and food paths "
        "(colour shade = time) with the phase events marked, the phases of operator and "
        "partner, the contact forces over time and the verdict, from the trial's /world and "
        "/events channels (plates from its scenario.toml). --out F.gif animates the two "
        "views. Prints the file written, the phases and the verdict as JSON.",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser: the subcommands of `bilate.cli_commands`."""
    parser = _Parser(
        prog="bilate",
        description="Imitation learning based on bilateral control: data, training, evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"bilate {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_commands(sub)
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
