"""The experiment's protocol (DESIGN §8): what is collected, how the models are trained and
which conditions, trials and seeds judge them — read from a TOML file (`protocols/*.toml`)
that is fixed before any training and never tuned on the evaluation results.

Every table rejects unknown keys with an error naming the key and the file.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from bilate.repo import repo_root

REMEDIES: dict[str, tuple[str, bool]] = {
    "residual": ("residual", False),
    "noise": ("absolute", True),
    "residual-noise": ("residual", True),
    "hold": ("absolute", False),
    "hold-noise": ("absolute", True),
    "hold-noise-init": ("absolute", True),
    "dagger": ("absolute", False),
    "long": ("absolute", False),
}
"""Remedy name → (training target, input noise on): departures from the paper (DESIGN §5).
The "hold" remedies (`HOLD_MEAN_REMEDIES`) train on the target's mean over the period the
output is held for (`DatasetConfig.target_mean_s` = one period) instead of its value at the
period's start: replayed as 20 ms frames, the recorded master sampled at each frame's time
serves 61 of 80 demonstrations on their own partners, its mean over each frame's hold 78 of
80 (`cargo run --release -p sim_touch --example replay_rate -- 20 mean`; docs/experiment.md).
"dagger" (SM-4CH only) is DAgger with the simulated operator as the expert (issue 14): round
r collects shared-control trials in which round r - 1's model (round 0: the paper's SM-4CH)
drives the slave together with the operator, whose share of the command is
`TrainSpec.dagger_betas[r - 1]`; every attempt is kept, the operator's master labelling every
state the policy leads into; round r's model fine-tunes round r - 1's on the demonstrations
plus all rounds so far.
"hold-noise-init" is "hold-noise" with a learned initial LSTM state (`TrainConfig.initial_state`
= "learned", issue 14, rung 4: never command from a cold state): the state every sequence
starts from is trained with the weights instead of being zeros.
"long" is the paper's model trained longer (issue 14, rung 4: towards convergence), with
`TrainSpec.long_epochs`, `long_patience` and `long_lr` instead of the protocol's epochs,
patience and learning rate; nothing else differs.
"""

HOLD_MEAN_REMEDIES = frozenset({"hold", "hold-noise", "hold-noise-init"})
"""Remedies whose target is the mean over the output's hold (one model period)."""

LEARNED_INIT_REMEDIES = frozenset({"hold-noise-init"})
"""Remedies whose models learn their initial LSTM state (`TrainConfig.initial_state`)."""


class ProtocolError(Exception):
    """A protocol file that cannot be used (one line naming the file and key)."""


def protocols_dir() -> Path:
    """The repository's `protocols/` folder."""
    return repo_root() / "protocols"


@dataclass(frozen=True)
class CollectSpec:
    """Demonstrations per collection method (4ch, possym)."""

    trials_per_food: int
    """Successful trials kept per trained food (paper: 20)."""
    max_attempts_per_food: int
    """Attempts per food before giving up on it."""
    seed: int = 0
    """First collection seed (food i uses seed + 1000 i + k)."""


@dataclass(frozen=True)
class TrainSpec:
    """Training of every model."""

    epochs: int
    """Epochs over all phase-offset sequences (20 per trial): 50 = the paper's 1000 passes;
    with `patience`, the most."""
    patience: int = 0
    """Validation-loss stopping: stop after this many epochs without improvement and keep
    the best epoch's weights (0: every epoch, the last weights, the paper)."""
    lr: float = 1e-3
    """Adam learning rate of every model (chosen on validation loss, demonstrations only)."""
    seed: int = 0
    """Weights, order and validation split."""
    val_fraction: float = 0.2
    """Whole trials held out for validation."""
    remedies: tuple[str, ...] = ()
    """Beyond-paper variants trained beside each paper model (keys of `REMEDIES`)."""
    input_noise: float = 0.2
    """Input-noise standard deviation of the noise remedies (normalised units; 0.2 was
    chosen on the trained foods' own partners, docs/experiment.md)."""
    dagger_betas: tuple[float, ...] = (0.8, 0.6, 0.4, 0.2, 0.0)
    """The dagger remedy's rounds, as the operator's share of the slave's command in each
    round's collection (1: the operator alone; 0: the previous round's model alone)."""
    dagger_trials_per_food: int = 5
    """Shared-control trials per trained food in each dagger round (every attempt kept)."""
    dagger_epochs: int = 30
    """Epochs of each dagger round's fine-tuning (from the previous round's weights)."""
    dagger_patience: int = 8
    """Validation stopping of each dagger round's fine-tuning (0: off)."""
    long_epochs: int = 200
    """Epochs of the "long" remedy (200 = 4000 passes, four times the paper's): set from the
    validation loss of the demonstrations, which still falls at 50, before any evaluation of
    it; adopting the remedy came after a probe's evaluation, so it stays a labelled variant
    beside the paper's rows (docs/experiment.md)."""
    long_patience: int = 25
    """Validation stopping of the "long" remedy (0: off)."""
    long_lr: float = 3e-3
    """Adam learning rate of the "long" remedy (quick.toml's, chosen on validation loss)."""
    extra_seeds: tuple[int, ...] = ()
    """Training seeds beyond `seed` (issue 14, rung 6: robust, not lucky): the models of
    `seed_models` are trained again with each, on the same demonstrations with the same
    settings, and evaluated on the paper's and the held-out conditions; the report gives
    each model's mean and minimum over all seeds. Empty: `seed` alone."""
    seed_models: tuple[str, ...] = ()
    """The models (names of this experiment) that `extra_seeds` trains again; empty: every
    model but the dagger rounds."""


