//! Ray-triangle kernels: the seed document's method and the watertight production
//! kernel, behind one signature.
//!
//! A kernel answers one question: does this ray hit this triangle inside
//! `[tmin, tmax]` (both ends included), and if so at which `t` and barycentrics
//! `(u, v)`, where the hit is `(1-u-v)·A + u·B + v·C`. `t` is in units of the
//! direction's length; callers pass unit directions, so `t` is a distance. Both
//! kernels report hits on either side (culling is the caller's choice), and both
//! return `None`, never NaN, for degenerate triangles and parallel rays.
//! Per-ray set-up (the watertight shear, for example) is done once in
//! [`Kernel::prepare`] and reused for every triangle the BVH offers.

pub mod block;
pub mod seed;
pub mod watertight;

use glam::Vec3;

/// A hit on one triangle: distance and barycentrics of B and C.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
}

/// One ray-triangle test, with per-ray state computed once.
pub trait Kernel: Sync + Send + Copy {
    type Prepared: Copy + Send + Sync;
    fn prepare(&self, origin: Vec3, direction: Vec3) -> Self::Prepared;
    fn intersect(p: &Self::Prepared, tri: &[Vec3; 3], tmin: f32, tmax: f32) -> Option<TriangleHit>;

    /// The lanes of `block` in `lanes` (bit i: lane i) against the ray, all with the
    /// same `[tmin, tmax]`. Must answer exactly what [`Kernel::intersect`] answers
    /// lane by lane, which is what this default does.
    #[inline(always)]
    fn intersect_block(
        p: &Self::Prepared,
        block: &TriBlock,
        lanes: u32,
        tmin: f32,
        tmax: f32,
    ) -> BlockHits {
        let mut out = BlockHits::default();
        for lane in 0..4 {
            if lanes & (1 << lane) != 0
                && let Some(h) = Self::intersect(p, &block.triangle(lane), tmin, tmax)
            {
                out.set(lane, h);
            }
        }
        out
    }
}

/// `--kernel seed|watertight`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KernelKind {
    /// Woop, Benthin, Wald 2013: no ray slips through a shared edge or vertex.
    #[default]
    Watertight,
    /// The seed document's method: ray-plane intersection, then barycentrics.
    Seed,
}

pub use block::{BlockHits, TriBlock};
pub use seed::Seed;
pub use watertight::Watertight;
