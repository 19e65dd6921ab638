//! The BVH answers exactly what brute force answers.
//!
//! For every build quality, both kernels and every SIMD path this CPU has (the AVX2
//! child test and its forced scalar fallback): `closest` (t, u, v, triangle) is
//! brute force's bit for bit, `any` returns a hit brute force has (the same one on
//! every path), `all` equals brute force, and culling through `accept` finds the
//! first accepted hit. The batch queries (lockstep groups, packets for coherent
//! camera rays) and the tracer's sorted batches give the per-ray answers. Scenes:
//! random soups and a mixed scene, tiny (1e-5) and far from the origin, flat grids
//! hit by axis-parallel rays with -0.0 components, hits exactly at tmin and tmax,
//! signed and infinite tmin, coincident triangles (deep trees, oversized leaves),
//! huge coordinates, empty and degenerate scenes. The regressions of the pitfalls
//! of obvhs's own traversal (which raypick does not use) are named after what broke.

use glam::Vec3;
use raypick::bvh::packet::PACKET;
use raypick::bvh::{BuildQuality, Bvh, Hit, SimdPath, brute};
use raypick::generate::icosphere;
use raypick::intersect::{Kernel, KernelKind, Seed, Watertight};
use raypick::query::{Cull, Tracer};
use raypick::random::SplitMix64;
use raypick::ray::Ray;
use raypick::rays::{RayDefaults, make_ray};
use raypick::scene::Scene;
use raypick::surface::front_facing;

use crate::support::rays::{aimed_at_box, camera_rays, ray_to, scattered};
use crate::support::scenes::{flat_grid, mixed, soup, vertices_and_edge_midpoints};

/// Every quality the build can be asked for (`Auto` resolves to one of them).
const QUALITIES: [BuildQuality; 4] = [
    BuildQuality::Fastest,
    BuildQuality::Fast,
    BuildQuality::Medium,
    BuildQuality::High,
];

/// The SIMD paths this CPU can run: scalar always, AVX2 where it exists.
fn paths() -> Vec<SimdPath> {
    let mut p = vec![SimdPath::Scalar];
    if SimdPath::Avx2.available() {
        p.push(SimdPath::Avx2);
    } else {
        eprintln!("note: this CPU has no AVX2; only the scalar path is tested");
    }
    p
}

fn odd(t: u32) -> bool {
    t % 2 == 1
}

/// Builds the scene at each of `qualities`, checks each tree's structure, and
/// checks every query of both kernels on every path against brute force, then the
/// batch queries; returns the number of rays that hit (watertight kernel).
fn check(scene: &Scene, rays: &[Ray], qualities: &[BuildQuality]) -> usize {
    let mut bvhs: Vec<Bvh> = qualities.iter().map(|&q| Bvh::build(scene, q)).collect();
    for (bvh, q) in bvhs.iter().zip(qualities) {
        bvh.validate_for(scene)
            .unwrap_or_else(|e| panic!("{q:?}: the tree is malformed: {e}"));
    }
    let hits = check_kernel(Watertight, "watertight", scene, &mut bvhs, rays);
    check_kernel(Seed, "seed", scene, &mut bvhs, rays);
    for bvh in &mut bvhs {
        check_batches(bvh, rays);
    }
    hits
}

fn check_kernel<K: Kernel>(
    kernel: K,
    name: &str,
    scene: &Scene,
    bvhs: &mut [Bvh],
    rays: &[Ray],
) -> usize {
    let (mut want_all, mut got_all) = (Vec::new(), Vec::new());
    let mut hits = 0;
    for (k, ray) in rays.iter().enumerate() {
        let want = brute::closest(kernel, scene, ray);
        brute::all(kernel, scene, ray, &mut want_all);
        assert_eq!(
            want,
            want_all.first().copied(),
            "brute force's closest is the first of its all, {name}, ray {k}"
        );
        let want_odd = want_all.iter().copied().find(|h| odd(h.triangle));
        hits += want.is_some() as usize;
        for bvh in bvhs.iter_mut() {
            let mut any_first = None;
            for p in paths() {
                assert!(bvh.set_simd_path(p));
                assert_eq!(bvh.simd_path(), p);
                let what = format!("{name}, ray {k} {ray:?}, path {p:?}");
                assert_eq!(bvh.closest(kernel, ray, |_| true), want, "closest, {what}");
                let any = bvh.any(kernel, ray, |_| true);
                assert_eq!(any.is_some(), want.is_some(), "any, {what}");
                if let Some(h) = any {
                    assert!(want_all.contains(&h), "any returned a non-hit, {what}");
                }
                match any_first {
                    None => any_first = Some(any),
                    Some(a) => assert_eq!(a, any, "any differs between paths, {what}"),
                }
                bvh.all(kernel, ray, |_| true, &mut got_all);
                assert_eq!(got_all, want_all, "all, {what}");
                // Culling through `accept`: odd triangles only.
                assert_eq!(bvh.closest(kernel, ray, odd), want_odd, "accept, {what}");
            }
        }
    }
    hits
}

