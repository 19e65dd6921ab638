//! The one place a walk is bound to a child-test implementation.
//!
//! A walk is written once, generic over [`ChildTest`], as a [`Walk`];
//! [`Bvh::dispatch`] runs it with the test of [`Bvh::simd_path`]. The AVX2 test
//! runs inside one `#[target_feature]` function, so the walk's loop, and every
//! `#[inline(always)]` function it calls, is compiled for AVX2 and the
//! bit-manipulation instructions that come with it; anything a walk calls that is
//! not inlined there runs without them.

use super::node::{self, ChildTest, SimdPath};
use super::tree::Bvh;

/// A traversal written against any child test; [`Bvh::dispatch`] picks the test.
/// Implementations mark `walk` `#[inline(always)]`, so it is compiled into the
/// caller's instruction set.
pub(super) trait Walk {
    type Output;

    /// Runs the walk with the child test `T`.
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    unsafe fn walk<T: ChildTest>(self) -> Self::Output;
}

impl Bvh {
    /// Runs `walk` with the child test of [`Bvh::simd_path`].
    #[inline(always)]
    pub(super) fn dispatch<W: Walk>(&self, walk: W) -> W::Output {
        match self.path {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `path` is Avx2 only when `SimdPath::available` found AVX2 and
            // the bit-manipulation features (`build`, `set_simd_path`).
            SimdPath::Avx2 => unsafe { avx2(walk) },
            // SAFETY: the scalar test needs no CPU feature.
            _ => unsafe { walk.walk::<node::Scalar>() },
        }
    }
}

/// `walk` with the AVX2 child test, compiled for the features
/// [`SimdPath::available`] checks.
///
/// # Safety
/// The CPU must have those features.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
unsafe fn avx2<W: Walk>(walk: W) -> W::Output {
    // SAFETY: this function is compiled for and only called on CPUs with
    // `SimdPath::Avx2`'s features.
    unsafe { walk.walk::<node::Avx2>() }
}
