//! Geometric invariants: kernels against hand-computed cases and an f64 reference,
//! the seed and watertight kernels against each other, every BVH query against
//! brute force, watertightness on a closed icosphere, and the obvhs hazards of
//! ../shared/HAZARDS.md, each as a regression test named after what broke.

use glam::{DVec3, Vec3};
use raypick::bvh::{self, BuildQuality, Bvh, Hit, Ray};
use raypick::generate::{self, Mesh};
use raypick::intersect::{Kernel, KernelKind, Seed, TriangleHit, Watertight};
use raypick::query::Tracer;
use raypick::random::SplitMix64;
use raypick::rays::{RayDefaults, make_ray};
use raypick::scene::Scene;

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

/// Möller–Trumbore in f64: an independent reference.
fn reference(tri: &[Vec3; 3], o: Vec3, d: Vec3) -> Option<(f64, f64, f64)> {
    let [a, b, c] = tri.map(|p| p.as_dvec3());
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t >= 0.0).then_some((t, u, v))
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
        let (rt, ru, rv) = reference(&tri, o32, d32).expect("reference hits the interior");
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

// ---------------------------------------------------------------- BVH vs brute force

fn random_scene(seed: u64, n: usize) -> Scene {
    let mut m = generate::soup(n, 10.0, 0.8, seed);
    let sphere = generate::icosphere(2, 2.0);
    let base = m.positions.len() as u32;
    m.positions
        .extend(sphere.positions.iter().map(|p| *p + Vec3::splat(5.0)));
    m.triangles
        .extend(sphere.triangles.iter().map(|t| t.map(|i| i + base)));
    // An axis-aligned grid (flat boxes) for axis-parallel rays.
    let g = generate::terrain(8, 10.0, seed);
    let base = m.positions.len() as u32;
    m.positions
        .extend(g.positions.iter().map(|p| Vec3::new(p.x, 0.0, p.z)));
    m.triangles
        .extend(g.triangles.iter().map(|t| t.map(|i| i + base)));
    // Coincident copies: triangles with identical boxes share one tree primitive.
    for k in 0..200 {
        let t = m.triangles[k * 3];
        m.triangles.push(t);
    }
    m.to_scene()
}

fn random_rays(seed: u64, n: usize) -> Vec<Ray> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|i| {
            let origin = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 14.0 - 2.0;
            let direction = match i % 4 {
                0 => rng.unit_vector(),
                // Axis-parallel, with both zero signs: -0.0 must behave like +0.0.
                1 => [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z][i / 4 % 6],
                2 => Vec3::new(-0.0, -1.0, -0.0),
                _ => {
                    let t = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 10.0;
                    (t - origin).normalize()
                }
            };
            let ray = make_ray(
                origin.as_dvec3().into(),
                direction.as_dvec3().into(),
                None,
                None,
                &RayDefaults::default(),
            )
            .expect("valid ray");
            Ray {
                origin: ray.origin,
                direction: ray.direction,
                tmin: 0.0,
                tmax: f32::INFINITY,
            }
        })
        .collect()
}

fn check_against_brute<K: Kernel>(k: K, scene: &Scene, bvh: &Bvh, rays: &[Ray]) {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for (i, r) in rays.iter().enumerate() {
        bvh::brute::all(k, scene, r, &mut b);
        bvh.all(k, r, |_| true, &mut a);
        assert_eq!(a, b, "all, ray {i} {r:?}");
        assert_eq!(
            bvh.closest(k, r, |_| true),
            b.first().copied(),
            "closest, ray {i} {r:?}"
        );
        let any = bvh.any(k, r, |_| true);
        assert_eq!(any.is_some(), !b.is_empty(), "any, ray {i}");
        if let Some(h) = any {
            assert!(
                b.contains(&h),
                "any returned a hit brute force does not have"
            );
        }
    }
}

#[test]
fn bvh_queries_equal_brute_force_for_every_build_and_kernel() {
    for (seed, quality) in [
        (1, BuildQuality::Fastest),
        (2, BuildQuality::Fast),
        (3, BuildQuality::Medium),
        (4, BuildQuality::High),
    ] {
        let scene = random_scene(seed, 1500);
        let bvh = Bvh::build(&scene, quality);
        let rays = random_rays(seed, 1500);
        check_against_brute(Watertight, &scene, &bvh, &rays);
        check_against_brute(Seed, &scene, &bvh, &rays);
    }
}

#[test]
fn culling_matches_brute_force_filtering() {
    let scene = random_scene(9, 800);
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let mut tracer = Tracer::new(&scene, &bvh);
    tracer.cull = raypick::query::Cull::Back;
    let mut all = Vec::new();
    for r in random_rays(9, 800) {
        bvh::brute::all(Watertight, &scene, &r, &mut all);
        let want = all
            .iter()
            .find(|h| raypick::surface::front_facing(&scene, h.triangle, r.direction))
            .copied();
        let ray = Ray {
            origin: r.origin,
            direction: r.direction,
            tmin: r.tmin,
            tmax: r.tmax,
        };
        assert_eq!(tracer.closest(&ray), want);
    }
}

