//! Helpers shared by the integration tests.

pub mod binary;
pub mod scratch;
pub mod trainer;
