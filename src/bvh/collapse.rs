//! From a binary tree to raypick's 8-wide nodes and four-triangle leaf blocks.
//!
//! obvhs (PLOC) or [`super::sah`] builds a binary tree with one primitive per leaf;
//! this module turns it into [`WideNode`]s the way wide-BVH builders usually do: a
//! node starts with the two children of a binary node and repeatedly opens its
//! largest child (by surface area) until it has eight, and a subtree of at most
//! [`LEAF_TRIANGLES`] triangles becomes a leaf, stored as one [`TriBlock`] (with the
//! triangles' ids) the kernel tests in one go. A child that would make a bottom node
//! (at most eight leaves) is kept whole while a larger one can be opened, so bottom
//! nodes come out full rather than many nodes of two or three leaves. A node lists
//! its leaf children first, then larger boxes first (the order `any` walks). Child
//! boxes are the binary nodes' boxes, exact in f32 (no quantisation), so the wide
//! tree is as tight as the binary one. Leaves start at a block boundary; lanes
//! past a leaf's count are padding, with id [`PADDING`].
//!
//! A tree primitive can stand for several triangles (triangles with identical boxes
//! are built as one, see `group_identical` in `build`); a leaf then holds
//! them all, and a leaf larger than a node's count field can say is spread over extra
//! nodes whose children share its box.

use super::node::WideNode;
use crate::intersect::TriBlock;
use glam::Vec3;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;

/// Subtrees with at most this many triangles become one leaf (one block).
pub const LEAF_TRIANGLES: u32 = 4;
/// The id of an unused lane of a leaf's last block.
pub const PADDING: u32 = u32::MAX;
/// The most triangles one leaf child can reference (its count is a `u16`).
pub(super) const COUNT_MAX: usize = u16::MAX as usize;

/// The collapsed tree: nodes (the root first) and leaf blocks (with the triangle id
/// of each lane, [`PADDING`] for unused ones).
#[derive(Default)]
pub struct Wide {
    pub nodes: Vec<WideNode>,
    pub blocks: Vec<TriBlock>,
}

/// The triangles each tree primitive stands for: one id each, or (when triangles
/// were grouped) the CSR ranges `flat[offsets[p]..offsets[p + 1]]`.
#[derive(Clone, Copy)]
pub enum Members<'a> {
    One(&'a [u32]),
    Groups { offsets: &'a [u32], flat: &'a [u32] },
}

impl Members<'_> {
    #[inline(always)]
    fn of(&self, p: u32) -> &[u32] {
        match self {
            Members::One(ids) => std::slice::from_ref(&ids[p as usize]),
            Members::Groups { offsets, flat } => {
                &flat[offsets[p as usize] as usize..offsets[p as usize + 1] as usize]
            }
        }
    }
}

/// The binary nodes that become one wide node's children: `ids[..n]`, and
/// whether each is opened into a wide node of its own (`open`; else it becomes a
/// leaf).
struct Kids {
    ids: [u32; 8],
    open: [bool; 8],
    n: usize,
}

/// What a child slot refers to.
enum Child {
    Inner(u32),
    Leaf { first_block: u32, count: u16 },
}

#[derive(Clone, Copy)]
struct Input<'a> {
    bvh2: &'a Bvh2,
    members: Members<'a>,
    triangles: &'a [[Vec3; 3]],
    /// Per binary node: the triangles below it, capped at `LEAF_TRIANGLES + 1`;
    /// binary leaves (which cannot be opened) count 0.
    small: &'a [u8],
    /// Per binary node: the wide leaves its subtree becomes when opened all the way
    /// (subtrees of at most `LEAF_TRIANGLES` triangles are one), saturating at 255.
    leaves: &'a [u8],
}

