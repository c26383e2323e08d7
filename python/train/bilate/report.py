"""The experiment's report: OUT/results.json (what a program reads) and OUT/report.md (what a
person reads), built from the stage outputs (`bilate.experiment`).

Every number in the report comes from the stage outputs of this run; the sentences that
compare with the paper are computed from them (`findings`, `diagnose`), never written in
advance. This module gathers results.json; the Markdown of report.md is
`bilate.report_text`, the figures `bilate.report_figures`.
"""

from __future__ import annotations

import json
from pathlib import Path

from bilate.experiment_plan import seed_name, seed_specs
from bilate.methods import DATA_FOR
from bilate.paper import METHOD_ORDER, TABLE_III, paper_total
from bilate.report_text import render
from bilate.results import ConditionResult, EvalResult

REPLAY_VALID = 0.9
"""A same-partner replay rate at or above this validates the pipeline (issue 7: ≈ 100 %)."""

BACKEND_TOLERANCE = 3
"""Issue 14, rung 6: one model's successes with the torch and the native backend may differ
by this many trials (of 60) — the trials whose verdict a last-bit rounding difference flips."""


def _load(path: Path) -> dict:
    return json.loads(path.read_text())


def _compact(rows: list[ConditionResult]) -> list[dict]:
    """Rows without per-trial bulk: condition, k/n, reasons, [seed, verdict] pairs."""
    return [
        {
            "group": r.group,
            "condition": r.condition,
            "successes": r.successes,
            "trials": r.trials,
            "reasons": r.reasons,
            "verdicts": [[v.seed, "ok" if v.success else v.reason] for v in r.verdicts],
            "failure_times_s": [round(v.time_s, 3) for v in r.verdicts if not v.success],
        }
        for r in rows
    ]


def _table(results: EvalResult) -> dict:
    return {"rows": _compact(results.rows), "total": results.total.to_json()}


def _totals(out: Path, name: str, label: str) -> dict | None:
    path = out / "eval" / f"{name}-{label}" / "results.json"
    return EvalResult.load(path).total.to_json() if path.exists() else None


def seed_results(out: Path, protocol, specs) -> dict:
    """Issue 14, rung 6: per model with other training seeds, each seed's totals on the
    paper's and the held-out conditions, and their mean and minimum successes."""
    seeds = protocol.train.extra_seeds
    bases = {s.base for s in seed_specs(protocol)}
    res: dict = {}
    for spec in specs:
        if spec.name not in bases:
            continue
        per: dict = {}
        for label in ("paper", "heldout", "own"):
            rows = []
            for s in (protocol.train.seed, *seeds):
                name = spec.name if s == protocol.train.seed else seed_name(spec.name, s)
                t = _totals(out, name, label)
                if t is not None:
                    rows.append({"seed": s, **t})
            if rows:
                n = [r["successes"] for r in rows]
                per[label] = {"seeds": rows, "mean": sum(n) / len(n), "min": min(n)}
        if per:
            res[spec.name] = per
    return res


def _verdicts(out: Path, name: str, label: str) -> dict[tuple[str, int], str] | None:
    path = out / "eval" / f"{name}-{label}" / "results.json"
    if not path.exists():
        return None
    return {
        (r.condition, v.seed): "ok" if v.success else v.reason
        for r in EvalResult.load(path).rows
        for v in r.verdicts
    }


def backend_results(out: Path, protocol) -> dict:
    """Issue 14, rung 6: the models evaluated with both backends, their totals, the
    difference in successes (torch - native) and how many trials changed verdict (a success
    lost and one gained cancel in the difference, not here)."""
    res: dict = {}
    for _, label, es in protocol.eval_sets():
        for name in es.torch_models:
            native, torch = _totals(out, name, label), _totals(out, name, f"{label}-torch")
            a, b = _verdicts(out, name, label), _verdicts(out, name, f"{label}-torch")
            if native is None or torch is None or a is None or b is None:
                continue
            res.setdefault(label, {})[name] = {
                "native": native,
                "torch": torch,
                "difference": torch["successes"] - native["successes"],
                "within": abs(torch["successes"] - native["successes"]) <= BACKEND_TOLERANCE,
                "changed": sum(a[k] != b.get(k) for k in a),
                "successes_changed": sum((a[k] == "ok") != (b.get(k) == "ok") for k in a),
            }
    return res


