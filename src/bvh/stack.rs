//! The traversal stack every walk uses, and where a node's children go on it.
//!
//! A [`Stack`] never clamps: entries past its inline part move to a Vec, so a walk
//! of any depth loses no child. [`places`] gives each child of a node its place
//! above the current top in one step, so children pop nearest first (ties by
//! lowest slot) or, for `any`, in slot order, without a compare-and-move loop.

use super::node::ChildTest;

/// What the traversal stacks hold: a copyable entry with a filler value.
pub(super) trait StackEntry: Copy {
    const EMPTY: Self;
}

/// Where the children in `mask` go on the stack (see [`Stack::push_placed`]):
/// nearest by `near` on top, ties by lowest slot; with `SLOT_ORDER` (`any`), by
/// slot alone.
///
/// # Safety
/// The CPU must support `T`'s instruction set.
#[inline(always)]
pub(super) unsafe fn places<T: ChildTest, const SLOT_ORDER: bool>(
    near: &[f32; 8],
    mask: u32,
) -> [u32; 8] {
    if SLOT_ORDER {
        std::array::from_fn(|i| (mask >> i >> 1).count_ones())
    } else {
        // SAFETY: forwarded from the caller.
        unsafe { T::farther(near, mask) }
    }
}

/// The traversal stack: [`INLINE`] entries inline; when a node's children would not
/// fit, the bottom half moves to a Vec (and comes back when the inline part
/// empties), so the stack is never clamped and the top is always contiguous.
pub(super) struct Stack<E: StackEntry> {
    inline: [E; INLINE],
    len: usize,
    spill: Vec<E>,
}

/// Entries a [`Stack`] holds inline.
const INLINE: usize = 64;

impl<E: StackEntry> Stack<E> {
    #[inline(always)]
    pub(super) fn new() -> Self {
        Stack {
            inline: [E::EMPTY; INLINE],
            len: 0,
            spill: Vec::new(),
        }
    }

    /// Empties the stack.
    #[inline(always)]
    pub(super) fn clear(&mut self) {
        self.len = 0;
        self.spill.clear();
    }

    /// Makes room for eight pushes.
    #[inline(always)]
    pub(super) fn make_room(&mut self) {
        if self.len + 8 > INLINE {
            self.spill_bottom();
        }
    }

    #[cold]
    fn spill_bottom(&mut self) {
        let half = INLINE / 2;
        self.spill.extend_from_slice(&self.inline[..half]);
        self.inline.copy_within(half..self.len, 0);
        self.len -= half;
    }

    /// Pushes after [`Stack::make_room`] (at most eight times).
    #[inline(always)]
    pub(super) fn push(&mut self, e: E) {
        self.inline[self.len] = e;
        self.len += 1;
    }

    /// Pushes the entries of the slots in `mask` (after [`Stack::make_room`]),
    /// slot `s`'s `place[s]` above the current top ([`places`]).
    #[inline(always)]
    pub(super) fn push_placed(&mut self, mask: u32, place: &[u32; 8], entry: impl Fn(usize) -> E) {
        let base = self.len;
        let mut m = mask;
        while m != 0 {
            let slot = m.trailing_zeros() as usize;
            m &= m - 1;
            self.inline[base + place[slot] as usize] = entry(slot);
        }
        self.len += mask.count_ones() as usize;
    }

    /// Pops right after pushes (the inline part is not empty).
    #[inline(always)]
    pub(super) fn pop_unchecked(&mut self) -> E {
        self.len -= 1;
        self.inline[self.len]
    }

    #[inline(always)]
    pub(super) fn pop(&mut self) -> Option<E> {
        if self.len == 0 {
            if self.spill.is_empty() {
                return None;
            }
            self.refill();
        }
        self.len -= 1;
        Some(self.inline[self.len])
    }

    #[cold]
    fn refill(&mut self) {
        let k = self.spill.len().min(INLINE / 2);
        let from = self.spill.len() - k;
        self.inline[..k].copy_from_slice(&self.spill[from..]);
        self.spill.truncate(from);
        self.len = k;
    }
}

#[cfg(test)]
mod tests {
    use super::super::node::{self, SimdPath};
    use super::*;

