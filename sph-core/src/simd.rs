//! Run-time choice of the instruction set for the hot loops.
//!
//! The release build targets baseline x86-64 (SSE2), so that the binary
//! runs on any x86-64 machine. The innermost per-row and per-block
//! functions of the neighbour filter and of the force and drift loops also
//! exist compiled with AVX2 enabled (`#[target_feature]` twins), called
//! when the CPU has it. The twins differ only in the instructions the
//! compiler may pick (wider vectors for the loops it vectorises, three-operand
//! encodings): every operation and its order are the same, no fused
//! multiply-add is allowed (Rust never contracts `a * b + c`), so results
//! are bitwise identical on either path (checked by the test
//! `avx2_and_baseline_loops_agree_bitwise` in `conservation.rs`, which runs
//! both paths). `cargo xtask bench` measures what the twins give.

use std::sync::atomic::{AtomicU8, Ordering};

/// 0: not yet decided, 1: baseline forced, 2: AVX2 allowed.
static MODE: AtomicU8 = AtomicU8::new(0);

/// True if the hot loops should take their AVX2 twins: the CPU has AVX2
/// and [`force_baseline`] has not been called.
#[inline]
pub fn use_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        MODE.load(Ordering::Relaxed) != 1 && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Use the baseline loops from now on (`false` restores the run-time
/// choice): for comparing the two paths.
pub fn force_baseline(baseline: bool) {
    MODE.store(if baseline { 1 } else { 2 }, Ordering::Relaxed);
}
