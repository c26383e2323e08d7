"""A remedy probe (issue 14, "if the ladder stalls"; docs/experiment.md, seventeenth session):
action chunking with temporal ensembling (ACT, Zhao et al. 2023; on bilateral control Bi-ACT,
Kobayashi et al. 2024) on the paper's LSTM.

Hypothesis: a model that predicts the next K commands at every 20 ms step, and a command that
averages the K predictions made for the same step (the newest by the latest state, the oldest
by the state K-1 steps back), drifts less in closed loop than a one-step model, because
averaging over the predictions of several past states damps the error each step feeds back.

    .venv/bin/python bench/chunk_probe.py train REF_MODEL K OUT [FIELD=VALUE ...]
    .venv/bin/python bench/chunk_probe.py eval OUT [M [CONDITIONS]]

`train` retrains REF_MODEL's network (a model folder written by `bilate train` or `bilate
experiment`: the same demonstrations, settings and seed, read from its `train_config.json`) with a
head of K x D outputs: at step t, the targets of steps t, t+1, ..., t+K-1 (each the command 20
ms after its own input; past a sequence's end the last target is repeated: the demonstrations
end at rest). With K = 1 it is REF_MODEL's own training, and the script checks that it gives
REF_MODEL's weights bit for bit. FIELD=VALUE pairs replace `TrainConfig` fields (e.g.
`epochs=200 patience=25 lr=0.003`: longer, with validation-loss stopping). It writes OUT/chunk.pt.

`eval` runs the paper's 12 conditions x 5 trials (seeds as `bilate eval`), or the scenario
files of CONDITIONS (comma-separated), 5 trials each from seed 5000 as the held-out set, with
the torch backend: one batched step per 20 ms, the command for the next hold the weighted mean
of the predictions for it, weight exp(-M i) with i = 0 for the oldest (ACT's scheme; M = 0
averages them equally). M < 0 weights the newest most; "newest" uses only the latest chunk's
first command (the multi-step training alone, no ensembling). It prints the verdict counts and
writes OUT/eval-M[-held-out].json.

The settings were fixed before any evaluation: K = 10 (200 ms, about a person's reaction
time), M = 0.1 (the oldest-to-newest weight ratio e^0.9, ACT's e^0.99 over its 100 steps).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import bilate.train as bt
import bilate_sim
import numpy as np
import torch
from bilate.dataset import Split
from bilate.evaluate import PAPER_CONDITIONS
from bilate.export import load_model
from bilate.methods import input_from_state
from bilate.models import LstmModel, ModelConfig
from bilate.policy import step_rows
from bilate.train_config import TrainConfig
from torch import nn

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
FULL_DIMS = 9


class ChunkLstm(LstmModel):
    """The paper's LSTM with a head of `k` x D outputs (D = input_dim)."""

    def __init__(self, config: ModelConfig, k: int) -> None:
        super().__init__(config)
        self.k = k
        # K = 1 keeps the base's head (and its draws from the seeded generator).
        if k != 1:
            self.head = nn.Linear(config.hidden_size, k * config.output_dim)


def chunk_split(split: Split, k: int) -> Split:
    """`split` with targets [N, T, K x D]: step t holds the targets of t .. t+K-1 (the last
    real target repeated past each sequence's end)."""
    y = split.y
    n, t_max, d = y.shape
    idx = (
        torch.arange(t_max)[None, :, None] + torch.arange(k)[None, None, :]
    )  # [1, T, K]
    last = (split.lengths - 1).clamp_min(0)[:, None, None]  # [N, 1, 1]
    idx = torch.minimum(idx.expand(n, t_max, k), last)
    gathered = torch.gather(y, 1, idx.reshape(n, t_max * k, 1).expand(n, t_max * k, d))
    chunks = gathered.reshape(n, t_max, k * d)
    return Split(x=split.x, y=chunks, lengths=split.lengths, sources=split.sources)


def train(ref: Path, k: int, out: Path, overrides: list[str]) -> int:
    resolved = json.loads((ref / "train_config.json").read_text())
    fields = dict(resolved["train"])
    for pair in overrides:
        key, _, value = pair.partition("=")
        if key not in fields:
            print(f"unknown TrainConfig field {key!r}", file=sys.stderr)
            return 2
        fields[key] = type(fields[key])(value)
    config = TrainConfig(**fields)
    data_dir = resolved["data"]
    saved: dict[str, object] = {}
    original_load = bt.load_dataset

    def load_dataset(folder, dataset_config, norms=None):
        data = original_load(folder, dataset_config, norms=norms)
        data.train = chunk_split(data.train, k)
        data.val = chunk_split(data.val, k)
        return data

    def write_model_dir(out_dir, overwrite, model, header, resolved_cfg, history):
        saved.update(model=model, header=header, history=history)

    bt.load_dataset = load_dataset
    bt.LstmModel = lambda cfg: ChunkLstm(cfg, k)  # type: ignore[assignment]
    bt.write_model_dir = write_model_dir
    out.mkdir(parents=True, exist_ok=True)
    bt.train(data_dir, out / "unused", config, progress=False, overwrite=True)
    model = saved["model"]
    header = saved["header"]
    history = saved["history"]
    best = min(
        (h["val_loss"] for h in history if h["val_loss"] is not None), default=None
    )
    torch.save(
        {
            "k": k,
            "state": model.state_dict(),
            "config": config.model_config().to_dict(),
            "ref": str(ref),
            "method": header.method,
            "target": header.target,
            "history": history,
            "train": config.to_dict(),
        },
        out / "chunk.pt",
    )
    print(f"trained K={k}: {len(history)} epochs, best validation loss {best}")
    if k == 1 and not overrides:
        ref_state = load_model(ref).model.state_dict()
        same = all(torch.equal(ref_state[n], v) for n, v in model.state_dict().items())
        print(f"K=1 weights equal {ref}'s bit for bit: {same}")
        if not same:
            return 1
    return 0


