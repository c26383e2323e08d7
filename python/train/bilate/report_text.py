"""The Markdown of the experiment's report (OUT/report.md) and the Table III-shaped table
`bilate experiment` prints, from the results that `bilate.report` gathers.

Every sentence is computed from those results (rates, findings, diagnoses); nothing is
written in advance.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from bilate.methods import LABELS
from bilate.paper import METHOD_ORDER, TABLE_III, paper_total

OWN_TARGET = 0.9
"""Issue 14, rung 4: the share of own-partner trials SM-4CH is to serve."""


def _cell(row: dict) -> str:
    return f"{100 * row['successes'] / row['trials']:.0f} ({row['successes']}/{row['trials']})"


def _total_cell(total: dict) -> str:
    return f"**{100 * total['rate']:.1f} ({total['successes']}/{total['trials']})**"


def _reasons(rows: list[dict]) -> Counter:
    c: Counter = Counter()
    for r in rows:
        c.update(r["reasons"])
    return c


def _reason_text(c: Counter) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(c.items(), key=lambda kv: -kv[1])) or "none"


def _paper_table(results: dict) -> list[str]:
    paper = results["tables"].get("paper", {})
    methods = [m for m in METHOD_ORDER if m in paper]
    head = "| Condition | Object | " + " | ".join(f"{LABELS[m]} | paper" for m in methods) + " |"
    lines = [head, "|---|---|" + "---|---|" * len(methods)]
    if not methods:
        return lines
    n_rows = len(paper[methods[0]]["rows"])
    for i in range(n_rows):
        row0 = paper[methods[0]]["rows"][i]
        cond = row0["condition"]
        cells = []
        for m in methods:
            cells.append(_cell(paper[m]["rows"][i]))
            p = TABLE_III.get(cond, {}).get(m)
            cells.append("—" if p is None else f"{20 * p} ({p}/5)")
        lines.append(f"| {row0['group']} | {cond} | " + " | ".join(cells) + " |")
    tot = []
    for m in methods:
        tot.append(_total_cell(paper[m]["total"]))
        tot.append(f"{100 * paper_total(m):.1f}")
    lines.append("| **Total** | | " + " | ".join(tot) + " |")
    return lines


def table_markdown(results: dict) -> str:
    """The Table III-shaped table alone (what `bilate experiment` prints at the end)."""
    return "\n".join(_paper_table(results)) + "\n"


def _models_table(tables: dict[str, dict], names: list[str]) -> list[str]:
    names = [n for n in names if n in tables]
    if not names:
        return []
    lines = ["| Condition | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for i, row0 in enumerate(tables[names[0]]["rows"]):
        lines.append(
            f"| {row0['condition']} | "
            + " | ".join(_cell(tables[n]["rows"][i]) for n in names)
            + " |"
        )
    lines.append(
        "| **Total** | " + " | ".join(_total_cell(tables[n]["total"]) for n in names) + " |"
    )
    return lines


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.1f} %"


def _epochs_text(train: dict) -> str:
    """The training length as the report states it (paper: 1000 passes)."""
    e = train["epochs"]
    text = f"{e} epochs over the 20 phase offsets (= {20 * e} passes; paper 1000)"
    if train.get("patience", 0):
        text += (
            f", stopped after {train['patience']} epochs without a lower validation loss "
            "(the best epoch's weights kept)"
        )
    return text


def _machine_text(rec: dict) -> list[str]:
    m = rec.get("machine")
    if not m:
        return []
    kernels = f", torch kernels {m['kernels']}" if m.get("kernels") else ""
    return [
        f"- Trained on: {m['cpu']} ({m['arch']}, {m['cores']} cores{kernels}). Training "
        "results depend on the CPU's rounding (docs/portability.md); evaluating a given model "
        "does not."
    ]


def render(results: dict, fig: dict) -> str:
    """report.md."""
    rec = results["protocol"]
    proto = rec["protocol"]
    tables = results["tables"]
    lines = [
        f"# bilate experiment — protocol `{proto['name']}`",
        "",
        f"{proto['description']}. The paper's Table III (Sasagawa et al. 2020) recomputed in "
        "the simulated world: demonstrations under 4ch and position-symmetric bilateral control, "
        "SM-4CH, SS-4CH and SM-w/o-Force trained on them, each evaluated in closed loop on the "
        "paper's 12 conditions.",
        "",
        "## Protocol discipline",
        "",
        f"- The protocol file (`{Path(proto['source']).name}`, digest `{rec['digest']}`) fixes "
        "the demonstrations, the training, the evaluation conditions and their seeds; "
        "`protocol.json` records it before anything is trained, and a re-run into the same "
        "folder with another protocol is refused.",
        f"- The judge is the code of bilate_sim {rec['versions']['bilate_sim']} "
        "(`crates/sim_touch/src/judge.rs`); scenario files are hashed in `protocol.json`.",
        "- Models see only demonstration data (80 % of the trials to train, 20 % to validate the "
        "loss); no evaluation result feeds back into training or model choice. Evaluation seeds "
        f"(from {proto['eval']['seed']}) are disjoint from collection seeds "
        f"(from {proto['collect']['seed']}).",
        f"- Versions: {', '.join(f'{k} {v}' for k, v in rec['versions'].items())}.",
        *_machine_text(rec),
        f"- Protocol: {proto['collect']['trials_per_food']} demonstrations per trained food and "
        f"collection method; {_epochs_text(proto['train'])}; batch 100, Adam "
        f"(lr {proto['train'].get('lr', 1e-3):g}), MSE, 2x50 LSTM; "
        f"{proto['eval']['trials']} trials per condition.",
        "",
        "## Table III — success rate [%], this simulation beside the paper",
        "",
        *_paper_table(results),
        "",
    ]
    lines += _findings_text(results)
    lines += _why_text(results)
    lines += ["", "## Failure reasons (paper conditions)", ""]
    for m in METHOD_ORDER:
        if m in tables.get("paper", {}):
            rows = tables["paper"][m]["rows"]
            times = sorted(t for r in rows for t in r["failure_times_s"])
            med = f"; median time of failure {times[len(times) // 2]:.2f} s" if times else ""
            lines.append(f"- {LABELS[m]}: {_reason_text(_reasons(rows))}{med}")
    lines += _diagnostics_text(results)
    lines += _beyond_text(results)
    lines += _robust_text(results)
    lines += _demos_text(results)
    lines += _trials_text(results)
    lines += ["", "## Figures", ""]
    for key, name in fig.get("files", {}).items():
        lines.append(f"![{key}](figures/{name})")
        lines.append("")
    return "\n".join(lines) + "\n"


def _trials_text(results: dict) -> list[str]:
    """One successful and one failed trial per model, linked (`bilate.report_trials`)."""
    trials = results.get("figures", {}).get("trials", {})
    if not trials:
        return []
    lines = [
        "",
        "## One success and one failure per model",
        "",
        "The first success and the first failure of each model on the paper's conditions "
        "(Table III's order), run again with recording and drawn by `bilate show` (side and "
        "top views, contact forces, phases); the recording lies beside each picture.",
        "",
    ]
    for name, kinds in trials.items():
        label = LABELS.get(name, name)
        parts = []
        for kind in ("success", "failure"):
            t = kinds.get(kind)
            if t is None:
                parts.append(f"no {kind} on the paper's conditions")
                continue
            what = "served" if t["verdict"] == "ok" else t["verdict"]
            note = "" if t["reproduced"] else f" (re-run gave {t['rerun_verdict']}: not this trial)"
            parts.append(
                f"[{kind}: {t['condition']} seed {t['seed']}, {what}](figures/{t['picture']}){note}"
            )
        lines.append(f"- {label}: " + "; ".join(parts))
    return lines


_KIND_TEXT = {
    "works": "succeeds at the paper's level",
    "latency": "a learning problem tied to timing: without the 20 ms hold it does much better",
    "out_of_distribution": "a learning problem of out-of-distribution inputs: it succeeds "
    "on the trained conditions and fails on new foods and geometry",
    "closed_loop_drift": "a learning problem of closed-loop drift: its closed loop leaves "
    "the demonstration (see the prediction figures and their divergence times) although its "
    "teacher-forced prediction is close",
}


def _why_text(results: dict) -> list[str]:
    paper = results["tables"].get("paper", {})
    out = ["", "### Why (diagnosis per model, computed from this run)", ""]
    for name in paper:
        d = results["diagnosis"][name]
        extra = ""
        if d.get("replay_cross_rate") is not None:
            extra = (
                f" (model {_pct(d['rate'])}; the demonstrations replayed unreactively on the "
                f"same conditions {_pct(d['replay_cross_rate'])})"
            )
        out.append(f"- {name}: {_KIND_TEXT[d['kind']]}{extra}.")
    return out


def _findings_text(results: dict) -> list[str]:
    f = results["findings"]
    if "rates" not in f or len(f["rates"]) < 3:
        return []
    r = f["rates"]
    out = ["### Does the simulation reproduce the paper?", ""]
    out.append(
        f"- SM-4CH {_pct(r['sm-4ch'])} (paper 98.3 %), SS-4CH {_pct(r['ss-4ch'])} (paper "
        f"51.7 %), SM-w/o-Force {_pct(r['sm-wo-force'])} (paper 60.0 %)."
    )
    out.append(
        "- The paper's ordering (SM-4CH first, SS-4CH lowest) is "
        + ("reproduced." if f.get("ordering_reproduced") else "**not** reproduced.")
        + (
            " SM-4CH reaches the 90 % target."
            if f.get("sm4ch_at_least_90")
            else " SM-4CH misses the 90 % target."
        )
    )
    for v, vf in f.get("variants", {}).items():
        vr = vf["rates"]
        out.append(
            f"- Labelled variant `+{v}`, applied identically to all three methods (section "
            f'"Beyond the paper"): SM-4CH {_pct(vr["sm-4ch"])}, SS-4CH {_pct(vr["ss-4ch"])}, '
            f"SM-w/o-Force {_pct(vr['sm-wo-force'])}; the paper's ordering is "
            + ("reproduced" if vf["ordering_reproduced"] else "**not** reproduced")
            + (
                ", and SM-4CH reaches the 90 % target."
                if vf["sm4ch_at_least_90"]
                else "; SM-4CH misses the 90 % target."
            )
        )
    if "replay_same_4ch" in f:
        out.append(
            f"- Replaying the recorded masters as commands (same partner, 20 ms hold and "
            f"latency) succeeds {_pct(f['replay_same_4ch'])}; every 1 ms frame applied 1 ms "
            f"later succeeds {_pct(f.get('replay_same_4ch_1ms'))}; a demonstration replayed "
            f"on the evaluation conditions (other partners) {_pct(f.get('replay_cross_4ch'))}."
        )
        if "replay_same_4ch_mean" in f:
            out.append(
                f"  The same masters as 20 ms frames of their mean over each hold (the target "
                f"of the `hold` remedies) succeed {_pct(f['replay_same_4ch_mean'])}: a single "
                f"sample held for 20 ms is not the command the demonstration applied over "
                f"those 20 ms (docs/experiment.md, issue 14 rung 2)."
            )
        elif not f.get("pipeline_validated"):
            out.append(
                "  The 20 ms replay is below the ≈ 100 % that would validate the pipeline "
                "(see docs/experiment.md)."
            )
    pred = results.get("figures", {}).get("prediction", {})
    for name, p in pred.items():
        d = p.get("diverged_at_s")
        out.append(
            f"- {name} on the partner and seed of {p['demo']}: "
            + ("success" if p["success"] else f"{p['reason']} at {p['time_s']:.2f} s")
            + (
                f"; the closed loop leaves the demonstration (> 0.05 rad) at {d:.2f} s"
                if d is not None
                else "; it stays within 0.05 rad of the demonstration"
            )
            + "."
        )
    models = results["models"]
    for name in ("sm-4ch", "sm-4ch+residual"):
        ol = (models.get(name) or {}).get("open_loop_rms")
        if ol:
            th = max(ol["theta_rad"])
            out.append(
                f"- {name} teacher-forced (input = recorded slave): RMS θ error ≤ {th:.4f} rad "
                f"per 20 ms step — accurate open loop; what fails is the closed loop."
                if th < 0.01
                else f"- {name} teacher-forced: RMS θ error up to {th:.4f} rad per step."
            )
            if "copy" in ol:
                out.append("  " + _vs_copy(ol))
            if ol.get("cues") and "tau_n_m" in ol:
                out.append("  " + _cues_line(ol))
            if ol.get("transitions"):
                out.append("  " + _transitions_line(ol["transitions"]))
    out += [
        _start_line(name, m["open_loop_rms"])
        for name, m in models.items()
        if (m.get("open_loop_rms") or {}).get("start")
    ]
    return out


def _start_line(name: str, ol: dict) -> str:
    """A model's teacher-forced θ error on each trial's first steps (the commands made from
    its initial state) beside its whole-trial error and the copy's first-step error."""
    start = ol["start"]
    first, whole = max(start["model"]["theta_rad"]), max(ol["theta_rad"])
    return (
        f"- {name}, its first {start['steps']} commands of a trial (from its initial state, "
        f"teacher-forced): RMS θ error ≤ {first:.4f} rad, against ≤ {whole:.4f} rad over whole "
        f"trials ({first / whole:.1f} times) and ≤ {max(start['copy']['theta_rad']):.4f} rad "
        "for the copy predictor."
    )


