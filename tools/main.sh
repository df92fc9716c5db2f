#!/usr/bin/env bash
# The README's main job on a fresh machine: install hintbench with the pinned constraints, then,
# fully offline, verify and replay every shipped recorded run (cassettes/) and print their
# paper-style tables, print the paper's own re-checked runs (transcribed/), and build the site;
# also check a path with both engines and solve one problem. Only runs committed to git are
# verified and published: a local recording (one made by following the README, say) is listed
# as skipped, never put on the site by accident.
# Works in an active virtual environment, or creates .venv/ beside this checkout.
set -euo pipefail
cd "$(dirname "$0")/.."
made_venv=""
if [ -z "${VIRTUAL_ENV:-}" ]; then
  [ -x .venv/bin/python ] || python3 -m venv .venv
  # shellcheck disable=SC1091
  . .venv/bin/activate
  made_venv=1
fi
python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e .
hintbench --version
hintbench problems list --suite handcrafted
echo
echo "== a path straight through Easy's obstacles, with both engines (same verdict)"
hintbench check easy --path '[[0.5, 0.5], [4.5, 4.5]]'
hintbench check easy --path '[[0.5, 0.5], [4.5, 4.5]]' --engine z3 --json | head -3
echo
echo "== the oracle's path for Maze"
hintbench solve maze
echo
echo "== verify and replay every committed run offline (no key, no network)"
mapfile -t recorded < <(python tools/committed_runs.py cassettes)
mapfile -t transcribed < <(python tools/committed_runs.py transcribed)
if [ "${#recorded[@]}" -gt 0 ]; then
  hintbench verify "${recorded[@]}" --jobs 2 --tables
else
  echo "no committed recorded run to verify"
fi
echo
echo "== the paper's own stored runs, re-checked exactly (transcribed, not replays)"
hintbench results transcribed/paper-gemini-1.5-pro-collision transcribed/paper-claude-3.5-sonnet-label-text
echo
echo "== build the static leaderboard site from the committed runs"
site_runs=()
for run in "${recorded[@]}" "${transcribed[@]}"; do site_runs+=(--runs "$run"); done
hintbench site build "${site_runs[@]}" --out _site --jobs 2
if [ -n "$made_venv" ]; then
  echo
  echo "hintbench is installed in $VIRTUAL_ENV: activate it with \`. .venv/bin/activate\` to"
  echo "call \`hintbench\` (or call .venv/bin/hintbench directly)."
fi
