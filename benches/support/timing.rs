//! Shared timing for the benchmarks: warm up, repeat, report the median.
//!
//! Benchmarks print ratios against a baseline measured in the same run, so the
//! figures stay comparable whatever else the machine is doing.

use std::hint::black_box;
use std::time::{Duration, Instant};

/// Median wall time of one call of `f`, over `samples` samples of at least
/// `min_sample` each, after one warm-up sample.
#[allow(dead_code)]
pub fn median_time<F: FnMut()>(samples: usize, min_sample: Duration, mut f: F) -> Duration {
    let mut calls_per_sample = 1u32;
    // Warm up, and size a sample so that timer resolution does not matter.
    loop {
        let start = Instant::now();
        for _ in 0..calls_per_sample {
            f();
        }
        if start.elapsed() >= min_sample || calls_per_sample >= 1 << 20 {
            break;
        }
        calls_per_sample *= 2;
    }
    let mut times: Vec<Duration> = (0..samples.max(1))
        .map(|_| {
            let start = Instant::now();
            for _ in 0..calls_per_sample {
                f();
            }
            start.elapsed() / calls_per_sample
        })
        .collect();
    times.sort();
    black_box(&times);
    times[times.len() / 2]
}

/// Formats a duration with a unit suited to its size.
#[allow(dead_code)]
pub fn pretty(d: Duration) -> String {
    let ns = d.as_nanos() as f64;
    if ns < 1e3 {
        format!("{ns:.0} ns")
    } else if ns < 1e6 {
        format!("{:.2} µs", ns / 1e3)
    } else if ns < 1e9 {
        format!("{:.2} ms", ns / 1e6)
    } else {
        format!("{:.3} s", ns / 1e9)
    }
}
