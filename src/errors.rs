//! Error helpers shared by the commands and the library.

use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Once;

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

thread_local! {
    /// Set while `contain_panic` runs on this thread: its panics print nothing.
    static CONTAINED: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f`, a third-party decoder given bytes from a file, and turns a panic inside it
/// into `Err` with the panic's message, so that a damaged file is an error naming it
/// rather than the end of the process. Such a panic prints nothing; any other panic goes
/// to the hook that was installed before.
pub fn contain_panic<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !CONTAINED.with(Cell::get) {
                previous(info);
            }
        }));
    });
    let outer = CONTAINED.with(|c| c.replace(true));
    let result = catch_unwind(AssertUnwindSafe(f));
    CONTAINED.with(|c| c.set(outer));
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".into())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_contained_panic_is_an_error_with_its_message() {
        assert_eq!(contain_panic(|| 3), Ok(3));
        let err = contain_panic(|| -> u8 { panic!("offset {} beyond {}", 9, 4) }).unwrap_err();
        assert_eq!(err, "offset 9 beyond 4");
        // Nested: the outer scope stays contained after the inner one ends.
        let outer = contain_panic(|| {
            let _ = contain_panic(|| panic!("inner"));
            panic!("outer")
        });
        assert_eq!(outer.unwrap_err(), "outer");
    }
}