def collect_results(out: Path, protocol, record: dict, specs, summaries: dict) -> dict:
    """results.json's content from the stage outputs."""
    tables: dict[str, dict] = {}
    for spec in specs:
        for label in ("paper", "heldout", "own", "paper-interp", "paper-interleaved"):
            path = out / "eval" / f"{spec.name}-{label}" / "results.json"
            if path.exists():
                tables.setdefault(label, {})[spec.name] = _table(EvalResult.load(path))
    diag = {}
    for path in sorted((out / "diagnostics").glob("replay-*.json")):
        d = _load(path)
        diag[path.stem] = {k: d[k] for k in ("collection", "law", "stride_ms", "total")} | {
            "hold_mean": d.get("hold_mean", False),
            "rows": _compact([ConditionResult.from_json(r) for r in d["rows"]]),
        }
    models = {}
    for spec in specs:
        ol = out / "diagnostics" / f"open-loop-{spec.name}.json"
        models[spec.name] = {
            "method": spec.method,
            "remedy": spec.remedy,
            "target": spec.target,
            "input_noise": spec.input_noise,
            "training": summaries.get(f"train-{spec.name}", {}),
            "open_loop_rms": _load(ol) if ol.exists() else None,
        }
    return {
        "protocol": record,
        "demonstrations": {
            k.removeprefix("collect-"): v
            for k, v in summaries.items()
            if k.startswith("collect-") and "+" not in k
        },
        "models": models,
        "tables": tables,
        "seeds": seed_results(out, protocol, specs),
        "backends": backend_results(out, protocol),
        "diagnostics": diag,
        "paper_table_iii": TABLE_III,
    }


def _ordering(rate: dict[str, float]) -> dict[str, bool]:
    """The paper's claims for one set of the three methods' rates."""
    first = rate["sm-4ch"] > max(rate["ss-4ch"], rate["sm-wo-force"])
    lowest = rate["ss-4ch"] < min(rate["sm-4ch"], rate["sm-wo-force"])
    return {
        "sm4ch_at_least_90": rate["sm-4ch"] >= 0.9,
        "sm4ch_first": first,
        "ss4ch_lowest": lowest,
        "ordering_reproduced": first and lowest,
    }


def findings(results: dict) -> dict:
    """Computed comparisons with the paper's claims."""
    paper = results["tables"].get("paper", {})
    rate = {m: paper[m]["total"]["rate"] for m in METHOD_ORDER if m in paper}
    f: dict = {"rates": rate}
    if len(rate) == 3:
        f.update(_ordering(rate))
    # Issue 14, rung 5: a labelled variant applied identically to all three methods may
    # carry the claim beside the paper-faithful rows; each such variant, judged the same way.
    variants = sorted({n.partition("+")[2] for n in paper if "+" in n})
    f["variants"] = {}
    for v in variants:
        vr = {m: paper[f"{m}+{v}"]["total"]["rate"] for m in METHOD_ORDER if f"{m}+{v}" in paper}
        if len(vr) == 3:
            f["variants"][v] = {"rates": vr, **_ordering(vr)}
    same = results["diagnostics"].get("replay-same-4ch-20ms")
    if same:
        f["replay_same_4ch"] = same["total"]["rate"]
        f["pipeline_validated"] = same["total"]["rate"] >= REPLAY_VALID
    mean = results["diagnostics"].get("replay-same-4ch-20ms-mean")
    if mean:
        f["replay_same_4ch_mean"] = mean["total"]["rate"]
    fast = results["diagnostics"].get("replay-same-4ch-1ms")
    if fast:
        f["replay_same_4ch_1ms"] = fast["total"]["rate"]
    cross = results["diagnostics"].get("replay-cross-4ch")
    if cross:
        f["replay_cross_4ch"] = cross["total"]["rate"]
    best = max(
        ((n, t["total"]["rate"]) for n, t in paper.items()), key=lambda kv: kv[1], default=None
    )
    if best:
        f["best_model"] = {"name": best[0], "rate": best[1]}
    return f


