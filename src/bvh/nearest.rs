//! Closest-point queries: the point of the tree's triangles nearest to a query
//! point, within a largest distance.
//!
//! The walk takes children nearest first by the distance from the point to their
//! boxes, and skips a child whose box lies farther than the best triangle so far.
//! Box distances are computed in f32 on the eight child boxes of a node at once and
//! made conservative (the point's rounding to f32 and the arithmetic's are
//! covered, see [`lower_bounds`]), so a child that could hold the answer, or a tie
//! with it, is never skipped. Triangles are measured in f64 four at a time
//! ([`closest4`]). Ties go to the lowest triangle id, so the answer is the same
//! whatever the tree and whatever the order of the walk.
//!
//! Points queried one after another in coherent order (a grid, or points sorted
//! along a curve) start from the block that answered the previous point: its
//! triangles give a first bound before the walk begins, which lets it skip most
//! of the tree ([`Bvh::nearest_many`]).

use super::dispatch::Walk;
use super::node::{ChildTest, WideNode};
use super::stack::{Stack, StackEntry};
use super::tree::Bvh;
use crate::proximity::triangle::{closest4, lower_bounds4};
use glam::DVec3;

/// The closest point of the tree's triangles to a query: the squared distance,
/// the barycentrics `(u, v)` of the point on the triangle, and the triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointHit {
    pub distance2: f64,
    pub u: f64,
    pub v: f64,
    pub triangle: u32,
}

impl PointHit {
    pub fn distance(&self) -> f64 {
        self.distance2.sqrt()
    }
}

/// A node (`count == 0`) or leaf waiting on the stack, with the lower bound of
/// its squared distance.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    child: u32,
    count: u32,
    d2: f32,
}

impl StackEntry for Entry {
    const EMPTY: Entry = Entry {
        child: 0,
        count: 0,
        d2: 0.0,
    };
}

/// Shrinks a squared box distance computed in f32 below every rounding of it.
const SHRINK: f32 = 1.0 - 1.0 / (1 << 18) as f32;

/// `maxps` semantics: `a` if `a > b`, else `b` (a NaN `a` gives `b`).
#[inline(always)]
fn maxps(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// A lower bound of the squared distance from the point to each child box.
/// `q.p` is the point rounded to f32 and `q.pad` at least the rounding error of any
/// of its coordinates: each gap is shrunk by it, so it never exceeds the exact
/// gap from the exact point, and [`SHRINK`] covers the arithmetic after it.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane loops, written for the vectoriser
fn lower_bounds(node: &WideNode, q: &Query) -> [f32; 8] {
    let (p, pad) = (q.p, q.pad);
    let mut out = [0f32; 8];
    for (l, o) in out.iter_mut().enumerate() {
        let mut s = 0.0f32;
        for a in 0..3 {
            let below = node.planes[2 * a][l] - p[a] - pad;
            let above = p[a] - node.planes[2 * a + 1][l] - pad;
            let g = maxps(maxps(below, above), 0.0);
            s += g * g;
        }
        *o = s * SHRINK;
    }
    out
}

/// A query point as the f32 bounds see it: rounded, with the padding that
/// covers the rounding.
#[derive(Clone, Copy, Debug)]
struct Query {
    p: [f32; 3],
    pad: f32,
}

impl Query {
    #[inline(always)]
    fn new(p: DVec3) -> Query {
        Query {
            p: [p.x as f32, p.y as f32, p.z as f32],
            pad: p.abs().max_element() as f32 * (1.0 / (1 << 22) as f32) + f32::MIN_POSITIVE,
        }
    }
}

/// `x` rounded up to f32 (+∞ stays +∞).
#[inline(always)]
fn up(x: f64) -> f32 {
    let y = x as f32;
    if (y as f64) < x { y.next_up() } else { y }
}

/// The best candidate so far: `none` until a triangle within the largest
/// distance is found.
#[derive(Clone, Copy, Debug)]
struct Best {
    d2: f64,
    /// `d2` rounded up, what boxes are compared with.
    bound: f32,
    u: f64,
    v: f64,
    triangle: u32,
    /// The block that holds it and its lanes, for the next point's warm start.
    block: u32,
    lanes: u32,
    found: bool,
}

impl Best {
    fn new(max_d2: f64) -> Best {
        Best {
            d2: max_d2,
            bound: up(max_d2),
            u: 0.0,
            v: 0.0,
            triangle: u32::MAX,
            block: u32::MAX,
            lanes: 0,
            found: false,
        }
    }

    /// Measures the lanes of block `b` below `lanes` and keeps any that is nearer,
    /// or as near on a lower triangle id.
    #[inline(always)]
    fn block(&mut self, bvh: &Bvh, p: DVec3, b: u32, lanes: u32, q: &Query) {
        let block = &bvh.blocks[b as usize];
        let near = lower_bounds4(q.p, &block.v);
        let mut live = 0u32;
        for (lane, d) in near.iter().enumerate().take(lanes as usize) {
            live |= ((*d <= self.bound) as u32) << lane;
        }
        if live == 0 {
            return;
        }
        let c = closest4(p, &block.v);
        for lane in 0..lanes as usize {
            if live >> lane & 1 == 0 {
                continue;
            }
            let (d2, id) = (c.d2[lane], block.id[lane]);
            if d2 < self.d2 || (d2 == self.d2 && id < self.triangle) {
                *self = Best {
                    d2,
                    bound: up(d2),
                    u: c.u[lane],
                    v: c.v[lane],
                    triangle: id,
                    block: b,
                    lanes,
                    found: true,
                };
            }
        }
    }

    fn hit(&self) -> Option<PointHit> {
        self.found.then_some(PointHit {
            distance2: self.d2,
            u: self.u,
            v: self.v,
            triangle: self.triangle,
        })
    }
}

/// A batch of point queries as one walk (see [`Bvh::nearest_many`]).
struct Nearest<'a> {
    bvh: &'a Bvh,
    points: &'a [(DVec3, f64)],
    out: &'a mut [Option<PointHit>],
}

