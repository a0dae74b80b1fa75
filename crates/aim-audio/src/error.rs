//! The crate's one error type: a message of one line a user can act on.
use std::fmt;

/// An audio error with a one-line message.
#[derive(Debug, Clone, PartialEq)]
pub struct AudioError(pub String);

impl fmt::Display for AudioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for AudioError {}
