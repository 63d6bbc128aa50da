//! A fill-reducing elimination order for the direct pressure solve from the
//! particles' positions: geometric nested dissection (George 1973, SIAM J.
//! Numer. Anal. 10:345). The pressure matrix couples particles closer than
//! the kernel support, so a slab of that width across the point cloud is a
//! vertex separator: the two sides share no entry. Ordering each side
//! first (recursively) and the slab last confines the fill of the Cholesky
//! factor to the slabs. The order is a function of the positions alone, so
//! it needs no state carried between steps (a resumed run orders alike),
//! and it costs a few sorts where faer's approximate minimum degree
//! analysis costs a graph traversal per step.

/// Subproblems this small are ordered as they come.
const LEAF: usize = 16;

/// The nested-dissection order of `points` (in up to three dimensions;
/// indices into it, written to `order`), with slabs `width` wide as the
/// separators. They separate only if `width` is at least the longest
/// coupling of the matrix; any width still gives a valid elimination
/// order, a narrower one just a larger fill.
pub(crate) fn nested_dissection(points: &[[f64; 3]], width: f64, order: &mut Vec<usize>) {
    order.clear();
    let mut ids: Vec<usize> = (0..points.len()).collect();
    let mut scratch = Vec::with_capacity(points.len());
    dissect(points, width, &mut ids, &mut scratch, order);
}

fn dissect(
    points: &[[f64; 3]],
    width: f64,
    ids: &mut [usize],
    scratch: &mut Vec<usize>,
    order: &mut Vec<usize>,
) {
    if ids.len() <= LEAF {
        order.extend_from_slice(ids);
        return;
    }
    // cut across the longer extent of the bounding box, at the median
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &i in ids.iter() {
        for a in 0..3 {
            lo[a] = lo[a].min(points[i][a]);
            hi[a] = hi[a].max(points[i][a]);
        }
    }
    let axis = (0..3).fold(0, |best, a| if hi[a] - lo[a] > hi[best] - lo[best] { a } else { best });
    let key = |i: usize| points[i][axis];
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&a, &b| key(a).total_cmp(&key(b)).then(a.cmp(&b)));
    let m = key(ids[mid]);
    let (below, above) = (m - 0.5 * width, m + 0.5 * width);
    // stable three-way split: left, right, separator
    scratch.clear();
    scratch.extend(ids.iter().copied().filter(|&i| key(i) < below));
    let n_left = scratch.len();
    scratch.extend(ids.iter().copied().filter(|&i| key(i) >= above));
    let n_right = scratch.len() - n_left;
    scratch.extend(ids.iter().copied().filter(|&i| (below..above).contains(&key(i))));
    if n_left == 0 || n_right == 0 {
        // thinner than the separator: one dense block
        ids.sort_unstable();
        order.extend_from_slice(ids);
        return;
    }
    ids.copy_from_slice(scratch);
    let (left, rest) = ids.split_at_mut(n_left);
    let (right, separator) = rest.split_at_mut(n_right);
    dissect(points, width, left, scratch, order);
    dissect(points, width, right, scratch, order);
    order.extend_from_slice(separator);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_order_is_a_permutation_with_each_separator_after_its_sides() {
        let (nx, ny) = (40, 25);
        let pts: Vec<[f64; 3]> = (0..nx * ny).map(|k| [(k % nx) as f64, (k / nx) as f64, 0.0]).collect();
        let mut order = Vec::new();
        nested_dissection(&pts, 2.6, &mut order);
        let mut seen = vec![false; pts.len()];
        for &i in &order {
            assert!(!seen[i], "{i} twice");
            seen[i] = true;
        }
        assert!(seen.iter().all(|&s| s));
        // the top-level separator (the last points in the order) is a slab
        // across the longer axis (x, 40 wide): every point of it lies within
        // half a width of the median
        let tail = &order[order.len() - 3 * ny..];
        let xs: Vec<f64> = tail.iter().map(|&i| pts[i][0]).collect();
        let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(hi - lo < 2.6, "separator spans {lo}..{hi}");
    }
}