TRAINED = ("salad1", "salad2", "pasta", "orange")
"""The conditions with the demonstrations' own foods and geometry."""


def diagnose(results: dict, name: str) -> dict:
    """Which problem a model's failures point to, from this run's numbers: `works` at 90 %
    or more; otherwise a learning problem — `latency` when the hold-free 1 ms timing gains
    20 points or more, `out_of_distribution` when the trained conditions succeed (≥ 60 %)
    and the others fail (≤ half of that), else `closed_loop_drift` (off the demonstration in
    closed loop although close teacher-forced). The unreactive replays' rate is given beside
    it: what the control structure achieves with no reaction at all."""
    tables = results["tables"]
    model = results["models"][name]
    paper = tables["paper"][name]
    rate = paper["total"]["rate"]
    collection = DATA_FOR[model["method"]]
    cross = results["diagnostics"].get(f"replay-cross-{collection}")
    cross_rate = cross["total"]["rate"] if cross else None
    d: dict = {"rate": rate, "replay_cross_rate": cross_rate}
    if rate >= 0.9:
        d["kind"] = "works"
        return d
    fast = tables.get("paper-interleaved", {}).get(name)
    if fast is not None:
        d["interleaved_rate"] = fast["total"]["rate"]
        if fast["total"]["rate"] >= rate + 0.2:
            d["kind"] = "latency"
            return d
    rows = paper["rows"]
    trained = [r for r in rows if r["condition"] in TRAINED]
    other = [r for r in rows if r["condition"] not in TRAINED]
    if trained and other:
        t = sum(r["successes"] for r in trained) / sum(r["trials"] for r in trained)
        o = sum(r["successes"] for r in other) / sum(r["trials"] for r in other)
        d["trained_rate"], d["untrained_rate"] = t, o
        if t >= 0.6 and o <= t / 2:
            d["kind"] = "out_of_distribution"
            return d
    d["kind"] = "closed_loop_drift"
    return d


def write_report(out: Path, protocol, record: dict, specs, summaries: dict) -> dict:
    """Runs the figure trials, writes figures, results.json and report.md; returns results."""
    from bilate.report_figures import draw_totals, make_figures
    from bilate.report_trials import trial_pictures

    results = collect_results(out, protocol, record, specs, summaries)
    models = {s.name: out / "models" / s.name for s in specs}
    seed = protocol.heldout.seed if protocol.heldout else protocol.eval.seed
    fig = make_figures(out, models, seed)
    results["figures"] = {
        "files": fig.get("files", {}),
        "runs": fig.get("runs", {}),
        "prediction": fig.get("prediction", {}),
        "trials": trial_pictures(out, models, results["tables"].get("paper", {})),
    }
    results["findings"] = findings(results)
    results["diagnosis"] = {n: diagnose(results, n) for n in results["tables"].get("paper", {})}
    paper = results["tables"].get("paper", {})
    measured = {n: t["total"]["rate"] for n, t in paper.items()}
    if measured:
        name = draw_totals(out, measured, {m: paper_total(m) for m in METHOD_ORDER})
        results["figures"]["files"]["totals"] = name
        fig.setdefault("files", {})["totals"] = name
    tmp = out / "results.json.tmp"
    tmp.write_text(json.dumps(results, indent=2) + "\n")
    tmp.replace(out / "results.json")
    tmp = out / "report.md.tmp"
    tmp.write_text(render(results, fig))
    tmp.replace(out / "report.md")
    return results