    /// A test entry: a child id and its distance.
    #[derive(Clone, Copy, Debug, PartialEq)]
    struct Entry {
        child: u32,
        dist: f32,
    }

    impl StackEntry for Entry {
        const EMPTY: Entry = Entry {
            child: 0,
            dist: 0.0,
        };
    }

    fn e(child: u32, dist: f32) -> Entry {
        Entry { child, dist }
    }

    #[test]
    fn stack_spills_past_its_inline_part_and_pops_in_order() {
        let mut s = Stack::new();
        for i in 0..500u32 {
            if i % 8 == 0 {
                s.make_room();
            }
            s.push(e(i, i as f32));
        }
        assert!(!s.spill.is_empty());
        for i in (0..500u32).rev() {
            assert_eq!(s.pop(), Some(e(i, i as f32)));
        }
        assert_eq!(s.pop(), None);
    }

    /// The children of `mask` placed by `places` on every child-test path this
    /// CPU has, in the order they pop (an entry pushed before them pops last).
    fn pop_order<const SLOT_ORDER: bool>(near: &[f32; 8], mask: u32) -> Vec<Vec<u32>> {
        let mut paths = vec![SimdPath::Scalar];
        if SimdPath::Avx2.available() {
            paths.push(SimdPath::Avx2);
        }
        let mut orders = Vec::new();
        for path in paths {
            // SAFETY: only paths this CPU has.
            let place = unsafe {
                match path {
                    #[cfg(target_arch = "x86_64")]
                    SimdPath::Avx2 => places::<node::Avx2, SLOT_ORDER>(near, mask),
                    _ => places::<node::Scalar, SLOT_ORDER>(near, mask),
                }
            };
            let mut s = Stack::new();
            s.make_room();
            s.push(e(99, -1.0));
            s.make_room();
            s.push_placed(mask, &place, |slot| e(slot as u32, near[slot]));
            let mut order: Vec<u32> = std::iter::from_fn(|| s.pop().map(|x| x.child)).collect();
            assert_eq!(
                order.pop(),
                Some(99),
                "{path:?}: the entry below stays below"
            );
            orders.push(order);
        }
        orders
    }

    #[test]
    fn placed_children_pop_nearest_first_ties_by_lowest_slot() {
        let mut near = [9.0; 8];
        for (slot, d) in [(7, 3.0), (5, 1.0), (4, 3.0), (2, 1.0), (0, 2.0)] {
            near[slot] = d;
        }
        let mask = 0b1011_0101;
        for order in pop_order::<false>(&near, mask) {
            assert_eq!(order, [2, 5, 0, 4, 7]);
        }
        for order in pop_order::<true>(&near, mask) {
            assert_eq!(order, [0, 2, 4, 5, 7]);
        }
    }

    /// Placed children pop in the order of a stable sort by distance (so ties by
    /// slot), on both child-test paths, with ties, signed zeros and infinities;
    /// in slot order with `SLOT_ORDER`.
    #[test]
    fn placed_children_pop_in_stable_sorted_order() {
        let mut rng = crate::random::SplitMix64::new(11);
        let values = [
            0.0,
            -0.0,
            1.0,
            f32::NEG_INFINITY,
            2.5,
            f32::INFINITY,
            0.5,
            3.0,
        ];
        for _ in 0..20_000 {
            let mask = (rng.next_u64() & 0xff) as u32;
            let near: [f32; 8] = std::array::from_fn(|_| {
                let k = rng.next_u64() as usize;
                if k.is_multiple_of(3) {
                    rng.f32() * 4.0
                } else {
                    values[k % values.len()]
                }
            });
            let mut want: Vec<u32> = (0..8).filter(|&s| mask & (1 << s) != 0).collect();
            for got in pop_order::<true>(&near, mask) {
                assert_eq!(got, want, "slot order, mask {mask:#x}");
            }
            want.sort_by(|&a, &b| near[a as usize].partial_cmp(&near[b as usize]).unwrap());
            for got in pop_order::<false>(&near, mask) {
                assert_eq!(got, want, "mask {mask:#x} near {near:?}");
            }
        }
    }
}
