#!/bin/sh
# Installs, upgrades, removes and purges the package that deb_package_test.sh built, with dpkg,
# as an administrator would, but inside a private mount namespace: /etc, /usr and /var are
# overlays on tmpfs and /run is a tmpfs, so the machine's own system (and its dpkg database) is
# never changed and nothing is left behind. In there, /usr/bin/systemctl is a stand-in that logs
# its arguments, so that the maintainer scripts are seen both as on a machine with systemd
# running (/run/systemd/system present) and as on one without (a CI VM, a chroot):
#   - dpkg -i: the user and group gantryd exist, the configuration is root:gantryd 0640 through
#     dpkg-statoverride and gantryd, as that user, accepts it (--check-config); the unit passes
#     systemd-analyze verify as installed, manual pages and drop-in included; systemd was asked
#     for daemon-reload and never to start or enable anything;
#   - upgrade with the configuration unedited: dpkg replaces it, the owner and mode stay;
#   - upgrade with the configuration edited by the site: the edit stays;
#   - dpkg -r: gantryd is stopped, the programs go, the configuration stays;
#   - dpkg -P: the configuration, its statoverride, /var/lib/gantryd and /var/log/gantryd go.
# Needs root (mount namespaces); elsewhere it is skipped (exit 77).
#   deb_install_test.sh DEB_DIR
set -eu
DIR=$(cd "$1" && pwd)
fail() { echo "FAIL: $*"; exit 1; }

if [ "${GANTRY_DEB_NAMESPACE:-}" != 1 ]; then
  [ "$(id -u)" -eq 0 ] || { echo "deb_install: needs root (mount namespace, dpkg): skipped"; exit 77; }
  set -- "$DIR"/gantryd_*.deb
  [ -f "$1" ] || fail "no gantryd_*.deb in $DIR (deb_package_test.sh builds it)"
  GANTRY_DEB_NAMESPACE=1 exec unshare --mount --propagation private -- "$0" "$DIR"
fi

# ---- inside the namespace
scratch=$DIR/namespace
mkdir -p "$scratch"
mount -t tmpfs -o mode=0755 gantry-deb-test "$scratch"
for d in etc usr var; do
  mkdir -p "$scratch/$d.upper" "$scratch/$d.work"
  mount -t overlay overlay -o "lowerdir=/$d,upperdir=$scratch/$d.upper,workdir=$scratch/$d.work" "/$d"
done
mount -t tmpfs -o mode=0755 gantry-deb-run /run
# No man-db index run by dpkg's trigger (slow, and not what is tested).
rm -f /var/lib/man-db/auto-update

log=/run/systemctl.log
cat > /usr/bin/systemctl <<'EOF'
#!/bin/sh
# Stand-in for systemctl (tests/package/deb_install_test.sh): logs every call.
echo "$*" >> /run/systemctl.log
case "$1" in --version) echo "systemd 252 (252)";; esac
exit 0
EOF
chmod 0755 /usr/bin/systemctl
: > "$log"

deb=$(ls "$DIR"/gantryd_*.deb)
version=$(dpkg-deb -f "$deb" Version)
config=/etc/gantryd/gantryd.toml

# Two later versions of the package, the second and third with a changed configuration, made
# from the first (dpkg-deb -R / -b): what an upgrade brings.
make_version() {  # VERSION LINE: the package at VERSION, LINE added to the configuration
  rm -rf "$scratch/pkg" && dpkg-deb -R "$deb" "$scratch/pkg"
  sed -i "s/^Version: .*/Version: $1/" "$scratch/pkg/DEBIAN/control"
  echo "$2" >> "$scratch/pkg$config"
  sum=$(md5sum "$scratch/pkg$config" | cut -d' ' -f1)
  sed -i "s|^[0-9a-f]*  etc/gantryd/gantryd.toml\$|$sum  etc/gantryd/gantryd.toml|" "$scratch/pkg/DEBIAN/md5sums"
  dpkg-deb --root-owner-group -b "$scratch/pkg" "$scratch/gantryd_$1.deb" >/dev/null
}
make_version "$version+1" "# shipped with $version+1"
make_version "$version+2" "# shipped with $version+2"

