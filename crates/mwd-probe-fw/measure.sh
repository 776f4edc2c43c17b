#!/usr/bin/env bash
# Firmware figures, deterministic, against the firmware's targets. Exits non-zero
# when a target is missed (CI runs it).
#
#   bash crates/mwd-probe-fw/measure.sh
#
# Three images are built (cargo build --release):
#
# - the SERVING image (`mwd-probe-fw`, src/main.rs), what a probe runs: its flash
#   (sections), its RAM (.data + .bss + its stack high-water mark) and its panic
#   path are the figures checked, and that it carries no semihosting (its
#   symbols, llvm-nm, and its code, no `bkpt 0xab`: a probe without a debugger
#   faults there). The stack mark needs the deepest path run, a calibration
#   upload over the UART: drive_serving.py boots the image in QEMU with UART0 on
#   a pty, streams raw samples and surveys, uploads the signed fixtures and reads
#   them back, as a host would; the image sends its high-water mark as a `Log`
#   frame after each calibration request. It then streams on for two of the
#   image's 200-sample reports, whose `Log` frames carry the SysTick ticks the
#   serve loop was awake (not inside WFI) and the ticks of the period: under
#   `-icount shift=6,sleep=off` the awake ticks are instructions and the period
#   is 10 s of virtual time, so the DUTY CYCLE (awake instructions × 40 ns at
#   25 MHz over the period) is measured in the image as it streams, not computed
#   from the harness's stage counts. The serving image's is reported (its
#   simulated sensors compute in double precision in software, most of its
#   time); the target is on the application-size build's, below.
# - the APPLICATION-SIZE build of the serving image (feature `application-size`,
#   its own target dir): the same main loop with the simulated probe replaced by
#   fixed counts (src/fixed_counts.rs). The simulated probe is QEMU's stand-in for
#   sensors that a real probe has in hardware (double-precision sensing, its
#   trigonometry, the drifting truth: some 17 KB), not code a probe ships, so the
#   flash target (128 KiB: the application with the store fits the flash a
#   Cortex-M4F part keeps for it) is checked on this build; the serving image's
#   own flash is reported beside it and bounded by 20 KiB more. Driven over its
#   UART like the serving image (it must serve and take uploads), for its stack
#   and for the DUTY CYCLE a probe's application has (target: at most 10 %).
#   RAM (.data + .bss + stack high-water) must stay within 32 KiB, so the same
#   application still fits a 32 KB-RAM part.
# - the measurement HARNESS (`measure`, src/bin/measure.rs): the same pipeline,
#   server and framing code, timed stage by stage with SysTick under
#   `-icount shift=6` (virtual time 2^6 ns per instruction; SysTick counts the
#   25 MHz core clock, so instructions = ticks · 40 / 2^6). Its instruction counts
#   are the figures checked (the serving image carries no timing code): per
#   stage, per ADC conversion (temperature check, linearize, decimate: every one
#   at 1000 SPS), per 20 Hz sample (what runs at a block's end), and the CPU load
#   they make at 25 MHz. They run with a temperature-model blob at a steady
#   temperature, at a general orientation (INC 37, AZ 211, HS 95); a block whose
#   temperature moved past the step (the model evaluated again, the correction
#   rebuilt) is reported beside it: it happens every few seconds at most, so the
#   5000-instruction target is the steady sample's. Only the harness uses
#   semihosting (built with the feature `semihosting`).
#
# - the REAL-BOARD image (feature `stm32f4`, its own target dir): the STM32F405
#   probe board's image, which runs on no emulator. Its flash (sections) and
#   static RAM (.data + .bss + .uninit) are checked against the same targets; its
#   stack is taken from the same application's build for QEMU's netduinoplus2
#   (feature `netduinoplus2`: the same board code but for the clock, DRDY and
#   the simulated front end), driven over its USART like the serving image (at
#   `-icount shift=3`: its simulated sensors in software double precision need
#   more than shift 6's 15.6 M instructions a second, and only its stack is
#   read). Its
#   duty cycle at 1000 SPS is the application-size build's measured instructions
#   a second over the board's 83.968 MHz core clock (an instruction a cycle: a
#   floor; the flash's wait states and the ART accelerator are not modelled).
#
# Needs qemu-system-arm, python3 and the llvm-tools rustup component
# (llvm-size/llvm-nm/llvm-objdump).
set -euo pipefail
cd "$(dirname "$0")"
SHIFT=6
# Every image is a keyed probe's (the published test key, fixtures/test-shop.pub):
# the verifier is in the flash, and the uploads below run it, so its stack is in
# the high-water mark. Keyed builds have their own target dirs (the default build
# stays unkeyed, and switching the key rebuilds).
export MWD_PROBE_TRUSTED_KEY=../../fixtures/test-shop.pub
cargo build -q --release --target-dir target/keyed
cargo build -q --release --features semihosting --bin measure --target-dir target/keyed
cargo build -q --release --features application-size --target-dir target/application-size
cargo build -q --release --features stm32f4 --target-dir target/keyed-stm32f4
cargo build -q --release --features netduinoplus2 --target-dir target/keyed-netduinoplus2
board=target/keyed-stm32f4/thumbv7em-none-eabihf/release/mwd-probe-fw
netduino=target/keyed-netduinoplus2/thumbv7em-none-eabihf/release/mwd-probe-fw
serving=target/keyed/thumbv7em-none-eabihf/release/mwd-probe-fw
application=target/application-size/thumbv7em-none-eabihf/release/mwd-probe-fw
harness=target/keyed/thumbv7em-none-eabihf/release/measure
tools=$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/host: //p')/bin
for t in llvm-size llvm-nm llvm-objdump; do
    [ -x "$tools/$t" ] || { echo "measure.sh: needs $t (rustup component add llvm-tools)" >&2; exit 2; }
