//! The two triangle kernels (seed and watertight) on single triangles: the
//! hand-computed interior, edge and vertex hits, hits behind the ray only when
//! tmin allows them, no hit and no NaN for parallel rays and degenerate triangles,
//! agreement with an f64 reference away from edges; and the interpolation of a
//! hit's attributes with weights (1 - u - v, u, v).

use glam::{DVec3, Vec3};
use raypick::bvh::{BuildQuality, Bvh, Hit};
use raypick::intersect::{Kernel, KernelKind, Seed, TriangleHit, Watertight};
use raypick::query::Tracer;
use raypick::random::SplitMix64;
use raypick::scene::Scene;
use raypick::surface::{AttributeSet, evaluate};

use crate::support::Scratch;
use crate::support::oracle::moller_trumbore_f64;
use crate::support::rays::ray_to;

const TRI: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];

fn hit<K: Kernel>(
    k: K,
    tri: &[Vec3; 3],
    o: Vec3,
    d: Vec3,
    tmin: f32,
    tmax: f32,
) -> Option<TriangleHit> {
    let p = k.prepare(o, d);
    K::intersect(&p, tri, tmin, tmax)
}

fn both(tri: &[Vec3; 3], o: Vec3, d: Vec3) -> [Option<TriangleHit>; 2] {
    [
        hit(Seed, tri, o, d, 0.0, f32::INFINITY),
        hit(Watertight, tri, o, d, 0.0, f32::INFINITY),
    ]
}

#[test]
fn kernels_hit_the_interior_at_the_hand_computed_point() {
    for h in both(&TRI, Vec3::new(0.25, 0.5, 2.0), -Vec3::Z) {
        let h = h.expect("interior hit");
        assert!(
            (h.t - 2.0).abs() < 1e-6 && (h.u - 0.25).abs() < 1e-6 && (h.v - 0.5).abs() < 1e-6,
            "{h:?}"
        );
    }
}

#[test]
fn kernels_hit_each_edge_and_vertex() {
    // (point, u, v): edges AB (v=0), AC (u=0), BC (u+v=1), vertices A, B, C.
    let cases = [
        (Vec3::new(0.5, 0.0, 0.0), 0.5, 0.0),
        (Vec3::new(0.0, 0.5, 0.0), 0.0, 0.5),
        (Vec3::new(0.5, 0.5, 0.0), 0.5, 0.5),
        (Vec3::ZERO, 0.0, 0.0),
        (Vec3::X, 1.0, 0.0),
        (Vec3::Y, 0.0, 1.0),
    ];
    for (p, u, v) in cases {
        for (name, h) in ["seed", "watertight"]
            .iter()
            .zip(both(&TRI, p + Vec3::Z, -Vec3::Z))
        {
            let h = h.unwrap_or_else(|| panic!("{name} misses {p}"));
            assert!((h.t - 1.0).abs() < 1e-6, "{name} {p} {h:?}");
            assert!(
                (h.u - u).abs() < 1e-6 && (h.v - v).abs() < 1e-6,
                "{name} {p} {h:?}"
            );
        }
    }
}

#[test]
fn kernels_report_behind_the_ray_only_when_asked() {
    let o = Vec3::new(0.25, 0.25, -1.0);
    for k in [KernelKind::Seed, KernelKind::Watertight] {
        let run = |tmin| match k {
            KernelKind::Seed => hit(Seed, &TRI, o, -Vec3::Z, tmin, f32::INFINITY),
            KernelKind::Watertight => hit(Watertight, &TRI, o, -Vec3::Z, tmin, f32::INFINITY),
        };
        assert!(run(0.0).is_none(), "{k:?}");
        let h = run(f32::NEG_INFINITY).expect("line hit");
        assert!((h.t + 1.0).abs() < 1e-6, "{k:?} {h:?}");
    }
}

