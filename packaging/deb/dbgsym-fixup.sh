#!/bin/sh
# Mends the gantryd-dbgsym .ddeb that cpack (3.25) writes, so that dpkg and lintian take it as
# debhelper's would be: its md5sums name the build folder's paths instead of the package's
# (lintian: md5sums-lists-nonexistent-file), its .debug files are executable, and it has no
# documentation; debhelper's -dbgsym packages share their package's, through a symbolic link
# /usr/share/doc/PACKAGE-dbgsym -> PACKAGE (the -dbgsym package depends on that exact version).
# Like dh_strip, it compresses the debug sections (objcopy --compress-debug-sections: 50 MB
# installed become 18 MB); the package is then gzip, as xz would shrink it no further.
# Run by cpack after packing (cmake/PackageDbgsym.cmake).
#   dbgsym-fixup.sh PACKAGE.ddeb
set -eu
ddeb=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
dpkg-deb -R "$ddeb" "$tmp/p"
package=$(sed -n 's/^Package: \(.*\)-dbgsym$/\1/p' "$tmp/p/DEBIAN/control")
[ -n "$package" ] || { echo "dbgsym-fixup: $ddeb is not a -dbgsym package"; exit 1; }
find "$tmp/p/usr/lib/debug" -type f -name '*.debug' -exec objcopy --compress-debug-sections {} \; \
  -exec chmod 0644 {} \;
mkdir -p "$tmp/p/usr/share/doc"
ln -s "$package" "$tmp/p/usr/share/doc/$package-dbgsym"
(cd "$tmp/p" && find usr -type f | LC_ALL=C sort | xargs md5sum) > "$tmp/p/DEBIAN/md5sums"
chmod 0644 "$tmp/p/DEBIAN/md5sums"
dpkg-deb --root-owner-group -Zgzip -b "$tmp/p" "$ddeb" >/dev/null
