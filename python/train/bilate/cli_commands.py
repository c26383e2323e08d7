"""The subcommands of `bilate` (`bilate.cli`): each one's options and what it runs.

A subcommand's options are those of its config dataclass, generated from the fields
(`bilate.cli_options`: name, type, default and help come from the dataclass, once); the few
flags without a config field are declared here by hand (`--data`, `--out` and `--overwrite`
of train, `--no-progress`, `--host`, `--quick`, show's). `NAME_options(parser)` adds a
subcommand's options, `run_NAME(args)` runs it; `bilate.cli` lists the subcommands and adds
their options only when one is parsed or its help printed, so that `bilate --version` and
`bilate --help` import no config module (and so no torch).
"""

from __future__ import annotations

import argparse
import json
import sys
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


# dataset-info ------------------------------------------------------------------------------

DATASET_FIELDS = ("method", "target", "normalization", "all_phases", "val_fraction", "seed")


def dataset_info_options(parser: argparse.ArgumentParser) -> None:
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


def run_dataset_info(args: argparse.Namespace) -> int:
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
    "target_mean_s",
    "lr",
    "batch_size",
    "val_fraction",
    "input_noise",
    "initial_state",
    "threads",
    "init",
)


def train_options(parser: argparse.ArgumentParser) -> None:
    from bilate.dataset_config import TARGETS
    from bilate.methods import METHODS
    from bilate.models import INITIAL_STATES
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
            "initial_state": Option(choices=INITIAL_STATES),
            "target_mean_s": Option(metavar="S"),
            "init": Option(metavar="MODEL_DIR"),
        },
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing --out folder at the end"
    )
    _no_progress(parser)


def run_train(args: argparse.Namespace) -> int:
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


def collect_options(parser: argparse.ArgumentParser) -> None:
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


def run_collect(args: argparse.Namespace) -> int:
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

EVAL_FIELDS = (
    "model",
    "conditions",
    "trials",
    "seed",
    "seed_stride",
    "out",
    "backend",
    "timing",
    "batch",
)


def eval_options(parser: argparse.ArgumentParser) -> None:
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


def run_eval(args: argparse.Namespace) -> int:
    from bilate.evaluate import EvalConfig, evaluate, markdown_table

    config = EvalConfig(**config_kwargs(EvalConfig, args, EVAL_FIELDS))
    sys.stdout.write(markdown_table(evaluate(config, progress=not args.no_progress)))
    return EXIT_OK


# policy serve ------------------------------------------------------------------------------

SERVE_FIELDS = (
    "model",
    "backend",
    "prefix",
    "max_frames",
    "connect_timeout_s",
    "sched_fifo_priority",
)


def serve_options(parser: argparse.ArgumentParser) -> None:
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


def run_policy_serve(args: argparse.Namespace) -> int:
    from bilate.serve import ServeConfig, exec_rust_host, main_json

    config = ServeConfig(**config_kwargs(ServeConfig, args, SERVE_FIELDS))
    if args.host == "rust":
        exec_rust_host(config)  # does not return
    print(main_json(config))
    return EXIT_OK


# experiment --------------------------------------------------------------------------------

EXPERIMENT_FIELDS = ("protocol", "out", "jobs", "fresh")


def experiment_options(parser: argparse.ArgumentParser) -> None:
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


def run_experiment(args: argparse.Namespace) -> int:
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


def show_options(parser: argparse.ArgumentParser) -> None:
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


def run_show(args: argparse.Namespace) -> int:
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
