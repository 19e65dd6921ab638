//! A top-down binned SAH build of the binary tree that [`super::collapse`] turns
//! into wide nodes: the alternative to obvhs's PLOC for when tracing dominates.
//!
//! Each node's primitives are binned by centroid along each axis (`BINS` bins);
//! the split with the lowest surface-area cost is taken, and the primitives are
//! partitioned in place. Leaves hold one primitive, like PLOC's. Below a depth
//! of [`DEEP`] (centroids spaced so that every split is lopsided) nodes split at
//! the median instead, so the recursion stays shallow. Node slots are known in
//! advance (a subtree over `n` primitives has `2n - 1` nodes), so the
//! two halves of a split are built in parallel into disjoint parts of one array.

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
    let centers: Vec<[f32; 3]> = aabbs.iter().map(|b| b.center().into()).collect();
    let mut prims: Vec<u32> = (0..n as u32).collect();
    let mut nodes = vec![Bvh2Node::new(Aabb::empty(), 0, 0); 2 * n - 1];
    let bounds = aabbs.iter().fold(Aabb::empty(), |a, b| a.union(b));
    let (root, below) = nodes.split_at_mut(1);
    let input = Input {
        aabbs,
        centers: &centers,
        deep,
    };
    subtree(&input, &mut prims, 0, 0, bounds, &mut root[0], below, 1);
    Bvh2 {
        nodes,
        primitive_indices: prims,
        children_are_ordered_after_parents: true,
        ..Bvh2::default()
    }
}

struct Input<'a> {
    aabbs: &'a [Aabb],
    centers: &'a [[f32; 3]],
    /// Depth from which nodes split at the median.
    deep: u32,
}

/// Builds the subtree over `prims` (at `first` in the final primitive order, at
/// `depth`) with box `bounds`: its root into `me`, its other nodes into `below`,
/// which starts at node index `below_at`.
#[allow(clippy::too_many_arguments)]
fn subtree(
    input: &Input,
    prims: &mut [u32],
    first: u32,
    depth: u32,
    bounds: Aabb,
    me: &mut Bvh2Node,
    below: &mut [Bvh2Node],
    below_at: u32,
) {
    let n = prims.len();
    if n == 1 {
        *me = Bvh2Node::new(bounds, 1, first);
        return;
    }
    let (left_n, left_box, right_box) = split(input, prims, depth >= input.deep);
    *me = Bvh2Node::new(bounds, 0, below_at);
    let (pair, rest) = below.split_at_mut(2);
    let (left_below, right_below) = rest.split_at_mut(2 * (left_n - 1));
    let (left_me, right_me) = pair.split_at_mut(1);
    let (left_prims, right_prims) = prims.split_at_mut(left_n);
    let left_at = below_at + 2;
    let right_at = left_at + 2 * (left_n as u32 - 1);
    let mut left = || {
        subtree(
            input,
            left_prims,
            first,
            depth + 1,
            left_box,
            &mut left_me[0],
            left_below,
            left_at,
        )
    };
    let mut right = || {
        subtree(
            input,
            right_prims,
            first + left_n as u32,
            depth + 1,
            right_box,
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

/// Partitions `prims` by the cheapest binned split (or, if `median`, at the
/// centroid median of the widest axis); returns the left count (at least 1, less
/// than `prims.len()`) and both boxes.
fn split(input: &Input, prims: &mut [u32], median: bool) -> (usize, Aabb, Aabb) {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for &p in prims.iter() {
        let c = input.centers[p as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
        }
    }
    let union = |ps: &[u32]| {
        ps.iter()
            .fold(Aabb::empty(), |acc, &p| acc.union(&input.aabbs[p as usize]))
    };
    if median {
        let axis = (0..3)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap_or(0);
        let mid = prims.len() / 2;
        prims.select_nth_unstable_by(mid, |&p, &q| {
            let (c, d) = (
                input.centers[p as usize][axis],
                input.centers[q as usize][axis],
            );
            c.total_cmp(&d).then(p.cmp(&q))
        });
        return (mid, union(&prims[..mid]), union(&prims[mid..]));
    }
    // Cost, axis, bin, bin scale of the best split so far.
    let mut best: Option<(f32, usize, usize, f32)> = None;
    for a in 0..3 {
        let extent = hi[a] - lo[a];
        if extent <= 0.0 || !extent.is_finite() {
            continue;
        }
        let scale = BINS as f32 / extent;
        let mut count = [0u32; BINS];
        let mut boxes = [Aabb::empty(); BINS];
        for &p in prims.iter() {
            let b = bin(input.centers[p as usize][a], lo[a], scale);
            count[b] += 1;
            boxes[b] = boxes[b].union(&input.aabbs[p as usize]);
        }
        let mut right_cost = [0.0f32; BINS];
        let (mut acc, mut acc_n) = (Aabb::empty(), 0u32);
        for b in (1..BINS).rev() {
            acc = acc.union(&boxes[b]);
            acc_n += count[b];
            right_cost[b] = if acc_n > 0 {
                acc.half_area() * acc_n as f32
            } else {
                0.0
            };
        }
        let (mut acc, mut acc_n) = (Aabb::empty(), 0u32);
        for b in 0..BINS - 1 {
            acc = acc.union(&boxes[b]);
            acc_n += count[b];
            if acc_n == 0 || acc_n as usize == prims.len() {
                continue;
            }
            let cost = acc.half_area() * acc_n as f32 + right_cost[b + 1];
            if best.is_none_or(|(c, ..)| cost < c) {
                best = Some((cost, a, b, scale));
            }
        }
    }
    let left_n = match best {
        Some((_, a, b, scale)) => {
            let mut i = 0;
            for j in 0..prims.len() {
                if bin(input.centers[prims[j] as usize][a], lo[a], scale) <= b {
                    prims.swap(i, j);
                    i += 1;
                }
            }
            i
        }
        None => prims.len() / 2,
    };
    let left_n = left_n.clamp(1, prims.len() - 1);
    (left_n, union(&prims[..left_n]), union(&prims[left_n..]))
}

#[inline]
fn bin(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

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