/// `closest_many` and `any_many` (lockstep groups, packets for coherent groups) give
/// exactly the per-ray answers, on every path, and with culling through `accept`.
fn check_batches(bvh: &mut Bvh, rays: &[Ray]) {
    // Each batch answer against the per-ray answer.
    let same = |what: &str, out: &[Option<Hit>], one: &dyn Fn(&Ray) -> Option<Hit>| {
        for (k, (ray, got)) in rays.iter().zip(out).enumerate() {
            assert_eq!(*got, one(ray), "{what}, ray {k}");
        }
    };
    for p in paths() {
        assert!(bvh.set_simd_path(p));
        let bvh = &*bvh;
        let mut out = vec![None; rays.len()];
        bvh.closest_many(Watertight, rays, |_| true, &mut out);
        same(&format!("closest_many, {p:?}"), &out, &|r| {
            bvh.closest(Watertight, r, |_| true)
        });
        bvh.closest_many(Seed, rays, odd, &mut out);
        same(&format!("closest_many (seed, odd), {p:?}"), &out, &|r| {
            bvh.closest(Seed, r, odd)
        });
        bvh.any_many(Watertight, rays, |_| true, &mut out);
        same(&format!("any_many, {p:?}"), &out, &|r| {
            bvh.any(Watertight, r, |_| true)
        });
        bvh.any_many(Watertight, rays, odd, &mut out);
        same(&format!("any_many (odd), {p:?}"), &out, &|r| {
            bvh.any(Watertight, r, odd)
        });
    }
}

#[test]
fn bvh_queries_equal_brute_force_for_every_build_kernel_and_path() {
    // A random soup, rays from outside and axis-parallel ones with -0.0 components.
    let s = soup(3000, 1.0, 0.08, 1, Vec3::ZERO);
    let hits = check(&s, &aimed_at_box(400, 1.0, 2), &QUALITIES);
    assert!(hits > 200, "the test should hit things: {hits}");
    // A mixed scene (soup, closed sphere, flat grid, coincident copies) and rays of
    // every kind from everywhere, a different scene for each quality.
    for (seed, quality) in (1..).zip(QUALITIES) {
        let scene = mixed(seed, 1500);
        let hits = check(&scene, &scattered(seed, 1500), &[quality]);
        assert!(hits > 300, "{quality:?}: {hits}");
    }
}

