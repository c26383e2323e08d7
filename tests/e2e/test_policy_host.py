"""The Rust policy host `bilate-policy-host` (policy_host/): torch embedded through PyO3
computes what `bilate.policy.Policy` computes, across an episode reset; it finds libpython
and the venv without any environment; it serves the daemon, answers only the newest of
queued frames, and stops on SIGTERM with its counters; bad input is one line and exit code
2, before it connects."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from bilate.policy import Policy
from bilate.serve import ServeError, find_rust_host
from fault_rig import (
    daemon_config,
    finish_daemon,
    serve_argv,
    start_daemon,
    start_host,
    still_model,
    trained_model,
    unique_prefix,
)

READY = "bilate policy serve:"


@pytest.fixture(scope="module")
def host() -> Path:
    try:
        return find_rust_host()
    except ServeError as exc:  # not built
        pytest.fail(f"{exc}")


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A paper-size SM-4CH model trained briefly on one demonstration."""
    return trained_model(tmp_path_factory.mktemp("host"))


def _states(model: Path, n: int, seed: int) -> np.ndarray:
    """A random walk of slave states over the model's input range."""
    header = json.loads((model / "model.json").read_text())
    norm = header["normalization"]["input"]
    offset, scale = np.asarray(norm["offset"]), np.asarray(norm["scale"])
    rng = np.random.default_rng(seed)
    u = np.clip(np.cumsum(rng.normal(scale=0.15, size=(n, 9)), axis=0), -1.0, 1.0)
    return offset + scale * u


