#!/bin/sh
# The Debian package as built (cpack, from a complete build): its name, lintian without an error
# or a warning, its contents, conffiles, stripped programs and their debug symbols in the -dbgsym
# package, changelog, copyright, and maintainer scripts that never start or enable gantryd. Leaves the package in WORK_DIR for
# deb_install_test.sh.
#   deb_package_test.sh BUILD_DIR WORK_DIR
set -eu
BUILD=$1
OUT=$2
fail() { echo "FAIL: $*"; exit 1; }

rm -rf "$OUT" && mkdir -p "$OUT"
cpack --config "$BUILD/CPackConfig.cmake" -G DEB -B "$OUT" > "$OUT/cpack.log" 2>&1 || {
  cat "$OUT/cpack.log"; fail "cpack (the build must be complete: ninja -C $BUILD)"; }

# Debian's file name: name_version_arch.deb, from the control file's own fields.
set -- "$OUT"/*.deb
[ $# -eq 1 ] && [ -f "$1" ] || fail "expected one .deb in $OUT, found: $*"
deb=$1
name=$(dpkg-deb -f "$deb" Package)
version=$(dpkg-deb -f "$deb" Version)
arch=$(dpkg-deb -f "$deb" Architecture)
[ "$(basename "$deb")" = "${name}_${version}_${arch}.deb" ] ||
  fail "$(basename "$deb") is not ${name}_${version}_${arch}.deb"
[ "$arch" = "$(dpkg --print-architecture)" ] || fail "Architecture $arch"

# The debug symbols: name-dbgsym_version_arch.ddeb, for exactly this version.
ddeb=$OUT/${name}-dbgsym_${version}_${arch}.ddeb
[ -f "$ddeb" ] || fail "no $(basename "$ddeb") in $OUT: $(ls "$OUT")"
[ "$(dpkg-deb -f "$ddeb" Depends)" = "$name (= $version)" ] ||
  fail "$(basename "$ddeb") depends on '$(dpkg-deb -f "$ddeb" Depends)', not '$name (= $version)'"

# lintian: no error and no warning (informational tags are listed, not fatal). scripts/setup.sh
# installs it; a machine without it has not checked the package.
command -v lintian >/dev/null || fail "lintian is missing (bash scripts/setup.sh installs it)"
lintian --info "$deb" "$ddeb" > "$OUT/lintian.txt" 2>&1 || true
if grep -q '^[EW]: ' "$OUT/lintian.txt"; then
  grep '^[EW]: ' "$OUT/lintian.txt"; fail "lintian reports errors or warnings on $deb"
fi
if grep -q '^[IPX]: ' "$OUT/lintian.txt"; then
  echo "lintian, informational:"; grep '^[IPX]: ' "$OUT/lintian.txt"
fi

dpkg-deb -c "$deb" > "$OUT/contents.txt"
has() { grep -q " \.$1\$" "$OUT/contents.txt" || { cat "$OUT/contents.txt"; fail "$1 missing from $deb"; }; }
for f in /usr/bin/gantryd /usr/bin/gantryctl /usr/bin/gantry-sim \
         /usr/lib/systemd/system/gantryd.service \
         /usr/lib/systemd/system/gantryd.service.d/can-interface.conf \
         /usr/lib/sysusers.d/gantryd.conf /usr/lib/systemd/network/80-can0.network \
         /usr/lib/systemd/network/80-can0.link /etc/gantryd/gantryd.toml \
         /usr/share/doc/gantryd/copyright /usr/share/doc/gantryd/changelog.gz \
         /usr/share/man/man1/gantryd.1.gz /usr/share/man/man1/gantryctl.1.gz \
         /usr/share/man/man1/gantry-sim.1.gz; do
  has "$f"
done

dpkg-deb -x "$deb" "$OUT/root"
dpkg-deb -e "$deb" "$OUT/control"
root=$OUT/root

# Every Documentation= of the unit is a file or a manual page that the package ships.
docs=$(sed -n 's/^Documentation=//p' "$root/usr/lib/systemd/system/gantryd.service")
[ -n "$docs" ] || fail "the unit has no Documentation="
for uri in $docs; do
  case "$uri" in
    file:*) [ -f "$root${uri#file:}" ] || fail "Documentation=$uri is not in the package" ;;
    man:*) page=${uri#man:}; prog=${page%(*}; sect=${page#*(}; sect=${sect%)}
           [ -f "$root/usr/share/man/man$sect/$prog.$sect.gz" ] ||
             fail "Documentation=$uri: no /usr/share/man/man$sect/$prog.$sect.gz in the package" ;;
  esac
done
# The unit waits for the CAN interface of the shipped configuration.
iface=$(sed -n 's/^interface = "\([^"]*\)".*/\1/p' "$root/etc/gantryd/gantryd.toml")
for key in Requires After; do
  grep -qx "$key=sys-subsystem-net-devices-$iface.device" \
    "$root/usr/lib/systemd/system/gantryd.service.d/can-interface.conf" ||
    fail "can-interface.conf lacks $key=sys-subsystem-net-devices-$iface.device ([can] interface = $iface)"
