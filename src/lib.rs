//! pbrsc: reward specs compiled to batched evaluators, a humanoid locomotion
//! environment that runs them, and a PPO trainer that learns from them.
//!
//! The modules, in pipeline order; dependencies flow down this list only:
//!
//! ```text
//!  language   source ─ diag ─ syntax ─ schema ─ check ─ ir ─ eval ─ driver
//!               .reward text ─ parse ─▶ AST ─ check ─▶ CheckedSpec ─ lower ─▶ Program ─▶ Evaluator
//!  RL         env (URDF ─▶ physics ─▶ HumanoidEnv; SpecEnv = env + Evaluator, a VecEnv)
//!             train (PPO on any VecEnv) ─ run (run folders: train, resume, play)
//!  outputs    plot (figures from runs and playbacks) ─ study (bench, sweep, reports)
//!             onnx (policies for other runtimes) ─ python (rewards as NumPy/PyTorch modules)
//! ```
//!
//! The `pbrsc` binary (`src/main.rs`, `src/cli/`) parses the command line and
//! calls into these. See ARCHITECTURE.md for the code map and the invariants.

/// The git commit this pbrsc was built from: 12 hex digits, with
/// `-modified` when its sources differed from that commit (`unknown`
/// outside a checkout).
pub const COMMIT: &str = env!("PBRSC_COMMIT");

/// What `pbrsc --version` prints after the name: the release and [`COMMIT`],
/// so that a binary says which sources it was built from.
pub const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("PBRSC_COMMIT"), ")");

#[cfg(test)]
mod commit_tests {
    #[test]
    fn the_commit_is_a_short_hash_marked_when_modified_or_unknown() {
        let hash = super::COMMIT
            .strip_suffix("-modified")
            .unwrap_or(super::COMMIT);
        let short_hash = hash.len() == 12 && hash.bytes().all(|b| b.is_ascii_hexdigit());
        assert!(
            short_hash || super::COMMIT == "unknown",
            "PBRSC_COMMIT is `{}`",
            super::COMMIT
        );
    }
}

// Lets test helpers shared with the integration tests (which name the crate
// `pbrsc`) compile inside the crate's own unit tests too.
#[cfg(test)]
extern crate self as pbrsc;

// Language: from `.reward` text to a batched evaluator.
mod check;
pub mod diag;
pub mod driver;
pub mod eval;
pub mod ir;
pub mod schema;
mod source;
mod syntax;

// RL: the environment, the trainer, run folders.
pub mod env;
pub mod run;
pub mod train;

// Into the field's tools: the policy network as ONNX (a run's export uses
// it), a compiled reward as a Python module.
pub mod onnx;
pub mod python;

// Outputs: figures and studies.
pub mod plot;
pub mod study;

// Shared by all layers.
pub mod errors;
pub mod fsutil;

pub use check::{CheckedSpec, Shaping};
pub use driver::{CompileFailure, CompileOptions, Compiled, compile_file, compile_source};
