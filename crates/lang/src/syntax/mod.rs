//! The parser: pest grammar to a typed AST with spans; pest types stop here.
//!
//! [`parse`] never panics and reports every syntax error of a file: when the
//! whole file does not parse, it is cut at item boundaries (lines that start
//! with an item keyword or `setting =`) and each piece is parsed on its own,
//! so one broken term does not hide the errors of the next.

pub mod ast;
mod errors;
mod parser;
mod scan;

use crate::diag::{Code, Diagnostic};
use crate::source::{SourceId, Span};
use parser::{Builder, RewardParser, Rule};
use pest::Parser;

/// Deepest nesting of `(` and `[` the parser accepts.
pub const MAX_BRACKET_DEPTH: usize = 64;
/// Deepest expression tree the parser builds (operations inside operations).
pub const MAX_EXPR_DEPTH: u32 = 256;

/// Where parse diagnostics collect.
pub type Sink = Vec<Diagnostic>;

/// Parses one file. The AST holds every item that parsed; the diagnostics
/// say what did not.
pub fn parse(source: SourceId, text: &str) -> (ast::File, Vec<Diagnostic>) {
    let mut diagnostics = Vec::new();
    let mut items = Vec::new();
    let mut broken = Vec::new();
    if parse_chunk(source, text, text, 0, &mut items, &mut diagnostics).is_err() {
        // Recover: parse item by item, keeping what parses.
        items.clear();
        diagnostics.clear();
        let bounds = item_starts(text);
        for (i, &start) in bounds.iter().enumerate() {
            let end = bounds.get(i + 1).copied().unwrap_or(text.len());
            let chunk = &text[start..end];
            if parse_chunk(source, text, chunk, start, &mut items, &mut diagnostics).is_err() {
                broken.extend(broken_item(source, chunk, start));
            }
        }
    }
    (ast::File { items, broken }, diagnostics)
}

/// Parses `text` (which starts at byte `offset` of the file `file`) as a
/// sequence of items. Errors are pushed to `diagnostics` and also returned as `Err`.
fn parse_chunk(
    source: SourceId,
    file: &str,
    text: &str,
    offset: usize,
    items: &mut Vec<ast::Item>,
    diagnostics: &mut Vec<Diagnostic>,
) -> Result<(), ()> {
    if let Some(at) = too_deep_bracket(text) {
        let span = Span::new(source, offset + at, offset + at + 1);
        diagnostics.push(
            Diagnostic::new(Code::TooDeep, "brackets are nested too deeply")
                .label(
                    span,
                    format!("more than {MAX_BRACKET_DEPTH} open brackets here"),
                )
                .help("split the expression into named parts with `let`"),
        );
        return Err(());
    }
    match RewardParser::parse(Rule::chunk, text) {
        Ok(mut pairs) => {
            let chunk = pairs.next().expect("a chunk pair");
            let mut builder = Builder {
                source,
                offset,
                sink: diagnostics,
            };
            // Errors found while building (numbers, depth) are local to
            // their expression and need no recovery.
            builder.items(chunk, items);
            Ok(())
        }
        Err(error) => {
            diagnostics.push(errors::from_pest(source, file, text, offset, &error));
            Err(())
        }
    }
}

/// The byte offset of the first bracket that opens past [`MAX_BRACKET_DEPTH`],
/// outside comments and strings.
fn too_deep_bracket(text: &str) -> Option<usize> {
    let mut depth = 0usize;
    for (i, c) in scan::brackets(text) {
        if scan::opens(c) {
            depth += 1;
            if depth > MAX_BRACKET_DEPTH {
                return Some(i);
            }
        } else {
            depth = depth.saturating_sub(1);
        }
    }
    None
}

/// The keyword (and a `let`'s name) of a chunk that did not parse.
fn broken_item(source: SourceId, chunk: &str, offset: usize) -> Option<ast::Broken> {
    let mut at = 0;
    for line in chunk.split_inclusive(['\n', '\r']) {
        let trimmed = line.trim_start();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            at += line.len();
            continue;
        }
        break;
    }
    let rest = &chunk[at..];
    let rest_trimmed = rest.trim_start();
    let word_at = at + (rest.len() - rest_trimmed.len());
    let word_len = rest_trimmed
        .find(|c: char| !is_word_char(c))
        .unwrap_or(rest_trimmed.len());
    let keyword = rest_trimmed[..word_len].to_string();
    if keyword.is_empty() {
        return None;
    }
    let after = &rest_trimmed[word_len..];
    let name_text = after.trim_start();
    let name_at = word_at + word_len + (after.len() - name_text.len());
    let name_len = name_text
        .find(|c: char| !is_word_char(c))
        .unwrap_or(name_text.len());
    let name = (keyword == "let" && name_len > 0).then(|| ast::Ident {
        name: name_text[..name_len].to_string(),
        span: Span::new(source, offset + name_at, offset + name_at + name_len),
    });
    Some(ast::Broken { keyword, name })
}

const ITEM_KEYWORDS: &[&str] = &[
    "env",
    "include",
    "let",
    "state",
    "fn",
    "reward",
    "potential",
    "shape",
    "curriculum",
];

fn is_word_char(c: char) -> bool {
    !c.is_whitespace() && !"#\"()[],.+-*/^<>=!≤≥≠".contains(c)
}

/// Byte offsets where items may start: offset 0, and every line whose first
/// word is an item keyword or is followed by a lone `=` (a setting). Only used
/// to recover after an error, so the heuristic never affects a valid file.
fn item_starts(text: &str) -> Vec<usize> {
    let mut starts = vec![0];
    let mut line_start = 0;
    for line in text.split_inclusive(['\n', '\r']) {
        let trimmed = line.trim_start();
        let at = line_start + (line.len() - trimmed.len());
        let word_len = trimmed
            .find(|c: char| !is_word_char(c))
            .unwrap_or(trimmed.len());
        let word = &trimmed[..word_len];
        let rest = trimmed[word_len..].trim_start();
        let is_item = !word.is_empty()
            && (ITEM_KEYWORDS.contains(&word)
                || (rest.starts_with('=') && !rest.starts_with("==")));
        if is_item && at > 0 {
            starts.push(at);
        }
        line_start += line.len();
    }
    starts
}

#[cfg(test)]
mod tests;
