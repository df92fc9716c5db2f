#!/usr/bin/env bash
# The project's test command (README, .ci/run): install .[dev] with the pinned constraints and
# run pytest with the network blocked except 127.0.0.1. Works in an active virtual environment,
# or creates .venv/ beside this checkout when none is active.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${VIRTUAL_ENV:-}" ]; then
  [ -x .venv/bin/python ] || python3 -m venv .venv
  # shellcheck disable=SC1091
  . .venv/bin/activate
fi
python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev]'
# The site's end-to-end test drives Debian's chromium with playwright (no browser download is
# possible here). Install it when missing and apt is usable; otherwise that test skips, saying so.
if ! command -v chromium > /dev/null 2>&1 && command -v apt-get > /dev/null 2>&1 \
    && [ "$(id -u)" = 0 ]; then
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium \
    > /dev/null) || echo "note: could not install chromium; the browser test will skip" >&2
fi
export HYPOTHESIS_PROFILE="${HYPOTHESIS_PROFILE:-ci}"
# No network but loopback; Unix-domain sockets are local IPC (a replay pool's fork server
# hands out its workers over one), never the network.
# One pytest worker per core (pytest-xdist, its default `load` distribution: measured faster
# here than `loadfile`, which kept the site test files' heavy set-ups on one worker).
# HINTBENCH_TEST_WORKERS=0 runs everything in this process (for a debugger or -x); a later -n in
# "$@" overrides it too.
python -m pytest --disable-socket --allow-hosts=127.0.0.1 --allow-unix-socket -q \
  -n "${HINTBENCH_TEST_WORKERS:-auto}" "$@"
# With no arguments (as .ci/run calls it), also run the README's main command as a new user
# would: a fresh copy of the tree, no virtual environment, a clean PATH. It installs the base
# package only, verifies and replays every published run offline and builds the site, so a
# main command that only works beside the dev extra cannot land. Arguments (a file, -k ...)
# mean a partial run for development: then only pytest runs.
if [ "$#" -eq 0 ]; then
  bash tools/check_main_job.sh
fi