def _diagnostics_text(results: dict) -> list[str]:
    d = results["diagnostics"]
    out = ["", "## Diagnostics: control structure vs learned model", ""]
    cross = {k: v for k, v in d.items() if k.startswith("replay-cross")}
    paper = results["tables"].get("paper", {})
    if cross and paper:
        names = [m for m in METHOD_ORDER if m in paper]
        header = ["replayed 4ch demo", "replayed possym demo"]
        keys = ["replay-cross-4ch", "replay-cross-possym"]
        lines = [
            "| Condition | "
            + " | ".join(header)
            + " | "
            + " | ".join(LABELS[m] for m in names)
            + " |",
            "|---|" + "---|" * (len(header) + len(names)),
        ]
        for i, row0 in enumerate(paper[names[0]]["rows"]):
            cells = [_cell(d[k]["rows"][i]) if k in d else "—" for k in keys]
            cells += [_cell(paper[m]["rows"][i]) for m in names]
            lines.append(f"| {row0['condition']} | " + " | ".join(cells) + " |")
        tot = [_total_cell(d[k]["total"]) if k in d else "—" for k in keys]
        tot += [_total_cell(paper[m]["total"]) for m in names]
        lines.append("| **Total** | " + " | ".join(tot) + " |")
        out += [
            "(2) a demonstration's recorded master replayed, unchanged, on each evaluation "
            "condition and seed — what the control structure tolerates without any reaction — "
            "beside (3) the learned policies:",
            "",
            *lines,
            "",
        ]
    out.append("(1) every demonstration replayed on its own partner and seed:")
    out.append("")
    out.append("| Demonstrations | law | command every | success | failures |")
    out.append("|---|---|---|---|---|")
    for k, v in sorted(d.items()):
        if k.startswith("replay-same"):
            every = f"{v['stride_ms']} ms" + (" (hold mean)" if v.get("hold_mean") else "")
            out.append(
                f"| {v['collection']} | {v['law']} | {every} | "
                f"{_total_cell(v['total'])} | {_reason_text(_reasons(v['rows']))} |"
            )
    return out


