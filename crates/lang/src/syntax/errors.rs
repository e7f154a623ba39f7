//! Turning pest's parse errors into diagnostics a person can act on.
//!
//! pest reports the rules it tried at the furthest position it reached; this
//! file names them in words ("expected an expression, found `)`"), points at
//! the offending token and adds a hint for the common mistakes.

use super::parser::Rule;
use crate::diag::{Code, Diagnostic};
use crate::source::{SourceId, Span};
use pest::error::{Error, ErrorVariant, InputLocation};

/// The words that open an expression's parts; with the items' keywords
/// (`super::ITEM_KEYWORDS`), every word the grammar reserves.
pub(super) const EXPRESSION_KEYWORDS: &[&str] =
    &["if", "then", "else", "and", "or", "not", "except"];

fn is_keyword(word: &str) -> bool {
    super::ITEM_KEYWORDS.contains(&word) || EXPRESSION_KEYWORDS.contains(&word)
}

/// What pest wanted, in words, in a stable order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Expected {
    Expression,
    Operator,
    Name,
    Weight,
    FormWeight,
    Index,
    Path,
    SettingValue,
    Except,
    Item,
    End,
    Token(&'static str),
}

impl Expected {
    fn words(self) -> String {
        match self {
            Expected::Expression => "an expression".into(),
            Expected::Operator => "an operator".into(),
            Expected::Name => "a name".into(),
            Expected::Weight => "a weight".into(),
            Expected::FormWeight => "a form and its weight (`direct 5.0`)".into(),
            Expected::Index => "an index (a number, a range `a..b`, or a joint name)".into(),
            Expected::Path => "a quoted file name".into(),
            Expected::SettingValue => "a value (a number or a word)".into(),
            Expected::Except => "`except`".into(),
            Expected::Item => {
                "a new item (`let`, `state`, `fn`, `reward`, `potential`, `shape`, ...)".into()
            }
            Expected::End => "the end of the file".into(),
            Expected::Token(t) => t.to_string(),
        }
    }
}

fn classify(rule: Rule) -> Expected {
    use Rule::*;
    match rule {
        expr | operand | number | quantity | call | vector | paren_expr | neg | not | kw_not
        | kw_if => Expected::Expression,
        unit => Expected::Token("a unit (m, s, kg, N, rad)"),
        add | sub | mul | div | pow | le | ge | ne | eq | lt | gt | and | or | kw_and | kw_or
        | kw_then | kw_else | member | index => Expected::Operator,
        name | word => Expected::Name,
        weight | weight_value | signed_number => Expected::Weight,
        weight_forms | form_weight => Expected::FormWeight,
        int | index_range | joint_ref => Expected::Index,
        string | string_inner => Expected::Path,
        setting_value => Expected::SettingValue,
        except_list | kw_except => Expected::Except,
        env_decl | include_decl | let_decl | state_decl | fn_decl | term_decl | setting
        | term_kind | kw_env | kw_include | kw_let | kw_state | kw_fn | kw_reward
        | kw_potential | kw_shape | chunk | keyword => Expected::Item,
        params => Expected::Token("parameters `(a, b)`"),
        EOI => Expected::End,
        _ => Expected::Token("a token"),
    }
}

/// The token at `at`, for "found ..." (a word, a two-character operator, or one character).
fn token_at(text: &str, at: usize) -> Option<&str> {
    let rest = text.get(at..)?;
    let first = rest.chars().next()?;
    let len = if first.is_alphanumeric() || first == '_' {
        rest.find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len())
    } else if ["**", "=>", "->", "&&", "||", ".."]
        .iter()
        .any(|op| rest.starts_with(op))
    {
        2
    } else {
        first.len_utf8()
    };
    Some(&rest[..len])
}

/// A found token as the message shows it: in backticks, or, when it is a
/// character that shows as nothing (a byte-order mark, a NUL, a control or
/// format character), by its code point and what it is.
fn shown(token: &str) -> String {
    let mut chars = token.chars();
    let (Some(c), None) = (chars.next(), chars.next()) else {
        return format!("`{token}`");
    };
    let what = match c {
        '\u{feff}' => "a byte-order mark; save the file as UTF-8 without one",
        '\0' => "a NUL byte",
        _ if c.is_control() => "a control character",
        '\u{200b}'..='\u{200f}' | '\u{2028}'..='\u{202e}' | '\u{2060}'..='\u{2064}' => {
            "an invisible character"
        }
        '\u{a0}' => "a no-break space",
        _ => return format!("`{token}`"),
    };
    format!("U+{:04X} ({what})", c as u32)
}

