//! Environments: the batched-env interface the trainer drives, and the tasks behind it.

pub mod cart_pole;
pub(crate) mod vec_env;

pub use vec_env::{EnvStateError, Step, TermInfo, VecEnv};

// The humanoid: URDF -> robot model -> rapier worlds -> the locomotion task.
mod error;
pub mod humanoid;
pub mod sim;
pub mod urdf;

pub use error::EnvError;
pub use humanoid::{HumanoidConfig, HumanoidEnv};

// The humanoid with a compiled reward spec: what `pbrsc train` drives.
pub mod spec_env;

pub use spec_env::SpecEnv;
