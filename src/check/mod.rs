//! Checking: names against the env's signal schema, shapes, arity and term kinds.
