#!/usr/bin/env bash
# The multi-track game model of docs/training.md (issue 14, item 5), as fixed there before any data:
# 225 episodes on each of the ten training tracks (seed = index in the sorted list), then V_i and Phi
# on the ten datasets joined. Every stage resumes: a dataset folder continues from its last shard, and
# a finished model is not trained again. Progress goes to <out>/train.log.
set -euo pipefail
out=${1:-data/multi}
workers=${WORKERS:-2}
bin=.venv/bin
training=(Austin Hockenheim Melbourne Monza Sakhir Sepang Shanghai Silverstone YasMarina Zandvoort)
mkdir -p "$out"
log="$out/train.log"
folders=()
for i in "${!training[@]}"; do
  track=${training[$i]}
  folders+=("$out/$track")
  echo "$(date -Is) data $track seed $i" >>"$log"
  "$bin/hybrid-train" data --track "$track" --episodes 225 --seed "$i" --out "$out/$track" --workers "$workers" --quiet >>"$log" 2>&1
done
joined=$(IFS=,; echo "${folders[*]}")
model="$out/model"
if [[ ! -f "$model/value_model.pt" ]]; then
  echo "$(date -Is) value" >>"$log"
  "$bin/hybrid-train" value --data "$joined" --out "$model" --threads 1 >>"$log" 2>&1
fi
if [[ ! -f "$model/game_model.pt" ]]; then
  echo "$(date -Is) potential" >>"$log"
  "$bin/hybrid-train" potential --data "$joined" --out "$model" --threads 1 --method finite_difference >>"$log" 2>&1
fi
echo "$(date -Is) done" >>"$log"
