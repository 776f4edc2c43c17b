#!/usr/bin/env bash
# The streaming FIR against scipy.signal.lfilter on the same 111 taps and the same
# 10^6-sample signal, in one run: prints samples/s of each and the ratio, and checks
# that the outputs agree.
#
#   bash bench/fir_vs_scipy.sh [samples] [repeats]
#
# Needs python3 with numpy and scipy (pip install numpy scipy).
set -euo pipefail
cd "$(dirname "$0")/.."
samples=${1:-1000000}
repeats=${2:-7}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

cargo build -q --release -p mwd-core --example fir_throughput

python3 - "$work" "$samples" <<'PY'
import sys, numpy as np, scipy.signal as sig
work, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(20261213)
t = np.arange(n) / 20.0
x = 0.5 + 0.1 * np.sin(2 * np.pi * 0.5 * t) + 0.05 * np.sin(2 * np.pi * 4.0 * t) + 0.01 * rng.standard_normal(n)
taps = sig.firwin(111, 1.05, window="hamming", fs=20.0)
x.astype("<f8").tofile(f"{work}/signal.f64")
taps.astype("<f8").tofile(f"{work}/taps.f64")
PY

rust=$(target/release/examples/fir_throughput "$work/taps.f64" "$work/signal.f64" "$work/rust.f64" "$repeats")
echo "$rust"

# A fair baseline: OPENBLAS_CORETYPE/OPENBLAS_L2_SIZE, set on some machines as a
# workaround, slow numpy down.
env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python3 - "$work" "$repeats" "$rust" <<'PY'
import sys, time, numpy as np, scipy, scipy.signal as sig
work, repeats, rust = sys.argv[1], int(sys.argv[2]), sys.argv[3]
x = np.fromfile(f"{work}/signal.f64", dtype="<f8")
taps = np.fromfile(f"{work}/taps.f64", dtype="<f8")
best = float("inf")
for _ in range(repeats):
    t0 = time.perf_counter()
    y = sig.lfilter(taps, 1.0, x)
    best = min(best, time.perf_counter() - t0)
r = dict(line.split() for line in rust.strip().splitlines())
y_rust = np.fromfile(f"{work}/rust.f64", dtype="<f8")
scipy_rate = len(x) / best
print(f"scipy_lfilter_samples_per_s {scipy_rate:.0f}   (scipy {scipy.__version__}, numpy {np.__version__})")
print(f"scipy_lfilter_ns_per_sample {1e9 * best / len(x):.2f}")
print(f"max_abs_difference_rust_f64_vs_scipy {np.max(np.abs(y - y_rust)):.2e}")
print(f"ratio_rust_f64_over_scipy {float(r['rust_f64_samples_per_s']) / scipy_rate:.2f}")
print(f"ratio_rust_f32_over_scipy {float(r['rust_f32_samples_per_s']) / scipy_rate:.2f}")
PY
