"""py_bridge (module `bilate_sim`): lock-step trials of the Rust world from Python."""

from __future__ import annotations

import json
from pathlib import Path

import bilate_sim
import pytest
from mcap.reader import make_reader

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"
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