fn join_words(items: &[Expected]) -> String {
    let words: Vec<String> = items.iter().map(|e| e.words()).collect();
    match words.len() {
        0 => "something else".into(),
        1 => words[0].clone(),
        n => format!("{} or {}", words[..n - 1].join(", "), words[n - 1]),
    }
}

fn hint(expected: &[Expected], found: Option<&str>) -> Option<String> {
    let found = found?;
    if is_keyword(found) && expected.contains(&Expected::Name) {
        return Some(format!(
            "`{found}` is a keyword and cannot be used as a name"
        ));
    }
    match found {
        "**" => Some("write powers as `x^2`".into()),
        "=" if expected.contains(&Expected::Operator) => {
            Some("compare with `==`; name a value with `let NAME = ...`".into())
        }
        "&&" | "||" => Some("write logic as `and`, `or`, `not`".into()),
        _ if expected.contains(&Expected::Weight) => Some(
            "a term reads `reward NAME WEIGHT EXPRESSION`, e.g. `reward alive 1.0 1`; \
             wrap a computed weight in parentheses"
                .into(),
        ),
        _ => None,
    }
}

/// What pest tried, in words, once each and in a stable order.
fn expected_words(positives: &[Rule]) -> Vec<Expected> {
    let mut expected: Vec<Expected> = positives.iter().map(|&r| classify(r)).collect();
    expected.sort();
    expected.dedup();
    // A name in expression position is part of "an expression".
    if expected.contains(&Expected::Expression) {
        expected.retain(|e| *e != Expected::Name);
    }
    expected
}

/// The innermost bracket of `text` that is still open at its end, if any.
fn unclosed_bracket(text: &str) -> Option<(usize, char)> {
    let mut open = Vec::new();
    for (i, c) in super::scan::brackets(text) {
        if super::scan::opens(c) {
            open.push((i, c));
        } else {
            open.pop();
        }
    }
    open.pop()
}

/// `chunk` is the text pest was given, starting at byte `offset` of `file`.
pub(super) fn from_pest(
    source: SourceId,
    file: &str,
    chunk: &str,
    offset: usize,
    error: &Error<Rule>,
) -> Diagnostic {
    let at = match error.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    // Past the end of the chunk is the next item of the file (or its end).
    let found = token_at(file, offset + at);
    let span = Span::new(source, offset + at, offset + at + found.map_or(0, str::len));
    let at_chunk_end = chunk.get(at..).is_none_or(|rest| rest.trim().is_empty());
    if at_chunk_end && let Some((open_at, bracket)) = unclosed_bracket(chunk) {
        let close = if bracket == '(' { ')' } else { ']' };
        return Diagnostic::new(Code::Syntax, format!("this `{bracket}` is never closed"))
            .label(
                Span::new(source, offset + open_at, offset + open_at + 1),
                "opened here",
            )
            .label(span, format!("expected `{close}` before this"))
            .help(format!("add the missing `{close}`"));
    }
    let after_star = at > 0 && chunk.as_bytes()[at - 1] == b'*' && found == Some("*");
    let expected = match &error.variant {
        ErrorVariant::ParsingError { positives, .. } => expected_words(positives),
        ErrorVariant::CustomError { message } => {
            // pest's own limits ("stack limit reached") end up here.
            return Diagnostic::new(Code::TooDeep, format!("the parser gave up: {message}"))
                .label(span, "here")
                .help("split the expression into named parts with `let`");
        }
    };
    let found_words = match found {
        Some(token) => shown(token),
        None => "the end of the file".into(),
    };
    let message = format!("expected {}, found {found_words}", join_words(&expected));
    let label = if found.is_some() {
        "unexpected here"
    } else {
        "the file ends here"
    };
    let help = if after_star {
        Some("write powers as `x^2`".to_string())
    } else {
        hint(&expected, found)
    };
    Diagnostic::new(Code::Syntax, message)
        .label(span, label)
        .maybe_help(help)
}
