//! Triangulation of one polygon (an OBJ face) into triangles on its own corners.
//!
//! OBJ faces may have any number of corners, and real exporters (CAD, DCC tools) write
//! concave ones: L and U outlines, stars, and "keyhole" rings whose outline runs round
//! the outer loop, in along a bridge, round the hole the other way and back out along
//! the bridge, visiting two positions twice. A fan from the first corner covers the
//! hole of such a face, so raypick triangulates faces here.
//!
//! # Contract
//!
//! [`triangulate`] appends triangles to `out` as index triples into the polygon's
//! corners (0-based, in the order given):
//!
//! - `n` corners give exactly `n - 2` triangles (none for `n < 3`), so a face's
//!   triangles can all carry its face id and their corners map back to the face's
//!   `vt`/`vn`/colour corners.
//! - When the fan from the first corner, `(0,1,2), (0,2,3), ...`, is already a correct
//!   triangulation, it is what comes out, in that order. That is every convex polygon
//!   (collinear corners and repeated neighbours included) and any polygon whose first
//!   corner sees all the others, so triangles and convex quads and n-gons keep their
//!   triangle numbering.
//! - Otherwise the polygon is projected onto its best-fit plane (the plane through the
//!   first corner perpendicular to Newell's normal) and ear-clipped there. For a
//!   polygon whose projection is simple or only touches itself (repeated positions,
//!   keyhole bridges, corners lying on other edges, collinear runs, zero-width spikes),
//!   the triangles cover it exactly: each has non-negative area in the projection
//!   (counter-clockwise about Newell's normal, the polygon's own orientation, so front
//!   and back stay as the face had them), none overlaps another, and their areas sum
//!   to the polygon's (the rare exception, see Method, is reported as
//!   [`Method::Forced`]). Triangles of zero area may come out (a collinear corner cut
//!   off, a bridge closed up); the scene flags them as never hit.
//! - It never panics and never loops: each step either cuts a corner off or moves on,
//!   a full round without a cut relaxes the rules (see below), and the work is capped
//!   at [`BUDGET_BASE`] + [`BUDGET_PER_CORNER`] units per corner (a unit is a queue
//!   entry, tree node or corner looked at: tens of nanoseconds), so the time is
//!   linear in the corners however hostile they are. 100,000 random corners give up
//!   after about 0.4 s in a release build; a 100,000-corner keyhole ring or star
//!   uses under a third of its budget (about 0.1 s).
//!
//! # Method
//!
//! The fan is checked first, in 3D and linear time. Ear clipping keeps the outline as
//! a doubly linked ring and a queue of corners to try; a convex corner is cut off
//! when no edge of the outline enters its triangle, found with a k-d tree over the
//! corners and their edges (a box per subtree, counts of corners not yet cut off).
//! Orientation tests run in f64 with a tolerance of a few ulps of the polygon's
//! extent squared. A weakly simple outline can still leave no ear on its ring (a hole
//! sharing a corner and an edge with the outer boundary); then the rules relax as for
//! self-crossing ones.
//!
//! # Degenerate input
//!
//! - Fewer than 3 corners: nothing (the OBJ loader counts such faces as points and
//!   lines). Exactly 3: `(0,1,2)`.
//! - A non-finite coordinate (NaN, infinity): the fan. The polygon has no plane; the
//!   triangles touching the bad corner can never be hit anyway.
//! - Zero area (Newell's normal is zero: every corner at one point, all corners on a
//!   line, or a self-crossing outline whose lobes cancel exactly): the fan, all of it
//!   zero-area or without a defined orientation.
//! - Collinear corners and repeated positions in a polygon that needs ear clipping:
//!   a corner straight between its neighbours is kept as a corner of later triangles
//!   where possible; a corner repeating its neighbour, or the tip of a zero-width
//!   spike, is cut off at once as a zero-area triangle (this changes no area).
//! - Non-planar polygons: triangulated in the projection onto the best-fit plane;
//!   "exactly covered" holds in that projection.
//! - Self-crossing polygons (edges crossing away from corners, such as a bow tie)
//!   cannot be covered exactly by triangles on their corners. When no ear is left,
//!   the rules relax in steps: collinear corners may be cut; then a convex corner
//!   whose triangle has no corner strictly inside; then any convex corner; then any
//!   corner (that triangle may wind backwards). The result is [`Method::Forced`].
//! - Work beyond the budget (only pathological input gets there): what is left of the
//!   outline is fanned from the current corner; the result is [`Method::Budget`].

use glam::{DVec3, Vec3};
use std::collections::VecDeque;
use std::f64::consts::TAU;

/// Work units any polygon may use.
pub const BUDGET_BASE: usize = 1 << 20;
/// Work units per corner on top of [`BUDGET_BASE`].
pub const BUDGET_PER_CORNER: usize = 256;

/// How a polygon was triangulated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Fewer than 3 corners: no triangles.
    Nothing,
    /// The fan from the first corner, because it covers the polygon exactly.
    Fan,
    /// The fan from the first corner because the polygon has no plane to work in: a
    /// non-finite coordinate or zero area.
    DegenerateFan,
    /// Ear clipping, every triangle an ear (or a zero-area cut): exact coverage.
    Ears,
    /// Ear clipping that had to cut corners that were not ears (self-crossing input).
    Forced,
    /// Ear clipping that ran out of its work budget and fanned what was left.
    Budget,
}

/// Triangulates one polygon, appending `n - 2` index triples to `out` (see the module
/// documentation). Allocates scratch space; [`Triangulator`] reuses it.
pub fn triangulate(points: &[Vec3], out: &mut Vec<[usize; 3]>) -> Method {
    Triangulator::default().triangulate(points, out)
}

/// [`triangulate`] with scratch buffers kept between polygons.
#[derive(Debug, Default)]
pub struct Triangulator {
    /// The corners projected onto the best-fit plane.
    p: Vec<[f64; 2]>,
    prev: Vec<usize>,
    next: Vec<usize>,
    removed: Vec<bool>,
    tree: KdTree,
    /// Corners to look at, with the stamp they were queued with: an entry whose
    /// stamp is no longer its corner's was superseded by a later one.
    queue: VecDeque<(usize, u32)>,
    stamp: Vec<u32>,
    /// Orientations (twice the signed area) at most this far from zero count as zero.
    eps: f64,
    /// Work left before [`Method::Budget`].
    work: usize,
}

/// A 2D k-d tree over the corners, each standing for its edge to the next corner,
/// stored implicitly: the corners of a subtree are `order[lo..hi]`; unless it is a
/// leaf (at most [`LEAF`] corners) its root is `order[mid]` with
/// `mid = (lo + hi) / 2`, the median along the wider side of the corners' box, with
/// the left subtree in `lo..mid` and the right in `mid + 1..hi`. `bounds[mid]` holds
/// a box round the subtree's edges (grown when an edge changes), `live[mid]` counts
/// the subtree's corners not yet cut off, so searches skip emptied subtrees.
#[derive(Debug, Default)]
struct KdTree {
    order: Vec<usize>,
    /// Where each corner is in `order`.
    at: Vec<usize>,
    /// Per subtree root, a box round the edges from its corners.
    bounds: Vec<[[f64; 2]; 2]>,
    live: Vec<u32>,
    /// Search stack of subtrees, as `lo..hi`.
    stack: Vec<(usize, usize)>,
}

