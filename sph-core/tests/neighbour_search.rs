//! The cell list returns exactly the brute-force neighbour sets, on random
//! clouds in 1D, 2D and 3D, in open and periodic boxes.

use proptest::prelude::*;
use sph_core::{brute_force_neighbours, CellList, Domain, NeighbourList, Vector};

fn cloud<const D: usize>(coords: &[f64], side: f64) -> Vec<Vector<D>> {
    coords.chunks_exact(D).map(|c| Vector::<D>::from_fn(|k, _| c[k] * side)).collect()
}

fn check<const D: usize>(pos: &[Vector<D>], radius: f64, domain: &Domain<D>) {
    let cells = CellList::build(pos, radius, domain).expect("valid input");
    let mut nl = NeighbourList::new();
    nl.build(pos, pos.len(), radius, domain, &cells);
    assert_eq!(nl.rows(), pos.len());
    for i in 0..pos.len() {
        let mut got: Vec<usize> = nl.neighbours(i).iter().map(|&j| j as usize).collect();
        got.sort_unstable();
        let want = brute_force_neighbours(pos, i, radius, domain);
        assert_eq!(got, want, "particle {i} at {:?}", pos[i].as_slice());
    }
    // every index appears once in the cell order
    let mut order: Vec<u32> = cells.cell_order().to_vec();
    order.sort_unstable();
    assert!(order.iter().enumerate().all(|(k, &j)| k == j as usize));
}

fn periodic_box<const D: usize>(side: f64, axes: [bool; D]) -> Domain<D> {
    Domain::periodic(Vector::<D>::zeros(), Vector::<D>::repeat(side), axes).expect("valid box")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn open_1d(coords in prop::collection::vec(0.0f64..1.0, 1..300), r in 0.01f64..0.3) {
        check::<1>(&cloud::<1>(&coords, 3.0), r, &Domain::open());
    }

    #[test]
    fn open_2d(coords in prop::collection::vec(-1.0f64..1.0, 2..800), r in 0.02f64..0.5) {
        check::<2>(&cloud::<2>(&coords, 2.0), r, &Domain::open());
    }

    #[test]
    fn open_3d(coords in prop::collection::vec(0.0f64..1.0, 3..1200), r in 0.05f64..0.4) {
        check::<3>(&cloud::<3>(&coords, 1.0), r, &Domain::open());
    }

    #[test]
    fn periodic_1d(coords in prop::collection::vec(0.0f64..1.0, 1..300), r in 0.01f64..0.3) {
        check::<1>(&cloud::<1>(&coords, 1.0), r, &periodic_box(1.0, [true]));
    }

    #[test]
    fn periodic_2d(coords in prop::collection::vec(0.0f64..1.0, 2..800), r in 0.02f64..0.33, px in any::<bool>()) {
        check::<2>(&cloud::<2>(&coords, 1.0), r, &periodic_box(1.0, [px, true]));
    }

    #[test]
    fn periodic_3d(coords in prop::collection::vec(0.0f64..1.0, 3..1200), r in 0.05f64..0.33) {
        check::<3>(&cloud::<3>(&coords, 1.0), r, &periodic_box(1.0, [true, false, true]));
    }
}

#[test]
fn periodic_box_too_small_is_an_error() {
    let pos = vec![Vector::<2>::new(0.1, 0.1)];
    let err = CellList::build(&pos, 0.4, &periodic_box(1.0, [true, true])).unwrap_err();
    assert!(err.to_string().contains("at least 3 search radii"), "{err}");
}

#[test]
fn non_finite_position_is_an_error() {
    let pos = vec![Vector::<2>::new(0.1, f64::NAN)];
    let err = CellList::build(&pos, 0.4, &Domain::open()).unwrap_err();
    assert!(err.to_string().contains("position"), "{err}");
}

#[test]
fn neighbour_order_is_independent_of_thread_count() {
    let pos: Vec<Vector<2>> = (0..5000)
        .map(|i| {
            let t = i as f64 * 0.618_033_988_749_895;
            Vector::<2>::new(t.fract(), (t * 0.37).fract())
        })
        .collect();
    let build = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let cells = CellList::build(&pos, 0.03, &Domain::open()).unwrap();
            let mut nl = NeighbourList::new();
            nl.build(&pos, pos.len(), 0.03, &Domain::open(), &cells);
            (0..pos.len()).map(|i| nl.neighbours(i).to_vec()).collect::<Vec<_>>()
        })
    };
    assert_eq!(build(1), build(2));
}

