//! What a walk does at a leaf: the leaf's triangles tested four at a time, and the
//! hits turned into the query's answer.
//!
//! Every walk (single ray, lockstep stream, packet) visits leaves through
//! [`LeafVisit`], so a ray's answer is built by the same code whichever walk
//! carried it: `closest` keeps the nearest accepted hit (ties to the lowest
//! triangle id) and shrinks `tmax` to it; `any` stops at the first accepted hit.

use super::tree::{Bvh, Hit, hit};
use crate::intersect::{Kernel, TriangleHit};

/// A leaf child: its first block and its number of triangles (in consecutive
/// blocks, four per block; the last block's spare lanes are padding).
#[derive(Clone, Copy, Debug)]
pub(super) struct Leaf {
    pub first: u32,
    pub count: u32,
}

impl Bvh {
    /// Calls `hit(id, h, tmax)` for every triangle of `leaf` the kernel hits within
    /// `[tmin, *tmax]`, in lane order; `hit` may shrink `tmax` (later blocks are
    /// tested against the new value) and returns false to stop.
    #[inline(always)]
    pub(super) fn leaf_hits<K: Kernel>(
        &self,
        p: &K::Prepared,
        leaf: Leaf,
        tmin: f32,
        tmax: &mut f32,
        mut hit: impl FnMut(u32, TriangleHit, &mut f32) -> bool,
    ) -> bool {
        let mut left = leaf.count;
        let mut b = leaf.first as usize;
        while left > 0 {
            let lanes = if left >= 4 { 0xf } else { (1 << left) - 1 };
            let block = &self.blocks[b];
            let hits = K::intersect_block(p, block, lanes, tmin, *tmax);
            let mut m = hits.mask;
            while m != 0 {
                let lane = m.trailing_zeros() as usize;
                m &= m - 1;
                let h = TriangleHit {
                    t: hits.t[lane],
                    u: hits.u[lane],
                    v: hits.v[lane],
                };
                if !hit(block.id[lane], h, tmax) {
                    return false;
                }
            }
            left = left.saturating_sub(4);
            b += 1;
        }
        true
    }
}

/// One ray's leaf visits for `closest` or `any`: its prepared kernel data, its
/// `tmin`, the caller's filter on triangle ids, and the answer so far.
pub(super) struct LeafVisit<'a, K: Kernel, A> {
    pub prepared: &'a K::Prepared,
    pub tmin: f32,
    pub accept: &'a A,
    pub hit: &'a mut Option<Hit>,
}

impl<K: Kernel, A: Fn(u32) -> bool> LeafVisit<'_, K, A> {
    /// Visits `leaf` for `any` (`ANY`) or a closest-hit query; false stops the walk.
    #[inline(always)]
    pub(super) fn visit<const ANY: bool>(&mut self, bvh: &Bvh, leaf: Leaf, tmax: &mut f32) -> bool {
        if ANY {
            self.any(bvh, leaf, tmax)
        } else {
            self.closest(bvh, leaf, tmax)
        }
    }

    /// The closest-hit visit: keeps the accepted hit that is nearer than the one
    /// so far, or as near on a lower triangle id, and shrinks `tmax` to it.
    #[inline(always)]
    fn closest(&mut self, bvh: &Bvh, leaf: Leaf, tmax: &mut f32) -> bool {
        let (accept, best) = (self.accept, &mut *self.hit);
        bvh.leaf_hits::<K>(self.prepared, leaf, self.tmin, tmax, |id, h, tmax| {
            if accept(id) && best.is_none_or(|b| h.t < b.t || (h.t == b.t && id < b.triangle)) {
                *best = Some(hit(h, id));
                *tmax = h.t;
            }
            true
        })
    }

    /// The `any` visit: the first accepted hit becomes the answer and stops the
    /// walk (returns false).
    #[inline(always)]
    fn any(&mut self, bvh: &Bvh, leaf: Leaf, tmax: &mut f32) -> bool {
        let (accept, found) = (self.accept, &mut *self.hit);
        bvh.leaf_hits::<K>(self.prepared, leaf, self.tmin, tmax, |id, h, _| {
            if accept(id) {
                *found = Some(hit(h, id));
                return false;
            }
            true
        })
    }
}
