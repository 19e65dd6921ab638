//! Watertightness on a closed mesh (a level-5 icosphere): rays through every
//! vertex and every edge midpoint never escape from inside, cross the surface an
//! even number of times from outside, and through the centre cross it exactly
//! twice (once from the centre); and `--query count` keeps both crossings of a ray
//! that enters and leaves a patch a hair apart near a vertex.

use glam::Vec3;
use raypick::bvh::{BuildQuality, Bvh};
use raypick::generate::{self, Mesh};
use raypick::query::Tracer;
use raypick::random::SplitMix64;
use raypick::scene::Scene;

use crate::support::rays::ray_to;
use crate::support::scenes::vertices_and_edge_midpoints;
use crate::support::{cast, fixture};

fn icosphere_scene() -> (Mesh, Scene) {
    let m = generate::icosphere(5, 1.0);
    let s = m.to_scene();
    (m, s)
}

#[test]
fn rays_through_vertices_and_edges_of_a_closed_mesh_never_escape() {
    let (m, scene) = icosphere_scene();
    let bvh = Bvh::build(&scene, BuildQuality::Fast);
    let tracer = Tracer::new(&scene, &bvh);
    let mut rng = SplitMix64::new(11);
    let mut scratch = Vec::new();
    let targets = vertices_and_edge_midpoints(&m);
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
    for &t in vertices_and_edge_midpoints(&m).iter().step_by(7) {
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

#[test]
fn regression_a_ray_grazing_near_a_vertex_counts_both_crossings() {
    // QA B1: entering and leaving 5e-6 apart near a vertex was merged into one crossing.
    let ray = "0.056322671473026276,-2.691520929336548,1.3238366842269897,-0.5696981549263,2.04494309425354,-1.8880908489227295\n";
    let out = cast(&fixture("obj/graze_patch.obj"), &["--query", "count"], ray)
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(String::from_utf8(out).unwrap(), "{\"ray\":0,\"count\":2}\n");
}