def _replay(
    host: Path, model: Path, backend: str, lines: list[str], env=None
) -> np.ndarray:
    done = subprocess.run(
        [str(host), "replay", "--model", str(model), "--backend", backend],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return np.array(
        [[float(w) for w in line.split()] for line in done.stdout.splitlines()]
    )


def test_the_torch_backend_computes_what_the_python_policy_computes_across_a_reset(
    host: Path, trained: Path
):
    first, second = _states(trained, 40, 1), _states(trained, 30, 2)
    fmt = lambda xs: [" ".join(repr(float(v)) for v in x) for x in xs]
    lines = fmt(first) + ["reset"] + fmt(second)
    torch.set_num_threads(1)
    policy = Policy.load(trained)
    expected = [policy.act(x) for x in first]
    policy.reset()
    expected += [policy.act(x) for x in second]
    expected = np.array(expected)
    # Without the reset the second part differs: the recurrent state matters here.
    carried = Policy.load(trained)
    no_reset = np.array([carried.act(x) for x in np.vstack([first, second])])
    assert np.abs(no_reset[40:] - expected[40:]).max() > 1e-6

    got = _replay(host, trained, "torch", lines)
    assert got.shape == (70, 9)
    assert np.abs(got - expected).max() <= 1e-9
    native = _replay(host, trained, "native", lines)
    assert np.abs(native - expected).max() <= 1e-5


def test_it_finds_libpython_and_the_venv_with_an_empty_environment(
    host: Path, tmp_path: Path
):
    libdir = sysconfig.get_config_var("LIBDIR")
    ldd = subprocess.run(
        ["ldd", str(host)], capture_output=True, text=True, check=True
    ).stdout
    libpython = [line for line in ldd.splitlines() if "libpython" in line]
    assert (
        libpython and f"{libdir}/" in libpython[0] and "not found" not in libpython[0]
    )
    model = still_model(tmp_path / "still")
    x = [0.1, 0.2, 0.3, 0.0, 0.5, 0.0, 0.01, 0.02, 0.03]
    got = _replay(host, model, "torch", [" ".join(map(str, x))], env={})
    # The still model commands the slave's own state (τ negated: SM-4CH's residual base).
    assert np.allclose(got[0], x[:6] + [-v for v in x[6:]], atol=1e-12)


def test_the_rust_host_serves_the_daemon_and_stops_on_sigterm_with_its_counters(
    host: Path, trained: Path, tmp_path: Path
):
    prefix = unique_prefix("rusthost")
    daemon = start_daemon(daemon_config(tmp_path, prefix), 8.0)
    served = start_host(trained, prefix, "torch")
    try:
        # `bilate policy serve` replaced itself with the Rust binary (same pid).
        assert Path(f"/proc/{served.pid}/exe").resolve().name == "bilate-policy-host"
        time.sleep(2.0)
        # Frozen for 150 ms (7 policy periods): the frames queued meanwhile are stale, only
        # the newest is answered when it runs again.
        served.send_signal(signal.SIGSTOP)
        time.sleep(0.15)
        served.send_signal(signal.SIGCONT)
        time.sleep(1.0)
        served.send_signal(signal.SIGTERM)
        out, err = served.communicate(timeout=30)
    finally:
        if served.poll() is None:
            served.kill()
    assert served.returncode == 0, err
    counters = json.loads(out.strip().splitlines()[-1])
    assert counters["method"] == "sm-4ch" and counters["backend"] == "torch"
    assert counters["answered"] > 50 and counters["episodes"] >= 1
    assert counters["worst_step_ms"] > 0 and counters["p50_step_us"] > 0
    assert counters["stale_dropped"] >= 1 and counters["unanswered"] == 0
    assert "Traceback" not in err
    status = finish_daemon(daemon)
    assert status["status"]["commands_accepted"] > 50


def _bad_folders(root: Path) -> dict[str, tuple[Path, str]]:
    """Model folders the host must refuse, with a word its message must hold."""
    good = still_model(root / "good")
    empty = root / "empty"
    empty.mkdir()
    pickled = root / "pickled"
    pickled.mkdir()
    (pickled / "model.json").write_bytes((good / "model.json").read_bytes())
    (pickled / "model.safetensors").write_bytes(pickle.dumps({"weights": "not these"}))
    return {
        "missing folder": (root / "none", "no such model folder"),
        "missing model.json": (empty, "model.json"),
        "pickled weights": (pickled, "pickle"),
    }


@pytest.mark.parametrize("via", ["binary", "bilate policy serve"])
def test_bad_input_is_one_line_and_exit_2(host: Path, tmp_path: Path, via: str):
    bad = _bad_folders(tmp_path)
    good = tmp_path / "good"
    bare_venv = tmp_path / "bare-venv"
    (
        bare_venv
        / "lib"
        / f"python{sys.version_info.major}.{sys.version_info.minor}"
        / "site-packages"
    ).mkdir(parents=True)
    prefix = unique_prefix("bad")
    cases: list[tuple[list[str], str]] = []
    for backend in ("torch", "native"):
        for folder, word in bad.values():
            cases.append((["--model", str(folder), "--backend", backend], word))
        cases.append(
            (
                [
                    "--model",
                    str(good),
                    "--backend",
                    backend,
                    "--connect-timeout-s",
                    "0.3",
                ],
                "is bilated running",
            )
        )
    cases.append((["--model", str(good), "--backend", "onnx"], "onnx"))
    if via == "binary":
        cases.append(
            (["--model", str(good), "--venv", str(bare_venv)], "No module named")
        )
        cases.append((["--model", str(good), "--venv", str(tmp_path / "nope")], "venv"))
    for args, word in cases:
        if via == "binary":
            argv = [str(host), "serve", "--prefix", prefix, *args]
        else:
            argv = serve_argv("--prefix", prefix, *args)
        done = subprocess.run(
            argv, capture_output=True, text=True, timeout=120, check=False
        )
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2, (args, done.stderr)
        assert len(lines) == 1 and word in lines[0], (args, done.stderr)
        assert READY not in done.stderr and "panicked" not in done.stderr
        assert "Traceback" not in done.stderr and done.stdout == ""


def test_bilate_policy_serve_without_the_rust_host_says_how_to_build_it(tmp_path: Path):
    env = {**os.environ, "BILATE_POLICY_HOST": str(tmp_path / "missing-host")}
    done = subprocess.run(
        serve_argv("--model", str(tmp_path)),
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "missing-host" in done.stderr
    assert "make policy-host" in done.stderr