// ---------------------------------------------------------------- watertightness

fn icosphere_scene() -> (Mesh, Scene) {
    let m = generate::icosphere(5, 1.0);
    let s = m.to_scene();
    (m, s)
}

/// Every vertex and every edge midpoint of the mesh.
fn targets(m: &Mesh) -> Vec<Vec3> {
    let mut t: Vec<Vec3> = m.positions.clone();
    for tri in &m.triangles {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if a < b {
                t.push((m.positions[a as usize] + m.positions[b as usize]) * 0.5);
            }
        }
    }
    t
}

fn ray_to(o: Vec3, target: Vec3) -> Ray {
    make_ray(
        o.as_dvec3().into(),
        (target - o).as_dvec3().into(),
        None,
        None,
        &RayDefaults::default(),
    )
    .unwrap()
}

#[test]
fn rays_through_vertices_and_edges_of_a_closed_mesh_never_escape() {
    let (m, scene) = icosphere_scene();
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let tracer = Tracer::new(&scene, &bvh);
    let mut rng = SplitMix64::new(11);
    let mut scratch = Vec::new();
    let targets = targets(&m);
    assert_eq!(targets.len(), 10242 + 30720);
    for (i, &t) in targets.iter().enumerate() {
        let inside = [Vec3::ZERO, rng.unit_vector() * 0.3 * rng.f32()];
        for o in inside {
            assert!(
                tracer.closest(&ray_to(o, t)).is_some(),
                "escaped from inside through target {i}"
            );
        }
        let outside = t * 3.0 + rng.unit_vector() * 1.5;
        let ray = ray_to(outside, t);
        let hit = tracer.closest(&ray);
        let count = tracer.count(&ray, &mut scratch);
        assert_eq!(
            count % 2,
            0,
            "odd count {count} from outside through target {i}"
        );
        if hit.is_none() {
            // Only a ray that merely grazes the sphere may miss.
            assert_eq!(count, 0);
        }
    }
}

#[test]
fn count_through_a_closed_mesh_from_outside_is_two_through_its_centre() {
    let (m, scene) = icosphere_scene();
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let tracer = Tracer::new(&scene, &bvh);
    let mut scratch = Vec::new();
    for &t in targets(&m).iter().step_by(7) {
        // From outside, through the target and on through the centre.
        let ray = ray_to(t * 3.0, t);
        assert_eq!(tracer.count(&ray, &mut scratch), 2, "through {t}");
        let inside = ray_to(Vec3::ZERO, t);
        assert_eq!(
            tracer.count(&inside, &mut scratch),
            1,
            "from the centre through {t}"
        );
    }
}

// ---------------------------------------------------------------- hazards (HAZARDS.md)

fn grid_scene(n: u32, size: f32) -> Scene {
    let g = generate::terrain(n, size, 1);
    Mesh {
        positions: g
            .positions
            .iter()
            .map(|p| Vec3::new(p.x, 0.0, p.z))
            .collect(),
        triangles: g.triangles,
    }
    .to_scene()
}

