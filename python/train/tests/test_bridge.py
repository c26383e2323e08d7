"""py_bridge (module `bilate_sim`): lock-step trials of the Rust world from Python."""

from __future__ import annotations

import json
from pathlib import Path

import bilate_sim
import pytest
from mcap.reader import make_reader

from bilate.repo import repo_root

SCENARIOS = repo_root() / "scenarios"
SALAD = str(SCENARIOS / "salad1.toml")


def test_a_trial_from_python_is_deterministic_and_judged():
    a = bilate_sim.run_trial(SALAD, "teleop-4ch", seed=3)
    b = bilate_sim.run_trial(SALAD, "teleop-4ch", seed=3)
    c = bilate_sim.run_trial(SALAD, "teleop-4ch", seed=4)
    assert a == b
    assert a["hash"] != c["hash"]
    assert a["success"] is True and a["reason"] is None and a["samples"] == 7000


def test_a_batch_equals_the_single_trials(tmp_path: Path):
    batch = bilate_sim.run_batch(SALAD, "teleop-4ch", [3, 4], out_dir=str(tmp_path))
    assert [r["hash"] for r in batch] == [
        bilate_sim.run_trial(SALAD, "teleop-4ch", seed=s)["hash"] for s in (3, 4)
    ]
    with (tmp_path / "salad1-3.mcap").open("rb") as f:
        topics = {c.topic for _, c, _ in make_reader(f).iter_messages()}
    assert "/slave/joints" in topics and "/world" in topics


