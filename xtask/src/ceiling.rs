//! The machine's own two-thread speed-up, measured beside the SPH bench.
//!
//! The two-thread target of issue 7 (1.8x) is a ratio of two timings on a
//! virtual machine whose speed moves between runs (one-thread runs of the
//! same binary have ranged over 2x on the same day) and whose two vCPUs do
//! not always deliver twice one vCPU's throughput. So the bench measures
//! what two threads can give at the moment for work with no serial part
//! and no sharing at all: each of two threads runs the same loop as one
//! thread alone does (throughput ratio `2 t1 / t2`). Two loops, as the SPH
//! loops are a mix: `compute`, 16 independent multiply-add chains in
//! registers (the kind of work the vectorised pair loops do), and
//! `stream`, a pass over a private 16 MB array per thread (larger than a
//! core's L2 cache, as the particle arrays are). One and two threads
//! alternate, round by round; each figure is the median over the rounds.

use std::hint::black_box;
use std::sync::Mutex;
use std::time::Instant;

/// Median two-thread throughput ratios (1 = no gain, 2 = perfect).
#[derive(Debug, Clone, Copy)]
pub struct Ceiling {
    /// Register-bound loop.
    pub compute: f64,
    /// Memory-streaming loop.
    pub stream: f64,
}

fn compute_work() {
    let mut acc = [0.0f64; 16];
    let mut m = [0.0f64; 16];
    for k in 0..16 {
        acc[k] = k as f64;
        m[k] = 1.0 + 1e-9 * k as f64;
    }
    let m = black_box(m);
    for _ in 0..20_000_000 {
        for k in 0..16 {
            acc[k] = acc[k] * m[k] + 1e-9;
        }
    }
    black_box(acc);
}

fn stream_work(v: &mut [f64]) {
    let a = black_box(0.999_999);
    for _ in 0..16 {
        for x in v.iter_mut() {
            *x = *x * a + 1e-12;
        }
    }
    black_box(&*v);
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[v.len() / 2]
}

/// `rounds` alternating rounds of one and two threads for each loop.
pub fn measure(rounds: usize) -> Result<Ceiling, String> {
    let build =
        |t| rayon::ThreadPoolBuilder::new().num_threads(t).build().map_err(|e| format!("thread pool: {e}"));
    let (one, two) = (build(1)?, build(2)?);
    let arrays: Vec<Mutex<Vec<f64>>> = (0..2).map(|k| Mutex::new(vec![k as f64; 2 << 20])).collect();
    let stream = |k: usize| {
        let mut a = arrays[k].lock().unwrap_or_else(|p| p.into_inner());
        stream_work(&mut a);
    };
    let timed = |f: &dyn Fn()| {
        let t0 = Instant::now();
        f();
        t0.elapsed().as_secs_f64()
    };
    let (mut compute, mut streamed) = (Vec::new(), Vec::new());
    // one warm-up round (page faults of the arrays, thread start)
    for round in 0..=rounds {
        let c1 = timed(&|| one.install(compute_work));
        let c2 = timed(&|| {
            two.broadcast(|_| compute_work());
        });
        let s1 = timed(&|| one.install(|| stream(0)));
        let s2 = timed(&|| {
            two.broadcast(|ctx| stream(ctx.index()));
        });
        if round > 0 {
            compute.push(2.0 * c1 / c2);
            streamed.push(2.0 * s1 / s2);
        }
    }
    Ok(Ceiling { compute: median(compute), stream: median(streamed) })
}
