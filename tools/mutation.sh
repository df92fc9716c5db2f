#!/usr/bin/env bash
# Mutation testing of the checker's verdict logic and of the collision, free-space and decimals
# hint modules, with mutmut (configured under [tool.mutmut] in pyproject.toml). Not run in CI:
# it takes about half an hour on 2 cores. See docs/checker.md.
#   bash tools/mutation.sh            # resume the last run (mutmut remembers results)
#   bash tools/mutation.sh --fresh    # start from scratch
# Ends with tools/mutation_report.py: per module, killed and surviving mutants, each survivor
# that tools/mutation_equivalents.txt explains as equivalent, and exit 1 if a verdict-logic
# module has a survivor nobody explained. It also rewrites tools/mutation_summary.json (kept in
# the repository: tool, version, commit, date, wall time, counts per module, every survivor with
# its reason); commit it with the change that moved the figures.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${VIRTUAL_ENV:-}" ]; then
  [ -x .venv/bin/python ] || python3 -m venv .venv
  # shellcheck disable=SC1091
  . .venv/bin/activate
fi
python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev]' \
  'mutmut==3.8.1'
# The z3 engine is not under mutation and is the slow part of every checker test; the exact
# engine against the independent reference checker catches what both engines share.
export HINTBENCH_TEST_ENGINES=exact HYPOTHESIS_PROFILE=mutation
if [ -d ../shared ]; then HINTBENCH_SHARED="$(cd ../shared && pwd)"; export HINTBENCH_SHARED; fi
fresh=()
if [ "${1:-}" = "--fresh" ]; then rm -rf mutants; fresh=(--fresh); shift; fi
# What the run tests: the commit, and whether the working tree differs from it.
commit="$(git rev-parse HEAD 2>/dev/null || echo unknown)"
if [ -n "$(git status --porcelain 2>/dev/null)" ]; then commit="$commit + uncommitted changes"; fi
start=$SECONDS
mutmut run --max-children "${JOBS:-2}" "$@" || true
mutmut results --all true > mutants/results.txt 2>&1 || mutmut results > mutants/results.txt 2>&1
python tools/mutation_report.py mutants/results.txt --summary tools/mutation_summary.json \
  --commit "$commit" --wall-seconds $((SECONDS - start)) ${fresh[@]+"${fresh[@]}"}
