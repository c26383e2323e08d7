"""Soak (issue 8): `bilated run` in autonomous mode at 1 kHz with `bilate policy serve`
attached, recording everything, for $BILATE_SOAK_S seconds (60 in every CI run; `make soak`
runs 600). Asserted:

- zero lost samples: the MCAP holds one sample per 1 ms period on the 1 kHz channels, as
  many as the loop ran iterations, and the recorder dropped nothing;
- unanswered state frames, from the host's first answer on, at most 0.5 % (a host stepping
  torch on a shared 2-core machine can stall past the daemon's 80 ms state buffer; the number is
  printed — it is 0 on a quiet machine);
- memory flat: the daemon's resident set grows by less than 1 MB between 10 s in (everything
  allocated at start-up is there by then) and the end;
- the loop statistics are printed, and written as JSON to $BILATE_SOAK_FIGURES when set.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import time
from pathlib import Path

from bilate.recording import MessageDecoder
from fault_rig import (
    MS,
    daemon_config,
    finish_daemon,
    rss_kib,
    start_daemon,
    start_host,
    still_model,
    unique_prefix,
)
from mcap.reader import make_reader

SOAK_S = float(os.environ.get("BILATE_SOAK_S", "60"))
WARM_UP_S = 10.0
RSS_GROWTH_MAX_KIB = 1024
UNANSWERED_MAX_FRACTION = 0.005


def _log_times(tmp: Path, topic: str) -> list[int]:
    out = []
    for f in sorted((tmp / "rec").glob("*.mcap")):
        with f.open("rb") as fh:
            for _, _, message in make_reader(fh).iter_messages(topics=[topic]):
                out.append(message.log_time)
    return out


def _seqs(tmp: Path, topic: str) -> list[int]:
    out = []
    for f in sorted((tmp / "rec").glob("*.mcap")):
        with f.open("rb") as fh:
            decoder = MessageDecoder()
            for schema, channel, message in make_reader(fh).iter_messages(
                topics=[topic]
            ):
                out.append(decoder.as_dict(schema, channel, message)["seq"])
    return out


def test_soak_autonomous_with_the_policy_host(tmp_path: Path):
    model = still_model(tmp_path / "model")
    prefix = unique_prefix("soak")
    # The loop as deployed (SCHED_FIFO falls back with a warning where not permitted).
    cfg = daemon_config(tmp_path, prefix).read_text()
    cfg = cfg.replace("sched_fifo = false", "sched_fifo = true")
    (tmp_path / "bilated.toml").write_text(cfg)
    started = time.monotonic()
    daemon = start_daemon(tmp_path / "bilated.toml", SOAK_S)
    host = start_host(model, prefix)
    rss = []
    try:
        while daemon.poll() is None:
            elapsed = time.monotonic() - started
            if WARM_UP_S <= elapsed <= SOAK_S - 2:
                rss.append((elapsed, rss_kib(daemon.pid)))
            time.sleep(1.0)
    finally:
        host.send_signal(signal.SIGTERM)
        host.wait(timeout=30)
        if daemon.poll() is None:  # only after an error above
            daemon.kill()
    summary = finish_daemon(daemon)
    status = summary["status"]
    iterations = summary["iterations"]
    assert iterations == round(SOAK_S * 1000)

    # Zero lost samples.
    for topic in ("/slave/joints", "/slave/command"):
        times = _log_times(tmp_path, topic)
        assert len(times) == iterations, topic
        gaps = sum(1 for a, b in itertools.pairwise(times) if b - a != MS)
        assert gaps == 0, f"{topic}: {gaps} gaps"
    assert status["record_dropped"] == 0
    assert all(
        r["dropped_records"] == 0 and r["complete"] for r in summary["recordings"]
    )

    # Unanswered frames, from the host's first answer on (the last state may be published
    # as the loop ends).
    states = _seqs(tmp_path, "/frames/state")
    answered = set(_seqs(tmp_path, "/frames/command"))
    first = min(answered)
    due = [s for s in states if first <= s < states[-1]]
    unanswered = sum(1 for s in due if s not in answered)
    assert unanswered <= UNANSWERED_MAX_FRACTION * len(due), (
        f"{unanswered} of {len(due)}"
    )
    assert status["dropped_invalid"] == 0

    # Memory flat.
    assert len(rss) >= 3, rss
    growth_kib = max(r for _, r in rss) - rss[0][1]
    assert growth_kib < RSS_GROWTH_MAX_KIB, f"RSS grew {growth_kib} KiB: {rss}"

    figures = {
        "soak_s": SOAK_S,
        "iterations": iterations,
        "samples_lost": 0,
        "states_due": len(due),
        "states_unanswered": unanswered,
        "commands_accepted": status["commands_accepted"],
        "stale_holds": status["stale_holds"],
        "rss_start_kib": rss[0][1],
        "rss_growth_kib": growth_kib,
        "sched_fifo": summary["sched_fifo"],
        "overruns": status["overruns"],
        "wakeup_us": [status[f"wakeup_{k}_ns"] / 1000 for k in ("p50", "p99", "max")],
        "work_us": [status[f"work_{k}_ns"] / 1000 for k in ("p50", "p99", "max")],
    }
    print(f"\nsoak: {json.dumps(figures)}")
    out = os.environ.get("BILATE_SOAK_FIGURES")
    if out:
        Path(out).write_text(json.dumps(figures, indent=2) + "\n")
