//! A top-down binned SAH build of the binary tree that [`super::collapse`] turns
//! into wide nodes: the alternative to obvhs's PLOC for when tracing dominates.
//!
//! Each node's primitives are binned by centroid along each axis (`BINS` bins);
//! the split with the lowest surface-area cost is taken, and the primitives are
//! partitioned in place. Leaves hold one primitive, like PLOC's. Below a depth
//! of `DEEP` (centroids spaced so that every split is lopsided) nodes split at
//! the median instead, so the recursion stays shallow. Node slots are known in
//! advance (a subtree over `n` primitives has `2n - 1` nodes), so the
//! two halves of a split are built in parallel into disjoint parts of one array.

use super::collapse::LEAF_TRIANGLES;
use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::node::Bvh2Node;

const BINS: usize = 16;
/// Depth from which nodes split at the centroid median, halving each time.
const DEEP: u32 = 48;
/// Subtrees smaller than this are built on one thread.
const PARALLEL_MIN: usize = 4096;

/// The binary tree over `aabbs` (primitive `i` is box `i`).
pub fn build(aabbs: &[Aabb]) -> Bvh2 {
    build_with(aabbs, DEEP)
}

/// [`build`], splitting at the median from depth `deep`.
fn build_with(aabbs: &[Aabb], deep: u32) -> Bvh2 {
    let n = aabbs.len();
    if n == 0 {
        return Bvh2::default();
    }
    // The primitives' boxes travel with their ids through the partitions, so
    // every pass over a node's primitives reads memory in order.
    let mut prims = Prims {
        boxes: aabbs.to_vec(),
        ids: (0..n as u32).collect(),
    };
    let mut nodes = vec![Bvh2Node::new(Aabb::empty(), 0, 0); 2 * n - 1];
    let bounds = aabbs.iter().fold(Aabb::empty(), |a, b| a.union(b));
    let centres = prims.view().centres();
    let (root, below) = nodes.split_at_mut(1);
    let root_prims = Part {
        prims: prims.view(),
        bounds,
        centres,
    };
    subtree(deep, root_prims, 0, 0, &mut root[0], below, 1);
    Bvh2 {
        nodes,
        primitive_indices: prims.ids,
        children_are_ordered_after_parents: true,
        ..Bvh2::default()
    }
}

/// The primitives being built over: boxes and ids, side by side.
struct Prims {
    boxes: Vec<Aabb>,
    ids: Vec<u32>,
}

impl Prims {
    fn view(&mut self) -> View<'_> {
        View {
            boxes: &mut self.boxes,
            ids: &mut self.ids,
        }
    }
}

/// A node's primitives: a range of [`Prims`].
struct View<'a> {
    boxes: &'a mut [Aabb],
    ids: &'a mut [u32],
}

impl<'a> View<'a> {
    fn len(&self) -> usize {
        self.boxes.len()
    }

    fn split_at(self, k: usize) -> (View<'a>, View<'a>) {
        let (bl, br) = self.boxes.split_at_mut(k);
        let (il, ir) = self.ids.split_at_mut(k);
        (View { boxes: bl, ids: il }, View { boxes: br, ids: ir })
    }

    fn swap(&mut self, i: usize, j: usize) {
        self.boxes.swap(i, j);
        self.ids.swap(i, j);
    }

    fn union(&self, range: std::ops::Range<usize>) -> Aabb {
        self.boxes[range]
            .iter()
            .fold(Aabb::empty(), |acc, b| acc.union(b))
    }

    /// The bounds of the (doubled) centres.
    fn centres(&self) -> Centres {
        self.boxes
            .iter()
            .fold(Centres::EMPTY, |acc, b| acc.grow(centre2(b)))
    }

    /// Splits at `k` into two parts, with their boxes and centre bounds.
    fn halves(self, k: usize) -> (Part<'a>, Part<'a>) {
        let (l, r) = self.split_at(k);
        let part = |prims: View<'a>| Part {
            bounds: prims.union(0..prims.len()),
            centres: prims.centres(),
            prims,
        };
        (part(l), part(r))
    }
}

/// Bounds of primitive centres (doubled, see [`centre2`]).
#[derive(Clone, Copy)]
struct Centres {
    lo: Vec3A,
    hi: Vec3A,
}

impl Centres {
    const EMPTY: Centres = Centres {
        lo: Vec3A::INFINITY,
        hi: Vec3A::NEG_INFINITY,
    };

