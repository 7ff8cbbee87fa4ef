//! The ALD's inner loop does not allocate: its workspace is allocated
//! once.
//!
//! A counting global allocator counts the heap allocations of the test's
//! own thread, and an observer reads the count at every inner iteration:
//! between two of one subproblem runs nothing but the inner loop (its
//! steps, line searches, the problem's evaluations, the preconditioner's
//! or Newton's assemblies and factorizations). A buffer made on first use
//! (the second factor of the shift search, made at the first search that
//! steps down; the projected variant's tangent-space buffers) allocates at
//! one iteration; an allocation per iteration would show at all of them.
//!
//! One test in this file: the counter is per thread, but a single test
//! keeps the binary's other threads out of the picture altogether.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::{bundled_problem, options};
use trajbench::ocp::TranscriptionKind;
use trajbench::transcription::transcribe;
use trajbench_solvers::ald::{AldSettings, InnerDirection, Variant};
use trajbench_solvers::observer::{InnerRecord, Observer};
use trajbench_solvers::result::IterationRecord;
use trajbench_solvers::Backend;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: no count (rather than a panic) while the thread ends.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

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
static ALLOCATOR: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// The allocation count at each inner iteration, with its outer iteration.
#[derive(Default)]
struct Counts(Vec<(usize, usize)>);

impl Observer for Counts {
    fn observe(&mut self, _: &IterationRecord) {}
    fn observe_inner(&mut self, r: &InnerRecord) {
        self.0.push((r.outer, allocations()));
    }
}

/// The cap on the inner iterations of a solve (its subproblems' together).
const ITERATIONS: usize = 100;

/// Iterations at which a buffer made on first use may allocate (one at
/// most was seen in each case below).
const FIRST_USES: usize = 2;

#[test]
fn the_inner_iterations_allocate_nothing() {
    use InnerDirection::{Lbfgs, Newton, Preconditioned};
    use TranscriptionKind::{MultipleShooting, SingleShooting};
    use Variant::{Plain, Projected};
    let cases = [
        ("pkm-line", SingleShooting, Plain, Preconditioned),
        ("pkm-line", SingleShooting, Plain, Lbfgs),
        ("pkm-line", SingleShooting, Projected, Preconditioned),
        ("pkm-line", MultipleShooting, Plain, Newton),
        ("serial3r-line", SingleShooting, Plain, Preconditioned),
        ("serial3r-line", SingleShooting, Plain, Newton),
        ("serial3r-line", MultipleShooting, Plain, Newton),
    ];
    for (name, kind, variant, inner) in cases {
        let what = format!("{name}, {kind:?}, {variant:?}, {inner:?}");
        let mut p = bundled_problem(name);
        p.grid.transcription = kind;
        let nlp = transcribe(&p).unwrap();
        let w0 = nlp.initial_point();
        let backend = Backend::Ald(AldSettings {
            variant,
            inner,
            max_total_inner_iterations: ITERATIONS,
            ..AldSettings::default()
        });
        // A first solve makes the buffers that evaluations create on first
        // use (the Hessian's), which the problem keeps.
        let mut counts = Counts::default();
        for _ in 0..2 {
            counts.0.clear();
            backend
                .solve(nlp.as_ref(), &w0, &options(&p), &mut counts)
                .unwrap();
        }
        let c = &counts.0;
        assert_eq!(c.len(), ITERATIONS, "{what}");
        // Between two inner iterations of one subproblem (the outer loop's
        // own work between subproblems is not the inner loop's).
        let allocating: Vec<usize> = (1..c.len())
            .filter(|&i| c[i].0 == c[i - 1].0 && c[i].1 > c[i - 1].1)
            .collect();
        assert!(
            allocating.len() <= FIRST_USES,
            "{what}: inner iterations {allocating:?} of {} allocated",
            c.len()
        );
    }
}
