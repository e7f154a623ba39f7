//! Helpers shared by the integration tests.

pub mod batch;
pub mod binary;
pub mod files;
pub mod python;
pub mod scratch;
pub mod trainer;