def _long_text(results: dict) -> str:
    """The long remedy's settings, from the protocol the results record."""
    t = results["protocol"]["protocol"]["train"]
    if "long_epochs" not in t:
        return "more epochs"
    return (
        f"up to {t['long_epochs']} epochs, validation stopping after {t['long_patience']}, "
        f"learning rate {t['long_lr']:g}"
    )


def _beyond_text(results: dict) -> list[str]:
    t = results["tables"]
    names = list(results["models"])
    out = [
        "",
        "## Beyond the paper (departures, each labelled)",
        "",
        "Remedies for closed-loop drift, each trained like the paper's model with one change: "
        + "; ".join(_remedy_texts(results))
        + ". Autoregressive training is not implemented.",
        "",
        *_models_table(t.get("paper", {}), names),
    ]
    timing = {}
    for label, suffix in (
        ("paper", "zoh"),
        ("paper-interp", "interp"),
        ("paper-interleaved", "1 ms interleaved"),
    ):
        for n, tab in t.get(label, {}).items():
            if n.startswith("sm-4ch"):
                timing[f"{n} · {suffix}"] = tab
    if timing:
        out += [
            "",
            "Command timing of the SM-4CH models: `zoh` = the paper's 20 ms hold; `interp` = the "
            "20 ms outputs interpolated linearly; `1 ms interleaved` = the native LSTM with 20 "
            "phase-shifted states, a new 20 ms-ahead prediction every 1 ms, applied 20 ms later, "
            "no hold.",
            "",
            *_models_table(timing, sorted(timing)),
        ]
    if "heldout" in t:
        out += [
            "",
            "Held-out conditions of our own (faster and slower partners, push-backs, a 50 % "
            "heavier orange, plates 3 cm higher, a soft new food, a slave with other "
            "parameters than identified; docs/experiment.md):",
            "",
            *_models_table(t["heldout"], names),
        ]
    if "own" in t:
        out += ["", *_own_text(t["own"], names)]
    return out


