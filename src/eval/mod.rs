//! The batched evaluator: a compiled program run over columns of N envs, with per-env state.
