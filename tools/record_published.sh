#!/usr/bin/env bash
# Maintainer script: record the published baseline runs through real HTTP.
#
# Starts `hintbench serve-baseline` on loopback and records, with the real openai SDK and vcrpy,
# the paper's full protocol (handcrafted: 10 trials, up to 20 feedback rounds; random: up to 5):
#   baseline-greedy and baseline-oracle with the presets collision, text and all;
#   baseline-straight with collision;
# and on the disc robot's suites handcrafted-r and random-r (issue 31):
#   baseline-greedy and baseline-oracle with all (every hint kind, the image's band and swept
#   disc included), baseline-straight with collision.
# ONLY=disc records only the disc runs. Output goes to $CASSETTES (default cassettes/); existing runs are resumed (a complete run is
# only re-sealed). Prints each run's wall time.
set -euo pipefail
cd "$(dirname "$0")/.."
CASSETTES=${CASSETTES:-cassettes}
RUNS=${RUNS:-build/runs}
PORT=${PORT:-8765}
HINTBENCH=${HINTBENCH:-hintbench}

"$HINTBENCH" serve-baseline --port "$PORT" --quiet > /dev/null &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 1 50); do
  curl -fsS "http://127.0.0.1:$PORT/health" > /dev/null 2>&1 && break
  sleep 0.2
done

record() {  # model preset
  local id="baseline-$1-$2"
  local start=$SECONDS
  "$HINTBENCH" record --model "openai:baseline-$1" --base-url "http://127.0.0.1:$PORT/v1" \
    --suite handcrafted --suite random --hints "$2" --run-id "$id" --cassettes "$CASSETTES" \
    --out "$RUNS/$id" --jobs "${JOBS:-2}" --resume --quiet
  echo "$id: recorded in $((SECONDS - start)) s"
}
if [ "${ONLY:-}" != disc ]; then  # ONLY=disc records the disc runs alone
  for model in greedy oracle; do
    for preset in collision text all; do
      record "$model" "$preset"
    done
  done
  record straight collision
fi

record_disc() {  # model preset
  local id="baseline-$1-disc-$2"
  local start=$SECONDS
  "$HINTBENCH" record --model "openai:baseline-$1" --base-url "http://127.0.0.1:$PORT/v1" \
    --suite handcrafted-r --suite random-r --hints "$2" --run-id "$id" --cassettes "$CASSETTES" \
    --out "$RUNS/$id" --jobs "${JOBS:-2}" --resume --quiet
  echo "$id: recorded in $((SECONDS - start)) s"
}
record_disc greedy all
record_disc oracle all
record_disc straight collision
