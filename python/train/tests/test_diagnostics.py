"""The open-loop diagnostic: the model's teacher-forced error beside the copy predictor's."""

from __future__ import annotations

from pathlib import Path

import bilate_sim
import numpy as np
import pytest

from bilate.diagnostics import MasterReplay, copy_prediction, open_loop_error
from bilate.repo import repo_root

ROOT = repo_root()


def test_the_copy_predictor_extrapolates_the_slave_and_signs_its_torque_per_method():
    slave = np.array([[0.1, 0.2, 0.3, 1.0, -2.0, 0.5, 0.01, -0.02, 0.03]])
    sm = copy_prediction("sm-4ch", slave)[0]
    np.testing.assert_allclose(sm[:3], [0.12, 0.16, 0.31], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(sm[3:6], slave[0, 3:6])
    np.testing.assert_array_equal(sm[6:], -slave[0, 6:])  # the master's reaction under 4ch
    ss = copy_prediction("ss-4ch", slave)[0]
    np.testing.assert_array_equal(ss[6:], slave[0, 6:])
    assert copy_prediction("sm-wo-force", slave).shape == (1, 6)


def test_a_hold_mean_replay_commands_each_period_the_masters_mean_over_it():
    master = np.arange(45.0)[:, None].repeat(9, axis=1)  # sample k holds k everywhere
    point = MasterReplay(master, 9, stride=20)
    mean = MasterReplay(master, 9, stride=20, hold_mean=True)
    slave = [0.0] * 9
    # The first call (state at 0 ms) answers for the hold from 20 ms: sample 20, or the
    # mean of samples 20..39; the last frame averages what is left (40..44) and repeats.
    assert point.act(slave)[0] == 20.0 and mean.act(slave)[0] == 29.5
    assert point.act(slave)[0] == 40.0 and mean.act(slave)[4] == 42.0
    assert mean.act(slave)[8] == 42.0
    six = MasterReplay(master, 6, stride=20, hold_mean=True)
    assert six.act(slave)[6:] == [0.0, 0.0, 0.0]  # no torque command without force


@pytest.mark.parametrize("target", ["absolute", "residual"])
def test_open_loop_error_reports_the_copy_predictor_on_the_same_steps(tmp_path: Path, target: str):
    from test_export import make_model

    demos = tmp_path / "demos"
    demos.mkdir()
    bilate_sim.run_trial(
        str(ROOT / "scenarios/salad1.toml"), "teleop-4ch", seed=1, out=str(demos / "a.mcap")
    )
    make_model(tmp_path / "m", "sm-4ch", target, seed=4)
    (tmp_path / "m" / "train_config.json").write_text(
        '{"dataset": {"method": "sm-4ch", "val_fraction": 0.0}}'
    )
    r = open_loop_error(tmp_path / "m", demos)
    assert r["trials"] == 1
    for key in ("theta_rad", "dtheta_rad_s", "tau_n_m"):
        assert len(r[key]) == len(r["copy"][key]) == 3
    # Under 4ch the master follows the slave closely: the copy is accurate to millimetres.
    assert max(r["copy"]["theta_rad"]) < 0.02
    # An untrained (random) model is far worse than the copy: the comparison is informative.
    assert max(r["theta_rad"]) > max(r["copy"]["theta_rad"])
    # Per operator phase switch (rung 4): the same phases the cues measure, each switch once
    # in this one demonstration, the model and the copy on the same steps near it.
    assert set(r["transitions"]) == set(r["cues"]) and r["transitions"]
    for t in r["transitions"].values():
        assert t["switches"] == 1
        for key in ("theta_rad", "dtheta_rad_s", "tau_n_m"):
            assert len(t["model"][key]) == len(t["copy"][key]) == 3
        assert max(t["copy"]["theta_rad"]) < 0.05