    #[inline(always)]
    fn grow(self, c: Vec3A) -> Centres {
        Centres {
            lo: self.lo.min(c),
            hi: self.hi.max(c),
        }
    }
}

/// A node's primitives with their box and centre bounds (computed where the
/// parent partitioned them, so no extra pass is needed).
struct Part<'a> {
    prims: View<'a>,
    bounds: Aabb,
    centres: Centres,
}

/// Twice a box's centre (the factor cancels in every use).
#[inline(always)]
fn centre2(b: &Aabb) -> Vec3A {
    b.min + b.max
}

/// Builds the subtree over `part` (at `first` in the final primitive order, at
/// `depth`; median splits from depth `deep`): its root into `me`, its other nodes
/// into `below`, which starts at node index `below_at`.
fn subtree(
    deep: u32,
    part: Part,
    first: u32,
    depth: u32,
    me: &mut Bvh2Node,
    below: &mut [Bvh2Node],
    below_at: u32,
) {
    let n = part.prims.len();
    if n == 1 {
        *me = Bvh2Node::new(part.bounds, 1, first);
        return;
    }
    *me = Bvh2Node::new(part.bounds, 0, below_at);
    let (left_part, right_part) = split(part, depth >= deep);
    let left_n = left_part.prims.len();
    let (pair, rest) = below.split_at_mut(2);
    let (left_below, right_below) = rest.split_at_mut(2 * (left_n - 1));
    let (left_me, right_me) = pair.split_at_mut(1);
    let left_at = below_at + 2;
    let right_at = left_at + 2 * (left_n as u32 - 1);
    let left = || {
        subtree(
            deep,
            left_part,
            first,
            depth + 1,
            &mut left_me[0],
            left_below,
            left_at,
        )
    };
    let right = || {
        subtree(
            deep,
            right_part,
            first + left_n as u32,
            depth + 1,
            &mut right_me[0],
            right_below,
            right_at,
        )
    };
    if n >= PARALLEL_MIN {
        rayon::join(left, right);
    } else {
        left();
        right();
    }
}

/// Partitions a part of at least two primitives by the cheapest binned split (or,
/// if `median`, at the centroid median of the widest axis; with at most
/// [`LEAF_TRIANGLES`] primitives, in halves: `collapse` makes them one leaf
/// whatever their tree, unless they stand for grouped triangles) into two
/// non-empty parts.
fn split(part: Part, median: bool) -> (Part, Part) {
    let Part {
        prims,
        centres: Centres { lo, hi },
        ..
    } = part;
    let n = prims.len();
    if n <= LEAF_TRIANGLES as usize {
        return prims.halves(n / 2);
    }
    if median {
        return median_split(prims, (hi - lo).max_position());
    }
    let mut bins = Bins::new(lo, hi);
    bins.fill(&prims);
    match bins.cheapest() {
        Some(cut) => partition(prims, &bins, cut),
        // No axis separates the centroids: halves in the order given.
        None => prims.halves(n / 2),
    }
}

/// `prims` split in halves at the centroid median along `axis` (ties by id).
fn median_split(prims: View, axis: usize) -> (Part, Part) {
    let mid = prims.len() / 2;
    let mut order: Vec<u32> = (0..prims.len() as u32).collect();
    order.select_nth_unstable_by(mid, |&p, &q| {
        let (bp, bq) = (&prims.boxes[p as usize], &prims.boxes[q as usize]);
        centre2(bp)[axis]
            .total_cmp(&centre2(bq)[axis])
            .then(prims.ids[p as usize].cmp(&prims.ids[q as usize]))
    });
    let boxes: Vec<Aabb> = order.iter().map(|&i| prims.boxes[i as usize]).collect();
    let ids: Vec<u32> = order.iter().map(|&i| prims.ids[i as usize]).collect();
    prims.boxes.copy_from_slice(&boxes);
    prims.ids.copy_from_slice(&ids);
    prims.halves(mid)
}

/// A part's primitives binned by centre along each axis: per axis the bin scale
/// (0 for an axis with no extent), and each bin's count and box.
struct Bins {
    lo: Vec3A,
    scale: Vec3A,
    count: [[u32; BINS]; 3],
    boxes: [[Aabb; BINS]; 3],
}

