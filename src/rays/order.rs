//! The order a batch of rays is traced in: incoherent rays sorted so that rays
//! traced one after another on a thread start near each other and point the same
//! way, and so walk the same part of the tree while it is still in cache.
//!
//! Random rays over a large mesh are bound by memory latency: each one fetches its
//! own nodes and triangles. Grouped by a coarse cell of origin (within the batch's
//! bounds) and direction, neighbours in the order share most of their path. The
//! key interleaves 2 bits per dimension (a 6-D Morton code of 4096 cells; finer
//! cells traced no faster, docs/performance.md), sorted by a counting sort, stable,
//! so rays of one cell keep input order. Only the order changes:
//! every ray still gets the answer it gets alone, and results go back to input
//! order.

use super::Ray;
use glam::Vec3;
use rayon::prelude::*;

/// Bits per dimension of the key.
const BITS: u32 = 2;
const CELLS: f32 = (1 << BITS) as f32;
/// Number of distinct keys.
const KEYS: usize = 1 << (6 * BITS);

/// `SPREAD[x]`: the bits of `x` moved to bits 0, 6, 12, ...
const SPREAD: [u16; 1 << BITS] = {
    let mut t = [0u16; 1 << BITS];
    let mut x = 0;
    while x < t.len() {
        let mut b = 0;
        while b < BITS {
            t[x] |= ((x as u16 >> b) & 1) << (6 * b);
            b += 1;
        }
        x += 1;
    }
    t
};

/// The indices of `rays` in coherent order: grouped by the cell of origin and
/// direction, cells along a 6-D Morton curve, rays of one cell in input order (the
/// order is a function of the rays alone).
pub fn coherent(rays: &[Ray]) -> Vec<u32> {
    assert!(
        u32::try_from(rays.len()).is_ok(),
        "a batch holds fewer than 2^32 rays"
    );
    if rays.is_empty() {
        return Vec::new();
    }
    // A ray outside the sampled bounds goes to the edge cell, which changes only
    // how well it is grouped.
    let (lo, hi) = origin_bounds(rays, 4096);
    let extent = hi - lo;
    // Per axis: origin → cell, zero for a flat (or infinite) extent.
    let scale = Vec3::select(
        extent.cmpgt(Vec3::ZERO) & extent.is_finite_mask(),
        Vec3::splat(CELLS) / extent,
        Vec3::ZERO,
    );
    let keys: Vec<u16> = rays.par_iter().map(|r| key(r, lo, scale)).collect();
    // A counting sort in parallel parts: each part counts its keys, the starts
    // give key k of part p the places after key k of the parts before it (so the
    // sort is stable), and each part then writes its own places.
    const PART: usize = 1 << 16;
    let mut starts: Vec<Vec<u32>> = keys
        .par_chunks(PART)
        .map(|ks| {
            let mut count = vec![0u32; KEYS];
            for &k in ks {
                count[k as usize] += 1;
            }
            count
        })
        .collect();
    let mut total = 0;
    for k in 0..KEYS {
        for part in starts.iter_mut() {
            let n = part[k];
            part[k] = total;
            total += n;
        }
    }
    let mut order = vec![0u32; rays.len()];
    let slots = Slots::new(&mut order);
    keys.par_chunks(PART)
        .zip(starts.par_iter_mut())
        .enumerate()
        .for_each(|(p, (ks, start))| {
            for (j, &k) in ks.iter().enumerate() {
                let at = &mut start[k as usize];
                // SAFETY: the starts hand out each place of `order` exactly once
                // (they partition 0..len by key and part).
                unsafe { slots.set(*at as usize, (p * PART + j) as u32) };
                *at += 1;
            }
        });
    order
}

/// A slice filled from parallel tasks in an order no task can split off as its
/// own subslice (a permutation): each slot is written by exactly one task.
pub struct Slots<'a, T> {
    ptr: *mut T,
    len: usize,
    _slice: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: sharing `Slots` only lets tasks call `set`, whose contract rules out two
// writes to one slot; the values moved in are `Send`.
unsafe impl<T: Send> Sync for Slots<'_, T> {}

impl<'a, T: Copy> Slots<'a, T> {
    pub fn new(slice: &'a mut [T]) -> Self {
        Slots {
            ptr: slice.as_mut_ptr(),
            len: slice.len(),
            _slice: std::marker::PhantomData,
        }
    }

    /// Overwrites slot `i` (`T` is `Copy`: nothing needs dropping). Panics if `i`
    /// is out of range.
    ///
    /// # Safety
    /// No other write or read of slot `i` may happen while `self` lives.
    #[inline]
    pub unsafe fn set(&self, i: usize, value: T) {
        assert!(i < self.len, "slot {i} out of range");
        // SAFETY: in bounds (checked); the caller guarantees no concurrent access
        // to this slot, and the slice is borrowed mutably for 'a.
        unsafe { self.ptr.add(i).write(value) }
    }
}