/// What a corner near a candidate ear says about it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Seen {
    /// Nothing: outside, or on the boundary with its edges outside.
    Clear,
    /// The outline enters the triangle there: not an ear.
    Blocks,
    /// On the boundary with an edge along a side: the winding decides.
    Along,
}

/// What cutting off a corner would do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Turn {
    /// Left turn: an ear when nothing is in the way.
    Convex,
    /// Right turn: never an ear.
    Reflex,
    /// Straight on between its neighbours: a zero-area cut, but the corner is better
    /// kept as a corner of a real triangle.
    Straight,
    /// Repeats a neighbour's position or turns back on itself: a zero-area cut that is
    /// always right to make.
    Spike,
}

impl Triangulator {
    /// Triangulates one polygon, appending `n - 2` index triples to `out`.
    pub fn triangulate(&mut self, points: &[Vec3], out: &mut Vec<[usize; 3]>) -> Method {
        let n = points.len();
        match n {
            0..=2 => return Method::Nothing,
            3 => {
                out.push([0, 1, 2]);
                return Method::Fan;
            }
            _ => {}
        }
        let Some(normal) = newell(points) else {
            fan(n, out);
            return Method::DegenerateFan;
        };
        if fan_is_exact(points, normal) {
            fan(n, out);
            return Method::Fan;
        }
        self.project(points, normal);
        self.clip_ears(out)
    }

    /// Projects the corners onto the plane perpendicular to `normal` (unit length),
    /// with the 2D orientation matching the normal's.
    fn project(&mut self, points: &[Vec3], normal: DVec3) {
        // A polygon in an axis plane gets an exactly axis-aligned basis, so its
        // projected coordinates are its own (relative to the first corner).
        let seed = match normal.abs().max_position() {
            0 => DVec3::Y,
            1 => DVec3::Z,
            _ => DVec3::X,
        };
        let u = (seed - normal * seed.dot(normal)).normalize();
        let v = normal.cross(u);
        let o = points[0].as_dvec3();
        self.p.clear();
        self.p.extend(points.iter().map(|p| {
            let d = p.as_dvec3() - o;
            [d.dot(u), d.dot(v)]
        }));
        let (lo, hi) = bounds(&self.p, 0..points.len());
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        // Rounding in the projection and in an orientation is a few ulps of the
        // extent squared; this is well above it and far below any visible feature.
        self.eps = 64.0 * f64::EPSILON * extent * extent;
    }

    fn turn(&self, a: usize, b: usize, c: usize) -> Turn {
        let (pa, pb, pc) = (self.p[a], self.p[b], self.p[c]);
        let o = orient(pa, pb, pc);
        if o > self.eps {
            Turn::Convex
        } else if o < -self.eps {
            Turn::Reflex
        } else {
            let (ab, bc) = (sub(pb, pa), sub(pc, pb));
            if ab[0] * bc[0] + ab[1] * bc[1] > 0.0 {
                Turn::Straight
            } else {
                Turn::Spike
            }
        }
    }

    /// Ear clipping over a doubly linked ring, with a k-d tree to find the edges near
    /// a candidate ear and a queue of corners to look at.
    ///
    /// The queue starts with every corner in order. A corner that is not an ear
    /// leaves it; cutting one off sends both neighbours (whose triangles changed) to
    /// the back, so cuts spread round the ring level by level (small triangles
    /// first, not a fan of ever longer slivers) and the work follows where ears
    /// appear, such as round a keyhole's bridge. When the queue runs dry every
    /// remaining corner is queued again (a corner can also become an ear when one
    /// inside its triangle is cut off); when a whole such round cuts nothing, the
    /// rules relax one step (module documentation), and go back to strict after the
    /// next cut.
    fn clip_ears(&mut self, out: &mut Vec<[usize; 3]>) -> Method {
        let n = self.p.len();
        self.prev.clear();
        self.prev.extend((0..n).map(|i| (i + n - 1) % n));
        self.next.clear();
        self.next.extend((0..n).map(|i| (i + 1) % n));
        self.removed.clear();
        self.removed.resize(n, false);
        self.stamp.clear();
        self.stamp.resize(n, 0);
        self.queue.clear();
        self.tree.build(&self.p);
        self.work = BUDGET_BASE.saturating_add(BUDGET_PER_CORNER.saturating_mul(n));
        let mut forced = false;
        let mut live = n;
        // A live corner: where the next full round starts and the last triangle is.
        let mut last = 0;
        // 0: ears and spikes; 1: also straight corners; 2: also convex corners with
        // nothing strictly inside; 3: any convex corner; 4: any corner.
        let mut mode = 0u8;
        // True before the first round, so that it starts strict.
        let mut cut_this_round = true;
        while live > 3 {
            if self.work == 0 {
                let r0 = last;
                let mut r = self.next[r0];
                for _ in 0..live - 2 {
                    out.push([r0, r, self.next[r]]);
                    r = self.next[r];
                }
                return Method::Budget;
            }
            self.work -= 1;
            let Some((b, stamp)) = self.queue.pop_front() else {
                if !cut_this_round {
                    mode = (mode + 1).min(4);
                }
                cut_this_round = false;
                let mut r = last;
                for _ in 0..live {
                    self.enqueue(r);
                    r = self.next[r];
                }
                self.work = self.work.saturating_sub(live);
                continue;
            };
            if self.removed[b] || self.stamp[b] != stamp {
                continue;
            }
            last = b;
            let (a, c) = (self.prev[b], self.next[b]);
            let turn = self.turn(a, b, c);
            let cut = match turn {
                Turn::Spike => true,
                Turn::Straight => mode >= 1,
                Turn::Convex => match mode {
                    0 | 1 => self.is_ear(a, b, c, false),
                    2 => self.is_ear(a, b, c, true),
                    _ => true,
                },
                Turn::Reflex => mode >= 4,
            };
            if cut {
                if mode >= 2 && matches!(turn, Turn::Convex | Turn::Reflex) {
                    forced = true;
                }
                out.push([a, b, c]);
                self.next[a] = c;
                self.prev[c] = a;
                self.removed[b] = true;
                self.tree.remove(b);
                self.tree.grow(a, self.p[c]);
                live -= 1;
                self.enqueue(a);
                self.enqueue(c);
                last = a;
                mode = 0;
                cut_this_round = true;
            }
        }
        let (a, c) = (self.prev[last], self.next[last]);
        out.push([a, last, c]);
        // What is left of a polygon that only touches itself cannot wind backwards;
        // of one that crosses itself, it can.
        if self.turn(a, last, c) == Turn::Reflex {
            forced = true;
        }
        if forced { Method::Forced } else { Method::Ears }
    }

    /// Queues corner `v` at the back, dropping any earlier entry of it.
    fn enqueue(&mut self, v: usize) {
        self.stamp[v] = self.stamp[v].wrapping_add(1);
        self.queue.push_back((v, self.stamp[v]));
    }