/// A split between bins: the primitives of axis `axis`'s bins `..=bin` go left;
/// with both sides' boxes.
struct Cut {
    axis: usize,
    bin: usize,
    left: Aabb,
    right: Aabb,
}

impl Bins {
    /// Empty bins for centres within `lo..=hi`.
    #[inline(always)]
    fn new(lo: Vec3A, hi: Vec3A) -> Bins {
        let extent = hi - lo;
        let scale: [f32; 3] = std::array::from_fn(|a| {
            if extent[a] > 0.0 && extent[a].is_finite() {
                BINS as f32 / extent[a]
            } else {
                0.0
            }
        });
        Bins {
            lo,
            scale: Vec3A::from_array(scale),
            count: [[0u32; BINS]; 3],
            boxes: [[Aabb::empty(); BINS]; 3],
        }
    }

    /// One pass over `prims` fills all three axes.
    #[inline(always)]
    fn fill(&mut self, prims: &View) {
        for b in prims.boxes.iter() {
            let k = bins(centre2(b), self.lo, self.scale);
            for (a, &ka) in k.iter().enumerate() {
                self.count[a][ka] += 1;
                self.boxes[a][ka] = self.boxes[a][ka].union(b);
            }
        }
    }

    /// The split with the lowest surface-area cost (the first of equal ones, axes
    /// in order), if some axis has primitives on both sides of a bin boundary.
    #[inline(always)]
    fn cheapest(&self) -> Option<Cut> {
        let mut best: Option<(f32, Cut)> = None;
        for a in (0..3).filter(|&a| self.scale[a] > 0.0) {
            // Per bin `k >= 1`: the box and count of bins `k..`.
            let mut right = [Aabb::empty(); BINS];
            let mut right_n = [0u32; BINS];
            let (mut acc, mut acc_n) = (Aabb::empty(), 0u32);
            for k in (1..BINS).rev() {
                acc = acc.union(&self.boxes[a][k]);
                acc_n += self.count[a][k];
                right[k] = acc;
                right_n[k] = acc_n;
            }
            let (mut acc, mut acc_n) = (Aabb::empty(), 0u32);
            for k in 0..BINS - 1 {
                acc = acc.union(&self.boxes[a][k]);
                acc_n += self.count[a][k];
                if acc_n == 0 || right_n[k + 1] == 0 {
                    continue;
                }
                let cost = acc.half_area() * acc_n as f32
                    + right[k + 1].half_area() * right_n[k + 1] as f32;
                if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                    let (left, right) = (acc, right[k + 1]);
                    best = Some((
                        cost,
                        Cut {
                            axis: a,
                            bin: k,
                            left,
                            right,
                        },
                    ));
                }
            }
        }
        best.map(|(_, cut)| cut)
    }
}

/// `prims` partitioned in place by `cut` (bins of `binned`), the sides' centre bounds gathered on
/// the way.
#[inline(always)]
fn partition<'a>(mut prims: View<'a>, binned: &Bins, cut: Cut) -> (Part<'a>, Part<'a>) {
    let (mut left_c, mut right_c) = (Centres::EMPTY, Centres::EMPTY);
    let mut i = 0;
    for j in 0..prims.len() {
        let c = centre2(&prims.boxes[j]);
        if bins(c, binned.lo, binned.scale)[cut.axis] <= cut.bin {
            prims.swap(i, j);
            i += 1;
            left_c = left_c.grow(c);
        } else {
            right_c = right_c.grow(c);
        }
    }
    let (l, r) = prims.split_at(i);
    (
        Part {
            prims: l,
            bounds: cut.left,
            centres: left_c,
        },
        Part {
            prims: r,
            bounds: cut.right,
            centres: right_c,
        },
    )
}