@dataclass(frozen=True)
class EvalSpec:
    """One set of evaluation conditions."""

    conditions: tuple[str, ...] | str
    """"paper" (Table III's 12) or scenario names (files `scenarios/NAME.toml`)."""
    trials: int = 5
    """Trials per condition."""
    seed: int = 1000
    """First seed (condition i uses seed + seed_stride i + k)."""
    seed_stride: int = 100
    """Seeds from one condition's first to the next's (at least `trials`)."""
    torch_models: tuple[str, ...] = ()
    """Models (names of this experiment, e.g. "sm-4ch") evaluated on these conditions with
    the torch backend too, beside the native one every model is judged with (issue 14,
    rung 6: verdict counts within ±3 of 60). Torch's verdicts depend on how the CPU rounds
    (docs/portability.md); the native ones do not."""


@dataclass(frozen=True)
class Protocol:
    """A whole experiment protocol."""

    name: str
    """Short name ("quick", "full", …)."""
    description: str
    """One line for the report."""
    collect: CollectSpec
    """Demonstrations."""
    train: TrainSpec
    """Training."""
    eval: EvalSpec
    """The paper's conditions."""
    heldout: EvalSpec | None
    """Conditions of our own beyond the paper (None: none)."""
    own: EvalSpec | None = None
    """The trained foods on their demonstrations' own partners (issue 14, rung 4): with
    `seed` = `collect.seed` and `seed_stride` 1000, trial k of food i meets the partner of
    the collection's attempt k (`bilate collect`: seeds seed + 1000 i + k). None: none."""
    source: str = ""
    """The file it was read from."""

    def eval_sets(self) -> list[tuple[str, str, EvalSpec]]:
        """(table key, results label, spec) of every evaluation set the protocol has."""
        sets = (("eval", "paper", self.eval), ("heldout", "heldout", self.heldout))
        sets += (("own", "own", self.own),)
        return [(key, label, es) for key, label, es in sets if es is not None]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return asdict(self)

    def digest(self) -> str:
        """A hash of everything that determines the results (not the source path)."""
        d = self.to_dict()
        d.pop("source")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def _table(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ProtocolError(f"{where}: expected a table")
    names = {f.name for f in fields(cls)}
    for key in data:
        if key not in names:
            raise ProtocolError(f"{where}: unknown key '{key}'")
    values = dict(data)
    for key in (
        "remedies",
        "conditions",
        "dagger_betas",
        "extra_seeds",
        "seed_models",
        "torch_models",
    ):
        if isinstance(values.get(key), list):
            values[key] = tuple(values[key])
    try:
        return cls(**values)
    except TypeError as exc:
        raise ProtocolError(f"{where}: {exc}") from None


def _check(p: Protocol, where: str) -> None:
    def integer(name: str, value: Any, least: int) -> None:
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ProtocolError(f"{where}: {name} must be an integer >= {least}, got {value!r}")

    def positive(name: str, value: Any) -> None:
        integer(name, value, 1)

    def rate(name: str, value: Any) -> None:
        number = not isinstance(value, bool) and isinstance(value, int | float)
        if not (number and 0 < value < float("inf")):
            raise ProtocolError(f"{where}: {name} must be a positive number, got {value!r}")

    def share(name: str, value: Any, low: float, high: float) -> None:
        number = not isinstance(value, bool) and isinstance(value, int | float)
        if not (number and low <= value < high):
            raise ProtocolError(
                f"{where}: {name} must be a number in [{low:g}, {high:g}), got {value!r}"
            )

    positive("collect.trials_per_food", p.collect.trials_per_food)
    positive("collect.max_attempts_per_food", p.collect.max_attempts_per_food)
    if p.collect.max_attempts_per_food < p.collect.trials_per_food:
        raise ProtocolError(f"{where}: collect.max_attempts_per_food < trials_per_food")
    integer("collect.seed", p.collect.seed, 0)
    positive("train.epochs", p.train.epochs)
    integer("train.patience", p.train.patience, 0)
    rate("train.lr", p.train.lr)
    integer("train.seed", p.train.seed, 0)
    share("train.val_fraction", p.train.val_fraction, 0.0, 1.0)
    share("train.input_noise", p.train.input_noise, 0.0, float("inf"))
    t = p.train
    stopping = (
        t.patience
        or ("long" in t.remedies and t.long_patience)
        or ("dagger" in t.remedies and t.dagger_patience)
    )
    if stopping and p.train.val_fraction == 0:
        raise ProtocolError(
            f"{where}: validation stopping (a patience) needs train.val_fraction > 0"
        )
    for r in p.train.remedies:
        if r not in REMEDIES:
            raise ProtocolError(
                f"{where}: unknown remedy '{r}' (expected one of {', '.join(REMEDIES)})"
            )
    positive("train.long_epochs", p.train.long_epochs)
    integer("train.long_patience", p.train.long_patience, 0)
    rate("train.long_lr", p.train.long_lr)
    positive("train.dagger_trials_per_food", p.train.dagger_trials_per_food)
    positive("train.dagger_epochs", p.train.dagger_epochs)
    integer("train.dagger_patience", p.train.dagger_patience, 0)
    betas = p.train.dagger_betas
    if not isinstance(betas, tuple) or not betas:
        raise ProtocolError(f"{where}: train.dagger_betas must be a non-empty list")
    for b in betas:
        if isinstance(b, bool) or not isinstance(b, int | float) or not 0.0 <= b <= 1.0:
            raise ProtocolError(f"{where}: train.dagger_betas must be numbers in [0, 1], got {b!r}")
    seeds = p.train.extra_seeds
    if not isinstance(seeds, tuple) or any(
        isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds
    ):
        raise ProtocolError(f"{where}: train.extra_seeds must be a list of integers >= 0")
    if len(set(seeds)) != len(seeds) or p.train.seed in seeds:
        raise ProtocolError(
            f"{where}: train.extra_seeds must differ from each other and from train.seed"
        )
    sm = p.train.seed_models
    if not isinstance(sm, tuple) or any(not isinstance(m, str) or not m for m in sm):
        raise ProtocolError(f"{where}: train.seed_models must be a list of model names")
    for name, _, spec in p.eval_sets():
        positive(f"{name}.trials", spec.trials)
        integer(f"{name}.seed", spec.seed, 0)
        integer(f"{name}.seed_stride", spec.seed_stride, max(spec.trials, 1))
        tm = spec.torch_models
        if not isinstance(tm, tuple) or any(not isinstance(m, str) or not m for m in tm):
            raise ProtocolError(f"{where}: {name}.torch_models must be a list of model names")
        if spec.conditions != "paper" and (isinstance(spec.conditions, str) or not spec.conditions):
            raise ProtocolError(f"{where}: {name}.conditions must be 'paper' or a list")


def _find(name_or_path: str | Path) -> Path:
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        path = protocols_dir() / f"{name_or_path}.toml"
    if not path.is_file():
        raise ProtocolError(f"protocol file {path} not found")
    return path


def _read(path: Path, seen: tuple[Path, ...] = ()) -> dict:
    """The file's tables; with `base = "NAME"` (a protocol name or path), that protocol's
    tables with this file's keys replacing theirs one by one (a table this file names
    replaces only the keys it gives)."""
    where = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ProtocolError(f"{where}: not valid TOML: {exc}") from None
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str) or not base:
        raise ProtocolError(f"{where}: base must be a protocol name or path")
    ref = Path(base)  # a name (protocols/NAME.toml) or a file beside this one
    base_path = _find(path.parent / ref if ref.suffix and not ref.is_absolute() else ref)
    base_path = base_path.resolve()
    if base_path in seen or base_path == path.resolve():
        raise ProtocolError(f"{where}: base '{base}' includes itself")
    merged = _read(base_path, (*seen, path.resolve()))
    for key, value in data.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def load_protocol(name_or_path: str | Path) -> Protocol:
    """`quick`, `full` (files in `protocols/`) or the path of a protocol TOML file."""
    path = _find(name_or_path)
    where = str(path)
    data = _read(path)
    allowed = {"name", "description", "collect", "train", "eval", "heldout", "own"}
    for key in data:
        if key not in allowed:
            raise ProtocolError(f"{where}: unknown key '{key}'")
    for key in ("name", "collect", "train", "eval"):
        if key not in data:
            raise ProtocolError(f"{where}: missing '{key}'")
    heldout, own = data.get("heldout"), data.get("own")
    p = Protocol(
        name=str(data["name"]),
        description=str(data.get("description", "")),
        collect=_table(CollectSpec, data["collect"], f"{where} [collect]"),
        train=_table(TrainSpec, data["train"], f"{where} [train]"),
        eval=_table(EvalSpec, data["eval"], f"{where} [eval]"),
        heldout=None if heldout is None else _table(EvalSpec, heldout, f"{where} [heldout]"),
        own=None if own is None else _table(EvalSpec, own, f"{where} [own]"),
        source=where,
    )
    _check(p, where)
    return p
