#!/usr/bin/env bash
# Firmware figures, deterministic: instructions per pipeline stage (QEMU -icount and
# SysTick), flash and RAM sections, stack high-water marks, and whether a panic path
# survives in the release image.
#
#   bash crates/mwd-probe-fw/measure.sh
#
# Needs qemu-system-arm and the llvm-tools rustup component (for llvm-size/llvm-nm).
set -euo pipefail
cd "$(dirname "$0")"
SHIFT=6   # virtual time 2^6 ns per instruction; SysTick counts the 25 MHz core clock
cargo build -q --release
elf=target/thumbv7em-none-eabihf/release/mwd-probe-fw
out=$(timeout 60 qemu-system-arm -machine mps2-an386 -display none -monitor none \
    -semihosting-config enable=on,target=native -icount shift=$SHIFT -serial null -kernel "$elf" 2>/dev/null \
    | grep -m 14 -E "measure|stack" || true)
echo "$out" | python3 -c '
import re, sys
shift = int(sys.argv[1])
lines = sys.stdin.read().splitlines()
reps = int(re.search(r"reps=(\d+)", lines[0]).group(1))
per = lambda t: t * 40 / 2**shift / reps
print("instructions per six-channel sample, by stage (Cortex-M4F, QEMU icount):")
for l in lines:
    m = re.match(r"measure stage=(\w+) ticks=(\d+)", l)
    if m:
        n = per(int(m.group(2)))
        extra = f"   ({n / (6 * 111):.2f} per tap per channel)" if m.group(1) == "fir" else ""
        print(f"  {m.group(1):<10} {n:8.0f}{extra}")
for l in lines:
    if "stack_high_water" in l:
        print("  " + l)
' "$SHIFT"
tools=$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/host: //p')/bin
if [ -x "$tools/llvm-size" ]; then
    echo "sections (bytes):"
    "$tools/llvm-size" -A "$elf" | grep -E '^\.(vector_table|text|rodata|data|bss|uninit) '
    symbols=$("$tools/llvm-nm" -C "$elf")   # not piped into grep -q: pipefail + SIGPIPE
    if grep -q rust_begin_unwind <<<"$symbols"; then
        echo "panic handler: reachable; panic entry points still linked, and their callers:"
        grep -E 'core::panicking::|slice_.*fail' <<<"$symbols" | sed 's/^/  /'
        "$tools/llvm-objdump" -d --no-show-raw-insn -C "$elf" | awk '
            /^[0-9a-f]+ <.*>:$/ { fn = $0 }
            /bl.*core::panicking::/ { print "    called from " fn }' | sort | uniq -c
    else
        echo "panic handler: unreachable (no panic path in the image)"
    fi
else
    echo "(rustup component add llvm-tools for section sizes and the panic check)"
fi
