#!/usr/bin/env bash
# Instructions the camera executes per frame, counted by valgrind's callgrind: a measure of
# renderer changes that the machine's speed, which drifts by ±15 % or more from run to run,
# does not blur. It runs `rivernav bench camera` (half the frames one view per submission,
# half in batches of 8) at two lengths and divides the difference by the extra frames, so
# that world generation, shader compilation and the shadow-map and lightmap bakes cancel out.
# Counts are not times (a texture gather is one instruction), and the total varies by about
# 0.3 M per frame between runs (threads waiting on each other), so confirm a change with
# alternating timed runs as well. Software Vulkan only: callgrind runs lavapipe's threads
# one at a time, ~100x slower.
#
#     apt-get install valgrind
#     cargo build --release
#     tools/camera_instructions.sh [path/to/rivernav]
#
# Prints: instructions per frame, and the ten largest per-frame costs (lavapipe's JIT-compiled
# shaders and rasteriser appear as addresses; lavapipe ships without symbols).
set -euo pipefail
bin=${1:-target/release/rivernav}
command -v valgrind >/dev/null || { echo "valgrind is missing: apt-get install valgrind" >&2; exit 1; }
[ -x "$bin" ] || { echo "'$bin' is not an executable: cargo build --release first" >&2; exit 1; }
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# Twice outside valgrind, so that Mesa's shader cache holds every pipeline before counting
# (it writes in the background, and a process that exits early leaves some entries out).
for _ in 1 2; do "$bin" bench camera --frames 16 --json >/dev/null; done
for n in 20 40; do
  valgrind --tool=callgrind --callgrind-out-file="$out/$n" "$bin" bench camera --frames "$n" --json \
    >/dev/null 2>"$out/$n.log" || { cat "$out/$n.log" >&2; exit 1; }
done
python3 - "$out/20" "$out/40" <<'EOF'
import re, subprocess, sys

def costs(path):
    """(total, [(function, instructions)]) of one callgrind profile."""
    text = subprocess.run(["callgrind_annotate", "--inclusive=no", "--threshold=100", path],
                          capture_output=True, text=True, check=True).stdout
    total, rows = 0, []
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(.*)$", line)
        if not m:
            continue
        if "PROGRAM TOTALS" in line:
            total = int(m.group(1).replace(",", ""))
        else:
            rows.append((m.group(2), int(m.group(1).replace(",", ""))))
    return total, rows

def keyed(rows):
    # JIT code sits at addresses that shift between runs; pair those by their order.
    jit = sorted((int(re.search(r"0x([0-9a-f]+)", k).group(1), 16), v) for k, v in rows if "[???]" in k)
    named = {}
    for k, v in rows:
        if "[???]" not in k:
            named[k] = named.get(k, 0) + v
    return [v for _, v in jit], named

(ta, ra), (tb, rb) = costs(sys.argv[1]), costs(sys.argv[2])
extra = 2 * (40 - 20)  # frames: one view each, then as many again in batches
total = (tb - ta) / extra
(ja, na), (jb, nb) = keyed(ra), keyed(rb)
if len(ja) != len(jb):
    sys.exit(f"the two runs compiled {len(ja)} and {len(jb)} pieces of JIT code: run again")
per = [(f"JIT code #{i}", (b - a) / extra) for i, (a, b) in enumerate(zip(ja, jb))]
per += [(k, (nb.get(k, 0) - na.get(k, 0)) / extra) for k in set(na) | set(nb)]
# LLVM or JIT code that ran less in the longer run means the shorter one compiled shaders
# that the cache did not hold yet, which would make the difference too small. lavapipe's own
# functions are left out of this test: one of them (a wait, it seems) varies by a few million
# instructions from run to run with the threads' timing and failed three runs in a row.
fewer = [k for k, v in per if v < -0.05e6 and ("JIT code" in k or "libLLVM" in k)]
if fewer:
    sys.exit(f"the 20-frame run did work the 40-frame run did not ({fewer[0][:60]}): run again")
print(f"{total / 1e6:.2f} M instructions per frame (320x240, map5)")
for k, v in sorted(per, key=lambda kv: -kv[1])[:10]:
    print(f"  {v / 1e6:7.3f} M  {100 * v / total:4.1f} %  {k[:90]}")
EOF