done
# The harness exits by itself when done.
harness_out=$(timeout 60 qemu-system-arm -machine mps2-an386 -display none -monitor none \
    -semihosting-config enable=on,target=native -icount shift=$SHIFT -serial null -kernel "$harness" 2>/dev/null \
    | grep -E "measure|stack" || true)
export SHIFT
serving_out=$(timeout 90 python3 drive_serving.py "$serving" ../../fixtures/probe-signed.cal ../../fixtures/probe-thermal-signed.cal) \
    || { echo "$serving_out"; echo "measure.sh: the serving image did not serve the upload" >&2; exit 1; }
netduino_out=$(SHIFT=3 MACHINE=netduinoplus2 timeout 120 python3 drive_serving.py "$netduino" ../../fixtures/probe-signed.cal ../../fixtures/probe-thermal-signed.cal) \
    || { echo "$netduino_out"; echo "measure.sh: the netduinoplus2 build did not serve the upload" >&2; exit 1; }
application_out=$(timeout 90 python3 drive_serving.py "$application" ../../fixtures/probe-signed.cal ../../fixtures/probe-thermal-signed.cal) \
    || { echo "$application_out"; echo "measure.sh: the application-size build did not serve the upload" >&2; exit 1; }
# Where panic entry points are called from, if any survive in an image: the
# functions outside core that call core's panic machinery (a panic, a failed
# unwrap, a slice index out of range, an assertion).
panic_callers() {
    local symbols
    symbols=$("$tools/llvm-nm" -C "$1")   # not piped into grep -q: pipefail + SIGPIPE
    if grep -q rust_begin_unwind <<<"$symbols"; then
        "$tools/llvm-objdump" -d --no-show-raw-insn -C "$1" | awk '
            /^[0-9a-f]+ <.*>:$/ { fn = $2 }
            /bl.*<core::(panicking|option::(unwrap|expect)_failed|result::unwrap_failed|slice::index::|str::slice_error_fail|cell::panic)/ {
                if (fn !~ /^<core::/) print fn
            }' | sort | uniq -c
    fi
}
# Semihosting in a production image: a symbol of cortex-m-semihosting, or its
# trap instruction (`bkpt 0xab`) inlined anywhere.
semihosting_uses() {
    local symbols code
    symbols=$("$tools/llvm-nm" -C "$1")
    code=$("$tools/llvm-objdump" -d --no-show-raw-insn "$1")
    grep -i semihosting <<<"$symbols" | sed 's/^/symbol: /' || true
    grep -iE 'bkpt[[:space:]]+#?0xab' <<<"$code" | sed 's/^/code: /' || true
}
export SHIFT HARNESS="$harness_out" SERVING="$serving_out" \
    SEMIHOSTING="$(semihosting_uses "$serving")$(semihosting_uses "$application")" \
    HARNESS_SEMIHOSTING="$(semihosting_uses "$harness" | head -n 3)" \
    SECTIONS="$("$tools/llvm-size" -A "$serving")" APPLICATION="$application_out" \
    APPLICATION_SECTIONS="$("$tools/llvm-size" -A "$application")" \
    CALLERS="$(panic_callers "$serving")" HARNESS_CALLERS="$(panic_callers "$harness")" \
    BOARD_SECTIONS="$("$tools/llvm-size" -A "$board")" NETDUINO="$netduino_out" \
    BOARD_CALLERS="$(panic_callers "$board")" BOARD_SEMIHOSTING="$(semihosting_uses "$board")"
