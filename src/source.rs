//! Source files and spans: byte offsets and their line/column lookup.
