"""One successful and one failed trial per model, seen: the report's trial pictures.

For every model of the paper's table, the first success and the first failure in the table's
order (conditions as in Table III, seeds ascending) are run again with recording — the same
scenario, seed, law and 20 ms timing as the evaluation, on the native backend whose verdicts
do not depend on the CPU — to OUT/figures/trials/MODEL-KIND.mcap, and drawn with `bilate
show` beside it (.png). The re-run's verdict is compared with the evaluation's: a picture
is only cited as the trial it stands for when they agree (`reproduced`).
"""

from __future__ import annotations

from pathlib import Path

from bilate.timing import PERIOD_S

KINDS: tuple[str, ...] = ("success", "failure")
"""The trials drawn per model."""


def pick(rows: list[dict]) -> dict[str, tuple[str, int, str]]:
    """(condition, seed, verdict) of the first success and the first failure in `rows` (the
    compact rows of results.json: `verdicts` = [seed, "ok" or reason] per trial)."""
    found: dict[str, tuple[str, int, str]] = {}
    for row in rows:
        for seed, verdict in row["verdicts"]:
            kind = "success" if verdict == "ok" else "failure"
            found.setdefault(kind, (row["condition"], int(seed), verdict))
    return {k: found[k] for k in KINDS if k in found}


def run_and_draw(model: Path, scenario: Path, seed: int, mcap: Path) -> dict:
    """Re-runs one evaluation trial with recording and draws it; returns its verdict."""
    import bilate_sim

    from bilate.export import read_header
    from bilate.policy import make_policy
    from bilate.show import show

    r = bilate_sim.run_trial(
        str(scenario),
        "autonomous",
        seed=seed,
        policy=make_policy(model, "native"),
        law=read_header(model).method,
        out=str(mcap),
        period_s=PERIOD_S,
        latency_s=PERIOD_S,
    )
    png, _ = show(mcap, out=mcap.with_suffix(".png"), force=True)
    return {"verdict": "ok" if r["success"] else r["reason"], "time_s": r["time_s"], "png": png}


def trial_pictures(out: Path, models: dict[str, Path], paper: dict[str, dict]) -> dict:
    """Runs and draws the trials of every model in `paper` (results.json's paper tables);
    returns, per model and kind, what the report cites (paths relative to OUT/figures)."""
    from bilate.collect import default_scenarios

    scenarios = default_scenarios()
    folder = out / "figures" / "trials"
    folder.mkdir(parents=True, exist_ok=True)
    info: dict[str, dict] = {}
    for name, table in paper.items():
        info[name] = {}
        for kind, (condition, seed, verdict) in pick(table["rows"]).items():
            mcap = folder / f"{name}-{kind}.mcap"
            rerun = run_and_draw(models[name], scenarios / f"{condition}.toml", seed, mcap)
            info[name][kind] = {
                "condition": condition,
                "seed": seed,
                "verdict": verdict,
                "rerun_verdict": rerun["verdict"],
                "reproduced": rerun["verdict"] == verdict,
                "picture": str(rerun["png"].relative_to(out / "figures")),
                "recording": str(mcap.relative_to(out / "figures")),
            }
    return info
