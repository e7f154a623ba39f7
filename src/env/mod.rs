//! Environments: the batched-env interface the trainer drives, and the tasks behind it.

pub mod cart_pole;
pub mod vec_env;

pub use vec_env::{EnvStateError, Step, TermInfo, VecEnv};