#[test]
fn regression_negative_zero_direction_does_not_miss_everything() {
    let scene = grid_scene(4, 1.0);
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let tracer = Tracer::new(&scene, &bvh);
    let ray = make_ray(
        [0.3, 1.0, 0.3],
        [-0.0, -1.0, -0.0],
        None,
        None,
        &RayDefaults::default(),
    )
    .unwrap();
    assert!(tracer.closest(&ray).is_some());
    let raw = Ray {
        origin: Vec3::new(0.3, 1.0, 0.3),
        direction: Vec3::new(-0.0, -1.0, -0.0),
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    assert!(
        bvh.closest(Watertight, &raw, |_| true).is_some(),
        "raw -0.0 components"
    );
}

#[test]
fn regression_axis_parallel_rays_on_a_flat_grid_never_miss() {
    let scene = grid_scene(64, 1.0);
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let mut rng = SplitMix64::new(5);
    for _ in 0..100_000 {
        let (x, z) = (rng.f32(), rng.f32());
        let r = Ray {
            origin: Vec3::new(x, 1.0, z),
            direction: -Vec3::Y,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        assert!(
            bvh.closest(Watertight, &r, |_| true).is_some(),
            "vertical ray at {x},{z} missed"
        );
    }
}

#[test]
fn regression_tiny_scenes_and_near_hits_are_not_clamped() {
    // A 1e-5-scale scene: every hit is closer than obvhs's 1e-4 clamp.
    let m = generate::icosphere(2, 1e-5);
    let scene = m.to_scene();
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let tracer = Tracer::new(&scene, &bvh);
    for t in targets(&m).iter().step_by(3) {
        let h = tracer
            .closest(&ray_to(Vec3::ZERO, *t))
            .expect("tiny sphere hit from inside");
        assert!(
            (h.t - t.length()).abs() < 1e-10,
            "{} vs {}",
            h.t,
            t.length()
        );
        assert!(tracer.closest(&ray_to(*t * 3.0, *t)).is_some());
    }
    // A ray starting 1e-6 above a unit-scale surface.
    let grid = grid_scene(4, 1.0);
    let bvh = Bvh::build(&grid, BuildQuality::Fast);
    let r = Ray {
        origin: Vec3::new(0.3, 1e-6, 0.3),
        direction: -Vec3::Y,
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let h = bvh.closest(Watertight, &r, |_| true).expect("near hit");
    assert!((h.t - 1e-6).abs() < 1e-9);
}

#[test]
fn regression_hits_exactly_at_tmax_are_kept() {
    let scene = grid_scene(4, 1.0);
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let r = Ray {
        origin: Vec3::new(0.3, 2.0, 0.3),
        direction: -Vec3::Y,
        tmin: 0.0,
        tmax: 2.0,
    };
    assert_eq!(
        bvh.closest(Watertight, &r, |_| true).map(|h| h.t),
        Some(2.0)
    );
    let r = Ray {
        tmax: 1.999_999,
        ..r
    };
    assert!(bvh.closest(Watertight, &r, |_| true).is_none());
    let r = Ray {
        tmin: 2.0,
        tmax: 2.0,
        ..r
    };
    assert!(
        bvh.closest(Watertight, &r, |_| true).is_some(),
        "tmin = tmax = t"
    );
}

#[test]
fn regression_non_finite_triangles_are_dropped_not_built() {
    let mut m = generate::icosphere(1, 1.0);
    m.positions.push(Vec3::new(f32::INFINITY, 0.0, 0.0));
    m.positions.push(Vec3::new(f32::NAN, 0.0, 0.0));
    let (a, b) = (m.positions.len() as u32 - 2, m.positions.len() as u32 - 1);
    m.triangles.push([a, 0, 1]);
    m.triangles.push([b, 0, 1]);
    let scene = m.to_scene();
    assert_eq!(scene.skipped().degenerate, 2);
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    assert_eq!(bvh.len(), 80);
    let tracer = Tracer::new(&scene, &bvh);
    assert!(
        tracer
            .closest(&ray_to(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO))
            .is_some()
    );
}

#[test]
fn regression_many_coincident_triangles_build_without_stack_overflow() {
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let scene = Scene::from_triangles(vec![tri; 100_000]);
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let r = Ray {
        origin: Vec3::new(0.2, 0.2, 1.0),
        direction: -Vec3::Z,
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let h = bvh.closest(Watertight, &r, |_| true).expect("hit");
    assert_eq!(h.triangle, 0, "ties go to the lowest triangle id");
    let mut all = Vec::new();
    bvh.all(Watertight, &r, |_| true, &mut all);
    assert_eq!(all.len(), 100_000, "no duplicates, none lost");
}

#[test]
fn empty_and_all_degenerate_scenes_miss_everything() {
    let scene = Mesh::default().to_scene();
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    assert!(bvh.is_empty());
    let r = Ray {
        origin: Vec3::ZERO,
        direction: Vec3::Z,
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    assert!(bvh.closest(Watertight, &r, |_| true).is_none());
    let flat = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
        triangles: vec![[0, 1, 2]],
    }
    .to_scene();
    assert_eq!(flat.skipped().degenerate, 1);
    assert!(flat.warnings().iter().any(|w| w.contains("degenerate")));
    assert!(Bvh::build(&flat, BuildQuality::Fast).is_empty());
}

// ---------------------------------------------------------------- interpolation

#[test]
fn attributes_interpolate_with_one_minus_u_minus_v_weights() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.obj");
    std::fs::write(
        &path,
        "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nvt 0.1 0.2\nvt 0.9 0.2\nvt 0.1 0.8\nvn 0 0 1\nvn 0 1 1\nvn 1 0 1\nf 1/1/1 2/2/2 3/3/3\n",
    )
    .unwrap();
    let scene = Scene::load(&path, &Default::default()).unwrap();
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let tracer = Tracer::new(&scene, &bvh);
    let ray = ray_to(Vec3::new(0.2, 0.3, 1.0), Vec3::new(0.2, 0.3, 0.0));
    let h: Hit = tracer.closest(&ray).unwrap();
    let attrs = raypick::surface::AttributeSet::all(&scene);
    let s = raypick::surface::evaluate(&scene, &h, ray.direction, &attrs);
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
    assert!(!raypick::surface::evaluate(&scene, &back, Vec3::Z, &attrs).front_facing);
}
