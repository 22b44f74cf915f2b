#!/usr/bin/env bash
# Runs the checksum one-liner printed in docs/job-protocol.md on the session's job frames
# (BEGIN .. last POINT) and compares it with the checksum in the session's accepted COMMIT.
set -euo pipefail
doc=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
line=$(grep -m1 "^s=0; for b in" "$doc")
grep -E '^cansend vcan0 680#(01|1[0-2]|20|30)\.' "$doc" > "$tmp/job.txt"
commit=$(grep -E '^cansend vcan0 680#40\.' "$doc" | tail -1 | sed 's/.*\.//')
got=$(cd "$tmp" && bash -c "$line")
echo "shell line: $got, accepted COMMIT: $commit"
[ "$got" = "$commit" ]
