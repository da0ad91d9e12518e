#!/usr/bin/env bash
# The held-out study of the multi-track game model (docs/training.md, issue 14 item 5), as fixed there before
# the model existed: on each track the baseline (w0), the shipped default with the Yas Marina model and the
# shipped default with the multi-track model, on the same episodes of the randomized set (seed 0). Held-out
# tracks first. The w0 row is run once per track and shared by both models' studies (its cache key holds no
# model). Every row is cached in runs/eval-multi/ and resumes; the comparison is scripts/model_comparison.py.
set -euo pipefail
multi=${MULTI_MODEL:-models/multi_track/game_model.pt}
yas=${YAS_MODEL:-models/game_model.pt}
out=${OUT:-docs/results/multi_track}
cache=${CACHE:-runs/eval-multi}
eval_bin=.venv/bin/hybrid-eval
for entry in Catalunya:300 Spielberg:300 YasMarina:200 Monza:200; do
  track=${entry%%:*}
  n=${entry##*:}
  study="$track-random"
  [[ $n == 200 ]] || study="$track-random-n$n-d0"
  echo "$(date -Is) $track: $n episodes, Yas Marina model"
  "$eval_bin" study --track "$track" --episodes "$n" --model "$yas" --cache "$cache/yas" --out "$out/yas_model"
  mkdir -p "$cache/multi/$study"
  cp "$cache/yas/$study/w0.json" "$cache/multi/$study/w0.json"
  echo "$(date -Is) $track: $n episodes, multi-track model"
  "$eval_bin" study --track "$track" --episodes "$n" --model "$multi" --cache "$cache/multi" --out "$out/multi_model"
done
echo "$(date -Is) done"
