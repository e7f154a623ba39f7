//! The reward language: `.reward` text to a checked spec and an optimised
//! program, with every diagnostic on the way.
//!
//! The stages, in pipeline order (each module uses only those before it):
//!
//! ```text
//!  source ─ diag ─ syntax ─ check ─ ir ─ driver
//!  .reward text ─ parse ─▶ AST ─ check ─▶ CheckedSpec ─ lower ─▶ Program
//! ```
//!
//! Specs are checked against a [`pbrsc_schema::Schema`] alone: no stage here
//! knows that an environment exists. Pest's types stop at `syntax`.

pub mod check;
pub mod diag;
pub mod driver;
pub mod ir;
pub mod source;
pub mod syntax;

pub use check::{CheckedSpec, Clock, Shaping};
pub use driver::{CompileFailure, CompileOptions, Compiled, compile_file, compile_source};