def _own_text(own: dict, names: list[str]) -> list[str]:
    """Issue 14, rung 4: the trained foods on their demonstrations' own partners."""
    lines = [
        "Own partners (issue 14, rung 4): the trained foods on the partners of their "
        "demonstrations (the collection's first seeds of each food), the closed loop that "
        "should come closest to what the models were shown:",
        "",
        *_models_table(own, names),
        "",
    ]
    for n in (n for n in names if n in own and n.startswith("sm-4ch")):
        tot = own[n]["total"]
        met = "meets" if tot["rate"] >= OWN_TARGET else "misses"
        lines.append(
            f"- {_label(n)}: {tot['successes']} of {tot['trials']} "
            f"({100 * tot['rate']:.1f} %); it {met} the rung's {100 * OWN_TARGET:.0f} %."
        )
    return lines


def _label(name: str) -> str:
    """A model's name with the paper's method label: "sm-4ch+hold-noise" → "SM-4CH+hold-noise"."""
    method, plus, remedy = name.partition("+")
    return LABELS.get(method, method) + plus + remedy


def _seed_cells(per: dict | None) -> list[str]:
    if not per:
        return ["—", "—"]
    n = per["seeds"][0]["trials"]
    counts = " / ".join(str(r["successes"]) for r in per["seeds"])
    return [f"{counts} of {n}", f"{per['mean']:.1f} / {per['min']}"]


