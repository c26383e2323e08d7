#!/bin/bash
# One training study (docs/experiment.md, issue 14 rung 4): train one model, evaluate it on
# the paper's 12 conditions x 5 and on the four trained scenarios' collection seeds.
# usage: [EXTRA_TRAIN="--lr X ..."] bench/train_study.sh NAME METHOD TARGET EPOCHS PATIENCE DEMOS
set -e
cd "$(dirname "$0")/.."
NAME=$1; METHOD=$2; TARGET=$3; EPOCHS=$4; PATIENCE=$5; DEMOS=$6
# Optional: EXTRA_TRAIN="--lr 3e-3 --batch-size 50" (extra bilate train flags)
OUT=out/study/$NAME
mkdir -p out/study
start=$(date +%s)
.venv/bin/bilate train --data $DEMOS --out $OUT/model --method $METHOD --target $TARGET --epochs $EPOCHS --patience $PATIENCE --device cpu --no-progress --overwrite $EXTRA_TRAIN > $OUT.train.log 2>&1
mid=$(date +%s)
.venv/bin/bilate eval --model $OUT/model --conditions paper --trials 5 --seed 1000 --out $OUT/paper --no-progress > $OUT.eval.log 2>&1
for i in 0 1 2 3; do
  food=$(echo salad1 salad2 pasta orange | cut -d' ' -f$((i+1)))
  .venv/bin/bilate eval --model $OUT/model --conditions scenarios/$food.toml --trials 5 --seed $((1000*i)) --out $OUT/own-$food --no-progress >> $OUT.eval.log 2>&1
done
end=$(date +%s)
python3 - "$OUT" $((mid-start)) $((end-mid)) <<'PY'
import json,sys,glob,collections
out=sys.argv[1]
m=json.load(open(f"{out}/model/model.json"))["training"]
def tot(d):
    r=json.load(open(f"{d}/results.json")); ok=n=0; c=collections.Counter()
    for row in r["rows"] if "rows" in r else r["conditions"]:
        for v in row["verdicts"]:
            n+=1; ok+=v["success"]; c[v["reason"]]+= (not v["success"])
    return ok,n,dict((k,v) for k,v in c.items() if v)
own=[tot(d) for d in sorted(glob.glob(f"{out}/own-*"))]
print(out, "train_s",sys.argv[2],"eval_s",sys.argv[3],"epochs_run",m.get("epochs_run"),"best",m["best_val_epoch"],round(m["best_val_loss"],5),
      "paper",tot(f"{out}/paper"),"own",sum(o[0] for o in own),"/",sum(o[1] for o in own),[o[2] for o in own])
PY
