#!/usr/bin/env bash
# Disk full and read-only folders: the write paths must fail with a clear error (the file
# and the reason, no panic) and leave the last committed state intact.
#
#   sudo RIVERNAV_BIN=target/release/rivernav tools/disk_full_check.sh
#
# It mounts a 2 MB tmpfs (so it needs root) and:
# 1. records a flight into it: the recording cannot fit;
# 2. runs DAgger into it until the disk is full, copies what it committed to a roomy
#    folder and resumes there: the resumed data set must equal an uninterrupted run's;
# 3. remounts it read-only and resumes there: a clear error, and nothing changed.
set -euo pipefail
bin="$(realpath "${RIVERNAV_BIN:-$(command -v rivernav || true)}")"
[ -x "$bin" ] || { echo "set RIVERNAV_BIN=path/to/rivernav" >&2; exit 2; }
[ "$(id -u)" = 0 ] || { echo "run as root: this mounts a tmpfs" >&2; exit 2; }
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
work="$(mktemp -d)"
mnt="$work/small"
mkdir -p "$mnt"
mount -t tmpfs -o size=2m tmpfs "$mnt"
trap 'umount "$mnt" 2>/dev/null || true; rm -rf "$work"' EXIT
fails=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fails=$((fails + 1)); fi; }
dagger() {
  "$bin" dagger --controller vae --pilot 3 --iterations 2 --maps map1,map5 --steps 60 \
    --width 96 --height 72 --resume --out "$1"
}

# 1. A recording that cannot fit.
set +e
"$bin" fly --map map2 --controller vae --seed 1 --record "$mnt/f.rrd" >"$work/fly.out" 2>"$work/fly.err"
rc=$?
set -e
check "a recording on a full disk fails (exit $rc)" '[ $rc -ne 0 ]'
check "… naming the file and the reason: $(tail -c 160 "$work/fly.err" | tr '\n' ' ')" \
  'grep -q "f.rrd" "$work/fly.err" && grep -qiE "no space|space left|full" "$work/fly.err"'
check "… without a panic" '! grep -q panicked "$work/fly.err"'
rm -f "$mnt"/f.rrd*

# 2. DAgger until the disk is full, then resumed elsewhere.
dagger "$work/whole" >/dev/null 2>&1
set +e
dagger "$mnt/d" >/dev/null 2>"$work/dagger.err"
rc=$?
set -e
check "DAgger on a full disk fails (exit $rc)" '[ $rc -ne 0 ]'
check "… saying what: $(tail -c 160 "$work/dagger.err" | tr '\n' ' ')" \
  'grep -qiE "no space|space left|full" "$work/dagger.err" && ! grep -q panicked "$work/dagger.err"'
cp -r "$mnt/d" "$work/resumed"
dagger "$work/resumed" >/dev/null 2>&1
# Chunk headers keep wall-clock timings, so the files differ byte for byte; the same data
# set trains the same weights, bit for bit.
check "what it committed resumes elsewhere to the uninterrupted run's chunks and weights" \
  '[ "$(cd "$work/whole" && find dataset -name "*.rnds" | sort)" = "$(cd "$work/resumed" && find dataset -name "*.rnds" | sort)" ] && cmp -s "$work/whole/weights/iter-2/vae_head.safetensors" "$work/resumed/weights/iter-2/vae_head.safetensors"'

# 3. A read-only folder.
rm -rf "$mnt/d"
mkdir -p "$mnt/d"
cp -r "$work/whole/dataset" "$work/whole/run.json" "$mnt/d/" 2>/dev/null || true
rm -rf "$mnt/d/dataset/iter-2"
before=$(cd "$mnt/d" && find . -type f -exec sha256sum {} + | sort)
mount -o remount,ro "$mnt"
set +e
dagger "$mnt/d" >/dev/null 2>"$work/ro.err"
rc=$?
set -e
after=$(cd "$mnt/d" && find . -type f -exec sha256sum {} + | sort)
check "DAgger in a read-only folder fails (exit $rc)" '[ $rc -ne 0 ]'
check "… saying so: $(tail -c 160 "$work/ro.err" | tr '\n' ' ')" \
  'grep -qiE "read-only" "$work/ro.err" && ! grep -q panicked "$work/ro.err"'
check "… and changes nothing" '[ "$before" = "$after" ]'

echo "$fails failed"
[ "$fails" = 0 ]
