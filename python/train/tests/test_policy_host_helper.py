"""`bilate.policy_host_helper`, the Python half of the Rust host's torch backend: what the
host calls is `Policy` itself, in Python floats, with a timer around the step alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from test_export import make_model

from bilate.export import ModelError
from bilate.policy import Policy
from bilate.policy_host_helper import load


def test_act_reset_and_time_act_are_the_policy_in_python_floats(tmp_path: Path) -> None:
    make_model(tmp_path / "m", "sm-4ch", "residual", seed=5)
    threads = torch.get_num_threads()
    try:
        method, act, reset, time_act = load(str(tmp_path / "m"))
        assert torch.get_num_threads() == 1  # one step at a time: one torch thread
    finally:
        torch.set_num_threads(threads)
    assert method == "sm-4ch"
    reference = Policy.load(tmp_path / "m")
    slave = np.random.default_rng(6).normal(size=(30, 9))
    got = [act(tuple(float(v) for v in s)) for s in slave]
    assert all(isinstance(c, list) and len(c) == 9 for c in got)
    assert all(isinstance(v, float) for v in got[0])
    np.testing.assert_array_equal(np.array(got), np.stack([reference.act(s) for s in slave]))
    reset()  # a new episode: the first command comes back
    np.testing.assert_array_equal(act(tuple(slave[0])), got[0])
    ns = time_act([list(s) for s in slave[:7]])
    assert len(ns) == 7 and all(isinstance(t, int) and t > 0 for t in ns)


def test_a_bad_folder_raises_the_loaders_error_naming_it(tmp_path: Path) -> None:
    threads = torch.get_num_threads()
    try:
        with pytest.raises(ModelError, match="none"):
            load(str(tmp_path / "none"))
    finally:
        torch.set_num_threads(threads)
