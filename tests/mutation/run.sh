#!/usr/bin/env bash
# Mutation testing by hand (not in CI): cosmic-ray mutates the files in place, one
# mutant at a time, so run it in a clean checkout with nothing else using it.
#
#   bash tests/mutation/run.sh [N]      # N random mutants per module (default: all)
#
# Needs the [mutation] extra (pip install -e ".[test,mutation]"). Writes
# tests/mutation/<module>.sqlite and prints each module's survival rate; list the
# survivors with `cr-report tests/mutation/<module>.sqlite --show-diff`.
set -euo pipefail
cd "$(dirname "$0")/../.."
n="${1:-}"
git diff --quiet -- controllers lfmujoco || { echo "commit or stash your changes first: the files are mutated in place"; exit 2; }
for module in pid allocation metrics; do
  cfg="tests/mutation/$module.toml"
  db="tests/mutation/$module.sqlite"
  rm -f "$db"
  cosmic-ray init "$cfg" "$db"
  [ -n "$n" ] && python tests/mutation/sample.py "$db" "$n" 1
  cosmic-ray baseline "$cfg"
  cosmic-ray exec "$cfg" "$db"
  echo "== $module"
  cr-rate "$db" --estimate
  git checkout -- controllers lfmujoco  # in case a mutant was left behind
done
