//! Diagnostics: codes, labelled spans, help lines, and their plain and colour rendering.
