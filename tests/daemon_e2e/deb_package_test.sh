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
# The configuration goes in 0640 and the postinst gives it to root:gantryd (the unit's user
# reads it through the group; gantryd refuses files others could change).
grep -q '^-rw-r----- .* \./etc/gantryd/gantryd.toml$' "$OUT/contents.txt" || {
  echo "FAIL: /etc/gantryd/gantryd.toml is not mode 0640 in $deb"; grep gantryd.toml "$OUT/contents.txt"; exit 1; }
dpkg-deb -e "$deb" "$OUT/control"
[ -x "$OUT/control/postinst" ] || { echo "FAIL: no executable postinst in $deb"; exit 1; }
sh -n "$OUT/control/postinst"
for line in 'systemd-sysusers gantryd.conf' 'chown root:gantryd /etc/gantryd/gantryd.toml' \
            'chmod 0640 /etc/gantryd/gantryd.toml'; do
  grep -qF "$line" "$OUT/control/postinst" || { echo "FAIL: postinst lacks '$line'"; exit 1; }
done
echo "PASS: $(basename "$deb")"