#[test]
fn camera_packets_match_brute_force() {
    let s = soup(4000, 1.0, 0.06, 21, Vec3::ZERO);
    for (eye, ortho) in [
        (Vec3::new(0.5, 0.6, 2.5), false),
        (Vec3::new(-1.5, 0.5, 0.5), false),
        (Vec3::new(0.5, 0.5, -2.0), true),
        // Axis-aligned orthographic rays: zero direction components.
        (Vec3::new(0.5, 3.0, 0.5), true),
        // The x direction changes sign inside a packet (pixels 24..32 of a row):
        // packets that mix octants, which pick their planes per ray.
        (Vec3::new(0.53, 0.6, 2.5), false),
    ] {
        let mut r = camera_rays(48, eye, ortho);
        // Some rays with a finite tmax, and one group mixing tmin signs.
        for (k, ray) in r.iter_mut().enumerate() {
            if k % 7 == 3 {
                ray.tmax = 2.2;
            }
            if k == 10 {
                ray.tmin = -1.0;
            }
        }
        let mut bvh = Bvh::build(&s, BuildQuality::Fastest);
        let packets = r
            .chunks(PACKET)
            .filter(|g| bvh.coherent((*g).try_into().unwrap()))
            .count();
        assert!(
            packets * 10 >= r.len() / PACKET * 9,
            "mostly packets: {packets}"
        );
        if eye.x == 0.53 {
            let octant = |d: Vec3| d.to_array().map(|c| (1.0 / c).is_sign_negative());
            let mixed = r
                .chunks(PACKET)
                .filter(|g| bvh.coherent((*g).try_into().unwrap()))
                .filter(|g| {
                    g.iter()
                        .any(|ray| octant(ray.direction) != octant(g[0].direction))
                })
                .count();
            assert!(mixed >= 40, "packets mixing octants: {mixed}");
        }
        let mut out = vec![None; r.len()];
        for p in paths() {
            assert!(bvh.set_simd_path(p));
            bvh.closest_many(Watertight, &r, |_| true, &mut out);
            let mut hits = 0;
            for (k, (ray, got)) in r.iter().zip(&out).enumerate() {
                assert_eq!(
                    *got,
                    brute::closest(Watertight, &s, ray),
                    "camera ray {k}, {p:?}"
                );
                hits += got.is_some() as usize;
            }
            assert!(
                hits > r.len() / 8,
                "the cameras should see the soup: {hits}"
            );
        }
        check_batches(&mut bvh, &r);
    }
}

/// `Tracer::closest_batch` / `any_batch` sort a large incoherent batch before
/// tracing it; every ray must still get its own per-ray answer, in input order,
/// for both kernels, with and without culling, on any thread count.
#[test]
fn sorted_batches_answer_like_single_rays() {
    let s = soup(4000, 1.0, 0.06, 11, Vec3::ZERO);
    let bvh = Bvh::build(&s, BuildQuality::Fast);
    // More rays than the sorting threshold, incoherent, some starting inside.
    let mut rays = aimed_at_box(5000, 1.0, 12);
    let mut rng = SplitMix64::new(13);
    for r in rays.iter_mut().step_by(7) {
        r.origin = Vec3::new(rng.f32(), rng.f32(), rng.f32());
        r.tmax = 0.3;
    }
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    for kernel in [KernelKind::Watertight, KernelKind::Seed] {
        for cull in [Cull::None, Cull::Back] {
            let mut t = Tracer::new(&s, &bvh);
            t.kernel = kernel;
            t.cull = cull;
            let closest: Vec<Option<Hit>> = rays.iter().map(|r| t.closest(r)).collect();
            let any: Vec<Option<Hit>> = rays.iter().map(|r| t.any(r)).collect();
            assert!(closest.iter().filter(|h| h.is_some()).count() > 1000);
            for threads in [1, 3] {
                let mut out = vec![None; rays.len()];
                pool(threads).install(|| t.closest_batch(&rays, &mut out));
                assert_eq!(
                    out, closest,
                    "closest, {kernel:?} {cull:?} {threads} threads"
                );
                pool(threads).install(|| t.any_batch(&rays, &mut out));
                assert_eq!(out, any, "any, {kernel:?} {cull:?} {threads} threads");
            }
        }
    }
}

#[test]
fn culling_matches_brute_force_filtering() {
    let scene = mixed(9, 800);
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let mut tracer = Tracer::new(&scene, &bvh);
    tracer.cull = Cull::Back;
    let mut all = Vec::new();
    for r in scattered(9, 800) {
        brute::all(Watertight, &scene, &r, &mut all);
        let want = all
            .iter()
            .find(|h| front_facing(&scene, h.triangle, r.direction))
            .copied();
        assert_eq!(tracer.closest(&r), want);
    }
}

#[test]
fn far_from_origin_matches_brute_force() {
    let offset = Vec3::new(1e4, -3e3, 5e2);
    let s = soup(1500, 1.0, 0.1, 5, offset);
    let r: Vec<Ray> = aimed_at_box(300, 1.0, 6)
        .into_iter()
        .map(|mut r| {
            r.origin += offset;
            r
        })
        .collect();
    assert!(check(&s, &r, &[BuildQuality::Fast]) > 50);
}

