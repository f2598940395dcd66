#!/usr/bin/env bash
# ctest McapIndependentReader: records an episode as MCAP (`ahead episode --record-run
# FILE.mcap`), reads it with npm's @mcap/core (McapIndexedReader: through the summary and
# the chunk and message indexes) and validates every Foxglove channel's messages against
# npm's @foxglove/schemas (check_mcap.mjs); `ahead mcap-info` must count the same messages
# per channel, and `ahead replay` must re-run the file bit-identical.
# Usage: record_and_check.sh AHEAD_BINARY CHECK_DIR (CHECK_DIR: where tools/test installed
# the npm packages, lib.sh's ahead_ensure_mcap_check). Exit 77 (ctest: skipped) with the
# reason where node or the packages are missing.
set -euo pipefail
ahead=$1 check_dir=$2
if [[ -f "$check_dir/unavailable" ]]; then
  echo "skipped: $(cat "$check_dir/unavailable")"
  exit 77
fi
if ! command -v node >/dev/null; then
  echo "skipped: node is not installed (tools/test installs Debian's nodejs and npm when run as root)"
  exit 77
fi
if [[ ! -f "$check_dir/check_mcap.mjs" || ! -d "$check_dir/node_modules/@mcap/core" ]]; then
  echo "skipped: the npm packages are not installed in $check_dir (tools/test runs npm ci there)"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
file="$work/run.mcap"
"$ahead" episode --scenario corridor_oncoming --agent ahead --seed 3 --set sim.episode_limit_s=25 \
  --record-run "$file" >"$work/episode.txt"
topics=(/tf /odom /camera/rgb/0 /camera/depth/0 /camera/rgb/11 /camera/depth/11 /perception/people
  /perception/paths /perception/sogm/static/0 /perception/sogm/movable/0 /perception/sogm/dynamic/7 /map/static
  /planning/risk /planning/decision /control/command /safety/failsafe /rt/stage_times /sim/truth/people
  /sim/metrics /ahead/replay)
expect=()
for t in "${topics[@]}"; do expect+=(--expect-topic "$t"); done
node "$check_dir/check_mcap.mjs" "$file" "${expect[@]}" --sample 30 >"$work/node.json"
"$ahead" mcap-info "$file" --json "$work/info.json" >/dev/null
# Two independent readers, the same count on every channel.
node -e '
  const fs = require("fs");
  const node = JSON.parse(fs.readFileSync(process.argv[1]));
  const info = JSON.parse(fs.readFileSync(process.argv[2]));
  const counts = Object.fromEntries(node.channels.map((c) => [c.topic, c.messages]));
  let bad = 0;
  for (const c of info.channels) {
    if (counts[c.topic] !== c.messages) {
      console.error(`${c.topic}: @mcap/core read ${counts[c.topic]} messages, ahead mcap-info ${c.messages}`);
      bad++;
    }
  }
  if (info.channels.length !== node.channels.length) { console.error("the channel lists differ"); bad++; }
  console.log(`${node.messages} messages on ${node.channels.length} channels, ${node.validated} validated against the schemas`);
  process.exit(bad ? 1 : 0);
' "$work/node.json" "$work/info.json"
"$ahead" replay "$file" >"$work/replay.txt" || { cat "$work/replay.txt"; exit 1; }
grep -q "bit-identical" "$work/replay.txt"
echo "ok: $(grep -o 'bit-identical: [0-9]* of [0-9]* ticks' "$work/replay.txt")"