    /// Whether corner `b` (between `a` and `c`, turning left) is an ear: no edge of
    /// the outline other than `a b` and `b c` enters the inside of triangle `a b c`
    /// (edges that only touch it, at a corner or along a side, as keyhole bridges
    /// and self-touching outlines do, are fine), and the outline winds round its
    /// inside at least once. The winding follows from the local picture unless an
    /// edge runs along `a b` or `b c`; then it is counted at the centroid. With
    /// `relaxed`, only corners strictly inside block.
    fn is_ear(&mut self, a: usize, b: usize, c: usize, relaxed: bool) -> bool {
        let t = [self.p[a], self.p[b], self.p[c]];
        let eps = self.eps;
        let sides = [sub(t[1], t[0]), sub(t[2], t[1]), sub(t[0], t[2])];
        let (tlo, thi) = bounds(&t, 0..3);
        // Whether a box misses the triangle: it misses the triangle's box, or its
        // corner farthest inside some side is outside that side.
        let outside = |r: &[[f64; 2]; 2]| {
            if r[0][0] > thi[0] || r[0][1] > thi[1] || r[1][0] < tlo[0] || r[1][1] < tlo[1] {
                return true;
            }
            for i in 0..3 {
                let x = if sides[i][1] <= 0.0 { r[1][0] } else { r[0][0] };
                let y = if sides[i][0] >= 0.0 { r[1][1] } else { r[0][1] };
                if sides[i][0] * (y - t[i][1]) - sides[i][1] * (x - t[i][0]) < -eps {
                    return true;
                }
            }
            false
        };
        // How far inside each side a point is (times the side's length).
        let depth = |q: [f64; 2]| [0, 1, 2].map(|i| cross(sides[i], sub(q, t[i])));
        let Triangulator {
            p,
            next,
            removed,
            tree,
            work,
            ..
        } = self;
        // What the edge from corner `v` to the next says about the ear.
        let edge = |v: usize| {
            if removed[v] || v == a || v == b {
                return Seen::Clear;
            }
            let w = next[v];
            let (dv, dw) = (depth(p[v]), depth(p[w]));
            if relaxed {
                let inside = dv.iter().all(|&d| d > eps) && v != c;
                return if inside { Seen::Blocks } else { Seen::Clear };
            }
            // The part of the edge more than eps inside every side, as t in [0, 1].
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            for i in 0..3 {
                let (f, g) = (dv[i] - eps, dw[i] - eps);
                if f <= 0.0 && g <= 0.0 {
                    t1 = -1.0;
                    break;
                }
                if f < 0.0 {
                    t0 = t0.max(f / (f - g));
                } else if g < 0.0 {
                    t1 = t1.min(f / (f - g));
                }
            }
            if t0 < t1 {
                return Seen::Blocks;
            }
            // Along side a b or b c: on its line, overlapping it.
            for i in 0..2 {
                if dv[i].abs() <= eps && dw[i].abs() <= eps {
                    let len2 = sides[i][0] * sides[i][0] + sides[i][1] * sides[i][1];
                    let along = |q: [f64; 2]| {
                        let d = sub(q, t[i]);
                        (d[0] * sides[i][0] + d[1] * sides[i][1]) / len2
                    };
                    let (u, v) = (along(p[v]), along(p[w]));
                    if u.max(v) > 0.0 && u.min(v) < 1.0 && u != v {
                        return Seen::Along;
                    }
                }
            }
            Seen::Clear
        };
        let n = tree.order.len();
        let mut doubt = false;
        tree.stack.clear();
        tree.stack.push((0, n));
        while let Some((lo, hi)) = tree.stack.pop() {
            *work = work.saturating_sub(1);
            let (lo, hi) = if hi - lo <= LEAF {
                *work = work.saturating_sub(hi - lo);
                (lo, hi)
            } else {
                let mid = (lo + hi) / 2;
                if tree.live[mid] == 0 || outside(&tree.bounds[mid]) {
                    continue;
                }
                tree.stack.push((lo, mid));
                tree.stack.push((mid + 1, hi));
                (mid, mid + 1)
            };
            for k in lo..hi {
                match edge(tree.order[k]) {
                    Seen::Blocks => return false,
                    Seen::Along => doubt = true,
                    Seen::Clear => {}
                }
            }
        }
        // Nothing enters the triangle, so the outline winds round all of its inside
        // the same number of times: once if nothing overlaps a b or b c (more would
        // mean the outline overlaps itself), otherwise count it.
        !doubt || self.winding_at(b, centroid(t)) >= 1
    }

    /// How many times the ring through corner `from` winds round point `x`.
    fn winding_at(&mut self, from: usize, x: [f64; 2]) -> i64 {
        let mut w = 0;
        let mut i = from;
        loop {
            self.work = self.work.saturating_sub(1);
            let j = self.next[i];
            let (a, b) = (self.p[i], self.p[j]);
            if a[1] <= x[1] {
                if b[1] > x[1] && orient(a, b, x) > 0.0 {
                    w += 1;
                }
            } else if b[1] <= x[1] && orient(a, b, x) < 0.0 {
                w -= 1;
            }
            i = j;
            if i == from {
                return w;
            }
        }
    }
}

/// Subtrees of at most this many corners are leaves, searched corner by corner.
const LEAF: usize = 8;

impl KdTree {
    /// Builds the tree over all of `p`, splitting each subtree at the median of its
    /// wider side.
    fn build(&mut self, p: &[[f64; 2]]) {
        let n = p.len();
        self.order.clear();
        self.order.extend(0..n);
        self.bounds.clear();
        self.bounds.resize(n, [[0.0; 2]; 2]);
        self.live.clear();
        self.live.resize(n, 0);
        self.stack.clear();
        self.stack.push((0, n));
        while let Some((lo, hi)) = self.stack.pop() {
            if hi - lo <= LEAF {
                continue;
            }
            let (bl, bh) = bounds(p, self.order[lo..hi].iter().copied());
            let d = usize::from(bh[1] - bl[1] > bh[0] - bl[0]);
            let mid = (lo + hi) / 2;
            self.order[lo..hi]
                .select_nth_unstable_by(mid - lo, |&i, &j| p[i][d].total_cmp(&p[j][d]));
            // The box of the edges from these corners to their successors.
            let ends = self.order[lo..hi].iter().map(|&i| (i + 1) % n);
            let (el, eh) = bounds(p, ends);
            self.bounds[mid] = [
                [bl[0].min(el[0]), bl[1].min(el[1])],
                [bh[0].max(eh[0]), bh[1].max(eh[1])],
            ];
            self.live[mid] = (hi - lo) as u32;
            self.stack.push((lo, mid));
            self.stack.push((mid + 1, hi));
        }
        self.at.clear();
        self.at.resize(n, 0);
        for (k, &i) in self.order.iter().enumerate() {
            self.at[i] = k;
        }
    }

    /// Grows the boxes of the subtrees holding corner `v` round `q`, the new end of
    /// its edge.
    fn grow(&mut self, v: usize, q: [f64; 2]) {
        let k = self.at[v];
        let (mut lo, mut hi) = (0, self.order.len());
        while hi - lo > LEAF {
            let mid = (lo + hi) / 2;
            let b = &mut self.bounds[mid];
            for d in 0..2 {
                b[0][d] = b[0][d].min(q[d]);
                b[1][d] = b[1][d].max(q[d]);
            }
            match k.cmp(&mid) {
                std::cmp::Ordering::Less => hi = mid,
                std::cmp::Ordering::Greater => lo = mid + 1,
                std::cmp::Ordering::Equal => break,
            }
        }
    }

