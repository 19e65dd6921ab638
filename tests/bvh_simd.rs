//! The BVH's SIMD child test, its scalar fallback and brute force must agree exactly.
//!
//! For every scene and ray: `closest` (t, u, v, triangle) is the same bit for bit
//! from the AVX2 path, the forced scalar fallback and brute force; `any` returns the
//! same hit from both paths and that hit is one brute force finds; `all` equals brute
//! force. Scenes: seeded random soups at ordinary and 1e-5 scale, a flat grid hit by
//! axis-parallel rays (with -0.0 components), hits exactly at tmax, 100k coincident
//! triangles (a degenerate, deep tree), an empty scene.

use glam::Vec3;
use raypick::bvh::packet::PACKET;
use raypick::bvh::{BuildQuality, Bvh, Hit, Ray, SimdPath, brute};
use raypick::intersect::{Seed, Watertight};
use raypick::random::SplitMix64;
use raypick::scene::Scene;

fn scene(triangles: Vec<[Vec3; 3]>) -> Scene {
    Scene::from_triangles(triangles)
}

fn soup(n: usize, scale: f32, size: f32, seed: u64) -> Vec<[Vec3; 3]> {
    let mut rng = SplitMix64::new(seed);
    let mut v = || Vec3::new(rng.f32(), rng.f32(), rng.f32());
    (0..n)
        .map(|_| {
            let c = v() * scale;
            [0, 1, 2].map(|_| c + (v() - 0.5) * size * scale)
        })
        .collect()
}

/// Rays from outside the unit-ish box at `scale` towards random points inside, plus
/// axis-parallel rays with zero and negative-zero components.
fn rays(n: usize, scale: f32, seed: u64) -> Vec<Ray> {
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::new();
    for i in 0..n {
        let o = (Vec3::splat(0.5) + rng.unit_vector() * 1.5) * scale;
        let t = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * scale;
        let d = (t - o).normalize();
        out.push(Ray {
            origin: o,
            direction: d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        });
        // Axis-parallel, through the same target, with -0.0 in the other components.
        let axis = i % 3;
        let mut d = Vec3::splat(-0.0);
        d[axis] = if i % 2 == 0 { 1.0 } else { -1.0 };
        let mut o = t;
        o[axis] = if i % 2 == 0 { -scale } else { 2.0 * scale };
        out.push(Ray {
            origin: o,
            direction: d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        });
    }
    out
}

fn paths() -> Vec<SimdPath> {
    let mut p = vec![SimdPath::Scalar];
    if SimdPath::Avx2.available() {
        p.push(SimdPath::Avx2);
    } else {
        eprintln!("note: this CPU has no AVX2; only the scalar path is tested");
    }
    p
}

/// Checks every query on every path against brute force; returns the number of hits.
fn check(scene: &Scene, rays: &[Ray], quality: BuildQuality) -> usize {
    let mut bvh = Bvh::build(scene, quality);
    let mut hits = 0;
    let mut all_b = Vec::new();
    let mut all_t = Vec::new();
    for (k, ray) in rays.iter().enumerate() {
        let want = brute::closest(Watertight, scene, ray);
        let want_seed = brute::closest(Seed, scene, ray);
        brute::all(Watertight, scene, ray, &mut all_b);
        hits += want.is_some() as usize;
        let mut any_first = None;
        for &p in &paths() {
            assert!(bvh.set_simd_path(p));
            assert_eq!(bvh.simd_path(), p);
            let got = bvh.closest(Watertight, ray, |_| true);
            assert_eq!(got, want, "closest, ray {k} {ray:?}, path {p:?}");
            let got = bvh.closest(Seed, ray, |_| true);
            assert_eq!(got, want_seed, "closest (seed kernel), ray {k}, path {p:?}");
            let any = bvh.any(Watertight, ray, |_| true);
            assert_eq!(any.is_some(), want.is_some(), "any, ray {k}, path {p:?}");
            if let Some(h) = any {
                assert!(all_b.contains(&h), "any returned a non-hit, ray {k}");
            }
            match any_first {
                None => any_first = Some(any),
                Some(a) => assert_eq!(a, any, "any differs between paths, ray {k}"),
            }
            bvh.all(Watertight, ray, |_| true, &mut all_t);
            assert_eq!(all_t, all_b, "all, ray {k}, path {p:?}");
            // Culling through `accept`: odd triangles only.
            let odd = |t: u32| t % 2 == 1;
            let want_odd = all_b.iter().copied().find(|h| odd(h.triangle));
            assert_eq!(
                bvh.closest(Watertight, ray, odd),
                want_odd,
                "accept, ray {k}"
            );
        }
    }
    check_batches(&mut bvh, rays);
    hits
}

