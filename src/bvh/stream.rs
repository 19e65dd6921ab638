//! Incoherent rays walked in lockstep: [`LANES`] single-ray walkers stepped in
//! turn, one node or leaf each.
//!
//! Every ray's walk is exactly its own single-ray walk (same [`Walker`], same
//! order, same answer), but the independent walks overlap their memory and
//! arithmetic latencies. A walker whose ray is done takes the next ray at once, so
//! all lanes stay busy to the end of a run. Rays with `tmin < 0` (the signed child
//! test) are traced one at a time as they come.

use super::dispatch::Walk;
use super::leaf::LeafVisit;
use super::node::ChildTest;
use super::tree::{Bvh, Hit};
use super::walk::{Walker, signed};
use crate::intersect::Kernel;
use crate::ray::Ray;
use glam::Vec3;

/// How many rays [`Bvh::closest_many`] and [`Bvh::any_many`] walk in lockstep
/// (a lane takes the next ray when its ray is done).
pub const LANES: usize = 8;

/// The lanes of a stream: each lane's walker, its ray's prepared kernel data,
/// index, `tmax` and hit so far. A few kilobytes (each walker's stack), so set up
/// once per batch, not once per run.
pub(super) struct Lanes<K: Kernel, const ANY: bool> {
    ws: [Walker<false, ANY>; LANES],
    p: [K::Prepared; LANES],
    idx: [usize; LANES],
    tmax: [f32; LANES],
    hits: [Option<Hit>; LANES],
}

impl<K: Kernel, const ANY: bool> Lanes<K, ANY> {
    fn new(kernel: K) -> Self {
        let idle = Ray {
            origin: Vec3::ZERO,
            direction: Vec3::Z,
            tmin: 0.0,
            tmax: 0.0,
        };
        Lanes {
            ws: std::array::from_fn(|_| Walker::new(&idle, 0.0)),
            p: std::array::from_fn(|_| kernel.prepare(idle.origin, idle.direction)),
            idx: [0; LANES],
            tmax: [0.0; LANES],
            hits: [None; LANES],
        }
    }

    /// Starts lane `l` on ray `i`, `ray`.
    #[inline(always)]
    fn start(&mut self, l: usize, i: usize, ray: &Ray, kernel: K) {
        (self.idx[l], self.tmax[l], self.hits[l]) = (i, ray.tmax, None);
        self.ws[l].reset(ray, ray.tmax);
        self.p[l] = kernel.prepare(ray.origin, ray.direction);
    }

    /// One step of lane `l`'s walk over `rays`; false when its ray is done.
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    #[inline(always)]
    unsafe fn step<T: ChildTest, A: Fn(u32) -> bool>(
        &mut self,
        l: usize,
        bvh: &Bvh,
        rays: &[Ray],
        accept: &A,
    ) -> bool {
        let Lanes {
            ws,
            p,
            idx,
            tmax,
            hits,
        } = self;
        let mut leaves = LeafVisit::<K, A> {
            prepared: &p[l],
            tmin: rays[idx[l]].tmin,
            accept,
            hit: &mut hits[l],
        };
        // SAFETY: forwarded from the caller.
        unsafe {
            ws[l].step::<T>(bvh, &mut tmax[l], &mut |leaf, t: &mut f32| {
                leaves.visit::<ANY>(bvh, leaf, t)
            })
        }
    }
}

impl Bvh {
    /// `any` (`ANY`) or closest hits of `rays` into `out`, [`LANES`] walks at a
    /// time in lockstep; `lanes`, the walkers' state, is set up here on first use.
    pub(super) fn stream<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
        lanes: &mut Option<Lanes<K, ANY>>,
    ) {
        if rays.is_empty() {
            return;
        }
        if self.nodes.is_empty() {
            out.fill(None);
            return;
        }
        let lanes = lanes.get_or_insert_with(|| Lanes::new(kernel));
        self.dispatch(Stream {
            bvh: self,
            kernel,
            rays,
            accept,
            out,
            lanes,
        });
    }
}

/// One run of a stream (see [`Bvh::stream`]), as a [`Walk`]; the tree is not
/// empty.
struct Stream<'a, K: Kernel, A, const ANY: bool> {
    bvh: &'a Bvh,
    kernel: K,
    rays: &'a [Ray],
    accept: &'a A,
    out: &'a mut [Option<Hit>],
    lanes: &'a mut Lanes<K, ANY>,
}

impl<K: Kernel, A: Fn(u32) -> bool, const ANY: bool> Walk for Stream<'_, K, A, ANY> {
    type Output = ();

    #[inline(always)]
    unsafe fn walk<T: ChildTest>(self) {
        let Stream {
            bvh,
            kernel,
            rays,
            accept,
            out,
            lanes,
        } = self;
        let mut next = 0;
        // The next ray a walker can take; signed ones are traced on the way.
        let mut take = |out: &mut [Option<Hit>]| {
            while next < rays.len() {
                let i = next;
                next += 1;
                if signed(rays[i].tmin) {
                    out[i] = bvh.one::<K, ANY>(kernel, &rays[i], accept);
                } else {
                    return Some(i);
                }
            }
            None
        };
        let mut live: u32 = 0;
        for l in 0..LANES {
            if let Some(i) = take(out) {
                lanes.start(l, i, &rays[i], kernel);
                live |= 1 << l;
            }
        }
        while live != 0 {
            for l in 0..LANES {
                if live & (1 << l) == 0 {
                    continue;
                }
                // SAFETY: forwarded from the caller.
                if unsafe { lanes.step::<T, _>(l, bvh, rays, accept) } {
                    continue;
                }
                out[lanes.idx[l]] = lanes.hits[l];
                match take(out) {
                    Some(i) => lanes.start(l, i, &rays[i], kernel),
                    None => live &= !(1 << l),
                }
            }
        }
    }
}
