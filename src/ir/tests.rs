//! IR tests.