/// The bin of a (doubled) centre `c` on each axis: `(c - lo) · scale`, at most
/// `BINS - 1`, truncated. The value is never negative or NaN (`c >= lo`, and
/// `scale` is finite and not negative), so on x86-64 one truncating conversion of
/// all three lanes does what `as` does with its range checks. Even a NaN centre
/// (never built from finite triangles) lands inside the bins: the float `min`
/// turns it into `BINS - 1`, and the integer clamp would catch the conversion's
/// `i32::MIN`.
#[inline(always)]
fn bins(c: Vec3A, lo: Vec3A, scale: Vec3A) -> [usize; 3] {
    let t = ((c - lo) * scale).min(Vec3A::splat((BINS - 1) as f32));
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86-64 baseline.
        let k = unsafe { _mm_cvttps_epi32(t.into()) };
        let mut out = [0i32; 4];
        // SAFETY: four i32s into a four-i32 array.
        unsafe { _mm_storeu_si128(out.as_mut_ptr() as *mut __m128i, k) };
        [0, 1, 2].map(|a| (out[a] as u32 as usize).min(BINS - 1))
    }
    #[cfg(not(target_arch = "x86_64"))]
    t.to_array().map(|x| x as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxes(centres: impl IntoIterator<Item = Vec3A>, half: f32) -> Vec<Aabb> {
        centres
            .into_iter()
            .map(|c| Aabb::new(c - Vec3A::splat(half), c + Vec3A::splat(half)))
            .collect()
    }

    /// Every primitive in exactly one leaf, every box holding its children; returns
    /// the depth.
    fn check(bvh: &Bvh2, aabbs: &[Aabb]) -> usize {
        let mut seen = vec![false; aabbs.len()];
        let mut stack = vec![(0usize, 0usize)];
        let mut depth = 0;
        while let Some((i, d)) = stack.pop() {
            depth = depth.max(d);
            let n = &bvh.nodes[i];
            if n.is_leaf() {
                for &p in &bvh.primitive_indices
                    [n.first_index as usize..(n.first_index + n.prim_count) as usize]
                {
                    assert!(!seen[p as usize], "primitive {p} twice");
                    seen[p as usize] = true;
                    let b = &aabbs[p as usize];
                    assert!(n.aabb.min.cmple(b.min).all() && n.aabb.max.cmpge(b.max).all());
                }
            } else {
                for c in [n.first_index as usize, n.first_index as usize + 1] {
                    let k = &bvh.nodes[c].aabb;
                    assert!(n.aabb.min.cmple(k.min).all() && n.aabb.max.cmpge(k.max).all());
                    stack.push((c, d + 1));
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "every primitive in a leaf");
        depth
    }

    #[test]
    fn random_boxes_make_a_valid_balanced_tree() {
        let mut rng = crate::random::SplitMix64::new(5);
        let aabbs = boxes(
            (0..20_000).map(|_| Vec3A::new(rng.f32(), rng.f32(), rng.f32())),
            0.01,
        );
        let bvh = build(&aabbs);
        assert_eq!(bvh.nodes.len(), 2 * aabbs.len() - 1);
        assert!(check(&bvh, &aabbs) < 40);
        // Coincident boxes (no centroid extent) are split in halves.
        let same = boxes(std::iter::repeat_n(Vec3A::ONE, 1000), 0.5);
        assert!(check(&build(&same), &same) <= 10);
        assert_eq!(build(&same[..1]).nodes.len(), 1);
        assert!(build(&[]).nodes.is_empty());
    }

    #[test]
    fn bins_truncate_clamp_and_survive_nan() {
        let (lo, scale) = (Vec3A::ZERO, Vec3A::new(BINS as f32, 1.0, 0.0));
        // Truncation, the top edge clamped into the last bin, a zero scale.
        assert_eq!(
            bins(Vec3A::new(0.99 / BINS as f32, 0.5, 7.0), lo, scale),
            [0, 0, 0]
        );
        assert_eq!(
            bins(Vec3A::new(1.0, 15.9, 3.0), lo, scale),
            [BINS - 1, 15, 0]
        );
        assert_eq!(
            bins(Vec3A::new(2.0, 100.0, 0.0), lo, scale),
            [BINS - 1, BINS - 1, 0]
        );
        // A NaN centre (never built from finite triangles) stays inside the bins.
        let k = bins(Vec3A::splat(f32::NAN), lo, scale);
        assert!(k.iter().all(|&k| k < BINS), "{k:?}");
    }

    #[test]
    fn lopsided_centroids_stay_shallow() {
        // Centroids at powers of two: every binned split peels off the top few,
        // so the binned tree is about 50 deep; from depth 8 on the median split
        // halves what is left.
        let aabbs = boxes(
            (-126..127).map(|i| Vec3A::new(2f32.powi(i), 0.0, 0.0)),
            0.25,
        );
        assert!(check(&build_with(&aabbs, u32::MAX), &aabbs) > 30);
        let depth = check(&build_with(&aabbs, 8), &aabbs);
        assert!(depth <= 8 + 9, "depth {depth}");
    }
}
