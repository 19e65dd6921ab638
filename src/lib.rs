//! raypick: mesh picking and ray casting, OBJ and glTF in, hits out.
//!
//! The library under the `raypick` command. A [`scene::Scene`] is a flat list of
//! world-space triangles with provenance and attributes, loaded from OBJ or glTF;
//! [`bvh::Bvh`] accelerates the four queries (closest, any, all, count) with a
//! kernel from [`intersect`]; [`surface`] turns a hit into everything a record
//! holds; [`rays`] reads rays or makes them from cameras; [`output`] writes them.

/// `eprintln!` that ignores a closed or failing stderr instead of panicking:
/// `raypick ... 2>&1 | head` must end quietly, not abort.
#[macro_export]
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
#[macro_export]
macro_rules! note_partial {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($arg)*);
    }};
}

pub mod bvh;
pub mod cli;
pub mod commands;
pub mod crossing;
pub mod error;
pub mod generate;
pub mod intersect;
pub mod output;
pub mod random;
pub mod ray;
pub mod rays;
pub mod scene;
pub mod surface;
pub mod trace;

pub use error::{Error, Result};
