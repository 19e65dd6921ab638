//! The ray queries: closest, any, all and count, answered by a [`Tracer`].
//!
//! Every command and every library caller asks its question through this layer:
//! [`Query`] says which question, [`Cull`] which sides count, and [`Traced`] is the
//! answer for one ray. The counting rule for `count` lives in [`crossing`].
//! Questions asked of points (closest point, signed distance, inside, winding
//! number) are answered by [`Points`] ([`point`]).

pub mod crossing;
pub mod point;
mod tracer;

pub use point::{PointAnswer, PointQuery, Points, Sign, WindingAccuracy};
pub use tracer::Tracer;

use crate::bvh::Hit;

/// The question a run asks of every ray, which also decides the record shape.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Query {
    /// The nearest hit.
    #[default]
    Closest,
    /// Some hit (the first found): an occlusion test.
    Any,
    /// Every hit, sorted by t, one per triangle.
    All,
    /// The number of surface crossings.
    Count,
}

/// Which side's hits are dropped (`--cull none|back|front`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Cull {
    #[default]
    None,
    Back,
    Front,
}

/// The answer to one query for one ray.
#[derive(Clone, Debug, PartialEq)]
pub enum Traced {
    /// closest / any: at most one hit.
    One(Option<Hit>),
    /// all: every hit, sorted by t.
    All(Vec<Hit>),
    Count(u32),
}