impl Walk for Nearest<'_> {
    type Output = ();

    #[inline(always)]
    unsafe fn walk<T: ChildTest>(self) {
        let bvh = self.bvh;
        let mut stack = Stack::<Entry>::new();
        // The block (and its lanes) that answered the previous point.
        let mut warm = (u32::MAX, 0);
        for (&(p, max_distance), out) in self.points.iter().zip(self.out.iter_mut()) {
            let q = Query::new(p);
            let mut best = Best::new(max_distance * max_distance);
            if warm.0 != u32::MAX {
                best.block(bvh, p, warm.0, warm.1, &q);
            }
            bvh.walk_point(p, &q, &mut best, &mut stack);
            if best.found {
                warm = (best.block, best.lanes);
            }
            *out = best.hit();
        }
    }
}

impl Bvh {
    /// The closest point of the tree's triangles to `p` within `max_distance`
    /// (inclusive; +∞ for no limit), or None when there is none.
    pub fn nearest(&self, p: DVec3, max_distance: f64) -> Option<PointHit> {
        let mut out = [None];
        self.nearest_many(&[(p, max_distance)], &mut out);
        out[0]
    }

    /// [`Bvh::nearest`] for each `(point, max_distance)`, in order, into `out` (same
    /// length). Each point starts from the triangles that answered the one before,
    /// so coherent sequences are much faster; the answers are those of one point
    /// at a time.
    pub fn nearest_many(&self, points: &[(DVec3, f64)], out: &mut [Option<PointHit>]) {
        assert_eq!(points.len(), out.len(), "one answer per point");
        if self.nodes.is_empty() {
            out.fill(None);
            return;
        }
        self.dispatch(Nearest {
            bvh: self,
            points,
            out,
        });
    }

    /// Walks the tree from the root for `p` (`q`: as the f32 bounds see it), improving `best`.
    #[inline(always)]
    fn walk_point(&self, p: DVec3, q: &Query, best: &mut Best, stack: &mut Stack<Entry>) {
        stack.clear();
        stack.make_room();
        stack.push(Entry {
            child: 0,
            count: 0,
            d2: 0.0,
        });
        while let Some(e) = stack.pop() {
            if e.d2 > best.bound {
                continue;
            }
            if e.count > 0 {
                let mut left = e.count;
                let mut b = e.child;
                while left > 0 {
                    best.block(self, p, b, left.min(4), q);
                    left = left.saturating_sub(4);
                    b += 1;
                }
                continue;
            }
            let node = &self.nodes[e.child as usize];
            let d2 = lower_bounds(node, q);
            // Leaf children within the bound are visited at once, nearest first
            // (the bound is usually tight already: it comes from the previous
            // point's answer); inner children within it go on the stack, farthest
            // first so the nearest pops first.
            let leaves = (node.valid & !node.inner) as u32;
            let mut order = [(0f32, 0usize); 8];
            let mut n = 0;
            let mut m = leaves;
            while m != 0 {
                let slot = m.trailing_zeros() as usize;
                m &= m - 1;
                if d2[slot] <= best.bound {
                    let mut k = n;
                    while k > 0 && order[k - 1].0 > d2[slot] {
                        order[k] = order[k - 1];
                        k -= 1;
                    }
                    order[k] = (d2[slot], slot);
                    n += 1;
                }
            }
            for &(d, slot) in &order[..n] {
                if d > best.bound {
                    break;
                }
                let mut left = node.count[slot] as u32;
                let mut b = node.child[slot];
                while left > 0 {
                    best.block(self, p, b, left.min(4), q);
                    left = left.saturating_sub(4);
                    b += 1;
                }
            }
            let mut n = 0;
            let mut m = (node.valid & node.inner) as u32;
            while m != 0 {
                let slot = m.trailing_zeros() as usize;
                m &= m - 1;
                if d2[slot] <= best.bound {
                    let mut k = n;
                    while k > 0 && order[k - 1].0 < d2[slot] {
                        order[k] = order[k - 1];
                        k -= 1;
                    }
                    order[k] = (d2[slot], slot);
                    n += 1;
                }
            }
            stack.make_room();
            for &(d, slot) in &order[..n] {
                stack.push(Entry {
                    child: node.child[slot],
                    count: 0,
                    d2: d,
                });
            }
        }
    }
}
