//! The hot paths allocate nothing per call: the evaluator's `eval` and
//! `reset`, and a physics step of the articulated engine, run under a
//! counting allocator (per thread, so tests running side by side do not
//! count each other) without a single allocation. The allocator also keeps
//! each thread's peak of live bytes, which the fuzz test bounds.

use pbrsc_eval::Evaluator;
use pbrsc_lang::{CompileOptions, Shaping, compile_file};
use pbrsc_schema::{SignalBatch, humanoid};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    /// Bytes this thread allocated and has not freed (freed by another
    /// thread: not subtracted here, so the figure errs high).
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

/// Starts this thread's peak of live bytes afresh, at what is live now.
pub fn reset_peak() {
    let _ = LIVE.try_with(|l| l.set(0));
    let _ = PEAK.try_with(|p| p.set(0));
}

/// The most bytes this thread had live at once since [`reset_peak`].
pub fn peak_bytes() -> usize {
    PEAK.try_with(Cell::get).unwrap_or(0).max(0) as usize
}

/// Allocations made so far by this thread.
fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // `try_with`: the thread's counter may already be gone at its exit.
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        let _ = LIVE.try_with(|l| {
            let live = l.get() + layout.size() as isize;
            l.set(live);
            let _ = PEAK.try_with(|p| p.set(p.get().max(live)));
        });
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        let _ = LIVE.try_with(|l| l.set(l.get() - layout.size() as isize));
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

#[test]
fn a_physics_step_of_the_articulated_engine_does_not_allocate() {
    use pbrsc_env::legged::MIT_HUMANOID_URDF;
    // The humanoid, and the toy biped with joint friction (its rows too).
    let toy =
        crate::dynamics_pinocchio::TOY_BIPED_URDF.replace(r#"friction="0""#, r#"friction="0.5""#);
    for urdf in [MIT_HUMANOID_URDF, &toy] {
        let model = pbrsc_sim::urdf::parse_urdf(urdf).unwrap();
        assert!(urdf == MIT_HUMANOID_URDF || model.joints.iter().any(|j| j.friction > 0.0));
        physics_steps_do_not_allocate(&model);
    }
}

fn physics_steps_do_not_allocate(model: &pbrsc_sim::urdf::RobotModel) {
    use nalgebra::{Isometry3, Translation3};
    use pbrsc_sim::{PdGains, RobotWorld, SimSettings};
    let bases: Vec<Isometry3<f64>> = (0..4)
        .map(|k| {
            Isometry3::from_parts(
                Translation3::new(3.0 * k as f64, 0.0, 0.7),
                Default::default(),
            )
        })
        .collect();
    let mut world = RobotWorld::new(model, &bases, &SimSettings::default()).expect("a world");
    let nj = model.joints.len();
    let gains = PdGains {
        kp: vec![30.0; nj],
        kd: vec![5.0; nj],
        effort: model.joints.iter().map(|j| j.effort as f32).collect(),
    };
    let targets = vec![0.3f32; 4 * nj];
    let mut torques = vec![0.0f32; 4 * nj];
    // The first step sizes the buffers; then robots land, make contacts, fall.
    world.step_pd(&targets, &gains, &mut torques);
    let before = allocations();
    for _ in 0..300 {
        world.step_pd(&targets, &gains, &mut torques);
    }
    assert_eq!(allocations(), before);
}