#[test]
fn regression_tiny_scenes_and_near_hits_are_not_clamped() {
    // A 1e-5-scale soup: every hit is closer than obvhs's 1e-4 clamp; the BVH
    // still finds exactly brute force's hits.
    let s = soup(1500, 1e-5, 0.1, 3, Vec3::ZERO);
    assert!(check(&s, &aimed_at_box(300, 1e-5, 4), &[BuildQuality::Fast]) > 100);
    // A 1e-5 sphere hit from inside and outside, at the exact distance.
    let m = icosphere(2, 1e-5);
    let scene = m.to_scene();
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let tracer = Tracer::new(&scene, &bvh);
    for t in vertices_and_edge_midpoints(&m).iter().step_by(3) {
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
    let grid = flat_grid(4, 1.0);
    let mut bvh = Bvh::build(&grid, BuildQuality::Fast);
    let r = Ray::new(Vec3::new(0.3, 1e-6, 0.3), -Vec3::Y);
    for p in paths() {
        assert!(bvh.set_simd_path(p));
        let h = bvh.closest(Watertight, &r, |_| true).expect("near hit");
        assert!((h.t - 1e-6).abs() < 1e-9, "{p:?}: {}", h.t);
    }
}

/// Slab distances of -∞ (coordinates near f32's limit, `tmin = -∞`, as `--line`
/// sets): the children entered at -∞ are still taken in order, and the walk ends
/// (a tie between such a child and an empty slot once lost an entry and left the
/// walk looping on a stale one).
#[test]
fn children_entered_at_minus_infinity_are_walked_and_the_walk_ends() {
    let tris = (0..12)
        .map(|i| {
            let x = -1e38 - i as f32 * 1e37;
            [
                Vec3::new(x, -1.0, -1.0),
                Vec3::new(x, 1.0, -1.0),
                Vec3::new(x, 0.0, 1.0),
            ]
        })
        .collect();
    let s = Scene::from_triangles(tris);
    let r = [Ray {
        tmin: f32::NEG_INFINITY,
        ..Ray::new(Vec3::new(3e38, 0.1, 0.2), Vec3::X)
    }];
    check(&s, &r, &[BuildQuality::Fastest, BuildQuality::High]);
}

/// A flat grid hit by vertical rays: the case where stock obvhs loses hits near box
/// faces. Every ray inside the grid hits, on every path, exactly as brute force.
#[test]
fn regression_axis_parallel_rays_on_a_flat_grid_never_miss() {
    let n = 64;
    let scene = flat_grid(n, 1.0);
    let n = n as usize;
    let mut rng = SplitMix64::new(9);
    let mut r = Vec::new();
    for k in 0..500 {
        // Also exactly on grid lines and vertices.
        let (x, z) = if k % 5 == 0 {
            ((k % n) as f32 / n as f32, ((k / 7) % n) as f32 / n as f32)
        } else {
            (rng.f32(), rng.f32())
        };
        for d in [Vec3::new(-0.0, -1.0, -0.0), Vec3::new(0.0, 1.0, 0.0)] {
            r.push(Ray::new(Vec3::new(x, -d.y, z), d));
        }
    }
    let hits = check(&scene, &r, &[BuildQuality::Fast]);
    assert_eq!(hits, r.len(), "every vertical ray inside the grid hits it");
    // Many more, straight down, on every path.
    let mut bvh = Bvh::build(&scene, BuildQuality::Fast);
    let mut rng = SplitMix64::new(5);
    let down: Vec<Ray> = (0..100_000)
        .map(|_| Ray::new(Vec3::new(rng.f32(), 1.0, rng.f32()), -Vec3::Y))
        .collect();
    for p in paths() {
        assert!(bvh.set_simd_path(p));
        for r in &down {
            assert!(
                bvh.closest(Watertight, r, |_| true).is_some(),
                "vertical ray at {} missed, {p:?}",
                r.origin
            );
        }
    }
}

#[test]
fn regression_negative_zero_direction_does_not_miss_everything() {
    let scene = flat_grid(4, 1.0);
    let mut bvh = Bvh::build(&scene, BuildQuality::Fast);
    let ray = make_ray(
        [0.3, 1.0, 0.3],
        [-0.0, -1.0, -0.0],
        None,
        None,
        &RayDefaults::default(),
    )
    .unwrap();
    assert!(Tracer::new(&scene, &bvh).closest(&ray).is_some());
    let raw = Ray::new(Vec3::new(0.3, 1.0, 0.3), Vec3::new(-0.0, -1.0, -0.0));
    for p in paths() {
        assert!(bvh.set_simd_path(p));
        assert!(
            bvh.closest(Watertight, &raw, |_| true).is_some(),
            "raw -0.0 components, {p:?}"
        );
    }
}

#[test]
fn regression_hits_exactly_at_tmax_and_tmin_are_kept() {
    // By hand: a flat grid at y = 0, straight down from y = 2.
    let scene = flat_grid(4, 1.0);
    let mut bvh = Bvh::build(&scene, BuildQuality::Fast);
    let r = Ray {
        tmax: 2.0,
        ..Ray::new(Vec3::new(0.3, 2.0, 0.3), -Vec3::Y)
    };
    let short = Ray {
        tmax: 1.999_999,
        ..r
    };
    let point = Ray {
        tmin: 2.0,
        tmax: 2.0,
        ..r
    };
    for p in paths() {
        assert!(bvh.set_simd_path(p));
        assert_eq!(
            bvh.closest(Watertight, &r, |_| true).map(|h| h.t),
            Some(2.0),
            "{p:?}"
        );
        assert!(bvh.closest(Watertight, &short, |_| true).is_none(), "{p:?}");
        assert!(
            bvh.closest(Watertight, &point, |_| true).is_some(),
            "tmin = tmax = t, {p:?}"
        );
    }
    // At random: each hit of brute force again with tmax = t, with tmin = t, with
    // tmax one float short of t, and with tmin = -inf from halfway to it.
    let s = soup(2000, 1.0, 0.08, 11, Vec3::ZERO);
    let mut r = Vec::new();
    for ray in aimed_at_box(300, 1.0, 12) {
        if let Some(h) = brute::closest(Watertight, &s, &ray) {
            r.push(Ray { tmax: h.t, ..ray });
            r.push(Ray { tmin: h.t, ..ray });
            r.push(Ray {
                tmax: f32::from_bits(h.t.to_bits() - 1),
                ..ray
            });
            r.push(Ray {
                tmin: -f32::INFINITY,
                origin: ray.origin + ray.direction * (h.t * 0.5),
                ..ray
            });
        }
    }
    assert!(r.len() > 200);
    check(&s, &r, &[BuildQuality::Fast]);
    // The tmax = t and tmin = t rays all hit at t (inclusive interval).
    let mut bvh = Bvh::build(&s, BuildQuality::Fast);
    for p in paths() {
        assert!(bvh.set_simd_path(p));
        for four in r.chunks(4) {
            let h = bvh.closest(Watertight, &four[0], |_| true);
            assert_eq!(h.map(|h| h.t), Some(four[0].tmax), "hit at tmax, {p:?}");
            let h = bvh.closest(Watertight, &four[1], |_| true);
            assert_eq!(h.map(|h| h.t), Some(four[1].tmin), "hit at tmin, {p:?}");
        }
    }
}

/// 100k coincident triangles: obvhs builds a chain, and the build must not
/// overflow the thread stack; every path then finds all of them, in id order.
#[test]
fn regression_many_coincident_triangles_build_without_stack_overflow() {
    let n = 100_000;
    let scene = Scene::from_triangles(vec![[Vec3::ZERO, Vec3::X, Vec3::Y]; n]);
    let mut bvh = Bvh::build(&scene, BuildQuality::Fast);
    assert_eq!(bvh.len(), n);
    let ray = Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z);
    let miss = Ray::new(Vec3::new(0.75, 0.75, 1.0), -Vec3::Z);
    let mut out = Vec::new();
    for p in paths() {
        assert!(bvh.set_simd_path(p));
        let h = bvh.closest(Watertight, &ray, |_| true).expect("hit");
        assert_eq!((h.t, h.triangle), (1.0, 0), "ties go to the lowest id");
        assert!(bvh.any(Watertight, &ray, |_| true).is_some());
        bvh.all(Watertight, &ray, |_| true, &mut out);
        assert_eq!(out.len(), n, "no duplicates, none lost, {p:?}");
        assert!(out.windows(2).all(|w| w[0].triangle < w[1].triangle));
        assert_eq!(bvh.closest(Watertight, &miss, |_| true), None);
        // Only the last triangle accepted: the walk must reach it.
        let last = n as u32 - 1;
        let h = bvh.closest(Watertight, &ray, |t| t == last).expect("hit");
        assert_eq!(h.triangle, last);
    }
}

