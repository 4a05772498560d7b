//! No heap allocation in a run: a counting global allocator sees none during
//! `Swarm::new`, `reinitialize`, `minimize` (cold and warm) or
//! `minimize_observed`, for both rules and every boundary rule. The only
//! allocation is std's one-time CPU-feature detection at the first run in the
//! process (it reads an environment variable), done here before counting.
//! Only the test's own thread is counted: under load the harness's main
//! thread allocates to print "has been running for over 60 seconds".
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use swarm::{Boundary, Bounds, Rule, Settings, Swarm};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// True on the thread whose allocations count (const: no allocation).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTED.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

// SAFETY: forwards to the system allocator unchanged, only counting calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn runs_allocate_nothing() {
    COUNTED.set(true);
    let probe = ALLOCATIONS.load(Ordering::SeqCst);
    drop(std::hint::black_box(vec![1u8; 8]));
    assert!(
        ALLOCATIONS.load(Ordering::SeqCst) > probe,
        "the counting allocator is not in use"
    );
    let bounds = Bounds::new([-2.0; 6], [2.0; 6]).unwrap();
    let f = |x: &[f64; 6]| x.iter().map(|v| (v - 0.3) * (v - 0.3)).sum::<f64>();
    let g = |x: &[f64; 6]| x.iter().map(|v| (v + 0.3).abs()).sum::<f64>();
    let mut best = [0.0f64; 200];
    Swarm::new(Settings::default(), bounds, 0)
        .unwrap()
        .minimize(&f); // CPU-feature detection
    for rule in [Rule::Standard, Rule::Improved { m: 0.74 }] {
        for boundary in [
            Boundary::ClampZeroVelocity,
            Boundary::Reflect,
            Boundary::Redraw,
        ] {
            let settings = Settings {
                rule,
                boundary,
                particles: 64,
                max_iterations: 100,
                ..Settings::default()
            };
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            let mut swarm = Swarm::new(settings, bounds, 9).unwrap();
            let a = swarm.minimize(&f);
            let b = swarm.minimize(&g); // warm start on a changed objective
            swarm.reinitialize(10);
            let c =
                swarm.minimize_observed(&f, &mut |k: usize, fit: f64, _: &[f64; 6]| best[k] = fit);
            let after = ALLOCATIONS.load(Ordering::SeqCst);
            assert_eq!(after - before, 0, "{rule:?} {boundary:?} allocated");
            assert!(a.best_fitness < 1e-3 || matches!(rule, Rule::Standard));
            assert!(b.best_fitness.is_finite() && c.iterations == 100);
        }
    }
}
