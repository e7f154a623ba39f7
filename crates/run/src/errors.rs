//! How an error is told in one line: its message, then each of its causes.
//!
//! Library errors are typed (thiserror) and keep their causes as sources
//! rather than in their messages, so that a caller can add context without
//! repeating it; whoever turns one into text for a person uses [`chain`].

use std::error::Error;

/// `error: cause: cause of the cause`, as one line.
pub fn chain(error: &dyn Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        // A cause the message already says is not said again.
        let part = cause.to_string();
        if !text.contains(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
        source = cause.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("cannot read config.toml")]
    struct Outer(#[source] std::io::Error);

    #[test]
    fn a_chain_joins_every_cause() {
        let inner = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        assert_eq!(
            chain(&Outer(inner)),
            "cannot read config.toml: no such file"
        );
    }

    #[derive(Debug, thiserror::Error)]
    #[error("cannot read config.toml: {0}")]
    struct Repeats(#[source] std::io::Error);

    #[test]
    fn a_cause_the_message_already_says_is_not_said_again() {
        let inner = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        assert_eq!(
            chain(&Repeats(inner)),
            "cannot read config.toml: no such file"
        );
    }
}
