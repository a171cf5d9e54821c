#!/usr/bin/env bash
# Runs .ci/run the way a fresh machine would: in a clean minbase root made with
# debootstrap from the distribution's own packages, as a normal user with sudo, on a
# fresh clone of this checkout's HEAD. The Rust toolchain comes from this machine
# (RUSTUP_HOME, read only); crates are fetched from the registry. A pass proves that
# .ci/run installs everything the tests need.
#
#   sudo tools/fresh-debian.sh [bookworm|noble] [ROOT]
#
# bookworm is Debian 12 (deb.debian.org); noble is Ubuntu 24.04 (archive.ubuntu.com).
# ROOT (default: a new folder under /tmp) is kept afterwards, for a look inside; the log
# is ROOT/ci.log. Needs root (debootstrap, chroot, bind mounts).
set -euo pipefail
suite="${1:-bookworm}"
root="${2:-$(mktemp -d /tmp/rivernav-fresh-"$suite".XXXX)}"
project="$(cd "$(dirname "$0")/.." && pwd)"
rustup_home="${RUSTUP_HOME:-$HOME/.rustup}"
toolchain="$(dirname "$(dirname "$(rustup which rustc)")")"
# Ubuntu's universe holds xdotool and qemu-user, as on any Ubuntu install; Debian 12's
# debootstrap has no noble script, and gutsy's is Ubuntu's generic one.
components=main
script=""
case "$suite" in
  bookworm) mirror=http://deb.debian.org/debian ;;
  noble)
    mirror=http://archive.ubuntu.com/ubuntu
    components=main,universe
    [ -e /usr/share/debootstrap/scripts/noble ] || script=/usr/share/debootstrap/scripts/gutsy
    ;;
  *) echo "unknown suite '$suite': use bookworm or noble" >&2; exit 2 ;;
esac
[ "$(id -u)" -eq 0 ] || { echo "run as root (debootstrap, chroot)" >&2; exit 2; }
command -v debootstrap >/dev/null || apt-get install -y -qq debootstrap
command -v zstd >/dev/null || apt-get install -y -qq zstd  # Ubuntu's packages are zstd

if [ ! -x "$root/usr/bin/sudo" ]; then
  debootstrap --variant=minbase --components="$components" --include=sudo,git \
    "$suite" "$root" "$mirror" $script
fi
chroot "$root" id ci >/dev/null 2>&1 || chroot "$root" useradd -m -s /bin/bash ci
echo 'ci ALL=(ALL) NOPASSWD:ALL' > "$root/etc/sudoers.d/ci"
cp /etc/resolv.conf "$root/etc/resolv.conf"
# This machine's own certificate authorities (a proxy's, say), so that the root reaches
# the same registries; ca-certificates, which .ci/run installs, takes them in.
mkdir -p "$root/usr/local/share/ca-certificates"
cp /usr/local/share/ca-certificates/*.crt "$root/usr/local/share/ca-certificates/" 2>/dev/null || true
[ -x "$root/usr/sbin/update-ca-certificates" ] && chroot "$root" update-ca-certificates >/dev/null

# The toolchain, read only, at the same path inside; a fresh clone owned by the user.
mkdir -p "$root/opt/toolchain" "$root/proc" "$root/dev"
mountpoint -q "$root/opt/toolchain" || mount --bind -o ro "$toolchain" "$root/opt/toolchain"
mountpoint -q "$root/proc" || mount -t proc proc "$root/proc"
mountpoint -q "$root/dev" || mount --bind /dev "$root/dev"
cleanup() { umount "$root/opt/toolchain" "$root/proc" "$root/dev" 2>/dev/null || true; }
trap cleanup EXIT
rm -rf "$root/home/ci/rivernav"
git clone -q "$project" "$root/home/ci/rivernav"
mkdir -p "$root/home/ci/shared"
cp -r "$project/../shared/." "$root/home/ci/shared/" 2>/dev/null || true
chroot "$root" sh -c 'chown -R ci:ci ~ci'

echo "running .ci/run in $root (log: $root/ci.log)"
chroot "$root" su - ci -c "export PATH=/opt/toolchain/bin:\$PATH CI=true; cd rivernav && bash .ci/run" \
  > "$root/ci.log" 2>&1 && status=0 || status=$?
tail -n 25 "$root/ci.log"
echo "tools/fresh-debian.sh: .ci/run exited $status in a fresh $suite root ($root)"
exit "$status"