def _robust_text(results: dict) -> list[str]:
    """Issue 14, rung 6: training seeds (mean and minimum per model) and the two backends."""
    seeds, backends = results.get("seeds") or {}, results.get("backends") or {}
    if not seeds and not backends:
        return []
    out = ["", "## Robust, not lucky: training seeds and backends", ""]
    if seeds:
        order = [s["seed"] for s in next(iter(seeds.values()))["paper"]["seeds"]]
        out += [
            "Each model below trained again with other seeds (weights, order and validation "
            "split; the same demonstrations and settings), each evaluated on "
            f"the same conditions and evaluation seeds. Training seeds {', '.join(map(str, order))}"
            " (the first is the model of every table above):",
            "",
            "| Model | paper, per seed | paper mean / min | held-out, per seed "
            "| held-out mean / min | own partners, per seed | own mean / min |",
            "|---|---|---|---|---|---|---|",
        ]
        for name, per in seeds.items():
            cells = [c for k in ("paper", "heldout", "own") for c in _seed_cells(per.get(k))]
            out.append(f"| {_label(name)} | " + " | ".join(cells) + " |")
        findings = _seed_findings(seeds)
        out += ["", *findings] if findings else []
    for label, models in backends.items():
        what = "the paper's conditions" if label == "paper" else "the held-out conditions"
        out += [
            *([""] if out[-1] else []),
            f"The same model judged with both policy backends on {what} (native: the Rust "
            "LSTM every table uses, whose verdicts do not depend on the CPU; torch: the "
            "trained module itself, which rounds as this CPU's kernels do):",
            "",
            "| Model | native | torch | torch - native | within ±3 | trials whose verdict "
            "changed (of them, served ↔ not) |",
            "|---|---|---|---|---|---|",
        ]
        for name, b in models.items():
            out.append(
                f"| {_label(name)} | {b['native']['successes']}/{b['native']['trials']}"
                f" | {b['torch']['successes']}/{b['torch']['trials']} | {b['difference']:+d} | "
                + ("yes" if b["within"] else "**no**")
                + f" | {b['changed']} ({b['successes_changed']}) |"
            )
    return out