    /// Counts corner `v` out of every subtree holding it.
    fn remove(&mut self, v: usize) {
        let k = self.at[v];
        let (mut lo, mut hi) = (0, self.order.len());
        while hi - lo > LEAF {
            let mid = (lo + hi) / 2;
            self.live[mid] -= 1;
            match k.cmp(&mid) {
                std::cmp::Ordering::Less => hi = mid,
                std::cmp::Ordering::Greater => lo = mid + 1,
                std::cmp::Ordering::Equal => break,
            }
        }
    }
}

/// The box of the corners `ids` of `p`.
fn bounds(p: &[[f64; 2]], ids: impl IntoIterator<Item = usize>) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for i in ids {
        for k in 0..2 {
            lo[k] = lo[k].min(p[i][k]);
            hi[k] = hi[k].max(p[i][k]);
        }
    }
    (lo, hi)
}

/// Newell's normal of the polygon, unit length, or None when there is no plane: a
/// non-finite coordinate, or zero area.
fn newell(points: &[Vec3]) -> Option<DVec3> {
    if !points.iter().all(|p| p.is_finite()) {
        return None;
    }
    // Relative to the first corner: exact in f64 (f32 differences are), and a
    // polygon in an axis plane gets an exactly axis-aligned normal.
    let o = points[0].as_dvec3();
    let mut normal = DVec3::ZERO;
    let mut a = points[1].as_dvec3() - o;
    for p in &points[2..] {
        let b = p.as_dvec3() - o;
        normal += a.cross(b);
        a = b;
    }
    let len = normal.length();
    (len > 0.0 && len.is_finite()).then(|| normal / len)
}

/// Whether the fan from corner 0 covers the polygon, projected along `normal` (unit
/// length), exactly: every fan triangle turns left (or is flat), and together they
/// sweep at most one turn around corner 0, so they are disjoint and fill the
/// polygon. A corner other than its neighbours projected onto corner 0 breaks the
/// sweep and fails. Computed in 3D, without projecting.
fn fan_is_exact(points: &[Vec3], normal: DVec3) -> bool {
    // Sines of -1e-6 count as flat: convex polygons whose straight runs are only
    // straight up to f32 rounding keep the fan (overlaps of a micro-radian).
    const SLACK: f64 = 1e-6;
    let n = points.len();
    let o = points[0].as_dvec3();
    let r2 = points
        .iter()
        .map(|p| (p.as_dvec3() - o).length_squared())
        .fold(0.0, f64::max);
    // As in the ear clipping: a few ulps of the extent (at most 2r) squared.
    let eps = 256.0 * f64::EPSILON * r2;
    let mut sweep = 0.0;
    let mut a = points[1].as_dvec3() - o;
    let mut an = a.dot(normal);
    for (k, p) in points.iter().enumerate().take(n - 1).skip(1) {
        let b = points[k + 1].as_dvec3() - o;
        let bn = b.dot(normal);
        // Lengths and dot product of the projections of a and b.
        let a2 = (a.length_squared() - an * an).max(0.0);
        let b2 = (b.length_squared() - bn * bn).max(0.0);
        if k >= 2 && (*p == points[0] || a2 <= eps) {
            return false;
        }
        let cross = a.cross(b).dot(normal);
        if cross < -(SLACK * (a2 * b2).sqrt() + eps) {
            return false;
        }
        // Two triangles cannot sweep more than a turn.
        if n > 4 {
            sweep += cross.atan2(a.dot(b) - an * bn);
        }
        (a, an) = (b, bn);
    }
    sweep <= TAU + SLACK
}

