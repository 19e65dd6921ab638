//! Point queries through the library: closest points equal a brute-force f64
//! search with an independent algorithm, winding numbers equal an independent
//! direct sum, and inside/outside agrees between the winding number and ray
//! parity on closed meshes.

use crate::support::oracle::{closest_point_f64, winding_f64};
use crate::support::scenes;
use glam::{DVec3, Vec3};
use raypick::bvh::BuildQuality;
use raypick::engine::Engine;
use raypick::generate;
use raypick::query::{PointAnswer, PointQuery, Sign, WindingAccuracy};
use raypick::random::SplitMix64 as Rng;
use raypick::scene::Scene;

/// The nearest valid triangle by brute force: (squared distance, triangle),
/// the lowest id among exact ties.
fn brute_nearest(scene: &Scene, p: DVec3) -> Option<(f64, u32, DVec3)> {
    let mut best: Option<(f64, u32, DVec3)> = None;
    for (i, t) in scene.triangles().iter().enumerate() {
        if !scene.valid()[i] {
            continue;
        }
        let (d2, q) = closest_point_f64(&t.map(|v| v.as_dvec3()), p);
        if best.is_none_or(|b| d2 < b.0) {
            best = Some((d2, i as u32, q));
        }
    }
    best
}

/// Checks every point's closest point against brute force, one at a time and
/// as a batch, for every build quality.
fn check_nearest(scene: Scene, points: &[DVec3], what: &str) {
    let want: Vec<_> = points.iter().map(|p| brute_nearest(&scene, *p)).collect();
    let diag = scene
        .bounds()
        .map_or(1.0, |b| (b.max - b.min).as_dvec3().length());
    for quality in [BuildQuality::Fastest, BuildQuality::High] {
        let engine = Engine::builder()
            .build_quality(quality)
            .build(scene.clone());
        let pts = engine.points();
        let query = PointQuery::default();
        let input: Vec<(DVec3, f64)> = points.iter().map(|p| (*p, f64::INFINITY)).collect();
        let mut batch = vec![PointAnswer::default(); points.len()];
        pts.answer_many(&input, &query, &mut batch);
        for (k, p) in points.iter().enumerate() {
            let one = pts.nearest(*p, f64::INFINITY);
            assert_eq!(
                one, batch[k].nearest,
                "{what}: batch and single differ at {p}"
            );
            let (Some(got), Some((d2, tri, q))) = (one, want[k]) else {
                assert_eq!(one.is_some(), want[k].is_some(), "{what} at {p}");
                continue;
            };
            let (gd, wd) = (got.distance2.sqrt(), d2.sqrt());
            assert!(
                (gd - wd).abs() <= 1e-9 * wd.max(1e-9 * diag) + 1e-12 * diag,
                "{what}: distance {gd} vs brute force {wd} at {p}"
            );
            if got.triangle != tri {
                // Only an exact tie (to rounding) may pick another triangle, and
                // then the lower id.
                let other = scene.triangles()[got.triangle as usize].map(|v| v.as_dvec3());
                let (od2, _) = closest_point_f64(&other, *p);
                assert!(
                    (od2.sqrt() - wd).abs() <= 1e-9 * wd.max(1e-9 * diag),
                    "{what}: triangle {} instead of {tri} at {p}",
                    got.triangle
                );
            }
            // The reported barycentrics give the closest point.
            let [a, b, c] = scene.triangles()[got.triangle as usize].map(|v| v.as_dvec3());
            let at = a * (1.0 - got.u - got.v) + b * got.u + c * got.v;
            assert!(
                at.distance(*p) <= gd + 1e-9 * diag,
                "{what}: position off at {p}"
            );
            assert!(at.distance(q) <= 1e-6 * diag || got.triangle != tri || wd > 0.0);
            assert!(
                scene.valid()[got.triangle as usize],
                "{what}: a degenerate triangle won"
            );
        }
    }
}

fn random_points(bounds_min: Vec3, bounds_max: Vec3, grow: f64, n: usize, seed: u64) -> Vec<DVec3> {
    let (lo, hi) = (bounds_min.as_dvec3(), bounds_max.as_dvec3());
    let (c, h) = ((lo + hi) * 0.5, (hi - lo) * 0.5 * grow);
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            c + h * DVec3::new(
                2.0 * rng.f64() - 1.0,
                2.0 * rng.f64() - 1.0,
                2.0 * rng.f64() - 1.0,
            )
        })
        .collect()
}

