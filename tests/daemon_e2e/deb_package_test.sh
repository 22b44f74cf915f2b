#!/bin/sh
# The Debian package builds and holds what an install needs: the three programs, the unit, the
# sysusers entry, the can0 network files and the example configuration.
#   deb_package_test.sh BUILD_DIR WORK_DIR
set -eu
BUILD=$1
OUT=$2
rm -rf "$OUT" && mkdir -p "$OUT"
cpack --config "$BUILD/CPackConfig.cmake" -G DEB -B "$OUT" > "$OUT/cpack.log" 2>&1 || {
  cat "$OUT/cpack.log"; exit 1; }
deb=$(ls "$OUT"/*.deb)
dpkg-deb -c "$deb" > "$OUT/contents.txt"
for f in ./usr/bin/gantryd ./usr/bin/gantryctl ./usr/bin/gantry-sim \
         ./usr/lib/systemd/system/gantryd.service ./usr/lib/sysusers.d/gantryd.conf \
         ./usr/lib/systemd/network/80-can0.network ./etc/gantryd/gantryd.toml; do
  grep -q " $f\$" "$OUT/contents.txt" || { echo "FAIL: $f missing from $deb"; cat "$OUT/contents.txt"; exit 1; }
done
echo "PASS: $(basename "$deb")"