/// `closest_many` and `any_many` (lockstep groups, packets for coherent groups) give
/// exactly the per-ray answers, on every path, and with culling through `accept`.
fn check_batches(bvh: &mut Bvh, rays: &[Ray]) {
    let odd = |t: u32| t % 2 == 1;
    // Each batch answer against the per-ray answer.
    let same = |what: &str, out: &[Option<Hit>], one: &dyn Fn(&Ray) -> Option<Hit>| {
        for (k, (ray, got)) in rays.iter().zip(out).enumerate() {
            assert_eq!(*got, one(ray), "{what}, ray {k}");
        }
    };
    for &p in &paths() {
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

/// Pinhole and orthographic camera rays: coherent groups take the packet path.
fn camera_rays(n: usize, eye: Vec3, ortho: bool) -> Vec<Ray> {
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
            let (origin, direction) = if ortho {
                (eye + (right * x + up * y) * 0.15, fwd)
            } else {
                (eye, (fwd + (right * x + up * y) * 0.1).normalize())
            };
            out.push(Ray {
                origin,
                direction,
                tmin: 0.0,
                tmax: f32::INFINITY,
            });
        }
    }
    out
}

#[test]
fn camera_packets_match_brute_force() {
    let s = scene(soup(4000, 1.0, 0.06, 21));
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
        for &p in &paths() {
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

/// More coincident triangles than one leaf child can count (65,535): the leaf is
/// spread over extra nodes, and none is lost.
#[test]
fn a_leaf_larger_than_a_node_can_count_is_split() {
    let t = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];
    let mut tris = vec![t; 70_000];
    tris.push(t.map(|p| p + Vec3::new(3.0, 0.0, 0.0)));
    let s = scene(tris);
    let bvh = Bvh::build(&s, BuildQuality::Fastest);
    assert_eq!(bvh.len(), 70_001);
    let ray = Ray {
        origin: Vec3::new(0.25, 0.25, 1.0),
        direction: Vec3::new(0.0, 0.0, -1.0),
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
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
fn random_soup_matches_brute_force() {
    let s = scene(soup(3000, 1.0, 0.08, 1));
    let r = rays(400, 1.0, 2);
    for q in [
        BuildQuality::Fastest,
        BuildQuality::Fast,
        BuildQuality::High,
    ] {
        let hits = check(&s, &r, q);
        assert!(hits > 200, "the test should hit things: {hits}");
    }
}

#[test]
fn tiny_scene_matches_brute_force() {
    let s = scene(soup(1500, 1e-5, 0.1, 3));
    let r = rays(300, 1e-5, 4);
    assert!(check(&s, &r, BuildQuality::Fast) > 100);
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
    let s = scene(tris);
    let r = [Ray {
        origin: Vec3::new(3e38, 0.1, 0.2),
        direction: Vec3::X,
        tmin: f32::NEG_INFINITY,
        tmax: f32::INFINITY,
    }];
    for quality in [BuildQuality::Fastest, BuildQuality::High] {
        check(&s, &r, quality);
    }
}

#[test]
fn far_from_origin_matches_brute_force() {
    let tris = soup(1500, 1.0, 0.1, 5)
        .into_iter()
        .map(|t| t.map(|p| p + Vec3::new(1e4, -3e3, 5e2)))
        .collect();
    let s = scene(tris);
    let r: Vec<Ray> = rays(300, 1.0, 6)
        .into_iter()
        .map(|mut r| {
            r.origin += Vec3::new(1e4, -3e3, 5e2);
            r
        })
        .collect();
    assert!(check(&s, &r, BuildQuality::Fast) > 50);
}

/// A flat grid hit by vertical rays: the case where stock obvhs loses hits near box
/// faces. Every ray inside the grid must hit.
#[test]
fn axis_parallel_rays_hit_a_flat_grid() {
    let n = 60;
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let p = |a: usize, b: usize| Vec3::new(a as f32 / n as f32, 0.25, b as f32 / n as f32);
            tris.push([p(i, j), p(i, j + 1), p(i + 1, j)]);
            tris.push([p(i + 1, j), p(i, j + 1), p(i + 1, j + 1)]);
        }
    }
    let s = scene(tris);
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
            r.push(Ray {
                origin: Vec3::new(x, 0.25 - d.y, z),
                direction: d,
                tmin: 0.0,
                tmax: f32::INFINITY,
            });
        }
    }
    let hits = check(&s, &r, BuildQuality::Fast);
    assert_eq!(hits, r.len(), "every vertical ray inside the grid hits it");
}