/// More coincident triangles than one leaf child can count (65,535): the leaf is
/// spread over extra nodes, and none is lost.
#[test]
fn a_leaf_larger_than_a_node_can_count_is_split() {
    let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let mut tris = vec![t; 70_000];
    tris.push(t.map(|p| p + Vec3::new(3.0, 0.0, 0.0)));
    let s = Scene::from_triangles(tris);
    let bvh = Bvh::build(&s, BuildQuality::Fastest);
    assert_eq!(bvh.len(), 70_001);
    let ray = Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z);
    let mut out = Vec::new();
    bvh.all(Watertight, &ray, |_| true, &mut out);
    assert_eq!(out.len(), 70_000);
    let h = bvh.closest(Watertight, &ray, |t| t == 69_999).expect("hit");
    assert_eq!(h.triangle, 69_999);
    let far = Ray {
        origin: Vec3::new(3.25, 0.25, 1.0),
        ..ray
    };
    assert_eq!(
        bvh.closest(Watertight, &far, |_| true).map(|h| h.triangle),
        Some(70_000)
    );
}

#[test]
fn regression_non_finite_triangles_are_dropped_not_built() {
    let mut m = icosphere(1, 1.0);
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
fn empty_and_degenerate_scenes_miss_everything() {
    let rays = [Ray::new(Vec3::ZERO, Vec3::X), Ray::new(Vec3::ZERO, Vec3::Z)];
    let cases: [(&str, Vec<[Vec3; 3]>); 4] = [
        ("empty", vec![]),
        ("a point", vec![[Vec3::X; 3]]),
        (
            "a NaN corner",
            vec![[
                Vec3::new(1.0, -1.0, -1.0),
                Vec3::new(1.0, 1.0, f32::NAN),
                Vec3::new(1.0, 1.0, 1.0),
            ]],
        ),
        (
            "collinear corners",
            vec![[Vec3::ZERO, Vec3::X, Vec3::X * 2.0]],
        ),
    ];
    let mut all = Vec::new();
    for (what, tris) in cases {
        let n = tris.len();
        let s = Scene::from_triangles(tris);
        assert_eq!(s.skipped().degenerate, n, "{what}");
        let warning = if n == 0 { "no triangles" } else { "degenerate" };
        assert!(
            s.warnings().iter().any(|w| w.contains(warning)),
            "{what}: {:?}",
            s.warnings()
        );
        for quality in [BuildQuality::Auto, BuildQuality::Fast] {
            let mut bvh = Bvh::build(&s, quality);
            assert!(bvh.is_empty(), "{what}, {quality:?}");
            bvh.validate_for(&s).unwrap();
            for p in paths() {
                assert!(bvh.set_simd_path(p));
                for ray in &rays {
                    assert_eq!(bvh.closest(Watertight, ray, |_| true), None, "{what}");
                    assert_eq!(bvh.any(Watertight, ray, |_| true), None, "{what}");
                    bvh.all(Watertight, ray, |_| true, &mut all);
                    assert!(all.is_empty(), "{what}");
                }
            }
        }
    }
}

/// The environment override and detection: the default path is the best available.
#[test]
fn detection_picks_an_available_path() {
    let p = SimdPath::detect();
    assert!(p.available());
    if std::env::var_os("RAYPICK_SIMD").is_none() && SimdPath::Avx2.available() {
        assert_eq!(p, SimdPath::Avx2);
    }
}
