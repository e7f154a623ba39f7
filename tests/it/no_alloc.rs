//! The evaluator allocates nothing per call: `eval` and `reset` run under a
//! counting allocator without a single allocation.
//!
//! The allocator is the whole test binary's, so it counts per thread: the
//! other tests, running in parallel, do not disturb the count.

use pbrsc::eval::Evaluator;
use pbrsc::schema::{SignalBatch, humanoid};
use pbrsc::{CompileOptions, Shaping, compile_file};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

struct Counting;

thread_local! {
    // A const-initialised Cell needs no destructor, so the allocator may touch it.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn eval_and_reset_do_not_allocate() {
    // The study's spec (potentials, history) and a port with states.
    for spec in ["specs/shaped.reward", "examples/isaaclab_humanoid.reward"] {
        no_allocation_in(spec);
    }
}

fn no_allocation_in(spec: &str) {
    let options = CompileOptions {
        shaping: Some(Shaping::Potential),
        ..CompileOptions::default()
    };
    let compiled = compile_file(Path::new(spec), &options).unwrap();
    let schema = humanoid();
    let n_envs = 300;
    let mut evaluator = Evaluator::new(&compiled.program, &schema, n_envs).unwrap();
    let batch = SignalBatch::new(&schema, n_envs);
    let ended: Vec<usize> = (0..n_envs).step_by(7).collect();
    evaluator.reset_all(&batch);
    let before = allocations();
    for _ in 0..3 {
        std::hint::black_box(evaluator.eval(&batch).total[0]);
        evaluator.reset(&ended, &batch);
    }
    evaluator.reset_all(&batch);
    assert_eq!(allocations(), before);
}