done

# Every file under /etc is a conffile, and the configuration is one.
find "$root/etc" -type f | sed "s|^$root||" | sort > "$OUT/etc-files.txt"
sort "$OUT/control/conffiles" > "$OUT/conffiles.txt"
cmp -s "$OUT/etc-files.txt" "$OUT/conffiles.txt" ||
  { diff "$OUT/etc-files.txt" "$OUT/conffiles.txt"; fail "conffiles differ from the files under /etc"; }
grep -qx /etc/gantryd/gantryd.toml "$OUT/conffiles.txt" || fail "gantryd.toml is not a conffile"

# Stripped programs (no symbol table, no DWARF) whose symbols the .ddeb holds, found by build id
# as gdb looks for them: /usr/lib/debug/.build-id/xx/yyyy.debug, with DWARF.
dpkg-deb -x "$ddeb" "$OUT/dbgsym"
for p in gantryd gantryctl gantry-sim; do
  if readelf -S "$root/usr/bin/$p" | grep -Eq '\.symtab|\.debug_'; then
    fail "/usr/bin/$p is not stripped"
  fi
  id=$(readelf -n "$root/usr/bin/$p" | sed -n 's/.*Build ID: \([0-9a-f]*\)$/\1/p')
  [ -n "$id" ] || fail "/usr/bin/$p has no build id"
  debug=$OUT/dbgsym/usr/lib/debug/.build-id/$(echo "$id" | cut -c1-2)/$(echo "$id" | cut -c3-).debug
  [ -f "$debug" ] || fail "no debug symbols for /usr/bin/$p (build id $id) in $(basename "$ddeb")"
  readelf -S "$debug" | grep -q '\.debug_info' || fail "$debug has no .debug_info"
done

# The changelog: Debian's format, gzip -9 without a time stamp, its newest entry this version.
gzip -t "$root/usr/share/doc/gantryd/changelog.gz"
top=$(gzip -dc "$root/usr/share/doc/gantryd/changelog.gz" | head -n 1)
echo "$top" | grep -Eq "^gantryd \($version\) [a-z-]+; urgency=[a-z]+$" ||
  fail "changelog's first line '$top' is not an entry for gantryd $version"
# A machine-readable (DEP-5) copyright file.
head -n 1 "$root/usr/share/doc/gantryd/copyright" |
  grep -qx 'Format: https://www.debian.org/doc/packaging-manuals/copyright-format/1.0/' ||
  fail "copyright is not in the DEP-5 format"

# The maintainer scripts: valid sh; the user from sysusers; the configuration's owner through
# dpkg-statoverride; and nothing that starts, restarts or enables a unit (installing a package
# must not move a machine): systemctl only for daemon-reload, deb-systemd-invoke only to stop.
for s in postinst prerm postrm; do
  [ -x "$OUT/control/$s" ] || fail "no executable $s in $deb"
  sh -n "$OUT/control/$s"
  code=$(grep -v '^[[:space:]]*#' "$OUT/control/$s")
  if echo "$code" | grep -Eq 'systemctl([^#]*)\b(start|restart|enable|reload-or|try-restart|isolate)\b' ||
     echo "$code" | grep -Eq 'deb-systemd-invoke[^#]*\b(start|restart|try-restart)\b' ||
     echo "$code" | grep -Eq 'deb-systemd-helper[^#]*\benable\b'; then
    fail "$s would start or enable a unit"
  fi
done
grep -qF 'systemd-sysusers ${DPKG_ROOT:+--root="$DPKG_ROOT"} gantryd.conf' "$OUT/control/postinst" ||
  fail "postinst does not run systemd-sysusers gantryd.conf"
grep -qF 'dpkg-statoverride --update --add root gantryd 0640 "$config"' "$OUT/control/postinst" ||
  fail "postinst does not register root:gantryd 0640 for the configuration"
grep -qF 'deb-systemd-invoke stop gantryd.service' "$OUT/control/prerm" || fail "prerm does not stop gantryd"
echo "PASS: $(basename "$deb") and $(basename "$ddeb"): lintian clean ($(grep -c '^[IPX]: ' "$OUT/lintian.txt" || true) informational tags)"