/// [`Input::small`] and [`Input::leaves`] for every node of `bvh2`: one backward
/// pass when children come after their parents (as PLOC leaves them), else a
/// post-order walk.
fn small_counts(bvh2: &Bvh2, members: Members<'_>) -> (Vec<u8>, Vec<u8>) {
    let nodes = &bvh2.nodes;
    let cap = LEAF_TRIANGLES as usize + 1;
    let mut tris = vec![0u8; nodes.len()];
    let mut small = vec![0u8; nodes.len()];
    let mut leaves = vec![0u8; nodes.len()];
    let visit = |i: usize, tris: &mut [u8], small: &mut [u8], leaves: &mut [u8]| {
        let n = &nodes[i];
        if n.is_leaf() {
            let first = n.first_index as usize;
            let mut c = 0;
            for &p in &bvh2.primitive_indices[first..first + n.prim_count as usize] {
                c += members.of(p).len();
            }
            tris[i] = c.min(cap) as u8;
            leaves[i] = 1;
        } else {
            let l = n.first_index as usize;
            let c = (tris[l] as usize + tris[l + 1] as usize).min(cap) as u8;
            tris[i] = c;
            small[i] = c;
            leaves[i] = if c <= LEAF_TRIANGLES as u8 {
                1
            } else {
                leaves[l].saturating_add(leaves[l + 1])
            };
        }
    };
    if bvh2.children_are_ordered_after_parents {
        for i in (0..nodes.len()).rev() {
            visit(i, &mut tris, &mut small, &mut leaves);
        }
    } else {
        let mut order = Vec::with_capacity(nodes.len());
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            order.push(i);
            let n = &nodes[i as usize];
            if !n.is_leaf() {
                stack.push(n.first_index);
                stack.push(n.first_index + 1);
            }
        }
        for &i in order.iter().rev() {
            visit(i as usize, &mut tris, &mut small, &mut leaves);
        }
    }
    (small, leaves)
}

struct Collapser<'a> {
    input: Input<'a>,
    out: Wide,
    /// Binary nodes waiting to become wide nodes, with the wide node they fill.
    work: Vec<(u32, u32)>,
    tris: Vec<u32>,
    stack: Vec<u32>,
}

/// Pending subtrees at which the sequential top of the collapse hands over to
/// parallel tasks.
const TASKS: usize = 32;

/// Collapses `bvh2`, whose primitive `p` stands for the triangles `members.of(p)`
/// (ids into `triangles`). The top of the tree is collapsed in order until
/// `TASKS` subtrees are pending; those are collapsed in parallel and appended.
pub fn collapse(bvh2: &Bvh2, members: Members<'_>, triangles: &[[Vec3; 3]]) -> Wide {
    use rayon::prelude::*;
    if bvh2.nodes.is_empty() {
        return Wide::default();
    }
    let (small, leaves) = small_counts(bvh2, members);
    let input = Input {
        bvh2,
        members,
        triangles,
        small: &small,
        leaves: &leaves,
    };
    let (top, pending) = collapse_top(input);
    let parts: Vec<Wide> = pending
        .par_iter()
        .map(|&(b, _)| collapse_subtree(input, b))
        .collect();
    append(top, &parts, &pending)
}

/// The top of the tree, collapsed breadth first (so the pending subtrees are of
/// similar size) until [`TASKS`] subtrees are pending: the nodes so far, and the
/// pending `(binary node, wide node)` pairs.
fn collapse_top(input: Input<'_>) -> (Wide, Vec<(u32, u32)>) {
    let mut top = Collapser::new(input);
    top.out.nodes.push(WideNode::EMPTY);
    if top.opens(0) {
        top.work.push((0, 0));
    } else {
        // A root small enough for one leaf: a wide root with that one child.
        let child = top.leaf_of(0);
        top.out.nodes[0].set(0, &input.bvh2.nodes[0].aabb, child);
    }
    let mut head = 0;
    while head < top.work.len() && top.work.len() - head < TASKS {
        let (b, w) = top.work[head];
        head += 1;
        top.fill(b, w);
    }
    let pending = top.work.split_off(head);
    (top.out, pending)
}

/// The subtree under binary node `b`, collapsed on its own: its root is node 0.
fn collapse_subtree(input: Input<'_>, b: u32) -> Wide {
    let mut c = Collapser::new(input);
    c.out.nodes.push(WideNode::EMPTY);
    c.work.push((b, 0));
    while let Some((b, w)) = c.work.pop() {
        c.fill(b, w);
    }
    c.out
}

