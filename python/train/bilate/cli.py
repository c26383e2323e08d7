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
from pathlib import Path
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


def _cmd_train(args: argparse.Namespace) -> int:
    from bilate.train import TrainConfig, dist_from_env, train

    config = TrainConfig(
        method=args.method,
        target=args.target,
        epochs=args.epochs,
        patience=args.patience,
        batch_size=args.batch_size,
        lr=args.lr,
        seed=args.seed,
        device=args.device,
        val_fraction=args.val_fraction,
        input_noise=args.input_noise,
        threads=args.threads,
        init=str(args.init) if args.init else "",
    )
    result = train(
        args.data, args.out, config, progress=not args.no_progress, overwrite=args.overwrite
    )
    if dist_from_env().is_main and result.out is not None:
        json.dump({"model": str(result.out), **result.summary}, sys.stdout, indent=2)
        sys.stdout.write("\n")
    return EXIT_OK


def _cmd_collect(args: argparse.Namespace) -> int:
    from bilate.collect import CollectConfig, collect

    foods = args.foods.split(",") if args.foods != "trained" else None
    config = CollectConfig(
        method=args.method,
        out=args.out,
        trials_per_food=args.trials_per_food,
        max_attempts_per_food=args.max_attempts_per_food,
        seed=args.seed,
        model=args.model,
        beta=args.beta,
        keep_failures=args.keep_failures,
        **({"foods": tuple(foods)} if foods else {}),
    )
    summary = collect(config, progress=not args.no_progress)
    short = {k: summary[k] for k in ("kept", "discarded", "success_rate")}
    short["foods"] = {
        f: {k: v[k] for k in ("kept", "discarded", "failed", "reasons")}
        for f, v in summary["foods"].items()
    }
    json.dump(short, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return EXIT_OK


def _add_collect(sub: argparse._SubParsersAction) -> None:
    collect = sub.add_parser(
        "collect",
        help="record demonstrations of the simulated operator and partner",
        description="Teleoperated trials under 4ch or position-symmetric control, one MCAP per "
        "trial in --out; only successful trials are kept (failures are retried with new "
        "seeds up to --max-attempts-per-food). Writes OUT/collect.json with what was "
        "discarded and why.",
    )
    collect.add_argument(
        "--method",
        required=True,
        choices=["4ch", "possym", "shared"],
        help="shared (beyond the paper, DAgger-style): 4ch with the slave's command mixed "
        "from the operator's master (--beta) and the --model policy's",
    )
    collect.add_argument("--model", type=Path, metavar="MODEL_DIR", help="sm-4ch model (shared)")
    collect.add_argument(
        "--beta", type=float, default=0.5, help="operator's share of the command (shared)"
    )
    collect.add_argument("--out", required=True, type=Path, metavar="DIR")
    collect.add_argument(
        "--foods", default="trained", help="'trained' (the paper's four) or a comma list"
    )
    collect.add_argument("--trials-per-food", type=int, default=20, metavar="N")
    collect.add_argument("--max-attempts-per-food", type=int, default=200, metavar="N")
    collect.add_argument("--seed", type=int, default=0, metavar="N")
    collect.add_argument(
        "--keep-failures",
        action="store_true",
        help="keep every attempt, failed ones too (DAgger labels: --trials-per-food attempts)",
    )
    collect.add_argument("--no-progress", action="store_true", help="no progress bar")
    collect.set_defaults(func=_cmd_collect)


def _cmd_eval(args: argparse.Namespace) -> int:
    from bilate.evaluate import EvalConfig, evaluate, markdown_table

    config = EvalConfig(
        model=args.model,
        out=args.out,
        conditions=args.conditions,
        trials=args.trials,
        seed=args.seed,
        backend=args.backend,
        timing=args.timing,
        batch=args.batch,
    )
    results = evaluate(config, progress=not args.no_progress)
    sys.stdout.write(markdown_table(results))
    return EXIT_OK


def _add_eval(sub: argparse._SubParsersAction) -> None:
    ev = sub.add_parser(
        "eval",
        help="evaluate a trained policy in closed loop on the paper's conditions",
        description="Lock-step autonomous trials of the model (policy period and latency "
        "20 ms, emulated) on the 12 conditions of the paper's Table III, or on scenario "
        "files; writes OUT/results.json (every verdict) and OUT/table.md.",
    )
    ev.add_argument("--model", required=True, type=Path, metavar="MODEL_DIR")
    ev.add_argument("--conditions", default="paper", help="'paper' or comma-separated files")
    ev.add_argument("--trials", type=int, default=5, metavar="N", help="trials per condition")
    ev.add_argument("--seed", type=int, default=1000, metavar="N")
    ev.add_argument("--out", required=True, type=Path, metavar="DIR")
    ev.add_argument(
        "--backend",
        default="native",
        choices=["native", "torch"],
        help="native: the Rust LSTM, the same verdicts on every machine (default); torch: "
        "bilate.policy (last bits depend on the CPU's kernels, < 1e-5 from native)",
    )
    ev.add_argument(
        "--timing",
        default="zoh",
        choices=["zoh", "interp", "interleaved"],
        help="zoh: the paper's 20 ms hold (default); interp: interpolated; interleaved: a new "
        "prediction every 1 ms from 20 phase-shifted LSTM states (beyond the paper)",
    )
    ev.add_argument(
        "--batch",
        type=int,
        default=60,
        metavar="N",
        help="trials stepped together, one batched policy call per 20 ms (results do not "
        "depend on it)",
    )
    ev.add_argument("--no-progress", action="store_true", help="no progress bar")
    ev.set_defaults(func=_cmd_eval)


def _cmd_policy_serve(args: argparse.Namespace) -> int:
    from bilate.serve import ServeConfig, exec_rust_host, main_json

    config = ServeConfig(
        model=args.model,
        prefix=args.prefix,
        backend=args.backend,
        connect_timeout_s=args.connect_timeout_s,
        max_frames=args.max_frames,
    )
    if args.host == "rust":
        exec_rust_host(config)  # does not return
    print(main_json(config))
    return EXIT_OK


def _add_policy(sub: argparse._SubParsersAction) -> None:
    policy = sub.add_parser("policy", help="the policy host (subcommand: serve)")
    psub = policy.add_subparsers(
        dest="policy_command", metavar="SUBCOMMAND", parser_class=_Parser, required=True
    )
    serve = psub.add_parser(
        "serve",
        help="answer bilated's state frames with a trained policy over shared memory",
        description="Subscribe to PREFIX/state, answer every frame on PREFIX/command with the "
        "policy's command (LSTM state carried, reset on a new episode). Runs until "
        "SIGTERM/SIGINT (or --max-frames), then prints its counters as JSON. The host is "
        "the Rust binary bilate-policy-host (make policy-host; torch embedded through PyO3), "
        "which replaces this process; --host python runs the Python fallback instead.",
    )
    serve.add_argument("--model", required=True, type=Path, metavar="MODEL_DIR")
    serve.add_argument("--backend", default="torch", choices=["torch", "native"])
    serve.add_argument("--prefix", default="bilate/")
    serve.add_argument("--max-frames", type=int, default=0, metavar="N")
    serve.add_argument(
        "--connect-timeout-s",
        type=float,
        default=10.0,
        metavar="S",
        help="how long to wait for the daemon's services (default 10 s)",
    )
    serve.add_argument(
        "--host",
        default="rust",
        choices=["rust", "python"],
        help="rust: bilate-policy-host (default; $BILATE_POLICY_HOST, else target/*/, else "
        "PATH); python: the Python host, the fallback without the Rust build",
    )
    serve.set_defaults(func=_cmd_policy_serve)


def _cmd_experiment(args: argparse.Namespace) -> int:
    from bilate.experiment import ExperimentConfig, run_experiment
    from bilate.report import table_markdown

    if args.quick and args.protocol:
        raise UsageError("--quick and --protocol exclude each other")
    protocol = args.protocol or ("quick" if args.quick else "full")
    out = args.out or Path("out") / f"experiment-{Path(protocol).stem}"
    kwargs = {"jobs": args.jobs} if args.jobs else {}
    kwargs["fresh"] = args.fresh
    results = run_experiment(
        ExperimentConfig(protocol=protocol, out=out, **kwargs), progress=not args.no_progress
    )
    sys.stdout.write(table_markdown(results))
    print(f"\nreport: {out / 'report.md'}")
    return EXIT_OK


def _add_experiment(sub: argparse._SubParsersAction) -> None:
    ex = sub.add_parser(
        "experiment",
        help="the paper's comparative experiment end to end (Table III) with a report",
        description="Collect 4ch and position-symmetric demonstrations, train SM-4CH, SS-4CH "
        "and SM-w/o-Force (and the protocol's remedies), evaluate each on the paper's 12 "
        "conditions and the held-out ones, run the replay diagnostics, and write "
        "OUT/report.md, OUT/results.json and OUT/figures. Complete stages are reused: a "
        "re-run after a crash resumes. Prints the Table III-shaped table at the end.",
    )
    ex.add_argument("--quick", action="store_true", help="the reduced protocol (quick.toml)")
    ex.add_argument(
        "--protocol", metavar="NAME|FILE", help="quick, full (default) or a protocol TOML file"
    )
    ex.add_argument("--out", type=Path, metavar="DIR", help="default out/experiment-PROTOCOL")
    ex.add_argument("--jobs", type=int, default=0, metavar="N", help="worker processes")
    ex.add_argument(
        "--fresh", action="store_true", help="remove an earlier experiment in --out first"
    )
    ex.add_argument("--no-progress", action="store_true", help="no progress bar")
    ex.set_defaults(func=_cmd_experiment)


def _cmd_show(args: argparse.Namespace) -> int:
    from bilate.show import show

    out, world = show(args.trial, out=args.out, frames=args.frames, force=args.force)
    summary = {
        "out": str(out),
        "samples": world.n_samples,
        "phases": [f"{p.actor}:{p.name}" if p.actor else p.name for p in world.phases],
        "verdict": world.verdict,
    }
    json.dump(summary, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return EXIT_OK


def _add_show(sub: argparse._SubParsersAction) -> None:
    sh = sub.add_parser(
        "show",
        help="draw what happened in one recorded trial (PNG, or an animated GIF)",
        description="Side and top views of plates A and B and the spoon, fork and food paths "
        "(colour shade = time) with the phase events marked, the phases of operator and "
        "partner, the contact forces over time and the verdict, from the trial's /world and "
        "/events channels (plates from its scenario.toml). --out F.gif animates the two "
        "views. Prints the file written, the phases and the verdict as JSON.",
    )
    sh.add_argument("trial", type=Path, metavar="TRIAL.mcap", help="one recorded trial")
    sh.add_argument(
        "--out", type=Path, metavar="F.png|F.gif", help="default: TRIAL.png beside the input"
    )
    sh.add_argument(
        "--frames",
        type=int,
        metavar="N",
        help="GIF frames over the trial (default 70: one per 100 ms of a 7 s trial)",
    )
    sh.add_argument("--force", action="store_true", help="replace an existing --out")
    sh.set_defaults(func=_cmd_show)


def _add_train(sub: argparse._SubParsersAction) -> None:
    train = sub.add_parser(
        "train",
        help="train the LSTM policy of METHOD on a folder of demonstrations",
        description="Train the paper's model (2 LSTM layers x 50 + linear; MSE, Adam, batch "
        "100) on every *.mcap trial of --data and write the model folder --out "
        "(model.safetensors, model.json, train_config.json, history.json, loss.png). The "
        "folder appears only when complete. Under torchrun (e.g. `torchrun "
        "--nproc_per_node=2 -m bilate.cli train ...`) it trains with DDP; rank 0 writes.",
    )
    train.add_argument(
        "--method",
        required=True,
        choices=["sm-4ch", "ss-4ch", "sm-wo-force"],
        help="sm-4ch: slave (θ, θ̇, τ) → master; ss-4ch: → slave; sm-wo-force: (θ, θ̇) only",
    )
    train.add_argument(
        "--data", required=True, metavar="DIR", help="folder with one MCAP file per trial"
    )
    train.add_argument(
        "--out",
        required=True,
        metavar="MODEL_DIR",
        help="model folder to write (must not exist, or be empty)",
    )
    train.add_argument(
        "--epochs", type=int, default=1000, metavar="N", help="epochs (default 1000)"
    )
    train.add_argument(
        "--patience",
        type=int,
        default=0,
        metavar="N",
        help="stop after N epochs without a lower validation loss and keep the best epoch's "
        "weights (default 0: every epoch, the last weights, as the paper)",
    )
    train.add_argument(
        "--seed", type=int, default=0, metavar="N", help="weights, order and split (default 0)"
    )
    train.add_argument(
        "--device",
        default="auto",
        choices=["auto", "cpu", "cuda"],
        help="auto: CUDA when available (default)",
    )
    train.add_argument(
        "--target",
        default="absolute",
        choices=["absolute", "residual"],
        help="absolute state 20 ms ahead (paper, default) or residual against the slave",
    )
    train.add_argument(
        "--lr", type=float, default=1e-3, metavar="X", help="Adam learning rate (default 1e-3)"
    )
    train.add_argument(
        "--batch-size", type=int, default=100, metavar="N", help="global batch (default 100)"
    )
    train.add_argument(
        "--val-fraction",
        type=float,
        default=0.2,
        metavar="F",
        help="fraction of whole trials for validation (default 0.2)",
    )
    train.add_argument(
        "--input-noise",
        type=float,
        default=0.0,
        metavar="STD",
        help="Gaussian noise on the normalised inputs while training (default 0: the paper)",
    )
    train.add_argument(
        "--threads",
        type=int,
        default=1,
        metavar="N",
        help="CPU threads for torch (default 1, fastest for this small model; 0: torch's choice)",
    )
    train.add_argument(
        "--init",
        type=Path,
        metavar="MODEL_DIR",
        help="start from this model's weights and normalisation (fine-tuning, e.g. DAgger "
        "rounds; method, target and size must match; default: fresh weights, the paper)",
    )
    train.add_argument(
        "--overwrite", action="store_true", help="replace an existing --out folder at the end"
    )
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(func=_cmd_train)


def _is_input_error(exc: Exception) -> bool:
    """Errors that mean bad input (one line, exit 2): data set, model folder, training config."""
    for module, name in (
        ("bilate.dataset", "DatasetError"),
        ("bilate.export", "ModelError"),
        ("bilate.train", "TrainError"),
        ("bilate.policy", "PolicyError"),
        ("bilate.collect", "CollectError"),
        ("bilate.evaluate", "EvalError"),
        ("bilate.serve", "ServeError"),
        ("bilate.protocol", "ProtocolError"),
        ("bilate.experiment", "ExperimentError"),
        ("bilate.show", "ShowError"),
    ):
        loaded = sys.modules.get(module)
        if loaded is not None and isinstance(exc, getattr(loaded, name)):
            return True
    return False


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
    _add_collect(sub)
    _add_eval(sub)
    _add_policy(sub)
    _add_train(sub)
    _add_experiment(sub)
    _add_show(sub)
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