python3 -c '
import os, re, sys
shift = int(os.environ["SHIFT"])
lines = os.environ["HARNESS"].splitlines()
head = [l for l in lines if "reps=" in l]
if not head:
    sys.exit("measure.sh: the harness printed no measurements (did it boot?)")
reps = int(re.search(r"reps=(\d+)", head[0]).group(1))
taps = int(re.search(r"taps=(\d+)", head[0]).group(1))
per = lambda t: t * 40 / 2**shift / reps
stage = {}
for l in lines:
    m = re.match(r"measure stage=(\w+) ticks=(\d+)", l)
    if m:
        stage[m.group(1)] = per(int(m.group(2)))
adc = [re.search(r"conversions=(\d+) ticks=(\d+) factor=(\d+)", l) for l in lines if l.startswith("measure adc")]
adc = adc[0] if adc else None
conversion = int(adc.group(2)) * 40 / 2**shift / int(adc.group(1)) if adc else 0
ver = [re.search(r"measure verify ticks=(\d+) bytes=(\d+) stack_high_water_bytes=(\d+)", l) for l in lines]
ver = [v for v in ver if v]
verify = int(ver[0].group(1)) * 40 / 2**shift if ver else 0
verify_stack = int(ver[0].group(3)) if ver else 0
factor = int(adc.group(3)) if adc else 0
serving = os.environ["SERVING"].splitlines()
stacks = [int(m.group(1)) for l in serving for m in [re.match(r"serving stack_high_water_bytes=(\d+)", l)] if m]
def sections(text):
    size = {}
    for l in text.splitlines():
        f = l.split()
        if len(f) >= 2 and f[0].startswith(".") and f[1].isdigit():
            size[f[0]] = int(f[1])
    return size
size = sections(os.environ["SECTIONS"])
app_size = sections(os.environ["APPLICATION_SECTIONS"])
app_stacks = [int(m.group(1)) for l in os.environ["APPLICATION"].splitlines() for m in [re.match(r"serving stack_high_water_bytes=(\d+)", l)] if m]
print(f"harness: instructions per six-channel sample, by stage (Cortex-M4F, QEMU -icount shift={shift}):")
for k, v in stage.items():
    extra = f"   ({v / (6 * taps):.2f} per tap per channel, 6 x {taps} taps)" if k == "fir" else ""
    label = {"sample": "sample (all)", "frame": "frame", "sample_recompute": "sample, model re-evaluated",
             "sample_constant": "sample, single-temperature",
             "model_at": "  of which: model at T", "correction_new": "  and: correction from it",
             "correction_libm": "  (with libm sincosf: not run)"}.get(k, k)
    print(f"  {label:<28} {v:8.0f}{extra}")
print("  (sample = what the serving image runs at each 20 Hz block end, with a temperature-model blob")
print("   at a steady temperature, at INC 37 AZ 211 HS 95: limit, FIR, align, survey, QC, frame; a")
print("   block whose temperature moved past the step also evaluates the model and rebuilds the")
print("   correction; single-temperature = the same with a plain blob and no temperature reading)")
sample = stage.get("sample", 0)
adc_rate = factor * 20
block = conversion * factor + sample
load = block * 20 / 25e6 * 100
print(f"  per ADC sample (every conversion: temperature check, linearize, decimate; {adc_rate} SPS): {conversion:.0f}")
print(f"  per 20 Hz output (its {factor} conversions and its sample): {block:.0f}")
print(f"  CPU load at {adc_rate} SPS on a 25 MHz Cortex-M4F: {load:.2f} % (an instruction a cycle: a floor)")
if ver:
    print(f"  one Ed25519 verification (salty, {ver[0].group(2)}-byte signed fixture, once per upload): {verify:.0f} instructions ({verify / 25e6 * 1000:.0f} ms at 25 MHz), stack {verify_stack} bytes")
