#!/usr/bin/env bash
# The sixth 1000-episode study (docs/evaluation.md, "The sixth 1000-episode study: the evasive pool"): the
# shipped default with the evasive pool against the baseline on set 0, four tracks, Monza first. The w0 rows
# are the fifth study's, copied into the cache beforehand (their key is unchanged); every row resumes.
set -euo pipefail
cache=${CACHE:-runs/eval-s13}
out=${OUT:-docs/results/study_sixth}
eval_bin=${EVAL_BIN:-.venv/bin/hybrid-eval}
for track in Monza YasMarina Catalunya Spielberg; do
  target="$out"
  [[ $track == YasMarina ]] && target="$out/YasMarina"  # the study writes Yas Marina, the default track, without a track folder
  echo "$(date -Is) $track"
  "$eval_bin" study --episodes 1000 --track "$track" --cache "$cache" --out "$target"
done
echo "$(date -Is) done"
