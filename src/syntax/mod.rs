//! The parser: pest grammar to a typed AST with spans; pest types stop here.