owner_mode() { stat -c '%U:%G %a' "$1"; }
status() { dpkg-query -W -f='${db:Status-Abbrev}' gantryd 2>/dev/null || true; }
no_start() {  # the stand-in's log holds daemon-reload, stop and queries, nothing that starts
  if grep -Eq '(^| )(start|restart|try-restart|reload-or-restart|enable|isolate)( |$)' "$log"; then
    cat "$log"; fail "$1: systemctl was asked to start or enable a unit"
  fi
}

# ---------------------------------------------------------------- systemd running
mkdir -p /run/systemd/system
# As on a real system: no policy-rc.d (container images have one that denies every action,
# which deb-systemd-invoke obeys).
rm -f /usr/sbin/policy-rc.d
dpkg -i "$deb" > "$scratch/dpkg-i.log" 2>&1 || { cat "$scratch/dpkg-i.log"; fail "dpkg -i"; }
[ "$(status)" = "ii " ] || fail "after dpkg -i gantryd is '$(status)', not installed"
getent passwd gantryd >/dev/null || fail "no user gantryd after dpkg -i"
getent group gantryd >/dev/null || fail "no group gantryd after dpkg -i"
[ "$(owner_mode $config)" = "root:gantryd 640" ] || fail "$config is $(owner_mode $config)"
dpkg-statoverride --list "$config" | grep -qx "root gantryd 640 $config" ||
  fail "no statoverride root gantryd 0640 for $config"
# gantryd, as the unit's user, reads the installed configuration and accepts it.
setpriv --reuid=gantryd --regid=gantryd --init-groups \
  /usr/bin/gantryd --config "$config" --check-config > "$scratch/check.log" 2>&1 ||
  { cat "$scratch/check.log"; fail "gantryd --check-config as user gantryd"; }
grep -q "configuration is usable" "$scratch/check.log" || { cat "$scratch/check.log"; fail "check-config"; }
# The installed unit, with its drop-in and its manual pages.
systemd-analyze verify /usr/lib/systemd/system/gantryd.service > "$scratch/verify.log" 2>&1 ||
  { cat "$scratch/verify.log"; fail "systemd-analyze verify of the installed unit"; }
[ ! -s "$scratch/verify.log" ] || { cat "$scratch/verify.log"; fail "systemd-analyze verify complained"; }
for p in gantryd gantryctl gantry-sim; do
  [ "$(man -w "$p")" = "/usr/share/man/man1/$p.1.gz" ] || fail "man -w $p: $(man -w "$p" 2>&1)"
done
grep -qx -- '--system daemon-reload' "$log" || { cat "$log"; fail "postinst did not reload systemd"; }
no_start "dpkg -i"
# The debug symbols install beside it (their documentation is gantryd's) and purge cleanly.
ddeb=$(ls "$DIR"/gantryd-dbgsym_*.ddeb)
dpkg -i "$ddeb" > "$scratch/dpkg-dbg.log" 2>&1 || { cat "$scratch/dpkg-dbg.log"; fail "dpkg -i $ddeb"; }
[ "$(readlink /usr/share/doc/gantryd-dbgsym)" = gantryd ] || fail "/usr/share/doc/gantryd-dbgsym"
id=$(readelf -n /usr/bin/gantryd | sed -n 's/.*Build ID: \([0-9a-f]*\)$/\1/p')
debug=/usr/lib/debug/.build-id/$(echo "$id" | cut -c1-2)/$(echo "$id" | cut -c3-).debug
[ -f "$debug" ] || fail "no installed debug symbols for /usr/bin/gantryd (build id $id)"
dpkg -P gantryd-dbgsym > "$scratch/dpkg-dbg.log" 2>&1 || { cat "$scratch/dpkg-dbg.log"; fail "dpkg -P gantryd-dbgsym"; }
[ ! -e "$debug" ] || fail "dpkg -P gantryd-dbgsym left $debug"

# Upgrade, configuration unedited: replaced by the new one, still root:gantryd 0640.
dpkg -i "$scratch/gantryd_$version+1.deb" > "$scratch/dpkg-u1.log" 2>&1 ||
  { cat "$scratch/dpkg-u1.log"; fail "upgrade to $version+1"; }
