#!/usr/bin/env bash
# Run the README's main command (bash tools/main.sh) the way a new user does: in a fresh copy of
# this tree, with no virtual environment active and a clean PATH, so that it builds its own
# .venv/ and nothing installed here (the dev extra, an existing .venv/, PYTHONPATH) can help it
# pass. tools/test.sh (so CI) calls this; it fails when the main command fails.
# The copy holds what a checkout holds: tracked files plus untracked files git does not ignore.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d -t hintbench-main-job.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
if git rev-parse --is-inside-work-tree > /dev/null 2>&1; then
  git ls-files -z --cached --others --exclude-standard \
    | python3 -c 'import os, sys; sys.stdout.buffer.write(b"\0".join(p for p in sys.stdin.buffer.read().split(b"\0") if p and os.path.lexists(p)))' \
    | tar --null -T - -cf - | tar -xf - -C "$tmp"
else
  tar --exclude=./.venv --exclude=./runs --exclude=./_site --exclude=./build -cf - . \
    | tar -xf - -C "$tmp"
fi
start=$(date +%s)
status=0
(cd "$tmp" && env -u VIRTUAL_ENV -u PYTHONPATH -u PYTHONHOME PATH=/usr/local/bin:/usr/bin:/bin \
  bash tools/main.sh < /dev/null) > "$tmp/main-job.log" 2>&1 || status=$?
took=$(( $(date +%s) - start ))
if [ "$status" -ne 0 ]; then
  tail -n 40 "$tmp/main-job.log"
  echo "error: the README's main command (bash tools/main.sh) exited $status after ${took}s in a" \
    "fresh copy with no virtual environment active; its last lines are above" >&2
  exit 1
fi
# It ends by printing the built site's path and then, since this copy had no .venv/ of its
# own, how to call hintbench from a shell (README: "Two commands on a fresh machine").
if ! tail -n 6 "$tmp/main-job.log" | grep -qx '_site/index.html'; then
  tail -n 20 "$tmp/main-job.log"
  echo "error: the main command exited 0 but did not print the built site's path" \
    "(_site/index.html) among its last lines" >&2
  exit 1
fi
last=$(tail -n 1 "$tmp/main-job.log")
case "$last" in
  *'.venv/bin/hintbench'*) ;;
  *) tail -n 20 "$tmp/main-job.log"
     echo "error: the main command made .venv/ but did not end by saying how to call hintbench" \
       "(activate .venv, or .venv/bin/hintbench); its last line was: $last" >&2
     exit 1 ;;
esac
[ -s "$tmp/_site/index.html" ] || { echo "error: the main command built no _site/index.html" >&2; exit 1; }
echo "main command (bash tools/main.sh, fresh copy, fresh .venv): ok in ${took}s"
