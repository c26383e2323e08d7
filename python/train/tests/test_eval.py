"""`bilate eval`: a policy trained on a tiny recorded data set runs the paper's 12
conditions in closed loop; 60 verdicts, a table in Table III's shape, deterministic."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bilate.collect import CollectConfig, collect
from bilate.evaluate import EvalConfig, EvalError, evaluate
from bilate.results import EvalResult
from bilate.train import train
from bilate.train_config import TrainConfig


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("eval")
    collect(
        CollectConfig(
            method="4ch", out=root / "demos", foods=("salad1", "pasta"), trials_per_food=1
        ),
        progress=False,
    )
    cfg = TrainConfig(method="sm-4ch", epochs=2, val_fraction=0.0)
    train(root / "demos", root / "model", cfg, progress=False)
    return root / "model"


def test_eval_runs_the_paper_conditions_and_writes_60_verdicts(tiny_model: Path, tmp_path: Path):
    res = evaluate(EvalConfig(model=tiny_model, out=tmp_path / "a"), progress=False)
    assert len(res.rows) == 12
    assert sum(len(r.verdicts) for r in res.rows) == 60
    assert res.total.trials == 60
    for r in res.rows:
        assert r.successes + sum(r.reasons.values()) == r.trials
    table = (tmp_path / "a" / "table.md").read_text().splitlines()
    assert len(table) == 2 + 12 + 1 and "Total" in table[-1]
    saved = json.loads((tmp_path / "a" / "results.json").read_text())
    assert saved["method"] == "sm-4ch"
    assert EvalResult.from_json(saved) == res, "results.json reads back as it was written"
    again = evaluate(
        EvalConfig(model=tiny_model, out=tmp_path / "b", conditions="paper", trials=1),
        progress=False,
    )
    first = [r.verdicts[0].hash for r in res.rows]
    assert [r.verdicts[0].hash for r in again.rows] == first, "same seed, same runs"


def test_eval_verdicts_do_not_depend_on_the_batch(tiny_model: Path, tmp_path: Path):
    """60 trials in one batched call, or in batches of 7 (the last one 4): the same runs."""
    whole = evaluate(EvalConfig(model=tiny_model, out=tmp_path / "a", batch=60), progress=False)
    split = evaluate(EvalConfig(model=tiny_model, out=tmp_path / "b", batch=7), progress=False)
    assert [v for r in split.rows for v in r.verdicts] == [
        v for r in whole.rows for v in r.verdicts
    ]
    with pytest.raises(EvalError, match="batch must be at least 1"):
        EvalConfig(model=tiny_model, out=tmp_path, batch=0)


def test_bad_eval_input_is_one_line_and_exit_2(tmp_path: Path):
    with pytest.raises(EvalError, match="not found"):
        EvalConfig(model=tmp_path, out=tmp_path, conditions="nope.toml").condition_list()
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "bilate.cli",
            "eval",
            "--model",
            str(tmp_path / "none"),
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2 and done.stderr.count("\n") == 1


def test_a_model_the_native_backend_cannot_run_is_one_line_exit_2_and_writes_nothing(
    tiny_model: Path, tmp_path: Path
):
    bad = tmp_path / "bad"
    shutil.copytree(tiny_model, bad)
    (bad / "model.safetensors").write_bytes(b"\x80\x04 a pickle, not safetensors")
    out = tmp_path / "o"
    argv = [sys.executable, "-m", "bilate.cli", "eval", "--model", str(bad), "--out", str(out)]
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "model.safetensors" in done.stderr and "Traceback" not in done.stderr
    assert not out.exists(), "no partial results"


def test_the_torch_backend_is_an_option_and_says_so(tiny_model: Path, tmp_path: Path):
    res = evaluate(
        EvalConfig(model=tiny_model, out=tmp_path / "t", trials=1, backend="torch"),
        progress=False,
    )
    assert res.backend == "torch" and res.total.trials == 12
    assert EvalConfig(model=tiny_model, out=tmp_path).backend == "native", "the default"
    with pytest.raises(EvalError, match="unknown backend 'onnx'"):
        EvalConfig(model=tiny_model, out=tmp_path, backend="onnx")


def test_the_seed_stride_places_each_conditions_seeds(tiny_model: Path, tmp_path: Path):
    """`--seed 0 --seed-stride 1000` gives food i the collection's seeds 1000 i + k (the
    demonstrations' own partners); the stride is recorded, and a file without it reads as 100."""
    from bilate.collect import default_scenarios

    sc = default_scenarios()
    files = f"{sc / 'salad1.toml'},{sc / 'pasta.toml'}"
    cfg = EvalConfig(
        model=tiny_model, out=tmp_path / "o", conditions=files, trials=2, seed=0, seed_stride=1000
    )
    res = evaluate(cfg, progress=False)
    assert [[v.seed for v in r.verdicts] for r in res.rows] == [[0, 1], [1000, 1001]]
    saved = json.loads((tmp_path / "o" / "results.json").read_text())
    assert saved["seed_stride"] == 1000 and EvalResult.from_json(saved) == res
    saved.pop("seed_stride")
    assert EvalResult.from_json(saved).seed_stride == 100, "a file from before the stride"
    with pytest.raises(EvalError, match=r"seed_stride must be at least trials \(5\), got 3"):
        EvalConfig(model=tiny_model, out=tmp_path, trials=5, seed_stride=3)
    argv = [sys.executable, "-m", "bilate.cli", "eval", "--model", str(tiny_model)]
    argv += ["--out", str(tmp_path / "c"), "--trials", "5", "--seed-stride", "2"]
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "seed_stride" in done.stderr and not (tmp_path / "c").exists()
