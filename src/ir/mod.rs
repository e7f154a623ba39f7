//! The arena IR: lowering from the checked AST, folding, sharing, variants, and the text dump.