/// Verlet lists: candidates within `kappa h + skin`, filtered at positions
/// moved by up to half the skin, give exactly the brute-force neighbours
/// within `kappa h` at the moved positions, with the kernel values of the
/// direct build. Rows from `split` on keep only their neighbours below it
/// (wall rows, which take the prefix of each cell).
fn check_verlet<const D: usize>(
    pos: &[Vector<D>],
    moves: &[f64],
    h: f64,
    skin: f64,
    domain: &Domain<D>,
    split: usize,
) {
    use sph_core::Kernel;
    let k = sph_kernels_free::Cubic;
    let radius = Kernel::<D>::support(&k, h);
    let cells = CellList::build(pos, radius + skin, domain).expect("valid input");
    let mut nl = NeighbourList::new();
    nl.build_candidates(pos, pos.len(), radius + skin, domain, &cells, split);
    // move every particle by less than skin / 2 in a pseudo-random direction
    let moved: Vec<Vector<D>> = pos
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let dir = Vector::<D>::from_fn(|c, _| moves[(i * D + c) % moves.len()] - 0.5);
            let n = dir.norm();
            let step = if n > 0.0 { dir * (0.499 * skin * moves[i % moves.len()] / n) } else { dir };
            domain.wrap(x + step)
        })
        .collect();
    nl.filter_with_kernel(&moved, &k, h, domain).expect("candidates exist");
    let direct_cells = CellList::build(&moved, radius, domain).expect("valid input");
    let mut direct = NeighbourList::new();
    direct.build_with_kernel(&moved, moved.len(), &k, h, domain, &direct_cells, split);
    assert_eq!(nl.n_pairs(), direct.n_pairs());
    for i in 0..moved.len() {
        let (idx, w, fac) = nl.row(i);
        let mut got: Vec<(u32, f64, f64)> =
            idx.iter().zip(w).zip(fac).map(|((&j, &w), &f)| (j, w, f)).collect();
        got.sort_by_key(|x| x.0);
        let mut want = brute_force_neighbours(&moved, i, radius, domain);
        if i >= split {
            want.retain(|&j| j < split);
        }
        assert_eq!(got.iter().map(|x| x.0 as usize).collect::<Vec<_>>(), want, "particle {i}");
        let (didx, dw, dfac) = direct.row(i);
        for &(j, w, f) in &got {
            let p = didx.iter().position(|&d| d == j).expect("same pairs");
            assert_eq!((w, f), (dw[p], dfac[p]), "kernel values of pair ({i}, {j})");
        }
    }
}

/// A cubic spline for the Verlet test (sph-core cannot depend on
/// sph-kernels).
mod sph_kernels_free {
    #[derive(Debug, Clone, Copy)]
    pub struct Cubic;
    impl<const D: usize> sph_core::Kernel<D> for Cubic {
        fn name(&self) -> &'static str {
            "cubic"
        }
        fn support_factor(&self) -> f64 {
            2.0
        }
        fn sigma(&self) -> f64 {
            [2.0 / 3.0, 10.0 / (7.0 * std::f64::consts::PI), 1.0 / std::f64::consts::PI][D - 1]
        }
        fn shape(&self, q: f64) -> f64 {
            if q < 1.0 {
                1.0 - 1.5 * q * q + 0.75 * q * q * q
            } else {
                0.25 * (2.0 - q).powi(3)
            }
        }
        fn shape_derivative(&self, q: f64) -> f64 {
            if q < 1.0 {
                -3.0 * q + 2.25 * q * q
            } else {
                -0.75 * (2.0 - q).powi(2)
            }
        }
    }
}

/// A split row from a fraction of the particle count; none (`usize::MAX`)
/// from 1 up.
fn split_of(frac: f64, n: usize) -> usize {
    if frac >= 1.0 {
        usize::MAX
    } else {
        (frac * n as f64) as usize
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn verlet_open_2d(coords in prop::collection::vec(-1.0f64..1.0, 2..800), moves in prop::collection::vec(0.0f64..1.0, 7..50), h in 0.02f64..0.15, skin in 0.0f64..0.1, split in 0.0f64..1.5) {
        let pos = cloud::<2>(&coords, 1.0);
        check_verlet::<2>(&pos, &moves, h, skin, &Domain::open(), split_of(split, pos.len()));
    }

    #[test]
    fn verlet_periodic_3d(coords in prop::collection::vec(0.0f64..1.0, 3..900), moves in prop::collection::vec(0.0f64..1.0, 7..50), h in 0.03f64..0.1, skin in 0.0f64..0.1, split in 0.0f64..1.5) {
        let pos = cloud::<3>(&coords, 1.0);
        check_verlet::<3>(&pos, &moves, h, skin, &periodic_box(1.0, [true, false, true]), split_of(split, pos.len()));
    }
}

#[test]
fn filtering_without_candidates_is_an_error() {
    let pos = vec![Vector::<2>::new(0.1, 0.1), Vector::<2>::new(0.2, 0.1)];
    let mut nl = NeighbourList::new();
    let err = nl.filter_with_kernel(&pos, &sph_kernels_free::Cubic, 0.1, &Domain::open()).unwrap_err();
    assert!(err.to_string().contains("candidates"), "{err}");
}

/// Particles spread over more cells than the cap allows (scattered by an
/// unstable step, or a span of more than 2^64 radii, which once wrapped
/// the cell count to 0 and indexed out of bounds) give an error naming the
/// cells, not a huge allocation or a panic; a sparse set within the cap is
/// searched as usual.
#[test]
fn scattered_particles_are_an_error_not_a_panic() {
    let r = 1e-3;
    for far in [1e3, 1e20, 1e30, 1e300] {
        let pos = vec![Vector::<2>::new(0.0, 0.0), Vector::<2>::new(far, 0.5 * far)];
        let e = CellList::build(&pos, r, &Domain::open()).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("cells of size"), "span {far}: {e}");
    }
    let sparse = vec![Vector::<2>::new(0.0, 0.0), Vector::<2>::new(1.0, 1.0), Vector::<2>::new(1.0005, 1.0)];
    check::<2>(&sparse, r, &Domain::open());
}