/// `out` with the collapsed `parts` of its `pending` subtrees put in place.
///
/// Each part's root fills the node reserved for it; its other nodes are
/// appended, so its node `k >= 1` lands at `base + k - 1`, and its blocks at
/// `block_base` on. The copies are made in parallel, straight into place.
fn append(mut out: Wide, parts: &[Wide], pending: &[(u32, u32)]) -> Wide {
    use rayon::prelude::*;
    let (mut base, mut block_base) = (out.nodes.len(), out.blocks.len());
    let mut bases = Vec::with_capacity(parts.len());
    for part in parts {
        bases.push((base as u32, block_base as u32));
        base += part.nodes.len() - 1;
        block_base += part.blocks.len();
    }
    for ((part, &(_, w)), &(base, block_base)) in parts.iter().zip(pending).zip(&bases) {
        out.nodes[w as usize] = rebased(part.nodes[0], base, block_base);
    }
    let (nodes, blocks) = (out.nodes.len(), out.blocks.len());
    out.nodes.reserve_exact(base - nodes);
    out.blocks.reserve_exact(block_base - blocks);
    let mut node_rest = &mut out.nodes.spare_capacity_mut()[..base - nodes];
    let mut block_rest = &mut out.blocks.spare_capacity_mut()[..block_base - blocks];
    let mut jobs = Vec::with_capacity(parts.len());
    for (part, &bases) in parts.iter().zip(&bases) {
        let (n, rest) = std::mem::take(&mut node_rest).split_at_mut(part.nodes.len() - 1);
        let (b, brest) = std::mem::take(&mut block_rest).split_at_mut(part.blocks.len());
        (node_rest, block_rest) = (rest, brest);
        jobs.push((part, n, b, bases));
    }
    jobs.into_par_iter()
        .for_each(|(part, n, b, (base, block_base))| {
            for (to, &from) in n.iter_mut().zip(&part.nodes[1..]) {
                to.write(rebased(from, base, block_base));
            }
            for (to, &from) in b.iter_mut().zip(&part.blocks) {
                to.write(from);
            }
        });
    // SAFETY: the loop above wrote every element of both spare ranges (the
    // parts' sizes sum to them), and nothing else touched the vectors.
    unsafe {
        out.nodes.set_len(base);
        out.blocks.set_len(block_base);
    }
    out
}

/// A part's node moved into the whole tree: its inner children's indices shifted
/// by `base - 1`, its leaves' first blocks by `block_base`.
#[inline]
fn rebased(mut n: WideNode, base: u32, block_base: u32) -> WideNode {
    for slot in 0..8 {
        if n.valid & (1 << slot) == 0 {
            continue;
        }
        if n.inner & (1 << slot) != 0 {
            n.child[slot] += base - 1;
        } else {
            n.child[slot] += block_base;
        }
    }
    n
}

