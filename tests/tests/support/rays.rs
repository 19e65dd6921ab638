//! Ray generators: seeded random rays at scenes (with axis-parallel and -0.0
//! components), camera grids that make coherent packets, rays through points, and
//! probe fans through a scene's bounds. Randomness is the library's `SplitMix64`.

use glam::Vec3;
use raypick::random::SplitMix64;
use raypick::ray::Ray;
use raypick::rays::{RayDefaults, make_ray};
use raypick::scene::Scene;

/// `n` pairs of rays at the box `[0, scale]³`: one from outside towards a random
/// point inside, and one axis-parallel through the same point (alternating axis and
/// sign) whose other components are -0.0.
pub fn aimed_at_box(n: usize, scale: f32, seed: u64) -> Vec<Ray> {
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::new();
    for i in 0..n {
        let o = (Vec3::splat(0.5) + rng.unit_vector() * 1.5) * scale;
        let t = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * scale;
        out.push(Ray::new(o, (t - o).normalize()));
        let axis = i % 3;
        let mut d = Vec3::splat(-0.0);
        d[axis] = if i % 2 == 0 { 1.0 } else { -1.0 };
        let mut o = t;
        o[axis] = if i % 2 == 0 { -scale } else { 2.0 * scale };
        out.push(Ray::new(o, d));
    }
    out
}

/// `n` rays from random points of `[-2, 12]³`, in four kinds taken in turn: a random
/// direction, one of the six axis directions, straight down with -0.0 in x and z,
/// and towards a random point of `[0, 10]³`. Directions that need normalising go
/// through `make_ray` as the sources' do; the axis ones are kept raw, so the -0.0
/// components reach the BVH.
pub fn scattered(seed: u64, n: usize) -> Vec<Ray> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|i| {
            let origin = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 14.0 - 2.0;
            match i % 4 {
                0 => ray_along(origin, rng.unit_vector()),
                1 => Ray::new(
                    origin,
                    [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z][i / 4 % 6],
                ),
                2 => Ray::new(origin, Vec3::new(-0.0, -1.0, -0.0)),
                _ => {
                    let t = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 10.0;
                    ray_to(origin, t)
                }
            }
        })
        .collect()
}

/// An `n`×`n` grid of camera rays from `eye` towards (0.5, 0.5, 0.5): pinhole (a
/// narrow fan) or orthographic (parallel rays). Neighbouring pixels make coherent
/// groups, which the BVH traces as packets.
pub fn camera_rays(n: usize, eye: Vec3, ortho: bool) -> Vec<Ray> {
    let target = Vec3::splat(0.5);
    let fwd = (target - eye).normalize();
    let up = if fwd.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y };
    let right = fwd.cross(up).normalize();
    let up = right.cross(fwd);
    let mut out = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (
                (i as f32 + 0.5) / n as f32 - 0.5,
                (j as f32 + 0.5) / n as f32 - 0.5,
            );
            out.push(if ortho {
                Ray::new(eye + (right * x + up * y) * 0.15, fwd)
            } else {
                Ray::new(eye, (fwd + (right * x + up * y) * 0.1).normalize())
            });
        }
    }
    out
}

/// The ray from `o` along `direction` (any length), normalised by `make_ray`.
pub fn ray_along(o: Vec3, direction: Vec3) -> Ray {
    make_ray(
        o.as_dvec3().into(),
        direction.as_dvec3().into(),
        None,
        None,
        &RayDefaults::default(),
    )
    .expect("a finite origin and a non-zero direction")
}

/// The ray from `o` through `target`, normalised by `make_ray`.
pub fn ray_to(o: Vec3, target: Vec3) -> Ray {
    ray_along(o, target - o)
}

/// `n`×`n` rays from each of the six axis directions through the scene's bounds,
/// tilted a little off the axis.
pub fn probe_rays(scene: &Scene, n: usize) -> Vec<Ray> {
    let b = scene.bounds().expect("scene has bounds");
    let c = b.center();
    let r = b.diagonal().max(1e-3);
    let mut out = Vec::new();
    for d in [
        Vec3::X,
        Vec3::NEG_X,
        Vec3::Y,
        Vec3::NEG_Y,
        Vec3::Z,
        Vec3::NEG_Z,
    ] {
        let (u, v) = d.any_orthonormal_pair();
        for i in 0..n {
            for j in 0..n {
                let s = (i as f32 + 0.5) / n as f32 - 0.5;
                let t = (j as f32 + 0.5) / n as f32 - 0.5;
                let o = c - d * r * 2.0 + u * s * r + v * t * r;
                out.push(Ray::new(o, (d + u * 0.013 + v * 0.007).normalize()));
            }
        }
    }
    out
}