/// The fan from corner 0: `(0,1,2), (0,2,3), ...`.
fn fan(n: usize, out: &mut Vec<[usize; 3]>) {
    out.extend((1..n - 1).map(|k| [0, k, k + 1]));
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn centroid(t: [[f64; 2]; 3]) -> [f64; 2] {
    [
        (t[0][0] + t[1][0] + t[2][0]) / 3.0,
        (t[0][1] + t[1][1] + t[2][1]) / 3.0,
    ]
}

/// Twice the signed area of `a b c`: positive when it turns left.
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    cross(sub(b, a), sub(c, a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::SplitMix64;

    fn v(x: f32, y: f32) -> Vec3 {
        Vec3::new(x, y, 0.0)
    }

    fn run(points: &[Vec3]) -> (Vec<[usize; 3]>, Method) {
        let mut out = Vec::new();
        let m = triangulate(points, &mut out);
        (out, m)
    }

    fn fan_of(n: usize) -> Vec<[usize; 3]> {
        (1..n - 1).map(|k| [0, k, k + 1]).collect()
    }

    /// An independent projection for the checks: Newell's normal from the textbook
    /// formula (in f64, about the centroid) and a Gram-Schmidt basis.
    fn plane_of(points: &[Vec3]) -> (DVec3, Vec<[f64; 2]>) {
        let n = points.len();
        let c = points.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n as f64;
        let q: Vec<DVec3> = points.iter().map(|p| p.as_dvec3() - c).collect();
        let mut nn = DVec3::ZERO;
        for i in 0..n {
            let (a, b) = (q[i], q[(i + 1) % n]);
            nn.x += (a.y - b.y) * (a.z + b.z);
            nn.y += (a.z - b.z) * (a.x + b.x);
            nn.z += (a.x - b.x) * (a.y + b.y);
        }
        let nn = nn.normalize();
        let t = if nn.z.abs() < 0.9 { DVec3::Z } else { DVec3::X };
        let e1 = t.cross(nn).normalize();
        let e2 = nn.cross(e1);
        (nn, q.iter().map(|p| [p.dot(e1), p.dot(e2)]).collect())
    }

    fn shoelace(p: &[[f64; 2]]) -> f64 {
        let n = p.len();
        (0..n)
            .map(|i| {
                let (a, b) = (p[i], p[(i + 1) % n]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum::<f64>()
            / 2.0
    }

    /// Even-odd crossing test (half-open in y).
    fn inside(poly: &[[f64; 2]], x: f64, y: f64) -> bool {
        let n = poly.len();
        let mut inside = false;
        for i in 0..n {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            if (a[1] > y) != (b[1] > y) {
                let xc = a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if x < xc {
                    inside = !inside;
                }
            }
        }
        inside
    }

    fn distance_to_outline(poly: &[[f64; 2]], x: f64, y: f64) -> f64 {
        let n = poly.len();
        (0..n)
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len2 = dx * dx + dy * dy;
                let t = if len2 > 0.0 {
                    (((x - a[0]) * dx + (y - a[1]) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (x - a[0] - t * dx).hypot(y - a[1] - t * dy)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The invariants of an exact triangulation of a polygon with real area: n - 2
    /// triangles of distinct corners, none winding backwards (2D or against Newell's
    /// normal in 3D), areas summing to the polygon's, and sample points of each
    /// triangle (its centroid first) inside the polygon. `samples: false` skips the
    /// quadratic point-in-polygon part for huge polygons.
    fn check_exact(points: &[Vec3], tris: &[[usize; 3]], samples: bool) {
        let n = points.len();
        assert_eq!(tris.len(), n - 2);
        let (normal, p) = plane_of(points);
        let area = shoelace(&p);
        assert!(area > 0.0, "Newell's normal orients the projection: {area}");
        let extent = p
            .iter()
            .flat_map(|q| q.iter().map(|c| c.abs()))
            .fold(0.0, f64::max);
        let flat = 1e-9 * extent * extent;
        let (mut sum, mut sum_abs) = (0.0, 0.0);
        for &[i, j, k] in tris {
            assert!(i < n && j < n && k < n && i != j && j != k && i != k);
            let a2 = (orient(p[i], p[j], p[k])) / 2.0;
            assert!(
                a2 >= -flat,
                "triangle {:?} winds backwards: {a2}",
                [i, j, k]
            );
            sum += a2;
            sum_abs += a2.abs();
            let [a, b, c] = [i, j, k].map(|m| points[m].as_dvec3());
            let n3 = (b - a).cross(c - a);
            if a2 > flat {
                assert!(n3.dot(normal) > 0.0, "3D winding of {:?}", [i, j, k]);
            }
            if samples && a2 > flat {
                for w in [
                    [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
                    [0.5, 0.25, 0.25],
                    [0.25, 0.5, 0.25],
                    [0.25, 0.25, 0.5],
                ] {
                    let x = w[0] * p[i][0] + w[1] * p[j][0] + w[2] * p[k][0];
                    let y = w[0] * p[i][1] + w[1] * p[j][1] + w[2] * p[k][1];
                    if distance_to_outline(&p, x, y) < 1e-7 * extent {
                        continue;
                    }
                    assert!(inside(&p, x, y), "{:?} sample {w:?} is outside", [i, j, k]);
                }
            }
        }
        let tol = 1e-9 * area.max(extent * extent * 1e-6);
        assert!((sum - area).abs() <= tol, "areas {sum} vs {area}");
        assert!((sum_abs - area).abs() <= tol, "|areas| {sum_abs} vs {area}");
    }

    fn ring(n: usize, r: f32, phase: f32, cw: bool) -> Vec<Vec3> {
        (0..n)
            .map(|i| {
                let t = phase + i as f32 * std::f32::consts::TAU / n as f32;
                let t = if cw { -t } else { t };
                v(r * t.cos(), r * t.sin())
            })
            .collect()
    }

    /// The keyhole: outer ring counter-clockwise, back to its first corner, in along
    /// the bridge, the hole clockwise, back to the hole's first corner (and out along
    /// the bridge to close). 32 + 32 + 2 corners.
    fn keyhole(outer: usize, inner: usize) -> Vec<Vec3> {
        let mut p = ring(outer, 2.0, 0.0, false);
        p.push(p[0]);
        let hole = ring(inner, 1.0, 0.0, true);
        p.extend_from_slice(&hole);
        p.push(hole[0]);
        p
    }

    fn star(points: usize, r_in: f32, r_out: f32) -> Vec<Vec3> {
        (0..2 * points)
            .map(|i| {
                let t = i as f32 * std::f32::consts::PI / points as f32;
                let r = if i % 2 == 0 { r_out } else { r_in };
                v(r * t.cos(), r * t.sin())
            })
            .collect()
    }

    fn l_shape() -> Vec<Vec3> {
        // Corner 0 does not see corner 3 past the reflex corner 2: the fan is wrong.
        vec![
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 2.0),
            v(0.0, 2.0),
            v(0.0, 0.0),
        ]
    }

    fn u_shape() -> Vec<Vec3> {
        vec![
            v(0.0, 3.0),
            v(0.0, 0.0),
            v(3.0, 0.0),
            v(3.0, 3.0),
            v(2.0, 3.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 3.0),
        ]
    }

    #[test]
    fn convex_polygons_keep_the_fan_exactly() {
        let tilted = |p: Vec3| Vec3::new(p.x, p.y * 0.6, p.y * 0.8 + 3.0);
        let cases: Vec<Vec<Vec3>> = vec![
            vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)],
            vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0)],
            ring(6, 1.0, 0.3, false),
            ring(40, 5.0, 0.1, false),
            ring(40, 5.0, 0.1, true),
            // A square with the midpoints of its sides, starting at one (wallhole.obj's
            // first face); a collinear run; a repeated last corner; repeated neighbours.
            vec![
                v(0.0, 5.0),
                v(0.0, 0.0),
                v(5.0, 0.0),
                v(10.0, 0.0),
                v(10.0, 5.0),
                v(10.0, 10.0),
                v(5.0, 10.0),
                v(0.0, 10.0),
            ],
            vec![
                v(0.0, 0.0),
                v(1.0, 0.0),
                v(2.0, 0.0),
                v(3.0, 0.0),
                v(3.0, 1.0),
            ],
            vec![
                v(0.0, 0.0),
                v(1.0, 0.0),
                v(1.0, 1.0),
                v(0.0, 1.0),
                v(0.0, 0.0),
            ],
            vec![
                v(0.0, 0.0),
                v(1.0, 0.0),
                v(1.0, 0.0),
                v(1.0, 1.0),
                v(0.0, 1.0),
            ],
            // Non-planar: a saddle quad, and a quad in a tilted plane.
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 1.0),
            ],
            ring(7, 1.0, 0.0, false).into_iter().map(tilted).collect(),
            // Concave, but the first corner sees every other one (the reflex corner
            // is opposite the diagonal 0-2 of a dart, or corner 0 itself).
            vec![v(0.0, 0.0), v(2.0, -1.0), v(1.0, 0.0), v(2.0, 1.0)],
            vec![v(1.0, 0.0), v(2.0, 1.0), v(0.0, 0.0), v(2.0, -1.0)],
        ];
        for (i, p) in cases.iter().enumerate() {
            let (t, m) = run(p);
            assert_eq!(t, fan_of(p.len()), "case {i}");
            assert_eq!(m, Method::Fan, "case {i}");
            check_exact(p, &t, true);
        }
    }

    #[test]
    fn concave_shapes_are_ear_clipped_exactly() {
        let mut cases = vec![l_shape(), u_shape(), star(5, 0.4, 1.0), star(12, 0.9, 1.0)];
        // Darts whose reflex corner is 1 or 3: the fan's diagonal 0-2 is outside.
        cases.push(vec![v(-1.0, 0.0), v(0.0, 0.7), v(1.0, 0.0), v(0.0, 2.0)]);
        cases.push(vec![v(1.0, 0.0), v(0.0, 1.0), v(-1.0, 0.0), v(0.0, 0.3)]);
        // A comb.
        let mut comb = vec![v(0.0, 0.0), v(9.0, 0.0)];
        for k in (0..5).rev() {
            let x = 2.0 * k as f32;
            comb.extend([v(x + 1.0, 3.0), v(x + 1.0, 1.0), v(x, 1.0), v(x, 3.0)]);
        }
        comb.truncate(comb.len() - 2);
        comb.push(v(0.0, 3.0));
        cases.push(comb);
        for (i, p) in cases.iter().enumerate() {
            let (t, m) = run(p);
            assert_eq!(m, Method::Ears, "case {i}");
            assert_ne!(t, fan_of(p.len()), "case {i}");
            check_exact(p, &t, true);
        }
    }

    #[test]
    fn the_keyhole_ring_leaves_its_hole_open() {
        let p = keyhole(32, 32);
        assert_eq!(p.len(), 66);
        let (t, m) = run(&p);
        assert_eq!(m, Method::Ears);
        check_exact(&p, &t, true);
        // The annulus's area, and nothing in the hole.
        let (_, q) = plane_of(&p);
        let area = shoelace(&q);
        let polygon = |n: f64, r: f64| n / 2.0 * r * r * (TAU / n).sin();
        assert!((area - (polygon(32.0, 2.0) - polygon(32.0, 1.0))).abs() < 1e-5);
        for &[i, j, k] in &t {
            let c = (p[i] + p[j] + p[k]) / 3.0;
            assert!(c.length() > 0.99, "{c} is in the hole");
        }
        // Started anywhere along the ring, in any plane, and with more corners.
        for start in [1, 17, 32, 33, 34, 50, 65] {
            let mut r = p.clone();
            r.rotate_left(start);
            let (t, _) = run(&r);
            check_exact(&r, &t, true);
        }
        let tilt = |p: Vec3| Vec3::new(p.x * 0.36 + 4.0, p.y, p.x * 0.48);
        let r: Vec<Vec3> = p.iter().map(|&p| tilt(p)).collect();
        let (t, _) = run(&r);
        check_exact(&r, &t, true);
        let big = keyhole(500, 300);
        let (t, m) = run(&big);
        assert_eq!(m, Method::Ears);
        check_exact(&big, &t, true);
    }

    #[test]
    fn two_holes_and_a_self_touching_outline() {
        // A rectangle with two square holes, each bridged from the outer ring.
        let hole = |x: f32| [v(x, 1.0), v(x, 2.0), v(x + 1.0, 2.0), v(x + 1.0, 1.0)];
        let mut p = vec![v(0.0, 0.0), v(6.0, 0.0), v(6.0, 3.0), v(0.0, 3.0)];
        let mut with = vec![p[0]];
        for x in [1.0, 4.0] {
            let h = hole(x);
            with.push(v(x, 0.0));
            with.extend_from_slice(&h);
            with.push(h[0]);
            with.push(v(x, 0.0));
        }
        with.extend_from_slice(&p[1..]);
        p = with;
        let (t, m) = run(&p);
        assert_eq!(m, Method::Ears);
        check_exact(&p, &t, true);
        // Two squares touching at one corner, as one outline through it twice.
        let p = vec![
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0),
            v(2.0, 1.0),
            v(2.0, 2.0),
            v(1.0, 2.0),
            v(1.0, 1.0),
            v(0.0, 1.0),
        ];
        let (t, _) = run(&p);
        check_exact(&p, &t, true);
        // A square notch whose tip touches the opposite side.
        let p = vec![
            v(0.0, 0.0),
            v(4.0, 0.0),
            v(4.0, 2.0),
            v(3.0, 2.0),
            v(2.0, 0.0),
            v(1.0, 2.0),
            v(0.0, 2.0),
        ];
        let (t, _) = run(&p);
        check_exact(&p, &t, true);
    }

    #[test]
    fn repeated_and_collinear_corners() {
        // The L with repeated corners (neighbours, and the closing one) and corners
        // on its sides.
        let l = vec![
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 2.0),
            v(0.5, 2.0),
            v(0.0, 2.0),
            v(0.0, 1.5),
            v(0.0, 1.0),
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(2.0, 0.0),
        ];
        let (t, m) = run(&l);
        assert_eq!(m, Method::Ears);
        check_exact(&l, &t, true);
        // Long collinear runs on every side of a U.
        let u = u_shape();
        let mut dense = Vec::new();
        for i in 0..u.len() {
            let (a, b) = (u[i], u[(i + 1) % u.len()]);
            for k in 0..7 {
                dense.push(a.lerp(b, k as f32 / 7.0));
            }
        }
        let (t, _) = run(&dense);
        check_exact(&dense, &t, true);
        // Zero-width spikes out of and into the polygon.
        let p = vec![
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(3.0, 1.0),
            v(2.0, 1.0),
            v(2.0, 2.0),
            v(1.0, 1.0),
            v(1.5, 1.5),
            v(1.0, 1.0),
            v(0.0, 2.0),
        ];
        let (t, _) = run(&p);
        check_exact(&p, &t, true);
    }

    #[test]
    fn outlines_touching_themselves_through_a_tip_or_along_a_side() {
        // An edge passes straight through corner 0/2 (a spike's root): the ear at
        // corner 0 between the spike and the triangle would cover outside.
        let through = [(0, 1), (2, 2), (0, 1), (-2, 1), (3, 1), (2, -1)];
        // Two triangles hanging off a point, one through an edge folded back along
        // its own side.
        let along = [
            (0, 0),
            (2, 0),
            (1, 1),
            (1, 0),
            (0, 0),
            (1, -1),
            (2, -1),
            (0, 0),
        ];
        for case in [&through[..], &along[..]] {
            let p: Vec<Vec3> = case.iter().map(|&(x, y)| v(x as f32, y as f32)).collect();
            let (t, m) = run(&p);
            assert_eq!(m, Method::Ears, "{case:?}");
            check_exact(&p, &t, true);
        }
    }

    /// How many times the outline winds round (x, y).
    fn winding(p: &[[f64; 2]], x: f64, y: f64) -> i32 {
        let n = p.len();
        let mut w = 0;
        for i in 0..n {
            let (a, b) = (p[i], p[(i + 1) % n]);
            let side = orient(a, b, [x, y]);
            if a[1] <= y {
                if b[1] > y && side > 0.0 {
                    w += 1;
                }
            } else if b[1] <= y && side < 0.0 {
                w -= 1;
            }
        }
        w
    }

    #[test]
    fn random_outlines_on_a_coarse_grid() {
        // Random corners on a 5x5 or 7x7 grid: repeated corners, collinear runs,
        // spikes, corners on edges, holes touching the outline. Those without
        // crossing edges that wind round every point at most once (a sampled test)
        // only touch themselves and must come out exact; a hole sharing both a
        // corner and an edge with the outline may leave no ear, rarely.
        let mut rng = SplitMix64::new(5);
        let (mut kept, mut forced) = (0, 0);
        for _ in 0..6000 {
            let n = 4 + (rng.next_u64() % 9) as usize;
            let r = 2 + (rng.next_u64() % 2) as i64;
            let mut coord = || (rng.next_u64() % (2 * r as u64 + 1)) as i64 - r;
            let p: Vec<Vec3> = (0..n).map(|_| v(coord() as f32, coord() as f32)).collect();
            let q: Vec<[f64; 2]> = p.iter().map(|p| [p.x as f64, p.y as f64]).collect();
            let crossing = (0..n).any(|i| {
                (0..n).any(|j| {
                    let (a, b, c, d) = (q[i], q[(i + 1) % n], q[j], q[(j + 1) % n]);
                    orient(a, b, c) * orient(a, b, d) < 0.0
                        && orient(c, d, a) * orient(c, d, b) < 0.0
                })
            });
            if crossing {
                continue;
            }
            let mut seen = [false; 2];
            let mut simple = true;
            for i in 0..20 {
                for j in 0..20 {
                    let x = -(r as f64) + (i as f64 + 0.37) * (2 * r) as f64 / 20.0;
                    let y = -(r as f64) + (j as f64 + 0.61) * (2 * r) as f64 / 20.0;
                    match winding(&q, x, y) {
                        0 => {}
                        1 => seen[0] = true,
                        -1 => seen[1] = true,
                        _ => simple = false,
                    }
                }
            }
            if !simple || seen[0] == seen[1] {
                continue;
            }
            kept += 1;
            let (t, m) = run(&p);
            match m {
                Method::Fan | Method::Ears => check_exact(&p, &t, true),
                Method::Forced => forced += 1,
                _ => panic!("{m:?} for {p:?}"),
            }
        }
        assert!(
            kept > 800 && forced * 500 < kept,
            "{kept} kept, {forced} forced"
        );
    }

    #[test]
    fn zero_area_polygons_fan() {
        let line: Vec<Vec3> = (0..7).map(|i| v(i as f32, 2.0 * i as f32)).collect();
        let back_and_forth = vec![v(0.0, 0.0), v(3.0, 0.0), v(1.0, 0.0), v(2.0, 0.0)];
        let point = vec![v(1.0, 1.0); 5];
        for p in [line, back_and_forth, point] {
            assert_eq!(run(&p), (fan_of(p.len()), Method::DegenerateFan));
        }
    }

    #[test]
    fn non_planar_and_clockwise_polygons() {
        // A U with its corners lifted off the plane by different amounts.
        let bumpy: Vec<Vec3> = u_shape()
            .into_iter()
            .enumerate()
            .map(|(i, p)| Vec3::new(p.x, p.y, 0.3 * ((i * 7 % 5) as f32 - 2.0)))
            .collect();
        let (t, m) = run(&bumpy);
        assert_eq!(m, Method::Ears);
        check_exact(&bumpy, &t, true);
        // Clockwise (seen from +z): the triangles wind clockwise too.
        for shape in [l_shape(), u_shape(), keyhole(32, 32)] {
            let cw: Vec<Vec3> = shape.iter().rev().copied().collect();
            let (t, _) = run(&cw);
            check_exact(&cw, &t, true);
            for &[i, j, k] in &t {
                let n = (cw[j] - cw[i]).cross(cw[k] - cw[i]);
                assert!(n.z <= 0.0, "{:?} turned to face +z", [i, j, k]);
            }
        }
        // The same in a plane facing every axis direction.
        let axes: [fn(Vec3) -> Vec3; 3] = [
            |p| Vec3::new(p.z, p.x, p.y),
            |p| Vec3::new(p.y, p.z, -p.x),
            |p| Vec3::new(-p.x, p.y, -p.z),
        ];
        for f in axes {
            let p: Vec<Vec3> = u_shape().into_iter().map(f).collect();
            let (t, _) = run(&p);
            check_exact(&p, &t, true);
        }
    }

    /// Whether closed segments `ab` and `cd` share a point.
    fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
        let (d1, d2) = (orient(a, b, c), orient(a, b, d));
        let (d3, d4) = (orient(c, d, a), orient(c, d, b));
        let within = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
            r[0] >= p[0].min(q[0])
                && r[0] <= p[0].max(q[0])
                && r[1] >= p[1].min(q[1])
                && r[1] <= p[1].max(q[1])
        };
        ((d1 > 0.0) != (d2 > 0.0) && d1 != 0.0 && d2 != 0.0)
            && ((d3 > 0.0) != (d4 > 0.0) && d3 != 0.0 && d4 != 0.0)
            || (d1 == 0.0 && within(a, b, c))
            || (d2 == 0.0 && within(a, b, d))
            || (d3 == 0.0 && within(c, d, a))
            || (d4 == 0.0 && within(c, d, b))
    }

    /// Simple: no two edges meet except neighbours at their shared corner (repeated
    /// neighbours are merged first), and no neighbours fold back onto each other.
    fn is_simple(points: &[Vec3]) -> bool {
        let mut q: Vec<[f64; 2]> = points.iter().map(|p| [p.x as f64, p.y as f64]).collect();
        q.dedup();
        while q.len() > 1 && q[0] == q[q.len() - 1] {
            q.pop();
        }
        let n = q.len();
        if n < 3 {
            return false;
        }
        for i in 0..n {
            let (a, b, c) = (q[i], q[(i + 1) % n], q[(i + 2) % n]);
            let (ab, bc) = (sub(b, a), sub(c, b));
            if cross(ab, bc) == 0.0 && ab[0] * bc[0] + ab[1] * bc[1] < 0.0 {
                return false;
            }
            for j in i + 2..n {
                if (j + 1) % n == i {
                    continue;
                }
                if segments_meet(a, b, q[j], q[(j + 1) % n]) {
                    return false;
                }
            }
        }
        true
    }

    /// Star-shaped about the origin with `n` random angles and radii in `radii`.
    fn random_star(rng: &mut SplitMix64, n: usize, radii: (f64, f64), grid: bool) -> Vec<Vec3> {
        let mut angles: Vec<f64> = (0..n).map(|_| rng.f64() * TAU).collect();
        angles.sort_by(f64::total_cmp);
        angles
            .iter()
            .map(|&a| {
                let r = radii.0 + rng.f64() * (radii.1 - radii.0);
                let (x, y) = (r * a.cos(), r * a.sin());
                if grid {
                    // On a coarse integer grid: exact collinear runs and repeats.
                    v((x * 4.0).round() as f32, (y * 4.0).round() as f32)
                } else {
                    v(x as f32, y as f32)
                }
            })
            .collect()
    }

    #[test]
    fn random_simple_polygons_are_covered_exactly() {
        let mut rng = SplitMix64::new(7);
        let (mut tested, mut clipped) = (0, 0);
        for round in 0..400 {
            // Simple, usually concave, and the first corner rarely sees all others.
            let n = 4 + (rng.next_u64() % 40) as usize;
            let p = random_star(&mut rng, n, (0.2, 3.2), round % 2 == 0);
            if !is_simple(&p) {
                continue;
            }
            let (t, m) = run(&p);
            assert!(
                matches!(m, Method::Fan | Method::Ears),
                "round {round}: {m:?}"
            );
            check_exact(&p, &t, true);
            tested += 1;
            clipped += (m == Method::Ears) as usize;
        }
        assert!(tested > 200 && clipped > 150, "{tested} {clipped}");
    }

    #[test]
    fn random_keyholes_are_covered_exactly() {
        let mut rng = SplitMix64::new(11);
        let mut tested = 0;
        for round in 0..200 {
            // A random outer ring about the origin, a random hole inside it, and a
            // bridge along the ray through both first corners (which the rings cross
            // only there, both being star-shaped about the origin).
            let n = 3 + (rng.next_u64() % 30) as usize;
            let h = 3 + (rng.next_u64() % 30) as usize;
            let mut outer = random_star(&mut rng, n, (2.0, 3.0), false);
            let mut hole = random_star(&mut rng, h, (0.5, 1.5), false);
            let a = rng.f64() * TAU;
            outer[0] = v((2.5 * a.cos()) as f32, (2.5 * a.sin()) as f32);
            hole[0] = v(a.cos() as f32, a.sin() as f32);
            outer.sort_by(|p, q| {
                let at = |p: &Vec3| (p.y.atan2(p.x) as f64 - a).rem_euclid(TAU);
                at(p).total_cmp(&at(q))
            });
            hole.sort_by(|p, q| {
                let at = |p: &Vec3| (a - p.y.atan2(p.x) as f64).rem_euclid(TAU);
                at(p).total_cmp(&at(q))
            });
            // Skip those whose rings cross (a long outer edge can cut into the hole)
            // or whose bridge crosses an edge.
            let flat = |p: &Vec3| [p.x as f64, p.y as f64];
            let edges = |r: &[Vec3]| -> Vec<([f64; 2], [f64; 2])> {
                (0..r.len())
                    .map(|i| (flat(&r[i]), flat(&r[(i + 1) % r.len()])))
                    .collect()
            };
            let (eo, eh) = (edges(&outer), edges(&hole));
            let crossing = eo
                .iter()
                .any(|o| eh.iter().any(|h| segments_meet(o.0, o.1, h.0, h.1)));
            let (b0, b1) = (flat(&outer[0]), flat(&hole[0]));
            let bridge_crosses = eo[1..n - 1]
                .iter()
                .chain(&eh[1..h - 1])
                .any(|e| segments_meet(b0, b1, e.0, e.1));
            let ring2: Vec<[f64; 2]> = outer.iter().map(flat).collect();
            let hole2: Vec<[f64; 2]> = hole.iter().map(flat).collect();
            // (Few corners may leave the origin outside a ring, which then does not
            // wind round it as sorted.)
            let hole_in = inside(&ring2, b1[0], b1[1]) && shoelace(&ring2) > 0.0;
            let hole_in = hole_in && shoelace(&hole2) < 0.0;
            if crossing || bridge_crosses || !hole_in || !is_simple(&outer) || !is_simple(&hole) {
                continue;
            }
            tested += 1;
            let mut p = outer.clone();
            p.push(outer[0]);
            p.extend_from_slice(&hole);
            p.push(hole[0]);
            let start = (rng.next_u64() as usize) % p.len();
            p.rotate_left(start);
            let (t, m) = run(&p);
            assert_eq!(m, Method::Ears, "round {round}");
            check_exact(&p, &t, true);
        }
        assert!(tested > 50, "{tested}");
    }

    #[test]
    fn hostile_polygons_end_in_bounded_time() {
        // A 100,000-corner star: ear clipping, exact.
        let p = star(50_000, 0.999, 1.0);
        let t0 = std::time::Instant::now();
        let (t, m) = run(&p);
        assert_eq!(m, Method::Ears);
        check_exact(&p, &t, false);
        // (100,000 random corners are in the_budget_bounds_the_work, smaller: the
        // budget is linear, but a debug build takes 10 s to use it up.)
        // 100,000 corners on a line, and a convex 100,000-gon.
        let line: Vec<Vec3> = (0..100_000).map(|i| v(i as f32, 0.5 * i as f32)).collect();
        assert_eq!(run(&line).1, Method::DegenerateFan);
        // (A regular 100,000-gon is not convex in f32; a rectangle on integers is.)
        let side = |i: usize| i as f32;
        let mut rect: Vec<Vec3> = (0..25_000).map(|i| v(side(i), 0.0)).collect();
        rect.extend((0..25_000).map(|i| v(25_000.0, side(i))));
        rect.extend((0..25_000).map(|i| v(25_000.0 - side(i), 25_000.0)));
        rect.extend((0..25_000).map(|i| v(0.0, 25_000.0 - side(i))));
        rect.rotate_left(12_345);
        let (t, m) = run(&rect);
        assert_eq!(m, Method::Fan);
        assert!(t == fan_of(100_000));
        assert!(t0.elapsed().as_secs() < 60, "{:?}", t0.elapsed());
    }

    #[test]
    fn self_crossing_and_non_finite_polygons_do_not_panic() {
        let bow_tie = vec![v(0.0, 0.0), v(1.0, 1.0), v(1.0, 0.0), v(0.0, 1.0)];
        let unequal = vec![v(0.0, 0.0), v(2.0, 2.0), v(2.0, 0.0), v(0.0, 1.0)];
        let pentagram: Vec<Vec3> = (0..5)
            .map(|i| ring(5, 1.0, 0.0, false)[i * 2 % 5])
            .collect();
        let twice: Vec<Vec3> = (0..12).map(|i| ring(6, 1.0, 0.0, false)[i % 6]).collect();
        for p in [bow_tie, unequal, pentagram, twice] {
            let (t, _) = run(&p);
            assert_eq!(t.len(), p.len() - 2);
            assert!(t.iter().flatten().all(|&i| i < p.len()));
        }
        let mut l = l_shape();
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            l[3].y = bad;
            assert_eq!(run(&l), (fan_of(6), Method::DegenerateFan));
        }
        let huge = vec![
            v(3e38, 3e38),
            v(0.0, 0.0),
            v(-3e38, 3e38),
            v(-3e38, -3e38),
            v(3e38, -3e38),
        ];
        let (t, m) = run(&huge);
        assert_eq!(m, Method::Ears);
        check_exact(&huge, &t, true);
        let tiny: Vec<Vec3> = l_shape().into_iter().map(|p| p * 1e-30).collect();
        let (t, m) = run(&tiny);
        assert_eq!(m, Method::Ears);
        assert_eq!(t, run(&l_shape()).0);
        assert_eq!(run(&[]).1, Method::Nothing);
        assert_eq!(run(&[v(0.0, 0.0), v(1.0, 0.0)]).1, Method::Nothing);
        assert_eq!(run(&[v(0.0, 0.0); 3]), (vec![[0, 1, 2]], Method::Fan));
    }

    #[test]
    fn the_budget_bounds_the_work() {
        // Random corners cross themselves everywhere: finishing with forced cuts,
        // rounds of the whole ring apiece, would take quadratic time; the budget
        // stops it and fans the rest.
        let mut rng = SplitMix64::new(3);
        let p: Vec<Vec3> = (0..10_000).map(|_| v(rng.f32(), rng.f32())).collect();
        let mut tr = Triangulator::default();
        let mut out = Vec::new();
        let t0 = std::time::Instant::now();
        let m = tr.triangulate(&p, &mut out);
        assert_eq!(m, Method::Budget);
        assert_eq!(out.len(), p.len() - 2);
        assert!(out.iter().flatten().all(|&i| i < p.len()));
        assert!(t0.elapsed().as_secs() < 30, "{:?}", t0.elapsed());
        // A few random corners end in forced cuts.
        let small: Vec<Vec3> = (0..12).map(|_| v(rng.f32(), rng.f32())).collect();
        out.clear();
        assert_eq!(tr.triangulate(&small, &mut out), Method::Forced);
        assert_eq!(out.len(), 10);
        // The scratch space is reused for the next polygon.
        out.clear();
        assert_eq!(tr.triangulate(&l_shape(), &mut out), Method::Ears);
        check_exact(&l_shape(), &out, true);
    }
}
