#!/bin/bash
# DAgger with the simulated operator as the expert (issue 14, "if the ladder stalls";
# docs/experiment.md). Round r: the operator shares the slave's command with the previous
# model's policy (`bilate collect --method shared`, operator share beta_r), every attempt is
# kept (`--keep-failures`: the operator's master labels every state the policy leads the
# slave into), all rounds are aggregated with the demonstrations, and the previous model is
# fine-tuned on the aggregate (`bilate train --init`). The last model is evaluated like
# bench/train_study.sh: the paper's 12 conditions x 5 (seed 1000) and the own partners.
# usage: bench/dagger_study.sh NAME INIT_MODEL DEMOS "BETAS" TRIALS_PER_FOOD EPOCHS PATIENCE
#   e.g. bench/dagger_study.sh dagger5 out/study/abs-e400-p25/model out/exp-felt/demos-4ch \
#        "0.8 0.6 0.4 0.2 0.0" 5 40 10
# EXTRA_TRAIN (e.g. "--seed 1") is passed to every fine-tuning run; COLLECT_SEED (default
# 20000) moves the collections' seeds, so that a second DAgger run meets other partners.
set -e
cd "$(dirname "$0")/.."
NAME=$1; INIT=$2; DEMOS=$3; BETAS=$4; PER_FOOD=$5; EPOCHS=$6; PATIENCE=$7
OUT=out/study/$NAME
mkdir -p "$OUT"
LOG=$OUT/log.txt
: > "$LOG"
prev=$INIT
r=0
for beta in $BETAS; do
  r=$((r + 1))
  round=$OUT/round$r
  rm -rf "$round"
  # Collection seeds COLLECT_SEED + 100 r (+ 1000 per food): disjoint from the demonstrations'
  # (0..) and the evaluation's (1000 + 100 i + k).
  .venv/bin/bilate collect --method shared --model "$prev" --beta "$beta" --out "$round" \
    --trials-per-food "$PER_FOOD" --keep-failures --seed $((${COLLECT_SEED:-20000} + 100 * r)) --no-progress \
    > "$round.collect.json" 2>> "$LOG"
  agg=$OUT/data$r
  rm -rf "$agg"; mkdir -p "$agg"
  for f in "$DEMOS"/*.mcap; do ln -s "$(realpath "$f")" "$agg/demo-$(basename "$f")"; done
  for i in $(seq 1 $r); do
    for f in "$OUT/round$i"/*.mcap; do ln -s "$(realpath "$f")" "$agg/r$i-$(basename "$f")"; done
  done
  .venv/bin/bilate train --data "$agg" --out "$OUT/model$r" --method sm-4ch --target absolute \
    --init "$prev" --epochs "$EPOCHS" --patience "$PATIENCE" --device cpu --no-progress \
    --overwrite $EXTRA_TRAIN > "$OUT/model$r.train.json" 2>> "$LOG"
  rate=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['success_rate'])" "$round.collect.json")
  echo "round $r beta $beta shared-collection success $rate trials $(ls "$agg" | wc -l)" | tee -a "$LOG"
  prev=$OUT/model$r
done
# Evaluate the last model as bench/train_study.sh does (its own folder layout).
STUDY=${NAME}-final
rm -rf "out/study/$STUDY"; mkdir -p "out/study/$STUDY"
cp -r "$prev" "out/study/$STUDY/model"
.venv/bin/bilate eval --model "out/study/$STUDY/model" --conditions paper --trials 5 --seed 1000 \
  --out "out/study/$STUDY/paper" --no-progress > "out/study/$STUDY.eval.log" 2>&1
for i in 0 1 2 3; do
  food=$(echo salad1 salad2 pasta orange | cut -d' ' -f$((i+1)))
  .venv/bin/bilate eval --model "out/study/$STUDY/model" --conditions "scenarios/$food.toml" \
    --trials 5 --seed $((1000*i)) --out "out/study/$STUDY/own-$food" --no-progress \
    >> "out/study/$STUDY.eval.log" 2>&1
done
python3 - "out/study/$STUDY" <<'PY' | tee -a "$LOG"
import collections, glob, json, sys
out = sys.argv[1]
def tot(d):
    r = json.load(open(f"{d}/results.json")); ok = n = 0; c = collections.Counter()
    for row in r["rows"] if "rows" in r else r["conditions"]:
        for v in row["verdicts"]:
            n += 1; ok += v["success"]; c[v["reason"]] += (not v["success"])
    return ok, n, {k: v for k, v in c.items() if v}
own = [tot(d) for d in sorted(glob.glob(f"{out}/own-*"))]
print(out, "paper", tot(f"{out}/paper"), "own", sum(o[0] for o in own), "/", sum(o[1] for o in own))
PY
