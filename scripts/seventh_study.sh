#!/usr/bin/env bash
# The seventh 1000-episode study (docs/evaluation.md, "The seventh 1000-episode study: the heading footprint"):
# the sixth study's four commands (Monza, Yas Marina, Catalunya, Spielberg; set 0) with the shipped default of
# this commit, into a cache and an output of its own. The w0 rows are the sixth study's, copied into the cache
# beforehand (their key is unchanged); every row resumes.
set -euo pipefail
CACHE=${CACHE:-runs/eval-s15} OUT=${OUT:-docs/results/study_seventh} exec "$(dirname "$0")/sixth_study.sh"