#[test]
fn parallel_rays_and_degenerate_triangles_never_hit_nor_nan() {
    let degenerate = [
        [Vec3::ZERO, Vec3::ZERO, Vec3::Y],
        [Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
        [Vec3::ZERO; 3],
        [Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y],
        [Vec3::ZERO, Vec3::new(f32::INFINITY, 0.0, 0.0), Vec3::Y],
    ];
    for tri in &degenerate {
        for d in [-Vec3::Z, Vec3::X, Vec3::new(1.0, 1.0, -1.0).normalize()] {
            assert_eq!(
                both(tri, Vec3::new(0.1, 0.1, 1.0), d),
                [None, None],
                "{tri:?} {d}"
            );
        }
    }
    // In the plane of the triangle.
    assert_eq!(
        both(&TRI, Vec3::new(-1.0, 0.25, 0.0), Vec3::X),
        [None, None]
    );
    assert_eq!(
        both(&TRI, Vec3::new(-1.0, 0.25, 1.0), Vec3::X),
        [None, None]
    );
}

/// The smallest corner angle, in radians.
fn min_angle(tri: &[Vec3; 3]) -> f64 {
    let p = tri.map(|v| v.as_dvec3());
    (0..3)
        .map(|k| {
            let (e1, e2) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            (e1.dot(e2) / (e1.length() * e2.length()))
                .clamp(-1.0, 1.0)
                .acos()
        })
        .fold(f64::INFINITY, f64::min)
}

fn random_triangle(rng: &mut SplitMix64) -> [Vec3; 3] {
    let c = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 10.0 - 5.0;
    [0, 1, 2].map(|_| c + rng.unit_vector() * (0.5 + rng.f32() * 2.0))
}

#[test]
fn seed_and_watertight_agree_with_f64_away_from_edges() {
    let mut rng = SplitMix64::new(7);
    let mut checked = 0;
    for _ in 0..40_000 {
        let tri = random_triangle(&mut rng);
        let (u, v) = (rng.f64(), rng.f64());
        if u < 0.02 || v < 0.02 || u + v > 0.98 {
            continue;
        }
        let [a, b, c] = tri.map(|p| p.as_dvec3());
        let target = a * (1.0 - u - v) + b * u + c * v;
        let o = target + rng.unit_vector().as_dvec3() * 20.0;
        let d = (target - o).normalize();
        let (o32, d32) = (o.as_vec3(), d.as_vec3());
        let n = (b - a).cross(c - a).normalize();
        if n.dot(d).abs() < 0.05 || min_angle(&tri) < 0.1 {
            continue; // grazing rays or needle triangles: f32 inputs move the hit too far
        }
        let (rt, ru, rv) = moller_trumbore_f64(&[a, b, c], o32.as_dvec3(), d32.as_dvec3())
            .filter(|(t, _, _)| *t >= 0.0)
            .expect("reference hits the interior");
        for (name, h) in ["seed", "watertight"].iter().zip(both(&tri, o32, d32)) {
            let h = h.unwrap_or_else(|| panic!("{name} missed an interior hit"));
            assert!(
                (h.t as f64 - rt).abs() < 1e-4 * rt.max(1.0),
                "{name} t {} vs {rt}",
                h.t
            );
            assert!(
                (h.u as f64 - ru).abs() < 1e-3 && (h.v as f64 - rv).abs() < 1e-3,
                "{name} uv"
            );
        }
        checked += 1;
    }
    assert!(checked > 10_000, "only {checked} cases");
}

#[test]
fn attributes_interpolate_with_one_minus_u_minus_v_weights() {
    let dir = Scratch::new();
    let path = dir.file(
        "t.obj",
        "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nvt 0.1 0.2\nvt 0.9 0.2\nvt 0.1 0.8\nvn 0 0 1\nvn 0 1 1\nvn 1 0 1\nf 1/1/1 2/2/2 3/3/3\n",
    );
    let scene = Scene::load(&path, &Default::default()).unwrap();
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let tracer = Tracer::new(&scene, &bvh);
    let ray = ray_to(Vec3::new(0.2, 0.3, 1.0), Vec3::new(0.2, 0.3, 0.0));
    let h: Hit = tracer.closest(&ray).unwrap();
    let attrs = AttributeSet::all(&scene);
    let s = evaluate(&scene, &h, ray.direction, &attrs);
    let (u, v) = (h.u, h.v);
    assert!((u - 0.2).abs() < 1e-6 && (v - 0.3).abs() < 1e-6);
    let w = 1.0 - u - v;
    let names: Vec<&str> = attrs.entries.iter().map(|e| e.0.as_str()).collect();
    assert_eq!(names, ["normal", "texcoord_0", "color_0"]);
    let tc = s.attributes[1].unwrap();
    assert!((tc[0] - (w * 0.1 + u * 0.9 + v * 0.1)).abs() < 1e-6);
    assert!((tc[1] - (w * 0.2 + u * 0.2 + v * 0.8)).abs() < 1e-6);
    let c = s.attributes[2].unwrap();
    assert!((c[0] - w).abs() < 1e-6 && (c[1] - u).abs() < 1e-6 && (c[2] - v).abs() < 1e-6);
    let n = s.attributes[0].unwrap();
    let want = (DVec3::new(0.0, 0.0, 1.0) * w as f64
        + DVec3::new(0.0, 1.0, 1.0) * u as f64
        + DVec3::new(1.0, 0.0, 1.0) * v as f64)
        .normalize();
    assert!(
        (Vec3::new(n[0], n[1], n[2]).as_dvec3() - want).length() < 1e-6,
        "renormalised shading normal"
    );
    assert!(s.front_facing, "the ray sees A, B, C counter-clockwise");
    assert_eq!(s.geometric_normal, Vec3::Z);
    let back = tracer
        .closest(&ray_to(Vec3::new(0.2, 0.3, -1.0), Vec3::new(0.2, 0.3, 0.0)))
        .unwrap();
    assert!(!evaluate(&scene, &back, Vec3::Z, &attrs).front_facing);
}