#[test]
fn closest_points_equal_brute_force_on_random_points() {
    let sphere = generate::icosphere(3, 1.0).to_scene();
    let b = sphere.bounds().unwrap();
    let pts = random_points(b.min, b.max, 1.5, 400, 1);
    check_nearest(sphere, &pts, "sphere");
    let soup = scenes::soup(3000, 10.0, 0.05, 7, Vec3::ZERO);
    let b = soup.bounds().unwrap();
    let pts = random_points(b.min, b.max, 1.5, 300, 2);
    check_nearest(soup, &pts, "soup");
    let mixed = scenes::mixed(3, 500);
    let b = mixed.bounds().unwrap();
    let pts = random_points(b.min, b.max, 1.2, 300, 3);
    check_nearest(mixed, &pts, "mixed");
}

#[test]
fn closest_points_on_vertices_edges_faces_far_and_inside() {
    let mesh = generate::icosphere(2, 1.0);
    let mut pts: Vec<DVec3> = scenes::vertices_and_edge_midpoints(&mesh)
        .into_iter()
        .map(|p| p.as_dvec3())
        .collect();
    // Face centres, points just off them, far points and points inside.
    for t in mesh.triangles.iter().take(80) {
        let c = t
            .iter()
            .map(|&i| mesh.positions[i as usize].as_dvec3())
            .sum::<DVec3>()
            / 3.0;
        pts.extend([c, c * 1.001, c * 0.999, c * 1e3, c * 0.3]);
    }
    pts.extend([DVec3::ZERO, DVec3::splat(1e6), DVec3::new(-3e7, 2.0, 0.5)]);
    check_nearest(mesh.to_scene(), &pts, "icosphere points");
}

#[test]
fn degenerate_triangles_never_win_and_ties_go_to_the_lowest_id() {
    // A degenerate (zero-area) triangle right at the query, then two coincident
    // triangles: the lower id wins.
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let scene = Scene::from_triangles(vec![
        [
            Vec3::new(0.2, 0.2, 0.5),
            Vec3::new(0.2, 0.2, 0.5),
            Vec3::new(0.3, 0.3, 0.5),
        ],
        tri,
        tri,
        [
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::new(1.0, 0.0, 5.0),
            Vec3::new(0.0, 1.0, 5.0),
        ],
    ]);
    let engine = Engine::builder().build(scene);
    let hit = engine
        .points()
        .nearest(DVec3::new(0.2, 0.2, 0.5), f64::INFINITY)
        .unwrap();
    assert_eq!(hit.triangle, 1);
    assert!((hit.distance() - 0.5).abs() < 1e-12);
    assert!((hit.u - 0.2).abs() < 1e-12 && (hit.v - 0.2).abs() < 1e-12);
}

#[test]
fn max_distance_is_inclusive_and_misses_beyond_it() {
    let scene = Scene::from_triangles(vec![[Vec3::ZERO, Vec3::X, Vec3::Y]]);
    let engine = Engine::builder().build(scene);
    let p = DVec3::new(0.25, 0.25, 2.0);
    assert!(engine.points().nearest(p, 2.0).is_some());
    assert!(engine.points().nearest(p, 1.999).is_none());
    assert!(engine.points().nearest(p, 0.0).is_none());
    let empty = Engine::builder().build(Scene::from_triangles(Vec::new()));
    assert!(empty.points().nearest(p, f64::INFINITY).is_none());
}

/// The winding number by an independent direct sum over every triangle.
fn direct_winding(scene: &Scene, q: DVec3) -> f64 {
    scene
        .triangles()
        .iter()
        .zip(scene.valid())
        .filter(|(_, ok)| **ok)
        .map(|(t, _)| winding_f64(&t.map(|v| v.as_dvec3()), q))
        .sum()
}

fn winding_of(engine: &Engine, points: &[DVec3], accuracy: WindingAccuracy) -> Vec<f64> {
    let query = PointQuery {
        nearest: false,
        winding_number: true,
        accuracy,
        ..PointQuery::default()
    };
    let input: Vec<(DVec3, f64)> = points.iter().map(|p| (*p, f64::INFINITY)).collect();
    let mut out = vec![PointAnswer::default(); points.len()];
    engine.points().answer_many(&input, &query, &mut out);
    out.iter().map(|a| a.winding.unwrap()).collect()
}

