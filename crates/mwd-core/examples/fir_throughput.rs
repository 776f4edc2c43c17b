//! Filters a signal file through the streaming FIR and reports samples/s, for
//! `bench/fir_vs_scipy.sh`.
//!
//! `fir_throughput TAPS.f64 SIGNAL.f64 OUT.f64 [repeats]`: raw little-endian f64
//! files; the output is the f64 result (for the equality check against scipy).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_core::filter::{FirCoefficients, FirState};
use std::time::Instant;

fn read_f64(path: &str) -> Vec<f64> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn best<T: mwd_core::Real, const N: usize>(taps: &[f64], x: &[T], repeats: usize) -> (f64, Vec<T>) {
    let h: Vec<T> = taps.iter().map(|&v| T::of(v)).collect();
    let c = FirCoefficients::<T, N>::new(&h).unwrap();
    let mut y = vec![T::zero(); x.len()];
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let mut s = FirState::<T, N>::new();
        let t = Instant::now();
        s.process_block(&c, x, &mut y);
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(&y);
    }
    (best, y)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: fir_throughput TAPS.f64 SIGNAL.f64 OUT.f64 [repeats]");
        std::process::exit(2);
    }
    let taps = read_f64(&args[1]);
    assert_eq!(
        taps.len(),
        111,
        "this benchmark is built for the paper's 111 taps"
    );
    let x = read_f64(&args[2]);
    let repeats = args.get(4).and_then(|r| r.parse().ok()).unwrap_or(5);
    let (t64, y64) = best::<f64, 111>(&taps, &x, repeats);
    let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let (t32, _) = best::<f32, 111>(&taps, &x32, repeats);
    let out: Vec<u8> = y64.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&args[3], out).unwrap();
    let n = x.len() as f64;
    println!("rust_f64_samples_per_s {:.0}", n / t64);
    println!("rust_f32_samples_per_s {:.0}", n / t32);
    println!("rust_f64_ns_per_sample {:.2}", 1e9 * t64 / n);
    println!("rust_f32_ns_per_sample {:.2}", 1e9 * t32 / n);
}
