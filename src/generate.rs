//! Procedural meshes: subdivided icospheres, height-field terrains, triangle soups.
//!
//! Tests need closed meshes with exactly known vertices and edges (watertightness),
//! and benchmarks need scenes of a given size that every machine rebuilds the same;
//! both come from here, seeded, without files.

use crate::Ray;
use crate::random::SplitMix64;
use crate::scene::{Bounds, Part, Scene, SceneBuilder, TriangleSource};
use glam::{DVec3, Vec3};
use std::collections::HashMap;

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// A single-part scene of this mesh (one OBJ-like mesh, no attributes).
    pub fn to_scene(&self) -> Scene {
        let mut scene = SceneBuilder {
            parts: vec![Part::single()],
            ..SceneBuilder::default()
        };
        scene.tables.mesh_names.push(Some("generated".into()));
        scene.tables.vertices = self.positions.len();
        scene.tables.primitives = 1;
        for (face, t) in self.triangles.iter().enumerate() {
            scene.triangles.push(t.map(|i| self.positions[i as usize]));
            scene.sources.push(TriangleSource {
                part: 0,
                face: face as u32,
            });
        }
        scene.finish().expect("one part, one source per triangle")
    }

    /// Wavefront OBJ text (1-based indices, counter-clockwise faces).
    pub fn to_obj(&self) -> String {
        let mut s = String::with_capacity(self.positions.len() * 40 + self.triangles.len() * 24);
        for p in &self.positions {
            s.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
        }
        for t in &self.triangles {
            s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        s
    }
}

/// An icosphere of the given radius: 20·4^level triangles, counter-clockwise seen
/// from outside, every edge shared by exactly two triangles.
pub fn icosphere(level: u32, radius: f32) -> Mesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    // Midpoints are computed and projected in f64, then rounded once to f32.
    let mut positions: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 2);
        let mut next = Vec::with_capacity(triangles.len() * 4);
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<DVec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                positions.push(((positions[a as usize] + positions[b as usize]) * 0.5).normalize());
                positions.len() as u32 - 1
            })
        };
        for [a, b, c] in triangles {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    let positions = positions
        .iter()
        .map(|p| (*p * radius as f64).as_vec3())
        .collect();
    Mesh {
        positions,
        triangles,
    }
}

/// A height field over `[-size/2, size/2]²` (in x and z, y up) with `n`×`n` quads
/// (2·n² triangles, counter-clockwise seen from +y): five octaves of sines whose
/// heights stay within ±0.08·size; `seed` shifts their phases (seed 0 is the
/// benchmark's terrain).
pub fn terrain(n: u32, size: f32, seed: u64) -> Mesh {
    let n = n.max(1);
    let half = size as f64 / 2.0;
    let shift = if seed == 0 {
        0.0
    } else {
        SplitMix64::new(seed).f32() as f64 * 6.3
    };
    let side = n + 1;
    let mut positions = Vec::with_capacity((side * side) as usize);
    for j in 0..side {
        for i in 0..side {
            // In unit coordinates [-1, 1]², scaled at the end.
            let x = -1.0 + 2.0 * i as f64 / n as f64;
            let z = -1.0 + 2.0 * j as f64 / n as f64;
            let mut h = 0.0;
            let mut amp = 0.08;
            let mut f = 3.0;
            for k in 0..5 {
                let ph = k as f64 * 1.7 + shift;
                h += amp * ((f * x + ph).sin() * (f * 1.3 * z - ph).cos());
                amp *= 0.5;
                f *= 2.1;
            }
            positions.push(Vec3::new(
                (x * half) as f32,
                (h * half) as f32,
                (z * half) as f32,
            ));
        }
    }
    let mut triangles = Vec::with_capacity((2 * n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let a = j * side + i;
            let (b, c) = (a + 1, a + side);
            let d = c + 1;
            triangles.push([a, c, b]);
            triangles.push([b, c, d]);
        }
    }
    Mesh {
        positions,
        triangles,
    }
}

/// `count` independent random triangles: centres uniform in a cube of side
/// `extent` at the origin's corner, each corner within `scale / 2` of its centre
/// on every axis (so triangles are about `scale` across).
pub fn soup(count: usize, extent: f32, scale: f32, seed: u64) -> Mesh {
    let mut rng = SplitMix64::new(seed);
    let mut positions = Vec::with_capacity(count * 3);
    let mut triangles = Vec::with_capacity(count);
    for i in 0..count {
        let c = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * extent;
        for _ in 0..3 {
            let d = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * scale - scale * 0.5;
            positions.push(c + d);
        }
        let b = (i * 3) as u32;
        triangles.push([b, b + 1, b + 2]);
    }
    Mesh {
        positions,
        triangles,
    }
}

/// Ray `i` of the reproducible random rays through `bounds`: its origin on the
/// sphere of 1.5 times the bounds' half diagonal around their centre, aimed at a
/// uniform point inside the bounds, so most rays meet geometry.
pub fn random_ray(bounds: &Bounds, seed: u64, i: u64) -> Ray {
    let c = bounds.center();
    let r = (bounds.diagonal() * 0.5).max(1e-6);
    let ext = bounds.max - bounds.min;
    let mut rng = SplitMix64::new(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let o = c + rng.unit_vector() * r * 1.5;
    let target = bounds.min + Vec3::new(rng.f32(), rng.f32(), rng.f32()) * ext;
    let d = (target - o).normalize_or(Vec3::Z);
    Ray::new(o, d + Vec3::ZERO)
}

/// `n` rays of [`random_ray`], made in parallel.
pub fn random_rays(bounds: &Bounds, n: usize, seed: u64) -> Vec<Ray> {
    use rayon::prelude::*;
    (0..n as u64)
        .into_par_iter()
        .map(|i| random_ray(bounds, seed, i))
        .collect()
}

/// `n` points uniform in `bounds` grown `scale` times about its centre (seeded):
/// the points of the point-query benchmark.
pub fn random_points(bounds: &Bounds, scale: f64, n: usize, seed: u64) -> Vec<glam::DVec3> {
    let (lo, hi) = (bounds.min.as_dvec3(), bounds.max.as_dvec3());
    let (centre, half) = ((lo + hi) * 0.5, (hi - lo) * 0.5 * scale);
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let mut unit = || 2.0 * rng.f64() - 1.0;
            let (x, y, z) = (unit(), unit(), unit());
            centre + half * glam::DVec3::new(x, y, z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_is_closed() {
        let m = icosphere(2, 1.0);
        assert_eq!(m.triangles.len(), 320);
        let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        assert!(edges.values().all(|&n| n == 2));
        // Counter-clockwise from outside: normals point away from the centre.
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0);
        }
    }
}
