//! Tracing rays against a scene: the kernel and culling chosen once, every query.
//!
//! A [`Tracer`] dispatches the kernel choice to a monomorphised BVH walk and applies
//! culling with the facing rule of [`crate::surface`], so every command and every
//! caller of the library answers the same question the same way.

use super::{Cull, Query, Traced};
use crate::bvh::{Bvh, Hit};
use crate::intersect::{KernelKind, Seed, Watertight};
use crate::rays::{Ray, order};
use crate::scene::Scene;
use crate::surface;
use rayon::prelude::*;

/// Rays per parallel task of [`Tracer::closest_batch`].
const TASK: usize = 256;
/// Batches at least this large are traced in coherent order; for smaller ones the
/// sort costs about what it saves (docs/performance.md).
const SORT_MIN: usize = 4096;

/// The scene, its BVH, and how rays are tested: the one object every query runs on.
#[derive(Clone, Copy)]
pub struct Tracer<'a> {
    pub scene: &'a Scene,
    pub bvh: &'a Bvh,
    pub kernel: KernelKind,
    pub cull: Cull,
}

impl<'a> Tracer<'a> {
    pub fn new(scene: &'a Scene, bvh: &'a Bvh) -> Self {
        Tracer {
            scene,
            bvh,
            kernel: KernelKind::default(),
            cull: Cull::None,
        }
    }

    fn accept(&self, d: glam::Vec3) -> impl Fn(u32) -> bool + '_ {
        move |tri| match self.cull {
            Cull::None => true,
            Cull::Back => surface::front_facing(self.scene, tri, d),
            Cull::Front => !surface::front_facing(self.scene, tri, d),
        }
    }

    pub fn closest(&self, ray: &Ray) -> Option<Hit> {
        let accept = self.accept(ray.direction);
        match self.kernel {
            KernelKind::Watertight => self.bvh.closest(Watertight, ray, accept),
            KernelKind::Seed => self.bvh.closest(Seed, ray, accept),
        }
    }

    pub fn any(&self, ray: &Ray) -> Option<Hit> {
        let accept = self.accept(ray.direction);
        match self.kernel {
            KernelKind::Watertight => self.bvh.any(Watertight, ray, accept),
            KernelKind::Seed => self.bvh.any(Seed, ray, accept),
        }
    }

    /// [`Tracer::closest`] for each ray, into `out` (same length); faster than
    /// one at a time (rays walk the tree in lockstep, see `Bvh::closest_many`).
    pub fn closest_many(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        self.many(rays, out, false)
    }

    /// [`Tracer::any`] for each ray, into `out` (same length).
    pub fn any_many(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        self.many(rays, out, true)
    }

    /// [`Tracer::closest`] for each ray, into `out` (same length), on all threads.
    /// A large batch of incoherent rays is traced in [`order::coherent`] order, so
    /// that rays traced one after another share cache; the answers are the same and
    /// land in input order.
    pub fn closest_batch(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        self.batch(rays, out, false)
    }

    /// [`Tracer::any`] for each ray, as [`Tracer::closest_batch`] does it.
    pub fn any_batch(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        self.batch(rays, out, true)
    }

    fn batch(&self, rays: &[Ray], out: &mut [Option<Hit>], any: bool) {
        assert_eq!(rays.len(), out.len(), "one hit slot per ray");
        if rays.len() < SORT_MIN || order::already_coherent(rays) {
            rays.par_chunks(TASK)
                .zip(out.par_chunks_mut(TASK))
                .for_each(|(rs, os)| self.many(rs, os, any));
            return;
        }
        let order = order::coherent(rays);
        let slots = order::Slots::new(out);
        order.par_chunks(TASK).for_each(|batch| {
            let mut rs = [rays[0]; TASK];
            for (r, &i) in rs.iter_mut().zip(batch) {
                *r = rays[i as usize];
            }
            let mut hits = [None; TASK];
            self.many(&rs[..batch.len()], &mut hits[..batch.len()], any);
            for (&i, h) in batch.iter().zip(hits) {
                // SAFETY: `order` is a permutation of the batch, and the tasks
                // take disjoint parts of it: every slot is written once.
                unsafe { slots.set(i as usize, h) };
            }
        });
    }

    fn many(&self, rays: &[Ray], out: &mut [Option<Hit>], any: bool) {
        const GROUP: usize = 64;
        for (rs, os) in rays.chunks(GROUP).zip(out.chunks_mut(GROUP)) {
            // Culling looks at each hit's triangle against the ray it belongs to;
            // with no culling one `accept` serves the whole group.
            if self.cull != Cull::None {
                for (r, o) in rs.iter().zip(os.iter_mut()) {
                    *o = if any { self.any(r) } else { self.closest(r) };
                }
                continue;
            }
            match (self.kernel, any) {
                (KernelKind::Watertight, false) => {
                    self.bvh.closest_many(Watertight, rs, |_| true, os)
                }
                (KernelKind::Seed, false) => self.bvh.closest_many(Seed, rs, |_| true, os),
                (KernelKind::Watertight, true) => self.bvh.any_many(Watertight, rs, |_| true, os),
                (KernelKind::Seed, true) => self.bvh.any_many(Seed, rs, |_| true, os),
            }
        }
    }

    pub fn all(&self, ray: &Ray, out: &mut Vec<Hit>) {
        let accept = self.accept(ray.direction);
        match self.kernel {
            KernelKind::Watertight => self.bvh.all(Watertight, ray, accept, out),
            KernelKind::Seed => self.bvh.all(Seed, ray, accept, out),
        }
    }

    /// Surface crossings (culling does not apply: a crossing is a crossing).
    pub fn count(&self, ray: &Ray, scratch: &mut Vec<Hit>) -> u32 {
        match self.kernel {
            KernelKind::Watertight => self.bvh.all(Watertight, ray, |_| true, scratch),
            KernelKind::Seed => self.bvh.all(Seed, ray, |_| true, scratch),
        }
        super::crossing::count(scratch, self.scene, ray.direction)
    }

    pub fn trace(&self, query: Query, ray: &Ray) -> Traced {
        match query {
            Query::Closest => Traced::One(self.closest(ray)),
            Query::Any => Traced::One(self.any(ray)),
            Query::All => {
                let mut v = Vec::new();
                self.all(ray, &mut v);
                Traced::All(v)
            }
            Query::Count => Traced::Count(self.count(ray, &mut Vec::new())),
        }
    }
}