class EnsemblePolicy:
    """`bilate_sim.run_batch`'s batch policy: a chunked model with temporal ensembling."""

    def __init__(self, out: Path, m: float | str) -> None:
        blob = torch.load(out / "chunk.pt", weights_only=False)
        self.k = int(blob["k"])
        ref = load_model(Path(blob["ref"]))
        self.header = ref.header
        if self.header.target != "absolute":
            raise SystemExit("chunk_probe handles absolute targets only")
        self.model = ChunkLstm(ModelConfig(**blob["config"]), self.k).eval()
        self.model.load_state_dict(blob["state"])
        self.d = self.model.config.output_dim
        newest = m == "newest"
        ages = np.arange(self.k)  # i = 0: made this step (newest)
        oldest_first = self.k - 1 - ages
        w = np.zeros(self.k) if newest else np.exp(-float(m) * oldest_first)
        if newest:
            w[0] = 1.0
        self.weights = w
        self.method = self.header.method

    def reset(self, n: int) -> None:
        self.n = n
        self.state = None
        # past[j] = the chunk made j steps ago, [n, K, D] (denormalised).
        self.past: list[np.ndarray] = []

    def act_batch(self, slaves) -> list[list[float]]:
        s = np.asarray(slaves, dtype=np.float64)
        x = input_from_state(self.method, s)
        z = self.header.input_norm.normalize(x)
        out, self.state = step_rows(self.model, z, self.state, torch.device("cpu"))
        chunk = self.header.target_norm.denormalize(
            out.reshape(self.n * self.k, self.d)
        )
        self.past.insert(0, chunk.reshape(self.n, self.k, self.d))
        del self.past[self.k :]
        # The prediction for the next hold made j steps ago is that chunk's entry j.
        num = np.zeros((self.n, self.d))
        den = 0.0
        for j, c in enumerate(self.past):
            num += self.weights[j] * c[:, j]
            den += self.weights[j]
        command = np.zeros((self.n, FULL_DIMS))
        command[:, : self.d] = num / den
        return command.tolist()


def evaluate(out: Path, m: float | str, conditions: str | None) -> int:
    policy = EnsemblePolicy(out, m)
    if conditions:
        files = [SCENARIOS / f"{c}.toml" for c in conditions.split(",")]
        trials = [
            (str(f), 5000 + 100 * i + j) for i, f in enumerate(files) for j in range(5)
        ]
        names = [f.stem for f in files]
    else:
        trials = [
            (str(SCENARIOS / f"{stem}.toml"), 1000 + 100 * i + j)
            for i, (_, stem) in enumerate(PAPER_CONDITIONS)
            for j in range(5)
        ]
        names = [stem for _, stem in PAPER_CONDITIONS]
    torch.set_num_threads(1)
    results = bilate_sim.run_batch(
        [p for p, _ in trials],
        "autonomous",
        [s for _, s in trials],
        policy=policy,
        law=policy.method,
    )
    rows = {}
    for i, name in enumerate(names):
        got = results[5 * i : 5 * i + 5]
        rows[name] = {
            "served": sum(1 for r in got if r["success"]),
            "reasons": [r["reason"] for r in got],
        }
    total = sum(r["served"] for r in rows.values())
    for name, r in rows.items():
        print(f"{name:24} {r['served']}/5  {r['reasons']}")
    print(f"K={policy.k} M={m}: {total}/{len(trials)}")
    tag = f"eval-{m}" + ("-held-out" if conditions else "")
    (out / f"{tag}.json").write_text(
        json.dumps({"total": total, "rows": rows}, indent=1)
    )
    return 0


def main(argv: list[str]) -> int:
    if len(argv) >= 4 and argv[0] == "train":
        return train(Path(argv[1]), int(argv[2]), Path(argv[3]), argv[4:])
    if len(argv) >= 2 and argv[0] == "eval":
        m: float | str = argv[2] if len(argv) > 2 else "0.1"
        m = m if m == "newest" else float(m)
        if isinstance(m, float) and not math.isfinite(m):
            print("M must be finite", file=sys.stderr)
            return 2
        return evaluate(Path(argv[1]), m, argv[3] if len(argv) > 3 else None)
    print(__doc__.split("\n\n")[2], file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