for l in lines:
    if "stack_high_water" in l:
        print("  " + l + "  [harness, not a target]")
print("serving image (mwd-probe-fw), driven over its UART:")
for l in serving:
    if l.startswith("drive_serving") or "stack_high_water" in l:
        print("  " + l)
def last(text, key):
    vals = [int(m.group(1)) for l in text.splitlines() for m in [re.match(rf"serving {key}=(\d+)", l)] if m]
    return vals[-1] if vals else 0
def duty_of(name, text):
    """The last report of a run: awake ticks are instructions under -icount
    (ticks * 40 / 2^S), the period is virtual time."""
    awake, period = last(text, "awake_ticks"), last(text, "period_ticks")
    instructions = awake * 40 / 2**shift
    seconds = period / 25e6
    qemu = awake / period * 100 if period else 0
    at_25mhz = instructions * 40e-9 / seconds * 100 if seconds else 0
    print(f"{name} duty cycle, streaming raw + surveys at 20 Hz (its last 200-sample report):")
    print(f"  awake {awake} of {period} SysTick ticks ({seconds:.1f} s virtual): {qemu:.2f} % under -icount shift={shift}")
    print(f"  = {instructions:.0f} instructions, {instructions / seconds if seconds else 0:.0f} a second: {at_25mhz:.2f} % of a 25 MHz Cortex-M4F (an instruction a cycle), asleep (WFI) the rest")
    return at_25mhz
serving_duty = duty_of("serving image (with the simulated sensors, double precision in software)", os.environ["SERVING"])
duty = duty_of("application-size build (the probe application: what a probe runs)", os.environ["APPLICATION"])
print("serving image sections (bytes):")
for k in (".vector_table", ".text", ".rodata", ".data", ".bss"):
    print(f"  {k:<14} {size.get(k, 0):7d}")
flash = sum(size.get(k, 0) for k in (".vector_table", ".text", ".rodata", ".data"))
app_flash = sum(app_size.get(k, 0) for k in (".vector_table", ".text", ".rodata", ".data"))
app_stack = max(app_stacks) if app_stacks else 0
print("application-size build (the serving image without the simulated probe), sections (bytes):")
for k in (".vector_table", ".text", ".rodata", ".data", ".bss"):
    print(f"  {k:<14} {app_size.get(k, 0):7d}")
