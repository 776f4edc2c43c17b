#!/usr/bin/env bash
# Firmware figures, deterministic, against the targets of issue 6: instructions per
# pipeline stage and per whole sample (QEMU -icount and SysTick), flash and RAM
# (sections plus the stack high-water mark), and whether a panic path survives in
# the release image. Exits non-zero when a target is missed (CI runs it).
#
#   bash crates/mwd-probe-fw/measure.sh
#
# Needs qemu-system-arm and the llvm-tools rustup component (llvm-size/llvm-nm).
set -euo pipefail
cd "$(dirname "$0")"
SHIFT=6   # virtual time 2^6 ns per instruction; SysTick counts the 25 MHz core clock
cargo build -q --release
elf=target/thumbv7em-none-eabihf/release/mwd-probe-fw
tools=$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/host: //p')/bin
for t in llvm-size llvm-nm llvm-objdump; do
    [ -x "$tools/$t" ] || { echo "measure.sh: needs $t (rustup component add llvm-tools)" >&2; exit 2; }
done
out=$(timeout 60 qemu-system-arm -machine mps2-an386 -display none -monitor none \
    -semihosting-config enable=on,target=native -icount shift=$SHIFT -serial null -kernel "$elf" 2>/dev/null \
    | grep -m 14 -E "measure|stack" || true)
sections=$("$tools/llvm-size" -A "$elf")
symbols=$("$tools/llvm-nm" -C "$elf")   # not piped into grep -q: pipefail + SIGPIPE
callers=""
if grep -q rust_begin_unwind <<<"$symbols"; then
    callers=$("$tools/llvm-objdump" -d --no-show-raw-insn -C "$elf" | awk '
        /^[0-9a-f]+ <.*>:$/ { fn = $2 }
        /bl.*core::panicking::/ { print fn }' | sort | uniq -c)
fi
export SHIFT SECTIONS="$sections" CALLERS="$callers"
echo "$out" | python3 -c '
import os, re, sys
shift = int(os.environ["SHIFT"])
lines = sys.stdin.read().splitlines()
head = [l for l in lines if "reps=" in l]
if not head:
    sys.exit("measure.sh: the firmware printed no measurements (did it boot?)")
reps = int(re.search(r"reps=(\d+)", head[0]).group(1))
per = lambda t: t * 40 / 2**shift / reps
stage = {}
for l in lines:
    m = re.match(r"measure stage=(\w+) ticks=(\d+)", l)
    if m:
        stage[m.group(1)] = per(int(m.group(2)))
stacks = [int(m.group(1)) for l in lines for m in [re.search(r"stack_high_water_bytes=(\d+)", l)] if m]
size = {}
for l in os.environ["SECTIONS"].splitlines():
    f = l.split()
    if len(f) >= 2 and f[0].startswith(".") and f[1].isdigit():
        size[f[0]] = int(f[1])
print("instructions per six-channel sample, by stage (Cortex-M4F, QEMU icount):")
for k, v in stage.items():
    extra = f"   ({v / (6 * 111):.2f} per tap per channel)" if k == "fir" else ""
    label = {"sample": "sample (all)", "frame": "frame"}.get(k, k)
    print(f"  {label:<13} {v:8.0f}{extra}")
print("  (sample = what serve runs per 50 ms: linearize, limit, FIR, align, survey, QC, frame)")
for l in lines:
    if "stack_high_water" in l:
        print("  " + l)
print("sections (bytes):")
for k in (".vector_table", ".text", ".rodata", ".data", ".bss"):
    print(f"  {k:<14} {size.get(k, 0):7d}")
flash = sum(size.get(k, 0) for k in (".vector_table", ".text", ".rodata", ".data"))
stack = max(stacks) if stacks else 0
ram = size.get(".data", 0) + size.get(".bss", 0) + stack
callers = os.environ["CALLERS"].strip()
fir = stage.get("fir", 0) / (6 * 111)
sample = stage.get("sample", 0)
checks = [
    ("FIR per tap per channel", f"{fir:.2f}", fir <= 4.0, "<= 4"),
    ("whole sample, instructions", f"{sample:.0f}", 0 < sample <= 5000, "<= 5000"),
    ("flash, bytes", f"{flash} ({flash / 1024:.1f} KiB)", flash <= 48 * 1024, "<= 48 KiB"),
    ("RAM, bytes (.data + .bss + stack high-water)", f"{ram} ({ram / 1024:.1f} KiB)", 0 < stack and ram <= 16 * 1024, "<= 16 KiB"),
    ("panic path", "none" if not callers else "present", not callers, "none"),
]
print("targets:")
bad = 0
for name, value, ok, target in checks:
    mark = "ok  " if ok else "MISS"
    print(f"  {mark} {name}: {value} (target {target})")
    bad += not ok
if callers:
    print("  panic entry points are called from:")
    for c in callers.splitlines():
        print("    " + c.strip())
sys.exit(1 if bad else 0)
'
