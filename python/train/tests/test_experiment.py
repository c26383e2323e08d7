"""A miniature experiment end to end (issue 7): the outputs' structure, determinism (two fresh
runs, different worker counts, give the same tables), resuming after a crash, and a protocol
change refused."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from bilate.cli import main
from bilate.experiment import ExperimentConfig, ExperimentError, run_experiment
from bilate.experiment_plan import model_specs
from bilate.protocol import ProtocolError, load_protocol

MINI = """
name = "mini"
description = "A miniature protocol for tests"
[collect]
trials_per_food = 1
max_attempts_per_food = 30
[train]
epochs = 1
remedies = ["residual", "dagger"]
dagger_betas = [0.5]
dagger_trials_per_food = 1
dagger_epochs = 2
extra_seeds = [1]
seed_models = ["sm-4ch"]
[eval]
conditions = ["salad1", "plate-high-pingpong"]
trials = 1
torch_models = ["sm-4ch"]
[heldout]
conditions = ["pushback-salad1"]
trials = 1
seed = 5000
[own]
conditions = ["salad1", "salad2"]
trials = 1
seed = 0
seed_stride = 1000
"""

DETERMINED = ("tables", "diagnostics", "demonstrations", "findings", "seeds")


def _stable(results: dict) -> dict:
    out = {k: results[k] for k in DETERMINED}
    out["losses"] = {n: m["training"] for n, m in results["models"].items()}
    out["runs"] = results["figures"]["runs"]
    out["prediction"] = results["figures"]["prediction"]
    out["trials"] = results["figures"]["trials"]
    out["digest"] = results["protocol"]["digest"]
    return out


@pytest.fixture(scope="module")
def mini(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("experiment")
    protocol = root / "mini.toml"
    protocol.write_text(MINI)
    first = run_experiment(
        ExperimentConfig(protocol=str(protocol), out=root / "a", jobs=2), progress=False
    )
    return {"root": root, "protocol": protocol, "first": first}


def test_outputs_have_the_papers_shape(mini) -> None:
    out = mini["root"] / "a"
    results = json.loads((out / "results.json").read_text())
    paper = results["tables"]["paper"]
    assert set(paper) == {
        "sm-4ch",
        "ss-4ch",
        "sm-wo-force",
        "sm-4ch+residual",
        "ss-4ch+residual",
        "sm-wo-force+residual",
        "sm-4ch+dagger1",
    }
    dagger = results["demonstrations"]["dagger1"]
    merged = sorted(p.name for p in (out / "demos-4ch+dagger1").glob("*.mcap"))
    assert len(merged) == results["demonstrations"]["4ch"]["kept"] + dagger["kept"]
    # Every attempt is kept (one per food), served or not; the model fine-tunes SM-4CH.
    assert dagger["kept"] == 4 and dagger["discarded"] == 0
    assert dagger["success_rate"] * 4 == 4 - sum(f["failed"] for f in dagger["foods"].values())
    assert results["models"]["sm-4ch+dagger1"]["target"] == "absolute"
    config = json.loads((out / "models" / "sm-4ch+dagger1" / "train_config.json").read_text())
    assert Path(config["train"]["init"]) == out.resolve() / "models" / "sm-4ch"
    for table in paper.values():
        assert [r["condition"] for r in table["rows"]] == ["salad1", "plate-high-pingpong"]
        assert table["total"]["trials"] == 2
        assert sum(r["successes"] for r in table["rows"]) == table["total"]["successes"]
    assert set(results["tables"]["heldout"]["sm-4ch"]["rows"][0]) >= {"condition", "verdicts"}
    assert {"paper-interp", "paper-interleaved"} <= set(results["tables"])
    assert {
        "replay-same-4ch-20ms",
        "replay-same-4ch-20ms-mean",
        "replay-same-4ch-1ms",
        "replay-cross-4ch",
        "replay-same-possym-20ms",
        "replay-cross-possym",
    } <= set(results["diagnostics"])
    same = results["diagnostics"]["replay-same-4ch-20ms"]
    assert same["total"]["trials"] == results["demonstrations"]["4ch"]["kept"] == 4
    mean = results["diagnostics"]["replay-same-4ch-20ms-mean"]
    assert mean["hold_mean"] and not same["hold_mean"]
    assert mean["total"]["trials"] == same["total"]["trials"]
    report = (out / "report.md").read_text()
    assert (
        "| Condition | Object | SM-w/o-Force | paper | SS-4CH | paper | SM-4CH | paper |" in report
    )
    assert "| plate-high-pingpong |" in report and "0 (0/5)" in report  # the paper's numbers
    assert "Protocol discipline" in report and "Beyond the paper" in report
    # The remedies are described as far as this run trained them (residual and DAgger).
    assert "`+residual` predicts" in report and "`+daggerR` (SM-4CH)" in report
    assert "`+long` is" not in report and "`+hold-noise` trains" not in report
    assert "| 4ch | sm-4ch | 20 ms (hold mean) |" in report
    for name in results["figures"]["files"].values():
        assert (out / "figures" / name).stat().st_size > 1000
    assert {"joint1_speed", "pushback", "totals"} <= set(results["figures"]["files"])
    # One success and one failure per model, re-run and drawn: the re-run is the trial the
    # evaluation judged (same verdict), and each picture and recording is on disk.
    trials = results["figures"]["trials"]
    assert set(trials) == set(results["tables"]["paper"])
    for name, kinds in trials.items():
        verdicts = [v for r in results["tables"]["paper"][name]["rows"] for _, v in r["verdicts"]]
        assert ("success" in kinds) == ("ok" in verdicts)
        assert ("failure" in kinds) == any(v != "ok" for v in verdicts)
        for t in kinds.values():
            assert t["reproduced"], (name, t)
            assert (out / "figures" / t["picture"]).stat().st_size > 1000
            assert (out / "figures" / t["recording"]).stat().st_size > 1000
            assert f"figures/{t['picture']}" in report
    assert "## One success and one failure per model" in report
    # Rung 6: SM-4CH trained again with seed 1 (only it: seed_models) and judged on the same
    # conditions; the mean and minimum are over both seeds' successes.
    seeds = results["seeds"]
    assert set(seeds) == {"sm-4ch"}
    paper_seeds = seeds["sm-4ch"]["paper"]["seeds"]
    assert [r["seed"] for r in paper_seeds] == [0, 1]
    assert paper_seeds[0]["successes"] == paper["sm-4ch"]["total"]["successes"]
    counts = [r["successes"] for r in paper_seeds]
    assert seeds["sm-4ch"]["paper"]["mean"] == sum(counts) / 2
    assert seeds["sm-4ch"]["paper"]["min"] == min(counts)
    assert [r["trials"] for r in seeds["sm-4ch"]["heldout"]["seeds"]] == [1, 1]
    assert [r["trials"] for r in seeds["sm-4ch"]["own"]["seeds"]] == [2, 2]
    # Rung 4: the trained foods on their demonstrations' partners — trial k of food i has
    # the seed of the collection's attempt k (seed + 1000 i + k), for every model.
    own = results["tables"]["own"]
    assert set(own) == set(paper)
    for table in own.values():
        rows = table["rows"]
        assert [r["condition"] for r in rows] == ["salad1", "salad2"]
        assert [[s for s, _ in r["verdicts"]] for r in rows] == [[0], [1000]]
    for i, food in enumerate(("salad1", "salad2")):  # the collection's seeds of each food
        demo_seeds = [int(f.stem.rsplit("-", 1)[1]) for f in (out / "demos-4ch").glob(f"{food}-*")]
        assert demo_seeds and all(1000 * i <= s < 1000 * i + 30 for s in demo_seeds)
    assert "Own partners (issue 14, rung 4)" in report and "own partners, per seed" in report
    config = json.loads((out / "models" / "sm-4ch-seed1" / "train_config.json").read_text())
    assert config["train"]["seed"] == 1 and Path(config["data"]).name == "demos-4ch"
    assert not (out / "models" / "ss-4ch-seed1").exists()
    assert "sm-4ch-seed1" not in paper  # not a model of the tables above
    # Rung 6: the same model judged with the torch backend beside the native one.
    both = results["backends"]["paper"]["sm-4ch"]
    assert both["native"] == paper["sm-4ch"]["total"] and both["torch"]["trials"] == 2
    assert both["difference"] == both["torch"]["successes"] - both["native"]["successes"]
    assert abs(both["difference"]) <= both["successes_changed"] <= both["changed"] <= 2
    torch_eval = json.loads((out / "eval" / "sm-4ch-paper-torch" / "results.json").read_text())
    assert torch_eval["backend"] == "torch"
    assert "## Robust, not lucky: training seeds and backends" in report
    # Rung 4: the model's error beside the copy's around each operator phase switch.
    transitions = results["models"]["sm-4ch"]["open_loop_rms"]["transitions"]
    assert transitions and "Around each operator phase switch" in report
    assert "| SM-4CH | " + " / ".join(map(str, counts)) + " of 2 |" in report
    protocol = json.loads((out / "protocol.json").read_text())
    assert protocol["digest"] == load_protocol(mini["protocol"]).digest()
    assert "salad1.toml" in protocol["scenarios"]
    # Training depends on the CPU's rounding, so the record names the machine that trained.
    assert protocol["machine"]["cpu"] and protocol["machine"]["cores"] >= 1
    assert f"Trained on: {protocol['machine']['cpu']}" in report
    import torch

    assert protocol["machine"]["kernels"] == torch.backends.cpu.get_cpu_capability()
    assert f"torch kernels {protocol['machine']['kernels']})" in report


def test_same_protocol_same_tables_whatever_the_worker_count(mini) -> None:
    second = run_experiment(
        ExperimentConfig(protocol=str(mini["protocol"]), out=mini["root"] / "b", jobs=1),
        progress=False,
    )
    assert _stable(second) == _stable(mini["first"])


def test_a_rerun_resumes_and_redoes_only_what_is_incomplete(mini, capsys) -> None:
    out = mini["root"] / "a"
    # A crash mid-evaluation: the stamp is gone and the output half-written.
    (out / ".stages" / "eval-sm-4ch-paper.json").unlink()
    (out / "eval" / "sm-4ch-paper" / "results.json").write_text("{")
    again = run_experiment(
        ExperimentConfig(protocol=str(mini["protocol"]), out=out, jobs=1), progress=True
    )
    assert "reusing" in capsys.readouterr().err
    assert _stable(again) == _stable(mini["first"])
    assert json.loads((out / "eval" / "sm-4ch-paper" / "results.json").read_text())


def test_another_protocol_into_the_same_folder_is_refused(mini, tmp_path, capsys) -> None:
    other = tmp_path / "other.toml"
    other.write_text(MINI.replace("epochs = 1", "epochs = 2"))
    with pytest.raises(ExperimentError, match="another protocol"):
        run_experiment(ExperimentConfig(protocol=str(other), out=mini["root"] / "a"))
    code = main(["experiment", "--protocol", str(other), "--out", str(mini["root"] / "a")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "another protocol" in err


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s.replace("epochs = 1", "epochs = 1\nepoch = 3"), "unknown key 'epoch'"),
        (lambda s: s.replace('"residual", "dagger"', '"magic"'), "unknown remedy"),
        (lambda s: s.replace("[0.5]", "[1.5]"), "dagger_betas must be numbers in [0, 1]"),
        (lambda s: s.replace("[0.5]", "[]"), "dagger_betas must be a non-empty list"),
        (lambda s: s.replace('"salad1", "plate', '"nofood", "plate'), "nofood"),
        (lambda s: s.replace("[eval]", "[evaluate]"), "unknown key 'evaluate'"),
        (lambda s: s.replace("extra_seeds = [1]", "extra_seeds = [0]"), "differ"),
        (lambda s: s.replace("extra_seeds = [1]", "extra_seeds = [1, 1]"), "differ"),
        (lambda s: s.replace("extra_seeds = [1]", "extra_seeds = [true]"), "extra_seeds"),
        (
            lambda s: s.replace("seed_stride = 1000", "seed_stride = 0"),
            "own.seed_stride must be an integer >= 1, got 0",
        ),
        (lambda s: s.replace("[own]", "[own]\nseeds = 3"), "[own]: unknown key 'seeds'"),
        (
            lambda s: s.replace("epochs = 1", "epochs = 1\ninput_noise = -0.1"),
            "train.input_noise must be a number in [0, inf), got -0.1",
        ),
        (
            lambda s: s.replace("epochs = 1", "epochs = 1\nval_fraction = 1.0"),
            "train.val_fraction must be a number in [0, 1), got 1.0",
        ),
        (
            lambda s: s.replace("epochs = 1", "epochs = 1\nval_fraction = 0\npatience = 3"),
            "needs train.val_fraction > 0",
        ),
        (lambda s: s.replace("seed = 5000", "seed = -1"), "heldout.seed must be an integer >= 0"),
        (
            lambda s: s.replace('seed_models = ["sm-4ch"]', 'seed_models = ["sm-4ch+dagger1"]'),
            "train.seed_models: no model 'sm-4ch+dagger1'",
        ),
        (
            lambda s: s.replace('torch_models = ["sm-4ch"]', 'torch_models = ["sm-5ch"]'),
            "eval.torch_models: no model 'sm-5ch'",
        ),
    ],
)
def test_bad_protocols_get_one_line_and_exit_2(tmp_path, capsys, edit, message) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(edit(MINI))
    code = main(["experiment", "--protocol", str(path), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and message in err


def test_missing_protocol_file(tmp_path) -> None:
    with pytest.raises(ProtocolError, match="not found"):
        load_protocol(tmp_path / "none.toml")


def test_shipped_protocols_load_and_quick_is_smaller() -> None:
    full, quick = load_protocol("full"), load_protocol("quick")
    assert full.eval.conditions == quick.eval.conditions == "paper"
    assert full.collect.trials_per_food == 20 and full.train.epochs * 20 == 1000
    assert quick.collect.trials_per_food < full.collect.trials_per_food

    # Cheaper to train: trials x epochs summed over the models each protocol trains (quick
    # trains fewer models for more epochs, to convergence; docs/experiment.md).
    def cost(p) -> int:
        return sum(p.collect.trials_per_food * (s.epochs or p.train.epochs) for s in model_specs(p))

    assert cost(quick) < cost(full)
    assert full.digest() != quick.digest()


def test_the_remedies_study_is_the_full_protocol_with_the_dropped_remedies(tmp_path) -> None:
    from dataclasses import replace

    from bilate.experiment_plan import plan
    from bilate.repo import repo_root

    full, study = load_protocol("full"), load_protocol("remedies")
    # The variant that may carry the claim and its seeds in the full protocol; the remedies
    # measured and dropped in the study, trained from the same demonstrations and settings.
    assert "long" in full.train.remedies and not {"residual", "noise", "dagger"} & set(
        full.train.remedies
    )
    assert {f"{m}+long" for m in ("sm-4ch", "ss-4ch", "sm-wo-force")} <= set(full.train.seed_models)
    assert {"residual", "noise", "dagger"} <= set(study.train.remedies)
    assert study.collect == full.collect and study.heldout == full.heldout
    assert study.eval == replace(full.eval, torch_models=())
    kept = ("remedies", "extra_seeds", "seed_models")
    assert replace(study.train, **{k: getattr(full.train, k) for k in kept}) == full.train
    # So every job the two share has the same arguments: the study's paper models are the
    # full protocol's.
    sc = repo_root() / "scenarios"
    a = {j.name: j.args for j in plan(full, tmp_path, sc)}
    b = {j.name: j.args for j in plan(study, tmp_path, sc)}
    shared = set(a) & set(b)
    assert {"train-sm-4ch", "train-ss-4ch", "train-sm-wo-force", "collect-possym"} <= shared
    assert all(a[n] == b[n] for n in shared)


def test_the_full_data_study_is_quick_training_on_full_collection() -> None:
    from dataclasses import replace

    # quick's training (to convergence) on the full protocol's demonstrations, the three
    # +hold-noise models with two more seeds; evaluated as quick.
    quick, full = load_protocol("quick"), load_protocol("full")
    study = load_protocol("full-data-converged")
    assert study.collect == full.collect
    hold_noise = tuple(f"{m}+hold-noise" for m in ("sm-4ch", "ss-4ch", "sm-wo-force"))
    assert study.train == replace(quick.train, extra_seeds=(1, 2), seed_models=hold_noise)
    assert (study.eval, study.heldout, study.own) == (quick.eval, quick.heldout, quick.own)


def test_the_learned_initial_state_study_is_quick_with_one_more_variant(tmp_path) -> None:
    from dataclasses import replace

    from bilate.experiment_plan import plan
    from bilate.repo import repo_root

    # quick, with +hold-noise-init beside +hold-noise: the same target, noise and settings,
    # only the LSTM's initial state learned; its three models and SM-4CH+hold-noise with two
    # more seeds; torch beside native for the SM-4CH ones; evaluated as quick.
    quick, study = load_protocol("quick"), load_protocol("learned-initial-state")
    init = tuple(f"{m}+hold-noise-init" for m in ("sm-4ch", "ss-4ch", "sm-wo-force"))
    assert study.train == replace(
        quick.train,
        remedies=("hold-noise", "hold-noise-init"),
        extra_seeds=(1, 2),
        seed_models=("sm-4ch+hold-noise", *init),
    )
    assert study.collect == quick.collect and (study.heldout, study.own) == (
        quick.heldout,
        quick.own,
    )
    assert study.eval == replace(
        quick.eval, torch_models=(*quick.eval.torch_models, "sm-4ch+hold-noise-init")
    )
    specs = {s.name: s for s in model_specs(study)}
    for m in ("sm-4ch", "ss-4ch", "sm-wo-force"):
        a, b = specs[f"{m}+hold-noise"], specs[f"{m}+hold-noise-init"]
        assert (a.initial_state, b.initial_state) == ("zero", "learned")
        assert replace(b, name=a.name, remedy=a.remedy, initial_state="zero") == a
    # The training jobs: only the learned ones carry the key, so the others' are as before.
    jobs = {j.name: j.args for j in plan(study, tmp_path, repo_root() / "scenarios")}
    assert jobs["train-ss-4ch+hold-noise-init-seed2"]["initial_state"] == "learned"
    assert "initial_state" not in jobs["train-ss-4ch+hold-noise"]
    learned = jobs["train-sm-4ch+hold-noise-init"]
    assert {k: v for k, v in learned.items() if k not in ("initial_state", "data")} == {
        k: v for k, v in jobs["train-sm-4ch+hold-noise"].items() if k != "data"
    }


def test_the_full_data_learned_init_study_is_the_full_data_study_with_the_learned_state() -> None:
    from dataclasses import replace

    # full-data-converged with +hold-noise-init in place of +hold-noise, SM-4CH's with the
    # extra seeds, native backend only; the same demonstrations and evaluation.
    data = load_protocol("full-data-converged")
    study = load_protocol("full-data-learned-init")
    assert study.collect == data.collect == load_protocol("full").collect
    assert study.train == replace(
        data.train, remedies=("hold-noise-init",), seed_models=("sm-4ch+hold-noise-init",)
    )
    assert study.eval == replace(data.eval, torch_models=())
    assert (study.heldout, study.own) == (data.heldout, data.own)


def test_a_protocol_can_start_from_another_and_replace_keys(tmp_path, capsys) -> None:
    from dataclasses import replace

    # The shipped quick-seeds is quick with two more training seeds, nothing else.
    quick, seeds = load_protocol("quick"), load_protocol("quick-seeds")
    assert seeds.train == replace(quick.train, extra_seeds=(1, 2))
    assert (seeds.collect, seeds.eval, seeds.heldout) == (quick.collect, quick.eval, quick.heldout)
    assert seeds.digest() != quick.digest()
    # A table named in the file replaces only the keys it gives; a base beside the file.
    (tmp_path / "mini.toml").write_text(MINI)
    (tmp_path / "child.toml").write_text('base = "mini.toml"\nname = "child"\n[eval]\ntrials = 3\n')
    child = load_protocol(tmp_path / "child.toml")
    assert child.name == "child" and child.eval.trials == 3
    assert child.eval.conditions == ("salad1", "plate-high-pingpong")
    assert child.train == load_protocol(tmp_path / "mini.toml").train
    # A base that does not exist, or that comes back to the file, is refused in one line.
    (tmp_path / "lost.toml").write_text('base = "nowhere"\n')
    (tmp_path / "loop.toml").write_text('base = "loop.toml"\n')
    for name, message in (("lost", "not found"), ("loop", "includes itself")):
        code = main(
            [
                "experiment",
                "--protocol",
                str(tmp_path / f"{name}.toml"),
                "--out",
                str(tmp_path / "x"),
            ]
        )
        err = capsys.readouterr().err
        assert code == 2 and message in err and err.count("\n") == 1, err


def test_cli_help_lists_experiment(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "--help"])
    assert exc.value.code == 0
    assert "--quick" in capsys.readouterr().out
    shutil.rmtree(Path("out") / "never-created", ignore_errors=True)


def test_an_out_that_is_a_file_is_refused(tmp_path, capsys) -> None:
    out = tmp_path / "file"
    out.write_text("x")
    code = main(["experiment", "--quick", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "not a folder" in err and err.count("\n") == 1


def test_results_of_other_code_are_not_reused(mini, tmp_path, capsys) -> None:
    out = tmp_path / "copy"
    shutil.copytree(mini["root"] / "a", out, symlinks=True)
    record = json.loads((out / "protocol.json").read_text())
    record["code"] = "0" * 16  # as if bilate_sim or bilate had changed since
    (out / "protocol.json").write_text(json.dumps(record))
    code = main(["experiment", "--protocol", str(mini["protocol"]), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "other code" in err and err.count("\n") == 1


def test_the_hold_remedies_train_on_the_mean_over_the_outputs_hold(tmp_path) -> None:
    from dataclasses import replace

    from bilate.experiment_plan import plan
    from bilate.repo import repo_root

    quick = load_protocol("quick")
    p = replace(quick, train=replace(quick.train, remedies=("noise", "hold-noise")))
    specs = {s.name: s for s in model_specs(p)}
    assert specs["sm-4ch+hold-noise"].target_mean_s == 0.02  # one 20 ms model period
    assert specs["sm-4ch+hold-noise"].input_noise == specs["sm-4ch+noise"].input_noise > 0
    assert specs["sm-4ch+noise"].target_mean_s == 0.0 and specs["sm-4ch"].target_mean_s == 0.0
    assert {"ss-4ch+hold-noise", "sm-wo-force+hold-noise"} <= set(specs)  # all three methods
    jobs = {j.name: j for j in plan(p, tmp_path, repo_root() / "scenarios")}
    assert jobs["train-sm-wo-force+hold-noise"].args["target_mean_s"] == 0.02
    assert jobs["train-sm-4ch"].args["target_mean_s"] == 0.0


def test_the_long_remedy_trains_the_papers_three_longer_and_nothing_else(tmp_path) -> None:
    from dataclasses import replace

    from bilate.experiment_plan import plan
    from bilate.repo import repo_root

    full = load_protocol("full")
    assert "long" in full.train.remedies
    p = replace(full, train=replace(full.train, remedies=("long",), extra_seeds=()))
    jobs = {j.name: j.args for j in plan(p, tmp_path, repo_root() / "scenarios")}
    t = p.train
    for m in ("sm-4ch", "ss-4ch", "sm-wo-force"):  # all three methods, one change
        long, paper = jobs[f"train-{m}+long"], jobs[f"train-{m}"]
        assert (long["epochs"], long["patience"], long["lr"]) == (
            t.long_epochs,
            t.long_patience,
            t.long_lr,
        )
        assert (paper["epochs"], paper["patience"], paper["lr"]) == (t.epochs, t.patience, t.lr)
        assert (long["epochs"], long["lr"]) != (paper["epochs"], paper["lr"])
        differ = {k for k in long if long[k] != paper[k]}
        assert differ == {"epochs", "patience", "lr"}, differ
    bad = tmp_path / "bad.toml"
    bad.write_text(MINI.replace("epochs = 1", "epochs = 1\nlong_lr = -1"))
    with pytest.raises(ProtocolError, match=r"train\.long_lr must be a positive number"):
        load_protocol(bad)


def test_a_variant_of_all_three_methods_is_judged_like_the_papers_three() -> None:
    from bilate.report import findings
    from bilate.report_text import _findings_text

    def row(k: int) -> dict:
        return {"total": {"successes": k, "trials": 60, "rate": k / 60}}

    counts = {"sm-4ch": 22, "ss-4ch": 26, "sm-wo-force": 0}  # the paper's: SS-4CH first
    counts |= {"sm-4ch+long": 24, "ss-4ch+long": 0, "sm-wo-force+long": 2}
    counts |= {"sm-4ch+dagger1": 30}  # one method only: not a variant of all three
    results = {
        "tables": {"paper": {n: row(k) for n, k in counts.items()}},
        "diagnostics": {},
        "models": {},
    }
    f = findings(results)
    assert not f["ordering_reproduced"]
    assert set(f["variants"]) == {"long"}
    long = f["variants"]["long"]
    assert long["ordering_reproduced"] and long["sm4ch_first"] and long["ss4ch_lowest"]
    assert not long["sm4ch_at_least_90"]
    text = "\n".join(_findings_text({**results, "findings": f}))
    assert "`+long`" in text and "SM-4CH 40.0 %" in text and "ordering is reproduced" in text
    assert "+dagger1" not in text


def test_a_resume_on_other_cpu_kernels_says_so(tmp_path, capsys) -> None:
    """The same CPU model name with other torch kernels (this VM has been "AMD EPYC" with
    AVX2 and with AVX-512): one line, naming what it was begun on."""
    from bilate.experiment import _check_protocol, machine_record

    now = machine_record()
    record = {"digest": "d", "scenarios": {}, "code": "c", "machine": now}
    before = dict(now, kernels="AVX2" if now["kernels"] != "AVX2" else "AVX512")
    (tmp_path / "protocol.json").write_text(json.dumps(dict(record, machine=before)))
    _check_protocol(tmp_path, record)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"another CPU ({before['kernels']})" in err
    (tmp_path / "protocol.json").write_text(json.dumps(record))
    _check_protocol(tmp_path, record)
    assert capsys.readouterr().err == "", "the same machine: nothing to say"


def test_every_evaluation_set_can_judge_a_model_with_torch_too(tmp_path) -> None:
    from dataclasses import replace

    from bilate.experiment_plan import plan
    from bilate.repo import repo_root

    full = load_protocol("full")
    p = replace(full, own=replace(full.own, torch_models=("sm-4ch",)))
    names = {j.name for j in plan(p, tmp_path, repo_root() / "scenarios")}
    assert {"eval-sm-4ch-paper-torch", "eval-sm-4ch-own-torch"} <= names
    assert "eval-sm-4ch-heldout-torch" not in names
