//! pbrsc: reward specs compiled to batched evaluators, a humanoid locomotion
//! environment that runs them, and a PPO trainer that learns from them.
//!
//! The pipeline, one stage per module, dependencies flowing down only:
//!
//! ```text
//!  .reward text ─ syntax::parse ─▶ AST ─ check::check ─▶ typed AST ─ ir::lower ─▶ Program
//!                                          ▲ schema                                 │
//!                                          │                          eval::Evaluator
//!  env (URDF ─▶ rapier multibody ─▶ HumanoidEnv) ─ SignalBatch ──────────▶ rewards
//!        └────────── VecEnv ◀── train (PPO on candle) ◀── cli (pbrsc ...)
//! ```
//!
//! See ARCHITECTURE.md for the code map and the invariants.

pub mod check;
pub mod diag;
pub mod driver;
pub mod env;
pub mod eval;
pub mod fsutil;
pub mod ir;
pub mod plot;
pub mod run;
pub mod schema;
pub mod source;
pub mod study;
pub mod syntax;
pub mod train;

pub use check::Shaping;
pub use driver::{
    CompileFailure, CompileOptions, Compiled, compile_file, compile_source, compile_with,
};