grep -qx "# shipped with $version+1" "$config" || fail "unedited $config not replaced on upgrade"
[ "$(owner_mode $config)" = "root:gantryd 640" ] || fail "after upgrade $config is $(owner_mode $config)"

# Upgrade, configuration edited by the site: the edit stays (the new one beside it, .dpkg-dist).
echo "# site edit" >> "$config"
dpkg -i --force-confdef --force-confold "$scratch/gantryd_$version+2.deb" > "$scratch/dpkg-u2.log" 2>&1 ||
  { cat "$scratch/dpkg-u2.log"; fail "upgrade to $version+2"; }
[ "$(dpkg-query -W -f='${Version}' gantryd)" = "$version+2" ] || fail "not upgraded to $version+2"
grep -qx "# site edit" "$config" || fail "the site's edit of $config is lost on upgrade"
grep -qx "# shipped with $version+2" "$config.dpkg-dist" || fail "no $config.dpkg-dist"
[ "$(owner_mode $config)" = "root:gantryd 640" ] || fail "after upgrade $config is $(owner_mode $config)"
no_start "upgrades"
grep -q 'stop' "$log" && { cat "$log"; fail "an upgrade stopped gantryd"; }

# What the service would have written.
mkdir -p /var/lib/gantryd /var/log/gantryd && touch /var/lib/gantryd/state /var/log/gantryd/log

# dpkg -r: stopped, programs gone, configuration kept.
dpkg -r gantryd > "$scratch/dpkg-r.log" 2>&1 || { cat "$scratch/dpkg-r.log"; fail "dpkg -r"; }
[ "$(status)" = "rc " ] || fail "after dpkg -r gantryd is '$(status)', not 'rc' (config-files)"
grep -Eq '(^| )stop gantryd.service$' "$log" || { cat "$log"; fail "prerm did not stop gantryd"; }
[ ! -e /usr/bin/gantryd ] || fail "/usr/bin/gantryd still there after dpkg -r"
grep -qx "# site edit" "$config" || fail "dpkg -r removed or changed $config"
no_start "dpkg -r"

# dpkg -P: configuration, statoverride, state and logs gone; the user stays.
dpkg -P gantryd > "$scratch/dpkg-p.log" 2>&1 || { cat "$scratch/dpkg-p.log"; fail "dpkg -P"; }
[ -z "$(status)" ] || [ "$(status)" = "un " ] || fail "after dpkg -P gantryd is '$(status)'"
for gone in /etc/gantryd /var/lib/gantryd /var/log/gantryd; do
  [ ! -e "$gone" ] || fail "$gone is still there after dpkg -P"
done
dpkg-statoverride --list "$config" >/dev/null && fail "the statoverride of $config outlived dpkg -P"
getent passwd gantryd >/dev/null || fail "dpkg -P removed the user gantryd (Debian keeps it)"
no_start "dpkg -P"
echo "with systemd running: dpkg -i, two upgrades, -r and -P pass; systemctl was called as:"
sort "$log" | uniq -c

# ---------------------------------------------------------------- no systemd (CI, a chroot)
rm -rf /run/systemd
: > "$log"
dpkg -i "$deb" > "$scratch/dpkg-i2.log" 2>&1 || { cat "$scratch/dpkg-i2.log"; fail "dpkg -i without systemd"; }
[ "$(owner_mode $config)" = "root:gantryd 640" ] || fail "without systemd $config is $(owner_mode $config)"
dpkg -r gantryd > "$scratch/dpkg-r2.log" 2>&1 || { cat "$scratch/dpkg-r2.log"; fail "dpkg -r without systemd"; }
dpkg -P gantryd > "$scratch/dpkg-p2.log" 2>&1 || { cat "$scratch/dpkg-p2.log"; fail "dpkg -P without systemd"; }
[ ! -e /etc/gantryd ] || fail "/etc/gantryd is still there after dpkg -P without systemd"
[ ! -s "$log" ] || { cat "$log"; fail "without systemd running the scripts still called systemctl"; }
echo "without systemd: dpkg -i, -r and -P pass and never call systemctl"
echo "PASS: $(basename "$deb") installs, upgrades, removes and purges"
