"""The subcommands of `bilate` (`bilate.cli`): each one's parser and what it runs.

A subcommand's options are those of its config dataclass, generated from the fields
(`bilate.cli_options`: name, type, default and help come from the dataclass, once); the few
flags without a config field are declared here by hand (`--data`, `--out` and `--overwrite`
of train, `--no-progress`, `--host`, `--quick`, show's). Options are added when the
subcommand is parsed or its help printed (`populate`), so that `bilate --version` and
`bilate --help` import no config module (and so no torch).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

from bilate.cli_options import Option, add_config_options, config_kwargs, field_default

EXIT_OK = 0


class UsageError(Exception):
    """Bad command-line input; printed as one line, exit code 2."""


def _dump(obj: object) -> None:
    json.dump(obj, sys.stdout, indent=2)
    sys.stdout.write("\n")


def _no_progress(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _lazy(parser: argparse.ArgumentParser, populate: Callable[[argparse.ArgumentParser], None]):
    parser.populate = populate  # type: ignore[attr-defined]  # bilate.cli._Parser runs it


# dataset-info ------------------------------------------------------------------------------

DATASET_FIELDS = ("method", "target", "normalization", "all_phases", "val_fraction", "seed")


def _dataset_info_options(parser: argparse.ArgumentParser) -> None:
    from bilate.dataset_config import TARGETS, DatasetConfig
    from bilate.methods import METHODS
    from bilate.normalizer import NORMALIZATIONS

    parser.add_argument("folder", metavar="FOLDER", help="folder with one MCAP file per trial")
    add_config_options(
        parser,
        DatasetConfig,
        DATASET_FIELDS,
        {
            "method": Option(choices=METHODS),
            "target": Option(choices=TARGETS),
            "normalization": Option(choices=NORMALIZATIONS),
            "all_phases": Option(flag="--phase0-only", invert=True),
            "val_fraction": Option(metavar="F"),
        },
    )


def _cmd_dataset_info(args: argparse.Namespace) -> int:
    from bilate.dataset import load_trials
    from bilate.dataset_config import DatasetConfig

    _dump(load_trials(args.folder, **config_kwargs(DatasetConfig, args, DATASET_FIELDS)).info())
    return EXIT_OK


# train -------------------------------------------------------------------------------------

TRAIN_FIELDS = (
    "method",
    "epochs",
    "patience",
    "seed",
    "device",
    "target",
    "lr",
    "batch_size",
    "val_fraction",
    "input_noise",
    "threads",
    "init",
)


def _train_options(parser: argparse.ArgumentParser) -> None:
    from bilate.dataset_config import TARGETS
    from bilate.methods import METHODS
    from bilate.train_config import DEVICES, TrainConfig

    parser.add_argument(
        "--data", required=True, metavar="DIR", help="folder with one MCAP file per trial"
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="MODEL_DIR",
        help="model folder to write (must not exist, or be empty)",
    )
    add_config_options(
        parser,
        TrainConfig,
        TRAIN_FIELDS,
        {
            "method": Option(choices=METHODS),
            "device": Option(choices=DEVICES),
            "target": Option(choices=TARGETS),
            "val_fraction": Option(metavar="F"),
            "input_noise": Option(metavar="STD"),
            "init": Option(metavar="MODEL_DIR"),
        },
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing --out folder at the end"
    )
    _no_progress(parser)


def _cmd_train(args: argparse.Namespace) -> int:
    from bilate.distributed import dist_from_env
    from bilate.train import train
    from bilate.train_config import TrainConfig

    config = TrainConfig(**config_kwargs(TrainConfig, args, TRAIN_FIELDS))
    result = train(
        args.data, args.out, config, progress=not args.no_progress, overwrite=args.overwrite
    )
    if dist_from_env().is_main and result.out is not None:
        _dump({"model": str(result.out), **result.summary})
    return EXIT_OK


# collect -----------------------------------------------------------------------------------

COLLECT_FIELDS = (
    "method",
    "model",
    "beta",
    "out",
    "foods",
    "trials_per_food",
    "max_attempts_per_food",
    "seed",
    "keep_failures",
)


def _collect_options(parser: argparse.ArgumentParser) -> None:
    from bilate.collect import DRIVES, TRAINED_FOODS, CollectConfig

    def foods(text: str) -> tuple[str, ...]:
        return TRAINED_FOODS if text == "trained" else tuple(text.split(","))

    add_config_options(
        parser,
        CollectConfig,
        COLLECT_FIELDS,
        {
            "method": Option(choices=tuple(DRIVES)),
            "model": Option(metavar="MODEL_DIR"),
            "foods": Option(type=foods, metavar="trained|FOOD,..."),
        },
    )
    _no_progress(parser)


def _cmd_collect(args: argparse.Namespace) -> int:
    from bilate.collect import CollectConfig, collect

    config = CollectConfig(**config_kwargs(CollectConfig, args, COLLECT_FIELDS))
    summary = collect(config, progress=not args.no_progress)
    short = {k: summary[k] for k in ("kept", "discarded", "success_rate")}
    short["foods"] = {
        f: {k: v[k] for k in ("kept", "discarded", "failed", "reasons")}
        for f, v in summary["foods"].items()
    }
    _dump(short)
    return EXIT_OK


# eval --------------------------------------------------------------------------------------

EVAL_FIELDS = ("model", "conditions", "trials", "seed", "out", "backend", "timing", "batch")


def _eval_options(parser: argparse.ArgumentParser) -> None:
    from bilate.evaluate import BACKENDS, EvalConfig
    from bilate.timing import TIMINGS

    add_config_options(
        parser,
        EvalConfig,
        EVAL_FIELDS,
        {
            "model": Option(metavar="MODEL_DIR"),
            "conditions": Option(metavar="paper|FILE,..."),
            "backend": Option(choices=BACKENDS),
            "timing": Option(choices=TIMINGS),
        },
    )
    _no_progress(parser)


def _cmd_eval(args: argparse.Namespace) -> int:
    from bilate.evaluate import EvalConfig, evaluate, markdown_table

    config = EvalConfig(**config_kwargs(EvalConfig, args, EVAL_FIELDS))
    sys.stdout.write(markdown_table(evaluate(config, progress=not args.no_progress)))
    return EXIT_OK


# policy serve ------------------------------------------------------------------------------

SERVE_FIELDS = ("model", "backend", "prefix", "max_frames", "connect_timeout_s")


def _serve_options(parser: argparse.ArgumentParser) -> None:
    from bilate.serve import BACKENDS, ServeConfig

    add_config_options(
        parser,
        ServeConfig,
        SERVE_FIELDS,
        {
            "model": Option(metavar="MODEL_DIR"),
            "backend": Option(choices=BACKENDS),
            "connect_timeout_s": Option(metavar="S"),
        },
    )
    parser.add_argument(
        "--host",
        default="rust",
        choices=["rust", "python"],
        help="rust: bilate-policy-host (default; $BILATE_POLICY_HOST, else target/*/, else "
        "PATH); python: the Python host, the fallback without the Rust build",
    )


def _cmd_policy_serve(args: argparse.Namespace) -> int:
    from bilate.serve import ServeConfig, exec_rust_host, main_json

    config = ServeConfig(**config_kwargs(ServeConfig, args, SERVE_FIELDS))
    if args.host == "rust":
        exec_rust_host(config)  # does not return
    print(main_json(config))
    return EXIT_OK


# experiment --------------------------------------------------------------------------------

EXPERIMENT_FIELDS = ("protocol", "out", "jobs", "fresh")


def _experiment_options(parser: argparse.ArgumentParser) -> None:
    from bilate.experiment import ExperimentConfig

    parser.add_argument("--quick", action="store_true", help="the reduced protocol (quick.toml)")
    add_config_options(
        parser,
        ExperimentConfig,
        EXPERIMENT_FIELDS,
        {
            # Not the config's defaults: --protocol defaults to --quick's choice, --out to a
            # folder named for the protocol.
            "protocol": Option(metavar="NAME|FILE", default=None),
            "out": Option(
                help="The experiment folder (created; a re-run into it resumes); default "
                "out/experiment-PROTOCOL.",
                default=None,
            ),
        },
    )
    _no_progress(parser)


def _cmd_experiment(args: argparse.Namespace) -> int:
    from bilate.experiment import ExperimentConfig, run_experiment
    from bilate.report_text import table_markdown

    if args.quick and args.protocol:
        raise UsageError("--quick and --protocol exclude each other")
    kwargs = config_kwargs(ExperimentConfig, args, EXPERIMENT_FIELDS)
    if kwargs.get("jobs") == 0:  # `--jobs 0`: the default, as before
        del kwargs["jobs"]
    if "protocol" not in kwargs:
        kwargs["protocol"] = "quick" if args.quick else field_default(ExperimentConfig, "protocol")
    out = kwargs.setdefault("out", Path("out") / f"experiment-{Path(kwargs['protocol']).stem}")
    results = run_experiment(ExperimentConfig(**kwargs), progress=not args.no_progress)
    sys.stdout.write(table_markdown(results))
    print(f"\nreport: {out / 'report.md'}")
    return EXIT_OK


# show (no config dataclass: `bilate.show.show`'s arguments) --------------------------------


def _show_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trial", type=Path, metavar="TRIAL.mcap", help="one recorded trial")
    parser.add_argument(
        "--out", type=Path, metavar="F.png|F.gif", help="default: TRIAL.png beside the input"
    )
    parser.add_argument(
        "--frames",
        type=int,
        metavar="N",
        help="GIF frames over the trial (default 70: one per 100 ms of a 7 s trial)",
    )
    parser.add_argument("--force", action="store_true", help="replace an existing --out")


def _cmd_show(args: argparse.Namespace) -> int:
    from bilate.show import show

    out, world = show(args.trial, out=args.out, frames=args.frames, force=args.force)
    _dump(
        {
            "out": str(out),
            "samples": world.n_samples,
            "phases": [f"{p.actor}:{p.name}" if p.actor else p.name for p in world.phases],
            "verdict": world.verdict,
        }
    )
    return EXIT_OK


# the table ---------------------------------------------------------------------------------


def _command(
    sub: argparse._SubParsersAction,
    name: str,
    populate: Callable[[argparse.ArgumentParser], None],
    run: Callable[[argparse.Namespace], int],
    **texts: str,
) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, **texts)
    _lazy(parser, populate)
    parser.set_defaults(func=run)
    return parser


def add_commands(sub: argparse._SubParsersAction, parser_class: type) -> None:
    """Adds every subcommand to `sub` (options added lazily, module docstring)."""
    _command(
        sub,
        "dataset-info",
        _dataset_info_options,
        _cmd_dataset_info,
        help="load a folder of demonstration MCAPs and print shapes and statistics as JSON",
        description="Load every *.mcap trial of FOLDER as the training data of METHOD and "
        "print the split shapes and the normalisation statistics as JSON.",
    )
    _command(
        sub,
        "collect",
        _collect_options,
        _cmd_collect,
        help="record demonstrations of the simulated operator and partner",
        description="Teleoperated trials under 4ch or position-symmetric control, one MCAP per "
        "trial in --out; only successful trials are kept (failures are retried with new "
        "seeds up to --max-attempts-per-food). Writes OUT/collect.json with what was "
        "discarded and why.",
    )
    _command(
        sub,
        "eval",
        _eval_options,
        _cmd_eval,
        help="evaluate a trained policy in closed loop on the paper's conditions",
        description="Lock-step autonomous trials of the model (policy period and latency "
        "20 ms, emulated) on the 12 conditions of the paper's Table III, or on scenario "
        "files; writes OUT/results.json (every verdict) and OUT/table.md.",
    )
    policy = sub.add_parser("policy", help="the policy host (subcommand: serve)")
    psub = policy.add_subparsers(
        dest="policy_command", metavar="SUBCOMMAND", parser_class=parser_class, required=True
    )
    _command(
        psub,
        "serve",
        _serve_options,
        _cmd_policy_serve,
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
        _train_options,
        _cmd_train,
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
        _experiment_options,
        _cmd_experiment,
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
        _show_options,
        _cmd_show,
        help="draw what happened in one recorded trial (PNG, or an animated GIF)",
        description="Side and top views of plates A and B and the spoon, fork and food paths "
        "(colour shade = time) with the phase events marked, the phases of operator and "
        "partner, the contact forces over time and the verdict, from the trial's /world and "
        "/events channels (plates from its scenario.toml). --out F.gif animates the two "
        "views. Prints the file written, the phases and the verdict as JSON.",
    )
