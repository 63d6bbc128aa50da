//! A time step allocates nothing once the run is under way (issue #21).
//! This test binary's global allocator counts the allocations of the
//! threads that run the simulation (the test's rayon pool), and the
//! runner's after-step hook reads the count after every step: between two
//! calls with no output between them, only the step ran. The outputs are
//! at the start and the end only, so every interval but the first is one
//! step. One test in this binary, so that no other test's allocations
//! count.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;

use sph_cases::cases::{default_scene, run};
use sph_cases::runner::{RunOptions, StepHook};
use sph_cases::scene::{apply_sets, Scene};

/// Allocations (and reallocations) of the counted threads.
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    /// Whether this thread's allocations count: set in the simulation's
    /// pool (not the test harness's threads, whose timer allocates).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTED.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

struct Counting;

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Most steps a run here takes.
const STEPS: usize = 8192;

/// The count at each hook call, in storage fixed before the run (the hook
/// must not allocate).
struct Counts {
    at: Vec<AtomicU64>,
    calls: AtomicUsize,
}

/// `(step, allocations)` of every step after the first that allocated,
/// in `case` with `sets` on `threads` threads; and the number of steps.
fn allocating_steps(case: &str, sets: &[&str], threads: usize) -> (Vec<(usize, u64)>, usize) {
    let mut v = serde_json::to_value(default_scene(case).unwrap()).unwrap();
    let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    sets.push("output.vtk=false".into());
    apply_sets(&mut v, &sets).unwrap();
    let mut scene = Scene::from_value(v).unwrap();
    scene.numerics.output_every = scene.numerics.t_end;
    scene.numerics.snapshot_every = scene.numerics.t_end;
    let counts =
        Arc::new(Counts { at: (0..STEPS).map(|_| AtomicU64::new(0)).collect(), calls: AtomicUsize::new(0) });
    let c = counts.clone();
    let hook = StepHook(Arc::new(move || {
        let k = c.calls.fetch_add(1, Ordering::SeqCst);
        if k < STEPS {
            c.at[k].store(ALLOCATIONS.load(Ordering::SeqCst), Ordering::SeqCst);
        }
    }));
    let dir = std::env::temp_dir().join(format!("sph-alloc-{case}-{threads}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .start_handler(|_| COUNTED.with(|c| c.set(true)))
        .build()
        .unwrap();
    pool.install(|| run(&scene, &dir, &RunOptions { after_step: Some(hook), ..RunOptions::quiet() }))
        .unwrap_or_else(|e| panic!("{case} {sets:?}: {e}"));
    std::fs::remove_dir_all(&dir).unwrap();
    let calls = counts.calls.load(Ordering::SeqCst);
    assert!(calls <= STEPS, "{case} {sets:?}: {calls} steps, more than this test records");
    let at: Vec<u64> = counts.at[..calls].iter().map(|a| a.load(Ordering::SeqCst)).collect();
    // hook call k follows step k + 1: the steps from the second on
    let allocating =
        at.windows(2).enumerate().filter(|(_, w)| w[1] > w[0]).map(|(k, w)| (k + 2, w[1] - w[0]));
    (allocating.collect(), calls)
}

/// From the second step on, no step allocates: the default dam break on
/// one and two threads, each wall model and the summation density there,
/// RK4, and the other time-stepping cases' defaults (the still tank, the
/// periodic Poiseuille and Taylor-Green boxes, the swallowing case's
/// moving walls), and the matrix-free incompressible schemes (DFSPH, and
/// IISPH from the last pressure: the start from the projection factors a
/// matrix each step). The buffers that vary with the flow (the neighbour
/// candidates of a row, the cells of a spreading fluid, the particles
/// with mirror ghosts) grow with room to spare, so that they stop growing
/// once the run is under way; a run whose needs keep growing past that
/// room (a fluid that compresses by half) still allocates, rarely.
#[test]
fn a_step_allocates_nothing_once_the_run_is_under_way() {
    let runs: &[(&str, &[&str], usize)] = &[
        ("dam-break", &["t_end=0.3"], 1),
        ("dam-break", &["t_end=0.3"], 2),
        ("dam-break", &["t_end=0.3", "boundary=ghost_no_slip"], 2),
        ("dam-break", &["t_end=0.3", "boundary=ghost_free_slip"], 2),
        ("dam-break", &["t_end=0.2", "boundary=generalized_walls"], 2),
        ("dam-break", &["t_end=0.3", "boundary=lennard_jones"], 2),
        ("dam-break", &["t_end=0.1", "integrator=rk4"], 2),
        (
            "dam-break",
            &[
                "t_end=0.2",
                "density={\"name\": \"summation\", \"free_surface\": \"clamp\"}",
                "density_diffusion=none",
            ],
            2,
        ),
        ("hydrostatic", &["t_end=0.2"], 2),
        ("poiseuille", &["t_end=0.1"], 2),
        ("taylor-green", &["t_end=0.2"], 2),
        ("swallowing", &["t_end=0.05"], 2),
        ("dam-break", &["t_end=0.3", "eos={\"name\": \"isph_projection\", \"solver\": \"cg\"}"], 2),
        ("dam-break", &["t_end=0.5", "eos=dfsph"], 2),
        ("dam-break", &["t_end=0.3", "eos={\"name\": \"iisph\", \"initial_guess\": \"last\"}"], 2),
    ];
    for &(case, sets, threads) in runs {
        let (allocating, steps) = allocating_steps(case, sets, threads);
        println!("{case} {sets:?}, {threads} threads: {steps} steps, (step, allocations) {allocating:?}");
        assert!(steps > 100, "{case} {sets:?}: only {steps} steps");
        assert!(
            allocating.is_empty(),
            "{case} {sets:?}, {threads} threads: steps that allocate {allocating:?}"
        );
    }
}