/// The key of one ray: per level, direction z, y, x above origin z, y, x.
#[inline]
fn key(r: &Ray, lo: Vec3, scale: Vec3) -> u16 {
    // `as` saturates (NaN → 0), so every value lands in 0..CELLS.
    let cell = |x: f32| (x as u32).min((1 << BITS) - 1) as usize;
    let o = (r.origin - lo) * scale;
    let d = (r.direction + Vec3::ONE) * (CELLS / 2.0);
    let mut k = 0;
    for (shift, x) in [o.x, o.y, o.z, d.x, d.y, d.z].into_iter().enumerate() {
        k |= SPREAD[cell(x)] << shift;
    }
    k
}

/// Whether `rays`, in the order given, are already coherent: most neighbours start
/// at (nearly) the same point and point within about 6° of each other, as camera
/// rays do. Sorting those would only cost time. Looks at up to 1024 neighbour
/// pairs spread over the batch.
pub fn already_coherent(rays: &[Ray]) -> bool {
    if rays.len() < 2 {
        return true;
    }
    let (lo, hi) = origin_bounds(rays, 1024);
    let near = 0.01 * (hi - lo).length();
    let (mut pairs, mut alike) = (0usize, 0usize);
    for i in (0..rays.len() - 1).step_by(sample_step(rays.len(), 1024)) {
        let (a, b) = (&rays[i], &rays[i + 1]);
        pairs += 1;
        if crate::bvh::packet::alike(a.origin, a.direction, b.origin, b.direction, near) {
            alike += 1;
        }
    }
    2 * alike >= pairs
}

/// The stride that picks about `samples` of `n` items.
fn sample_step(n: usize, samples: usize) -> usize {
    (n / samples).max(1)
}

/// The bounds of the origins of about `samples` rays spread over `rays`.
fn origin_bounds(rays: &[Ray], samples: usize) -> (Vec3, Vec3) {
    rays.iter()
        .step_by(sample_step(rays.len(), samples))
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), r| {
            (lo.min(r.origin), hi.max(r.origin))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
        Ray {
            origin: Vec3::from(o),
            direction: Vec3::from(d).normalize(),
            tmin: 0.0,
            tmax: f32::INFINITY,
        }
    }

    #[test]
    fn spread_interleaves_every_sixth_bit() {
        assert_eq!(SPREAD[0b11], 1 | 1 << 6);
        assert_eq!(SPREAD[0b10], 1 << 6);
        assert_eq!(KEYS, 4096);
    }

    #[test]
    fn order_is_a_permutation_grouping_alike_rays() {
        // Two kinds of ray, interleaved: the order puts each kind together.
        let rays: Vec<Ray> = (0..1000)
            .map(|i| {
                if i % 2 == 0 {
                    ray([0.0, 0.0, i as f32 * 1e-3], [1.0, 0.0, 0.0])
                } else {
                    ray([5.0, 5.0, 5.0 + i as f32 * 1e-3], [-1.0, -1.0, 0.0])
                }
            })
            .collect();
        let order = coherent(&rays);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..1000).collect::<Vec<u32>>());
        let switches = order.windows(2).filter(|w| w[0] % 2 != w[1] % 2).count();
        assert_eq!(switches, 1, "each kind is one run");
    }

    #[test]
    fn degenerate_batches_keep_input_order() {
        // One origin, one direction: every key is equal, so ties go by index.
        let rays = vec![ray([1.0, 2.0, 3.0], [0.0, 0.0, -1.0]); 100];
        let order = coherent(&rays);
        assert_eq!(order, (0..100).collect::<Vec<u32>>());
        // Origins spread over an infinite extent do not break the key.
        let wild = [
            ray([f32::MAX, 0.0, 0.0], [1.0, 0.0, 0.0]),
            ray([-f32::MAX, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ];
        assert_eq!(coherent(&wild).len(), 2);
        assert!(coherent(&[]).is_empty());
    }

    #[test]
    fn camera_rays_are_coherent_and_random_rays_are_not() {
        let camera: Vec<Ray> = (0..4096)
            .map(|i| {
                let (x, y) = ((i % 64) as f32 / 64.0 - 0.5, (i / 64) as f32 / 64.0 - 0.5);
                ray([0.0, 0.0, 3.0], [x, y, -1.0])
            })
            .collect();
        assert!(already_coherent(&camera));
        let mut rng = crate::random::SplitMix64::new(7);
        let random: Vec<Ray> = (0..4096)
            .map(|_| {
                let o = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 4.0;
                ray(o.into(), rng.unit_vector().into())
            })
            .collect();
        assert!(!already_coherent(&random));
        // Sorting random rays makes them more alike, neighbour to neighbour.
        let sorted: Vec<Ray> = coherent(&random)
            .iter()
            .map(|&i| random[i as usize])
            .collect();
        let closeness = |rs: &[Ray]| -> f32 {
            rs.windows(2)
                .map(|w| {
                    w[0].origin.distance(w[1].origin) + w[0].direction.distance(w[1].direction)
                })
                .sum()
        };
        assert!(closeness(&sorted) < 0.5 * closeness(&random));
    }
}