def _seed_findings(seeds: dict) -> list[str]:
    """Whether SM-4CH is first over seeds, for the paper models and for each variant."""
    lines = []
    for suffix in sorted({n.partition("+")[2] for n in seeds}):
        tag = f"+{suffix}" if suffix else ""
        names = [f"{m}{tag}" for m in METHOD_ORDER]
        if not all(n in seeds and "paper" in seeds[n] for n in names):
            continue
        mean = {n: seeds[n]["paper"]["mean"] for n in names}
        low = {n: seeds[n]["paper"]["min"] for n in names}
        sm, others = f"sm-4ch{tag}", [n for n in names if n != f"sm-4ch{tag}"]
        first = mean[sm] > max(mean[n] for n in others)
        lines.append(
            f"- {_label(sm)}: mean {mean[sm]:.1f}, minimum {low[sm]} on the paper's "
            "conditions; it is "
            + ("first" if first else "**not** first")
            + " of the three by the mean ("
            + ", ".join(f"{_label(n)} {mean[n]:.1f}" for n in others)
            + ")."
        )
    return lines


def _remedy_texts(results: dict) -> list[str]:
    """What each remedy this run trained is, in the order of `bilate.protocol.REMEDIES`."""
    trained = {m.get("remedy") for m in results["models"].values()}
    texts = {
        "residual": "`+residual` predicts the normalised master-minus-slave residual (DESIGN §5)",
        "noise": "`+noise` adds Gaussian noise to the normalised inputs while training",
        "residual-noise": "`+residual-noise` both",
        "hold": "`+hold` trains on the target's mean over the 20 ms the output is held for "
        "instead of its value 20 ms ahead",
        "hold-noise": "`+hold-noise` trains on the target's mean over the 20 ms the output is "
        "held for instead of its value 20 ms ahead, with Gaussian noise on the normalised inputs",
        "hold-noise-init": "`+hold-noise-init` is `+hold-noise` with a learned initial LSTM "
        "state: the state each trial starts from is trained with the weights instead of being "
        "zeros, so the first command does not come from a cold state",
        "dagger": "`+daggerR` (SM-4CH) is round R of DAgger with the simulated operator as the "
        "expert: round R - 1's model (round 0: the paper's SM-4CH) moves the slave together "
        f"with the operator, whose share of the command falls round by round "
        f"({_betas_text(results)}); every attempt is kept, the operator's master labelling "
        "every state the policy leads into, and round R fine-tunes round R - 1's model on the "
        "demonstrations plus all rounds so far",
        "long": f"`+long` is the paper's model trained longer ({_long_text(results)})",
    }
    return [text for name, text in texts.items() if name in trained] or ["none in this run"]


