//! The one scanner of brackets outside comments and strings, for the checks made before and after pest.
//!
//! The grammar (`grammar/reward.pest`) defines comments (`#` to the end of
//! the line, which ends at LF or CR) and strings (`"..."` on one line); this scanner follows the same
//! two rules, so the nesting limit checked before parsing and the unclosed
//! bracket named after a parse error agree with what pest saw.

/// Every `(`, `)`, `[` and `]` of `text` outside comments and strings, with its byte offset.
pub(super) fn brackets(text: &str) -> impl Iterator<Item = (usize, char)> + '_ {
    let mut in_comment = false;
    let mut in_string = false;
    text.char_indices().filter(move |&(_, c)| {
        match c {
            // A line ends at LF or a lone CR (classic Mac files), as in the grammar.
            '\n' | '\r' => {
                in_comment = false;
                in_string = false;
            }
            _ if in_comment => {}
            '"' => in_string = !in_string,
            _ if in_string => {}
            '#' => in_comment = true,
            '(' | ')' | '[' | ']' => return true,
            _ => {}
        }
        false
    })
}

/// Whether a bracket opens (`(`, `[`) rather than closes.
pub(super) fn opens(c: char) -> bool {
    matches!(c, '(' | '[')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comments_and_strings_hide_brackets() {
        let text = "f(a) # (x\ninclude \"[q\" [b]";
        let found: Vec<(usize, char)> = brackets(text).collect();
        let offsets: Vec<usize> = found.iter().map(|&(i, _)| i).collect();
        assert_eq!(offsets, [1, 3, 23, 25]);
        assert!(opens('(') && opens('[') && !opens(')'));
    }
}
