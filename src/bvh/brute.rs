//! Brute force over every hittable triangle of a scene: the oracle the tests
//! compare the tree's answers with.
//!
//! It shares no code with the traversal (only the kernel and
//! [`sort_and_dedupe`]), so a tree that loses or invents a hit disagrees with it.

use super::tree::{Hit, hit, sort_and_dedupe};
use crate::intersect::Kernel;
use crate::ray::Ray;
use crate::scene::Scene;

/// The nearest hit in `[tmin, tmax]`; ties go to the lowest triangle id.
pub fn closest<K: Kernel>(kernel: K, scene: &Scene, ray: &Ray) -> Option<Hit> {
    let mut hits = Vec::new();
    all(kernel, scene, ray, &mut hits);
    hits.first().copied()
}

/// Every hit in `[tmin, tmax]` into `out`, sorted by (t, triangle).
pub fn all<K: Kernel>(kernel: K, scene: &Scene, ray: &Ray, out: &mut Vec<Hit>) {
    out.clear();
    let p = kernel.prepare(ray.origin, ray.direction);
    let valid = scene.valid();
    for (i, tri) in scene.triangles().iter().enumerate() {
        if valid[i]
            && let Some(h) = K::intersect(&p, tri, ray.tmin, ray.tmax)
        {
            out.push(hit(h, i as u32));
        }
    }
    sort_and_dedupe(out);
}