#[test]
fn winding_numbers_of_a_closed_mesh_are_one_inside_and_zero_outside() {
    let mesh = generate::icosphere(3, 1.0);
    let scene = mesh.to_scene();
    let engine = Engine::builder().build(scene.clone());
    let pts = random_points(Vec3::splat(-1.0), Vec3::splat(1.0), 1.5, 500, 11);
    // Exact to 1e-3 away from the surface, fast to its stated accuracy.
    for (accuracy, tolerance) in [
        (WindingAccuracy::Exact, 1e-3),
        (WindingAccuracy::Fast, 1e-2),
    ] {
        let w = winding_of(&engine, &pts, accuracy);
        for (p, w) in pts.iter().zip(&w) {
            // Away from the surface (the icosphere lies within [0.98, 1] of the centre).
            let r = p.length();
            if r < 0.95 {
                assert!((w - 1.0).abs() < tolerance, "{accuracy:?} inside {p}: {w}");
            } else if r > 1.05 {
                assert!(w.abs() < tolerance, "{accuracy:?} outside {p}: {w}");
            }
        }
    }
    let exact = winding_of(&engine, &pts, WindingAccuracy::Exact);
    for (p, w) in pts.iter().zip(&exact) {
        let want = direct_winding(&scene, *p);
        assert!((w - want).abs() < 1e-9, "exact at {p}: {w} vs {want}");
    }
}

#[test]
fn winding_numbers_of_open_meshes_match_the_direct_sum() {
    // A sphere with a hole, and a soup.
    let mut holed = generate::icosphere(3, 1.0);
    holed.triangles.retain(|t| {
        let c: Vec3 = t.iter().map(|&i| holed.positions[i as usize]).sum::<Vec3>() / 3.0;
        c.y < 0.6
    });
    let soup = scenes::soup(2000, 4.0, 0.1, 5, Vec3::splat(-2.0));
    for (name, scene) in [("holed sphere", holed.to_scene()), ("soup", soup)] {
        let engine = Engine::builder().build(scene.clone());
        let b = scene.bounds().unwrap();
        let pts = random_points(b.min, b.max, 1.5, 300, 13);
        let exact = winding_of(&engine, &pts, WindingAccuracy::Exact);
        let fast = winding_of(&engine, &pts, WindingAccuracy::Fast);
        let mut worst: f64 = 0.0;
        for (k, p) in pts.iter().enumerate() {
            let want = direct_winding(&scene, *p);
            assert!(
                (exact[k] - want).abs() < 1e-9,
                "{name} exact at {p}: {} vs {want}",
                exact[k]
            );
            worst = worst.max((fast[k] - want).abs());
        }
        // The stated accuracy of the fast evaluation (docs/points.md).
        assert!(worst < 1e-2, "{name}: fast winding off by {worst}");
    }
}

#[test]
fn inside_by_winding_and_by_rays_agree_on_closed_meshes() {
    // A sphere, and two closed meshes side by side.
    let sphere = generate::icosphere(3, 1.0);
    let mut two = generate::icosphere(2, 0.5);
    for p in &mut two.positions {
        *p += Vec3::new(2.0, 0.3, 0.1);
    }
    let mut tris: Vec<[Vec3; 3]> = two
        .triangles
        .iter()
        .map(|t| t.map(|i| two.positions[i as usize]))
        .collect();
    tris.extend(
        sphere
            .triangles
            .iter()
            .map(|t| t.map(|i| sphere.positions[i as usize])),
    );
    for scene in [sphere.to_scene(), Scene::from_triangles(tris)] {
        let engine = Engine::builder().build(scene.clone());
        let b = scene.bounds().unwrap();
        let pts = random_points(b.min, b.max, 1.5, 400, 17);
        let input: Vec<(DVec3, f64)> = pts.iter().map(|p| (*p, f64::INFINITY)).collect();
        let ask = |sign| {
            let q = PointQuery {
                inside: true,
                sign,
                samples: 3,
                ..PointQuery::default()
            };
            let mut out = vec![PointAnswer::default(); pts.len()];
            engine.points().answer_many(&input, &q, &mut out);
            out
        };
        let (w, r) = (ask(Sign::Winding), ask(Sign::Rays));
        for k in 0..pts.len() {
            let near = w[k].nearest.unwrap().distance();
            if near > 1e-3 {
                assert_eq!(w[k].inside, r[k].inside, "at {}", pts[k]);
                let sd = w[k].signed_distance().unwrap();
                assert_eq!(sd < 0.0, w[k].inside.unwrap());
            }
        }
    }
}
