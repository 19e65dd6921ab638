//! Messages on stderr that never fail the run: `raypick ... 2>&1 | head` must
//! end quietly, not abort, when stderr closes.

/// `eprintln!` that ignores a closed or failing stderr.
macro_rules! note {
    () => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr());
    }};
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// [`note!`] without the newline (progress lines).
macro_rules! note_partial {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($arg)*);
    }};
}
