//! Errors as people read them.

/// An error and its sources, as one line (`what: why: why`), for logs and reports that
/// keep a message rather than the error.
pub fn error_chain(err: &dyn std::error::Error) -> String {
    let mut text = err.to_string();
    let mut source = err.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}