def _betas_text(results: dict) -> str:
    betas = results["protocol"]["protocol"]["train"].get("dagger_betas", ())
    return "operator share " + " → ".join(f"{b:g}" for b in betas) if betas else "see protocol"


def _demos_text(results: dict) -> list[str]:
    out = ["", "## Demonstrations", ""]
    for c, s in results["demonstrations"].items():
        if not s:
            continue
        foods = "; ".join(
            f"{f} {v['kept']} kept, {v['discarded']} discarded"
            + (f" ({_reason_text(Counter(v['reasons']))})" if v["reasons"] else "")
            for f, v in s["foods"].items()
        )
        if c.startswith("dagger"):
            failed = sum(v.get("failed", 0) for v in s["foods"].values())
            out.append(
                f"- shared control, {c}: {s['kept']} trials, every attempt kept "
                f"({s['kept'] - failed} served, {_pct(s['success_rate'])}): {foods}."
            )
            continue
        out.append(
            f"- {c}: {s['kept']} kept of {s['kept'] + s['discarded']} "
            f"(success {_pct(s['success_rate'])}): {foods}."
        )
    return out


def _cues_line(ol: dict) -> str:
    """The events before each operator phase switch in the slave's τ beside the model's τ
    error (issue 14, rung 1)."""
    cues = ol["cues"]
    parts = [f"{name} " + "/".join(f"{v:.3f}" for v in c["tau_n_m"]) for name, c in cues.items()]
    err = "/".join(f"{v:.3f}" for v in ol["tau_n_m"])
    return (
        "Cue before each operator phase switch (median largest |Δτs| per joint in the 200 ms "
        "before it, N m): " + "; ".join(parts) + f" — vs the model's τ RMS error {err} N m."
    )


def _transitions_line(transitions: dict) -> str:
    """The model's teacher-forced error beside the copy's around each operator phase switch
    (issue 14, rung 4: per channel and per phase transition)."""

    def pair(t: dict, key: str) -> str:
        m = "/".join(f"{v:.3f}" for v in t["model"][key])
        c = "/".join(f"{v:.3f}" for v in t["copy"][key])
        return f"{m} vs {c}"

    parts = []
    for name, t in transitions.items():
        text = f"{name} ({t['switches']}): θ {pair(t, 'theta_rad')} rad"
        if "tau_n_m" in t["model"]:
            text += f", τ {pair(t, 'tau_n_m')} N m"
        parts.append(text)
    return (
        "Around each operator phase switch (inputs within ±200 ms), model vs copy RMS per "
        "joint: " + "; ".join(parts) + "."
    )


def _vs_copy(ol: dict) -> str:
    """The model's teacher-forced RMS error per joint beside the copy predictor's."""

    def fmt(key: str, unit: str) -> str:
        m = "/".join(f"{v:.4f}" for v in ol[key])
        c = "/".join(f"{v:.4f}" for v in ol["copy"][key])
        return f"{key.split('_')[0]} {m} vs {c} {unit}"

    keys = [("theta_rad", "rad"), ("dtheta_rad_s", "rad/s"), ("tau_n_m", "N m")]
    parts = [fmt(k, u) for k, u in keys if k in ol and k in ol["copy"]]
    return (
        "Per joint, model vs the copy predictor (θs + 0.02 s·θ̇s, θ̇s, ∓τs): "
        + "; ".join(parts)
        + "."
    )
