//! Where a run's messages go: stderr at once, or, while a fleet's file is
//! calibrated ([`captured`]), that file's own buffer, printed as one block
//! and kept in its `.log`, so that files calibrated in parallel do not
//! interleave their lines.

use std::cell::RefCell;

thread_local! {
    static BUFFER: RefCell<Option<Vec<String>>> = const { RefCell::new(None) };
}

/// One line for the user (see [`say!`](crate::say!)).
pub fn line(text: String) {
    let text = BUFFER.with_borrow_mut(|b| match b {
        Some(lines) => {
            lines.push(text);
            None
        }
        None => Some(text),
    });
    if let Some(text) = text {
        eprintln!("{text}");
    }
}

/// True while this thread's lines go to a buffer (no progress bar then).
pub fn capturing() -> bool {
    BUFFER.with_borrow(Option::is_some)
}

/// Runs `f` with this thread's lines going to a buffer of their own, and
/// returns them. Nests: a job that rayon runs on this thread while `f`
/// waits has its own buffer, and `f`'s is restored after it.
pub fn captured<T>(f: impl FnOnce() -> T) -> (T, Vec<String>) {
    let outer = BUFFER.with_borrow_mut(|b| b.replace(Vec::new()));
    let out = f();
    let lines = BUFFER.with_borrow_mut(|b| std::mem::replace(b, outer));
    (out, lines.unwrap_or_default())
}

/// `eprintln!` for the user's messages, through [`line`].
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::say::line(format!($($arg)*))
    };
}