impl<'a> Collapser<'a> {
    fn new(input: Input<'a>) -> Collapser<'a> {
        Collapser {
            input,
            out: Wide::default(),
            work: Vec::new(),
            tris: Vec::new(),
            stack: Vec::new(),
        }
    }

    /// Whether binary node `b` becomes an inner wide node (else a leaf): it is
    /// inner and has more than [`LEAF_TRIANGLES`] triangles below it.
    #[inline(always)]
    fn opens(&self, b: u32) -> bool {
        self.input.small[b as usize] > LEAF_TRIANGLES as u8
    }

    /// Fills wide node `w` from binary inner node `b`.
    fn fill(&mut self, b: u32, w: u32) {
        let kids = self.open_up(b);
        self.place(w, &kids);
    }

    /// The children of binary inner node `b` for one wide node: its two children,
    /// opened while there are slots (see [`Kids`]).
    fn open_up(&self, b: u32) -> Kids {
        let nodes = &self.input.bvh2.nodes;
        let first = nodes[b as usize].first_index;
        let mut kids = Kids {
            ids: [first, first + 1, 0, 0, 0, 0, 0, 0],
            open: [false; 8],
            n: 2,
        };
        kids.open[..2].copy_from_slice(&[self.opens(first), self.opens(first + 1)]);
        let leaves = |k: u32| self.input.leaves[k as usize] as usize;
        // Children that would make a bottom node (at most eight leaves) are kept
        // whole while a larger one can be opened, so bottom nodes come out full
        // instead of many nodes of two or three leaves; then any child whose
        // leaves all fit in the free slots is inlined. A node over at most eight
        // leaves thus holds them all.
        while kids.n < 8 {
            let free = 8 - kids.n;
            let i = self
                .largest_open(&kids, &|k| leaves(k) > 8)
                .or_else(|| self.largest_open(&kids, &|k| leaves(k) <= free + 1));
            let Some(i) = i else { break };
            let (k, n) = (nodes[kids.ids[i] as usize].first_index, kids.n);
            (kids.ids[i], kids.ids[n]) = (k, k + 1);
            (kids.open[i], kids.open[n]) = (self.opens(k), self.opens(k + 1));
            kids.n += 1;
        }
        kids
    }

    /// Which child to open next: the largest by surface area among the openable
    /// ones that `fits` allows (the first of equal ones).
    fn largest_open(&self, kids: &Kids, fits: &dyn Fn(u32) -> bool) -> Option<usize> {
        let nodes = &self.input.bvh2.nodes;
        let mut best: Option<(usize, f32)> = None;
        for i in 0..kids.n {
            if kids.open[i] && fits(kids.ids[i]) {
                let area = nodes[kids.ids[i] as usize].aabb.half_area();
                if best.is_none_or(|(_, a)| area > a) {
                    best = Some((i, area));
                }
            }
        }
        best.map(|(i, _)| i)
    }

    /// Puts `kids` into wide node `w` in slot order, queueing the inner ones.
    ///
    /// Slot order is the order `any` takes children in (see `Bvh::any`): leaves
    /// first, where a hit ends the walk at once, then larger boxes, which more
    /// rays cross. Closest hits and the nodes' contents do not depend on it.
    /// (A leaf too large for one count field becomes an inner node of leaves,
    /// but keeps its leaf's place.)
    fn place(&mut self, w: u32, kids: &Kids) {
        let nodes = &self.input.bvh2.nodes;
        let (n, open) = (kids.n, &kids.open);
        let mut order: [usize; 8] = std::array::from_fn(|i| i);
        order[..n].sort_by(|&x, &y| {
            let area = |i: usize| nodes[kids.ids[i] as usize].aabb.half_area();
            open[x].cmp(&open[y]).then(area(y).total_cmp(&area(x)))
        });
        for (slot, &i) in order[..n].iter().enumerate() {
            let k = kids.ids[i];
            let child = if open[i] {
                let c = self.out.nodes.len() as u32;
                self.out.nodes.push(WideNode::EMPTY);
                self.work.push((k, c));
                Child::Inner(c)
            } else {
                self.leaf_of(k)
            };
            self.out.nodes[w as usize].set(slot, &nodes[k as usize].aabb, child);
        }
    }

    /// The leaf for the subtree under binary node `b`.
    fn leaf_of(&mut self, b: u32) -> Child {
        let mut tris = std::mem::take(&mut self.tris);
        tris.clear();
        self.stack.clear();
        self.stack.push(b);
        let bvh2 = self.input.bvh2;
        while let Some(i) = self.stack.pop() {
            let n = &bvh2.nodes[i as usize];
            if n.is_leaf() {
                let first = n.first_index as usize;
                for &p in &bvh2.primitive_indices[first..first + n.prim_count as usize] {
                    tris.extend_from_slice(self.input.members.of(p));
                }
            } else {
                // Left child first: pushed last.
                self.stack.push(n.first_index + 1);
                self.stack.push(n.first_index);
            }
        }
        let aabb = bvh2.nodes[b as usize].aabb;
        let child = self.leaf(&tris, &aabb);
        self.tris = tris;
        child
    }

    /// A leaf over `tris`; more than [`COUNT_MAX`] are spread over extra nodes that
    /// share `aabb`.
    fn leaf(&mut self, tris: &[u32], aabb: &Aabb) -> Child {
        if tris.len() <= COUNT_MAX {
            let first_block = self.out.blocks.len() as u32;
            for chunk in tris.chunks(4) {
                let mut block = TriBlock {
                    id: [PADDING; 4],
                    ..TriBlock::default()
                };
                for (lane, &id) in chunk.iter().enumerate() {
                    block.set(lane, id, &self.input.triangles[id as usize]);
                }
                self.out.blocks.push(block);
            }
            return Child::Leaf {
                first_block,
                count: tris.len() as u16,
            };
        }
        let w = self.out.nodes.len() as u32;
        self.out.nodes.push(WideNode::EMPTY);
        let part = tris.len().div_ceil(8);
        for (slot, chunk) in tris.chunks(part).enumerate() {
            let child = self.leaf(chunk, aabb);
            self.out.nodes[w as usize].set(slot, aabb, child);
        }
        Child::Inner(w)
    }
}

impl WideNode {
    /// An empty node: no valid child.
    pub const EMPTY: WideNode = WideNode {
        planes: [[0.0; 8]; 6],
        child: [0; 8],
        count: [0; 8],
        valid: 0,
        inner: 0,
    };

    fn set(&mut self, slot: usize, aabb: &Aabb, child: Child) {
        let (mn, mx) = (aabb.min, aabb.max);
        for a in 0..3 {
            self.planes[2 * a][slot] = mn[a];
            self.planes[2 * a + 1][slot] = mx[a];
        }
        self.valid |= 1 << slot;
        match child {
            Child::Inner(node) => {
                self.child[slot] = node;
                self.inner |= 1 << slot;
            }
            Child::Leaf { first_block, count } => {
                self.child[slot] = first_block;
                self.count[slot] = count;
            }
        }
    }
}
