//! Parallel copies and element-wise updates for the per-particle arrays of
//! a step.
//!
//! These loops are bound by memory traffic, and a parallel loop has a
//! price: on this project's 2-core machine, handing chunks to a worker that
//! went idle (rayon's idle workers sleep after a few tens of microseconds)
//! costs 20-50 us. At 25 k particles a copy of the positions (0.4 MB) takes
//! ~30 us on one thread, and made parallel it took longer on two threads
//! than on one (the density copy: 17 us serial, 58 us in parallel chunks).
//! So the helpers run in parallel chunks of [`CHUNK_BYTES`] only where the
//! array holds at least [`PARALLEL_BYTES`] (~60 k 2D positions), and in
//! place on the calling thread below that. Element order and arithmetic
//! are those of the serial loop either way: the results do not depend on
//! the thread count.

use rayon::prelude::*;

/// Arrays of at least this many bytes are handled in parallel chunks.
pub const PARALLEL_BYTES: usize = 1 << 20;

/// Bytes per parallel chunk.
pub const CHUNK_BYTES: usize = 1 << 18;

/// Most rows one task takes in the per-row pair loops (forces, drift,
/// gathers). Rayon's default splitting cuts a loop into about four pieces
/// on two threads; when the second worker starts late (waking it costs
/// tens of microseconds here), the first one finishes its half and then
/// waits for the other's last piece. Pieces of at most 256 rows (tens of
/// microseconds of force work) keep both threads busy to the end of a
/// loop (the README of commit 2882533, Benchmarks, has the measurement).
pub const ROWS_PER_TASK: usize = 256;

/// Elements per chunk for `T`, or `None` where `n` elements stay serial.
fn chunk_len<T>(n: usize) -> Option<usize> {
    let size = std::mem::size_of::<T>().max(1);
    (n * size >= PARALLEL_BYTES).then(|| (CHUNK_BYTES / size).max(1))
}

/// `dst.copy_from_slice(src)`, in parallel chunks.
///
/// # Panics
/// If the lengths differ (as `copy_from_slice`).
pub fn copy<T: Copy + Send + Sync>(dst: &mut [T], src: &[T]) {
    assert_eq!(dst.len(), src.len(), "par::copy: length mismatch");
    match chunk_len::<T>(dst.len()) {
        None => dst.copy_from_slice(src),
        Some(c) => dst.par_chunks_mut(c).zip(src.par_chunks(c)).for_each(|(d, s)| d.copy_from_slice(s)),
    }
}

/// `v.resize(n, value)`, but where `n` is past the capacity the capacity
/// becomes a quarter more than `n`: a buffer whose length varies a little
/// from step to step (the particles with mirror ghosts, the cells of a
/// spreading fluid) then stops allocating once it has grown to the run's
/// needs, where `resize` alone grows it to the exact length each time it
/// is first exceeded after a doubling.
pub fn resize_with_room<T: Clone>(v: &mut Vec<T>, n: usize, value: T) {
    reserve_with_room(v, n);
    v.resize(n, value);
}

/// Room for `n` elements in `v` (its length unchanged): where `n` is past
/// the capacity, the capacity becomes a quarter more than `n`, as
/// [`resize_with_room`] does, for a buffer filled by pushes.
pub fn reserve_with_room<T>(v: &mut Vec<T>, n: usize) {
    if n > v.capacity() {
        v.reserve_exact(n + n / 4 - v.len());
    }
}

/// Make `dst` a copy of `src` (length included), in parallel chunks; only
/// elements past the old length are written twice. Grows with room, as
/// [`resize_with_room`].
pub fn assign<T: Copy + Send + Sync>(dst: &mut Vec<T>, src: &[T]) {
    match src.first() {
        None => dst.clear(),
        Some(&first) => {
            resize_with_room(dst, src.len(), first);
            copy(dst, src);
        }
    }
}

/// Every element of `dst` set to `value`, in parallel chunks.
pub fn fill<T: Copy + Send + Sync>(dst: &mut [T], value: T) {
    match chunk_len::<T>(dst.len()) {
        None => dst.fill(value),
        Some(c) => dst.par_chunks_mut(c).for_each(|d| d.fill(value)),
    }
}

/// `f(&mut a[i], &b[i])` for every `i`, in parallel chunks.
///
/// # Panics
/// If the lengths differ.
pub fn zip_apply<A: Send, B: Sync>(a: &mut [A], b: &[B], f: impl Fn(&mut A, &B) + Sync) {
    assert_eq!(a.len(), b.len(), "par::zip_apply: length mismatch");
    match chunk_len::<A>(a.len()) {
        None => a.iter_mut().zip(b).for_each(|(x, y)| f(x, y)),
        Some(c) => a.par_chunks_mut(c).zip(b.par_chunks(c)).for_each(|(xa, xb)| {
            xa.iter_mut().zip(xb).for_each(|(x, y)| f(x, y));
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_match_the_serial_operations() {
        let c = CHUNK_BYTES / 8;
        let p = PARALLEL_BYTES / 8;
        for n in [0, 1, c - 1, c + 1, p - 1, p, p + 1, 3 * p + 17] {
            let src: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
            let mut d = vec![0.0; n];
            copy(&mut d, &src);
            assert_eq!(d, src);
            let mut v = vec![7.0; n / 2 + 3];
            assign(&mut v, &src);
            assert_eq!(v, src);
            fill(&mut d, 2.5);
            assert!(d.iter().all(|&x| x == 2.5));
            let mut a = src.clone();
            zip_apply(&mut a, &src, |x, y| *x += 0.5 * y);
            let serial: Vec<f64> = src.iter().map(|&y| y + 0.5 * y).collect();
            assert_eq!(a, serial);
        }
    }

    #[test]
    #[should_panic(expected = "length mismatch")]
    fn copy_refuses_unequal_lengths() {
        copy(&mut [0.0; 3], &[1.0; 4]);
    }
}
