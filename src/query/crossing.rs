//! Counting surface crossings (`--query count`) from the sorted hits of a ray.
//!
//! A ray through the interior of a triangle crosses the surface once. A ray through
//! a shared edge or vertex is reported by every triangle that shares it (the
//! watertight kernel gives exact zero barycentrics there), so hits at the same
//! point must be merged. Hits at (nearly) the same t that lie on an edge or vertex
//! their triangles share form a group; each hit contributes the signed fraction of a full turn
//! that its triangle covers around the hit point, seen along the ray: 1 inside,
//! 1/2 on an edge, (projected corner angle)/2π at a vertex, positive when the ray
//! sees the front side, negative for the back. The cluster crosses the surface
//! |round(sum)| times; a group whose triangles all face the same way is one
//! crossing without further arithmetic. So entering a closed mesh through an edge or a vertex counts
//! 1, grazing a silhouette edge or vertex counts 0, and a ray from outside through
//! a closed mesh always counts an even number.

use crate::bvh::Hit;
use crate::scene::Scene;
use crate::surface;
use glam::{DVec3, Vec3};

/// Crossings along one ray, from hits sorted by t (as `Bvh::all` returns them).
pub fn count(hits: &[Hit], scene: &Scene, direction: Vec3) -> u32 {
    let mut total = 0;
    let mut i = 0;
    while i < hits.len() {
        let mut j = i + 1;
        while j < hits.len() && same_t(hits[i].t, hits[j].t) {
            j += 1;
        }
        total += cluster_crossings(&hits[i..j], scene, direction);
        i = j;
    }
    total
}

fn same_t(a: f32, b: f32) -> bool {
    (b - a).abs() <= 1e-5 * a.abs().max(b.abs()) + f32::MIN_POSITIVE
}

fn cluster_crossings(cluster: &[Hit], scene: &Scene, d: Vec3) -> u32 {
    if cluster.len() == 1 {
        return 1;
    }
    let groups = connected_groups(cluster, scene);
    let mut total = 0;
    for group in groups {
        let facing: Vec<bool> = group
            .iter()
            .map(|&k| surface::front_facing(scene, cluster[k].triangle, d))
            .collect();
        if facing.iter().all(|f| *f == facing[0]) {
            total += 1;
            continue;
        }
        let sum: f64 = group
            .iter()
            .map(|&k| signed_turn(&cluster[k], scene, d))
            .sum();
        total += sum.abs().round() as u32;
    }
    total
}

/// Splits a cluster into groups of hits at one point of the surface: two hits join
/// when their triangles share vertices and both hits lie on what they share (the
/// weights of the vertices not shared are zero), i.e. on a common edge or vertex.
fn connected_groups(cluster: &[Hit], scene: &Scene) -> Vec<Vec<usize>> {
    let n = cluster.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for a in 0..n {
        for b in a + 1..n {
            if same_point(&cluster[a], &cluster[b], scene) {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                parent[ra] = rb;
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut root_of: Vec<Option<usize>> = vec![None; n];
    for k in 0..n {
        let r = find(&mut parent, k);
        match root_of[r] {
            Some(g) => groups[g].push(k),
            None => {
                root_of[r] = Some(groups.len());
                groups.push(vec![k]);
            }
        }
    }
    groups
}

/// True when both hits lie on vertices their triangles share.
fn same_point(a: &Hit, b: &Hit, scene: &Scene) -> bool {
    let ta = &scene.triangles()[a.triangle as usize];
    let tb = &scene.triangles()[b.triangle as usize];
    on_shared(a, ta, tb) && on_shared(b, tb, ta)
}

/// The weight `hit` puts on the corners of `own` that `other` lacks is zero.
fn on_shared(hit: &Hit, own: &[Vec3; 3], other: &[Vec3; 3]) -> bool {
    let w = [1.0 - hit.u - hit.v, hit.u, hit.v];
    let mut shared = 0;
    let mut outside = 0.0f32;
    for (k, p) in own.iter().enumerate() {
        if other.contains(p) {
            shared += 1;
        } else {
            outside += w[k].abs();
        }
    }
    shared > 0 && outside <= ZERO_WEIGHT
}

/// A barycentric weight this small puts the hit on the opposite edge (the kernel's
/// weights are exact zeros there, but 1-u-v carries rounding).
const ZERO_WEIGHT: f32 = 1e-6;

/// The signed fraction of a full turn around the hit point that the hit triangle
/// covers, seen along the ray.
fn signed_turn(hit: &Hit, scene: &Scene, d: Vec3) -> f64 {
    let sign = if surface::front_facing(scene, hit.triangle, d) {
        1.0
    } else {
        -1.0
    };
    let w = [1.0 - hit.u - hit.v, hit.u, hit.v];
    let on_edge = |x: &f32| x.abs() <= ZERO_WEIGHT;
    let zeros = w.iter().filter(|x| on_edge(x)).count();
    let fraction = match zeros {
        0 => 1.0,
        1 => 0.5,
        _ => {
            let corner = w.iter().position(|x| !on_edge(x)).unwrap_or(0);
            corner_angle(&scene.triangles()[hit.triangle as usize], corner, d)
                / std::f64::consts::TAU
        }
    };
    sign * fraction
}

/// The angle at `corner` of the triangle projected onto the plane normal to `d`.
fn corner_angle(tri: &[Vec3; 3], corner: usize, d: Vec3) -> f64 {
    let d = d.as_dvec3().normalize();
    let project = |p: DVec3| p - d * p.dot(d);
    let p = tri.map(|v| v.as_dvec3());
    let a = p[corner];
    let e1 = project(p[(corner + 1) % 3] - a);
    let e2 = project(p[(corner + 2) % 3] - a);
    let (l1, l2) = (e1.length(), e2.length());
    if l1 == 0.0 || l2 == 0.0 {
        return 0.0;
    }
    (e1.dot(e2) / (l1 * l2)).clamp(-1.0, 1.0).acos()
}