print(f"  served the uploads; stack high-water {app_stack} bytes")
print(f"  the simulated probe share of the serving image: {flash - app_flash} bytes of flash")
stack = max(stacks) if stacks else 0
ram = size.get(".data", 0) + size.get(".bss", 0) + stack
callers = os.environ["CALLERS"].strip()
# The serving image is the application plus the simulated probe (the stand-in in
# QEMU for sensor hardware, about 17 KB): bounded at 128 KiB for the application plus 20 KiB.
SERVING_FLASH = 148 * 1024
semihosting = os.environ["SEMIHOSTING"].strip()
harness_semihosting = os.environ["HARNESS_SEMIHOSTING"].strip()
fir = stage.get("fir", 0) / (6 * taps)
recompute = stage.get("sample_recompute", 0)
checks = [
    ("FIR per tap per channel (harness)", f"{fir:.2f}", 0 < fir <= 4.0, "<= 4"),
    ("whole 20 Hz sample, instructions (harness)", f"{sample:.0f}", 0 < sample <= 5000, "<= 5000"),
    ("sample that re-evaluates the model, instructions (harness)", f"{recompute:.0f}", recompute > sample, "reported; more than a steady sample"),
    ("per ADC sample, instructions (harness)", f"{conversion:.0f}", 0 < conversion <= 1000, "<= 1000"),
    ("CPU load at the ADC rate, % of 25 MHz (harness)", f"{load:.2f}", 0 < load <= 10, "<= 10"),
    ("Ed25519 verification, instructions (harness)", f"{verify:.0f}", verify > 0, "reported; once per upload"),
    ("duty cycle, % of 25 MHz (application-size build, streaming: measured)", f"{duty:.2f}", load <= duty <= 10, f"<= 10, and not below the harness CPU load {load:.2f}: the same work and the link besides"),
    ("duty cycle, % of 25 MHz (serving image, with the simulated sensors)", f"{serving_duty:.2f}", 0 < serving_duty < 100, "reported; awake less than all the time"),
    ("flash, bytes (probe application with the verifier and the store: the application-size build)", f"{app_flash} ({app_flash / 1024:.1f} KiB)", 0 < app_flash <= 128 * 1024 and app_stack > 0, "<= 128 KiB"),
    ("flash, bytes (serving image, with the simulated probe)", f"{flash} ({flash / 1024:.1f} KiB)", flash <= SERVING_FLASH, f"<= {SERVING_FLASH // 1024} KiB"),
    ("RAM, bytes (serving image: .data + .bss + stack high-water)", f"{ram} ({ram / 1024:.1f} KiB)", 0 < stack and ram <= 32 * 1024, "<= 32 KiB"),
    ("panic path (serving image; a panic would reset the probe, reason Panic)", "none" if not callers else "present", not callers, "none"),
    ("semihosting (serving image and application-size build: llvm-nm symbols, bkpt 0xab)", "none" if not semihosting else "present", not semihosting and bool(harness_semihosting), "none (and seen in the harness, which uses it)"),
]
board_size = sections(os.environ["BOARD_SECTIONS"])
board_flash = sum(board_size.get(k, 0) for k in (".vector_table", ".text", ".rodata", ".data"))
board_static = sum(board_size.get(k, 0) for k in (".data", ".bss", ".uninit"))
n2_stacks = [int(m.group(1)) for l in os.environ["NETDUINO"].splitlines() for m in [re.match(r"serving stack_high_water_bytes=(\d+)", l)] if m]
n2_stack = max(n2_stacks) if n2_stacks else 0
board_ram = board_static + n2_stack
BOARD_CLOCK_HZ = 83.968e6
app_per_s = last(os.environ["APPLICATION"], "awake_ticks") * 40 / 2**shift
app_seconds = last(os.environ["APPLICATION"], "period_ticks") / 25e6
board_duty = app_per_s / app_seconds / BOARD_CLOCK_HZ * 100 if app_seconds else 0
board_callers = os.environ["BOARD_CALLERS"].strip()
print("real-board image (STM32F405 probe board, feature stm32f4), sections (bytes):")
for k in (".vector_table", ".text", ".rodata", ".data", ".bss", ".uninit"):
    print(f"  {k:<14} {board_size.get(k, 0):7d}")
print(f"  stack high-water of the same application on netduinoplus2 (driven over USART1): {n2_stack} bytes")
print(f"  duty cycle at 1000 SPS: {app_per_s / app_seconds if app_seconds else 0:.0f} instructions a second (application-size build, measured) on the 83.968 MHz core clock: {board_duty:.2f} % (an instruction a cycle: a floor)")
print(f"  per-sample instructions: those of the harness above (the same thumbv7em-none-eabihf code; no emulator of the board counts them)")
checks += [
    ("real-board flash, bytes (STM32F405 image: vectors + .text + .rodata + .data)", f"{board_flash} ({board_flash / 1024:.1f} KiB)", 0 < board_flash <= 128 * 1024, "<= 128 KiB"),
    ("real-board RAM, bytes (.data + .bss + .uninit + the netduinoplus2 build stack high-water)", f"{board_ram} ({board_ram / 1024:.1f} KiB)", n2_stack > 0 and board_ram <= 32 * 1024, "<= 32 KiB"),
    ("real-board duty cycle at 1000 SPS, % of 83.968 MHz", f"{board_duty:.2f}", 0 < board_duty <= 10, "<= 10"),
    ("real-board panic path and semihosting", "none" if not (board_callers or os.environ["BOARD_SEMIHOSTING"].strip()) else "present", not (board_callers or os.environ["BOARD_SEMIHOSTING"].strip()), "none"),
]
print("targets:")
bad = 0
for name, value, ok, target in checks:
    mark = "ok  " if ok else "MISS"
    print(f"  {mark} {name}: {value} (target {target})")
    bad += not ok
if semihosting:
    print("  semihosting in a production image:")
    for c in semihosting.splitlines()[:10]:
        print("    " + c.strip())
if not harness_semihosting:
    print("  the semihosting check found none in the harness either: the check is broken")
if board_callers:
    print("  real-board panic entry points are called from:")
    for c in board_callers.splitlines():
        print("    " + c.strip())
if callers:
    print("  panic entry points are called from:")
    for c in callers.splitlines():
        print("    " + c.strip())
print("  (harness panic path: " + ("present" if os.environ["HARNESS_CALLERS"].strip() else "none") + ", not a target)")
sys.exit(1 if bad else 0)
'
