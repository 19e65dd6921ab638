//! Sources: what every input of items (rays, query points) has in common.
//!
//! Every command that reads items from a file or a pipe reads them a chunk at a
//! time, in input order, so it holds one chunk however many items come in. The
//! [`Source`] trait is that contract, whatever the item; [`ahead::ReadAhead`] reads
//! any source on a thread of its own, a bounded number of chunks ahead. The item
//! types and their formats live with their layers: [`crate::rays`] for rays
//! ([`crate::rays::RaySource`]), [`crate::points`] for query points
//! ([`crate::points::PointSource`]).

pub mod ahead;

use crate::Error;

/// Anything that yields items (rays, points) in input order, a chunk at a time.
pub trait Source<T>: Send {
    /// Appends up to `max` items to `out`; returns false once the input is exhausted
    /// and nothing was appended. Errors here are fatal (I/O, a bad header).
    fn next_chunk(&mut self, max: usize, out: &mut Vec<T>) -> Result<bool, Error>;

    /// The name used in messages (`rays.csv`, `<stdin>`).
    fn name(&self) -> &str;

    /// Whether the items carry user ids, when the source knows it for the whole
    /// input once its first chunk is read (CSV: the header has an `id` column);
    /// `None` when only the items themselves tell (JSON).
    fn carries_ids(&self) -> Option<bool> {
        None
    }
}

/// A boxed source is a source, so a `Box<dyn RaySource>` goes wherever a
/// `Source<InputRay>` does.
impl<T, S: Source<T> + ?Sized> Source<T> for Box<S> {
    fn next_chunk(&mut self, max: usize, out: &mut Vec<T>) -> Result<bool, Error> {
        (**self).next_chunk(max, out)
    }

    fn name(&self) -> &str {
        (**self).name()
    }

    fn carries_ids(&self) -> Option<bool> {
        (**self).carries_ids()
    }
}