class HoldPolicy:
    """Commands the slave to stay where it is (a real, if useless, policy)."""

    def __init__(self) -> None:
        self.calls = 0
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def act(self, slave: list[float]) -> list[float]:
        self.calls += 1
        return [*slave[:3], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def test_a_python_policy_is_called_every_20_ms():
    p = HoldPolicy()
    r = bilate_sim.run_trial(SALAD, "autonomous", seed=1, policy=p)
    assert p.calls == 350 and p.resets == 1
    assert r["rejected_commands"] == 0
    assert r["success"] is False  # holding still serves nothing: the judge says why
    assert r["reason"] == "timeout"


def test_bad_arguments_name_themselves(tmp_path: Path):
    with pytest.raises(ValueError, match="drive"):
        bilate_sim.run_trial(SALAD, "fly")
    with pytest.raises(ValueError, match="law"):
        bilate_sim.run_trial(SALAD, "autonomous", policy=HoldPolicy(), law="sm-5ch")
    with pytest.raises(ValueError, match="policy"):
        bilate_sim.run_trial(SALAD, "autonomous")
    with pytest.raises(OSError, match="scenario"):
        bilate_sim.run_trial(str(tmp_path / "missing.toml"), "hold")
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[food]\nname = "pasta"\nmass_kg = -1\n')
    with pytest.raises(ValueError, match=r"food\.mass_kg"):
        bilate_sim.run_trial(str(bad), "hold")
    out = tmp_path / "exists.mcap"
    out.write_bytes(b"")
    with pytest.raises(OSError, match="out"):
        bilate_sim.run_trial(SALAD, "hold", out=str(out))


def test_a_failing_policy_raises_its_own_error():
    class Broken:
        def act(self, slave: list[float]) -> list[float]:
            raise ZeroDivisionError("inside the policy")

    with pytest.raises(ZeroDivisionError, match="inside the policy"):
        bilate_sim.run_trial(SALAD, "autonomous", policy=Broken())


def test_check_scenario_resolves_defaults():
    text = bilate_sim.check_scenario(SALAD)
    assert "duration_s = 7.0" in text and json.dumps("salad1") in text


class FollowPolicy:
    """A policy whose command depends on the state it is fed: θ pulled a little ahead of the
    slave along joint 1, with a recurrent term (a real feedback law, so any mix-up of states
    between trials in a batch changes the trajectories)."""

    def __init__(self) -> None:
        self.calls = 0
        self.memory = 0.0

    def reset(self) -> None:
        self.calls = 0
        self.memory = 0.0

    def act(self, slave: list[float]) -> list[float]:
        self.calls += 1
        self.memory = 0.9 * self.memory + 0.1 * slave[3]
        theta = [slave[0] + 0.02 + 0.01 * self.memory, slave[1], slave[2]]
        return [*theta, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]


class RowWise:
    """A batch policy made of per-trial FollowPolicies (act_batch over all rows)."""

    def __init__(self) -> None:
        self.policies: list[FollowPolicy] = []
        self.batches: list[int] = []

    def reset(self, n: int) -> None:
        self.policies = [FollowPolicy() for _ in range(n)]

    def act_batch(self, slaves: list[list[float]]) -> list[list[float]]:
        self.batches.append(len(slaves))
        return [p.act(s) for p, s in zip(self.policies, slaves, strict=True)]


def _short_scenario(tmp_path: Path) -> str:
    """pasta, 3 s long: a batch whose trials end at different times."""
    text = (SCENARIOS / "pasta.toml").read_text().replace("duration_s = 7.0", "duration_s = 3.0")
    assert "duration_s = 3.0" in text
    path = tmp_path / "pasta-short.toml"
    path.write_text(text.replace('name = "pasta"', 'name = "pasta-short"', 1))
    return str(path)


def test_an_autonomous_batch_equals_its_trials_run_one_by_one(tmp_path: Path):
    short = _short_scenario(tmp_path)
    scenarios = [SALAD, short, str(SCENARIOS / "pingpong.toml"), SALAD]
    seeds = [1, 2, 3, 4]
    alone = [
        bilate_sim.run_trial(sc, "autonomous", seed=s, policy=FollowPolicy())
        for sc, s in zip(scenarios, seeds, strict=True)
    ]
    per_trial = [FollowPolicy() for _ in seeds]
    listed = bilate_sim.run_batch(scenarios, "autonomous", seeds, policy=per_trial)
    batched = RowWise()
    one_call = bilate_sim.run_batch(scenarios, "autonomous", seeds, policy=batched, threads=1)
    two_threads = bilate_sim.run_batch(scenarios, "autonomous", seeds, policy=RowWise(), threads=2)
    assert [r["hash"] for r in listed] == [r["hash"] for r in alone]
    assert one_call == listed == two_threads
    assert len({r["hash"] for r in alone}) == 4
    # 20 ms policy periods: 350 in 7 s, 150 in the 3 s trial; the batch is called 350 times
    # with all 4 rows (the ended trial repeats its last state; its answers are ignored).
    assert [p.calls for p in per_trial] == [350, 150, 350, 350]
    assert batched.batches == [4] * 350
    assert [r["samples"] for r in one_call] == [7000, 3000, 7000, 7000]


def test_a_native_policy_batch_runs_in_rust_and_equals_single_trials(tmp_path: Path):
    from test_export import make_model

    make_model(tmp_path / "m", "sm-4ch", "residual", seed=2)
    model = str(tmp_path / "m")
    seeds = [5, 6, 7]
    alone = [
        bilate_sim.run_trial(SALAD, "autonomous", seed=s, policy=bilate_sim.NativePolicy(model))
        for s in seeds
    ]
    batch = bilate_sim.run_batch(
        SALAD, "autonomous", seeds, policy=[bilate_sim.NativePolicy(model) for _ in seeds]
    )
    assert [r["hash"] for r in batch] == [r["hash"] for r in alone]


def test_an_autonomous_batch_records_every_trial(tmp_path: Path):
    out = tmp_path / "rec"
    out.mkdir()
    res = bilate_sim.run_batch(SALAD, "autonomous", [8, 9], out_dir=str(out), policy=RowWise())
    assert len(res) == 2
    for seed in (8, 9):
        with (out / f"salad1-{seed}.mcap").open("rb") as f:
            counts: dict[str, int] = {}
            for _, channel, _ in make_reader(f).iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert counts["/slave/joints"] == 7000


def test_bad_batches_name_their_argument_and_leave_no_files(tmp_path: Path):
    class Broken(RowWise):
        def act_batch(self, slaves: list[list[float]]) -> list[list[float]]:
            if len(self.batches) == 10:
                raise ZeroDivisionError("inside the batch policy")
            return super().act_batch(slaves)

    class Short(RowWise):
        def act_batch(self, slaves: list[list[float]]) -> list[list[float]]:
            return super().act_batch(slaves)[:-1]

    out = tmp_path / "rec"
    out.mkdir()
    with pytest.raises(ZeroDivisionError, match="inside the batch policy"):
        bilate_sim.run_batch(SALAD, "autonomous", [1, 2], out_dir=str(out), policy=Broken())
    assert list(out.iterdir()) == [], "a failed batch leaves no half-written recording"
    with pytest.raises(ValueError, match="act_batch returned 1 commands for 2 trials"):
        bilate_sim.run_batch(SALAD, "autonomous", [1, 2], policy=Short())
    with pytest.raises(ValueError, match="policy: 1 policies for 2 trials"):
        bilate_sim.run_batch(SALAD, "autonomous", [1, 2], policy=[FollowPolicy()])
    with pytest.raises(ValueError, match="scenario: 2 scenario files for 3 seeds"):
        bilate_sim.run_batch([SALAD, SALAD], "autonomous", [1, 2, 3], policy=RowWise())
    with pytest.raises(ValueError, match="policy is required"):
        bilate_sim.run_batch(SALAD, "autonomous", [1])
    with pytest.raises(ValueError, match="only used with"):
        bilate_sim.run_batch(SALAD, "teleop-4ch", [1], policy=RowWise())
    with pytest.raises(ValueError, match=r"policy\[1\] has no act"):
        bilate_sim.run_batch(SALAD, "autonomous", [1, 2], policy=[FollowPolicy(), object()])
    with pytest.raises(ValueError, match="drive"):
        bilate_sim.run_batch(SALAD, "fly", [1])


def test_a_batch_takes_paths_and_an_empty_batch_is_empty():
    r = bilate_sim.run_batch(SCENARIOS / "salad1.toml", "hold", [1])
    assert r[0]["samples"] == 7000
    both = bilate_sim.run_batch([SCENARIOS / "salad1.toml", SALAD], "hold", [1, 1])
    assert both[0] == both[1] == r[0]
    assert bilate_sim.run_batch(SALAD, "autonomous", [], policy=RowWise()) == []