#[test]
fn hits_exactly_at_tmax_and_tmin_count() {
    let s = scene(soup(2000, 1.0, 0.08, 11));
    let mut r = Vec::new();
    for ray in rays(300, 1.0, 12) {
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
    check(&s, &r, BuildQuality::Fast);
    // The tmax = t rays all hit (inclusive interval).
    let bvh = Bvh::build(&s, BuildQuality::Fast);
    for ray in r.iter().step_by(4) {
        let h = bvh.closest(Watertight, ray, |_| true).expect("hit at tmax");
        assert_eq!(h.t, ray.tmax);
    }
}

/// 10k coincident triangles: obvhs builds a chain; the build must not overflow the
/// thread stack. (100k work too, but obvhs's PLOC is quadratic on identical boxes:
/// about 30 s in release.)
#[test]
fn coincident_triangles_build_and_trace() {
    let t = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];
    let s = scene(vec![t; 10_000]);
    let mut bvh = Bvh::build(&s, BuildQuality::Fast);
    assert_eq!(bvh.len(), 10_000);
    let ray = Ray {
        origin: Vec3::new(0.25, 0.25, 1.0),
        direction: Vec3::new(0.0, 0.0, -1.0),
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let miss = Ray {
        origin: Vec3::new(0.75, 0.75, 1.0),
        ..ray
    };
    let mut out = Vec::new();
    for p in paths() {
        bvh.set_simd_path(p);
        let h = bvh.closest(Watertight, &ray, |_| true).expect("hit");
        assert_eq!((h.t, h.triangle), (1.0, 0), "ties go to the lowest id");
        assert!(bvh.any(Watertight, &ray, |_| true).is_some());
        bvh.all(Watertight, &ray, |_| true, &mut out);
        assert_eq!(out.len(), 10_000);
        assert!(out.windows(2).all(|w| w[0].triangle < w[1].triangle));
        assert_eq!(bvh.closest(Watertight, &miss, |_| true), None);
        // Only the last triangle accepted: the walk must reach it.
        let h = bvh.closest(Watertight, &ray, |t| t == 9_999).expect("hit");
        assert_eq!(h.triangle, 9_999);
    }
}

#[test]
fn empty_and_degenerate_scenes_miss() {
    let ray = Ray {
        origin: Vec3::ZERO,
        direction: Vec3::X,
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    for tris in [
        vec![],
        vec![[Vec3::new(1.0, 0.0, 0.0); 3]],
        vec![[
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(1.0, 1.0, f32::NAN),
            Vec3::new(1.0, 1.0, 1.0),
        ]],
    ] {
        let s = scene(tris);
        let mut bvh = Bvh::build(&s, BuildQuality::Auto);
        assert!(bvh.is_empty());
        for p in paths() {
            bvh.set_simd_path(p);
            assert_eq!(bvh.closest(Watertight, &ray, |_| true), None);
            assert_eq!(bvh.any(Watertight, &ray, |_| true), None);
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

/// `Tracer::closest_batch` / `any_batch` sort a large incoherent batch before
/// tracing it; every ray must still get its own per-ray answer, in input order,
/// for both kernels, with and without culling, on any thread count.
#[test]
fn sorted_batches_answer_like_single_rays() {
    use raypick::intersect::KernelKind;
    use raypick::query::{Cull, Tracer};
    use raypick::rays::Ray;
    let s = scene(soup(4000, 1.0, 0.06, 11));
    let bvh = Bvh::build(&s, BuildQuality::Fast);
    // More rays than the sorting threshold, incoherent, some starting inside.
    let mut rays: Vec<Ray> = rays(5000, 1.0, 12)
        .into_iter()
        .map(|r| Ray {
            origin: r.origin,
            direction: r.direction,
            tmin: r.tmin,
            tmax: r.tmax,
        })
        .collect();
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
