#!/usr/bin/env bash
# Offline checks of the systemd files:
#  1. systemd-analyze verify on systemd/gantryd.service. Before `ninja install` /usr/bin/gantryd
#     does not exist and verify reports exactly that; the test accepts this one message and then
#     verifies a copy whose ExecStart points to a binary that exists (the built gantryd when
#     given, else /bin/true), so every other directive is still checked. --man=no: the manual
#     pages of Documentation= are there only once the package is installed (its own test,
#     tests/package/deb_install_test.sh, verifies the installed unit with them).
#  2. systemd-analyze security --offline=true: the exposure score must be at most 2.0.
#  3. the .network / .link files carry the settings docs/REALTIME.md asks for.
# usage: systemd_check.sh SYSTEMD_DIR [GANTRYD_BINARY]
set -euo pipefail
dir=$1
binary=${2:-}
unit=$dir/gantryd.service

# Missing systemd-analyze is a failure: scripts/setup.sh installs it (package systemd) on every
# machine that runs the tests, so a missing one means the unit went unchecked. A machine that
# cannot have systemd may say so explicitly (GANTRY_NO_SYSTEMD=1), and the test is then skipped.
if ! command -v systemd-analyze >/dev/null; then
  if [ "${GANTRY_NO_SYSTEMD:-0}" = 1 ]; then
    echo "systemd_check: systemd-analyze missing and GANTRY_NO_SYSTEMD=1: skipped"
    exit 77
  fi
  echo "systemd_check: FAILED: systemd-analyze missing (bash scripts/setup.sh installs package"
  echo "systemd; set GANTRY_NO_SYSTEMD=1 only on a machine that cannot have it)"
  exit 1
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# 1. verify
if out=$(systemd-analyze verify --man=no "$unit" 2>&1); then
  echo "verify: $unit passes as installed"
else
  if [ -x /usr/bin/gantryd ]; then
    echo "$out"; echo "verify: FAILED although /usr/bin/gantryd exists"; exit 1
  fi
  others=$(echo "$out" | grep -v "Command /usr/bin/gantryd is not executable" || true)
  if [ -n "$others" ]; then
    echo "$out"; echo "verify: FAILED"; exit 1
  fi
  echo "verify: /usr/bin/gantryd is not installed (the only complaint); verifying a copy"
fi
if [ -z "$binary" ] || [ ! -x "$binary" ]; then binary=/bin/true; fi
sed "s|^ExecStart=/usr/bin/gantryd |ExecStart=$binary |" "$unit" > "$tmp/gantryd.service"
grep -q "^ExecStart=$binary --config /etc/gantryd/gantryd.toml$" "$tmp/gantryd.service"
systemd-analyze verify --man=no "$tmp/gantryd.service"
echo "verify: copy with ExecStart=$binary passes"

# 2. security
report=$(systemd-analyze security --offline=true "$tmp/gantryd.service" 2>&1)
score=$(echo "$report" | sed -n 's/.*Overall exposure level for gantryd.service: \([0-9.]*\).*/\1/p')
if [ -z "$score" ]; then echo "$report"; echo "security: no score found"; exit 1; fi
echo "security: exposure $score"
awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || { echo "$report"; echo "security: exposure $score > 2.0"; exit 1; }

# 3. the unit's real-time essentials and the CAN link files
for line in "Type=notify" "LimitMEMLOCK=infinity" "AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK" \
            "CapabilityBoundingSet=CAP_SYS_NICE CAP_IPC_LOCK" "User=gantryd" "Restart=on-failure" \
            "RestrictAddressFamilies=AF_CAN AF_UNIX AF_NETLINK" "RuntimeDirectory=gantryd" \
            "RuntimeDirectoryMode=0750"; do
  grep -qx "$line" "$unit" || { echo "unit: missing '$line'"; exit 1; }
done
grep -q "^WatchdogSec=" "$unit" && grep -q "^LimitRTPRIO=" "$unit"
if grep -q "^RestrictRealtime=yes" "$unit" || grep -q "^PrivateNetwork=yes" "$unit"; then
  echo "unit: RestrictRealtime / PrivateNetwork break the RT thread / can0"; exit 1
fi
# The example configuration's control socket lies in the unit's RuntimeDirectory.
grep -q '^control_socket = "/run/gantryd/[^/"]*"' "$dir/gantryd.toml" ||
  { echo "gantryd.toml: control_socket is not in /run/gantryd (RuntimeDirectory=gantryd)"; exit 1; }
for line in "Name=can0" "BitRate=1M" "RestartSec=100ms"; do
  grep -qx "$line" "$dir/80-can0.network" || { echo "network: missing '$line'"; exit 1; }
done
grep -q "^TransmitQueueLength=[0-9]*$" "$dir/80-can0.link"
echo "systemd_check: ok"
