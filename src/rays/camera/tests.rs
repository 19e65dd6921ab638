//! Camera math against hand-computed rays, one model at a time, and the errors.

use super::spec::FIELDS;
use super::*;
use crate::scene::{Projection as GltfProjection, SceneCamera};
use glam::{Mat4, Quat};

fn spec(f: impl FnOnce(&mut Spec)) -> Spec {
    let mut s = Spec::default();
    f(&mut s);
    s
}

fn cam(f: impl FnOnce(&mut Spec)) -> Camera {
    Camera::from_spec(&spec(f), None).unwrap()
}

fn err(f: impl FnOnce(&mut Spec)) -> String {
    Camera::from_spec(&spec(f), None).unwrap_err().to_string()
}

fn close(a: Vec3, b: DVec3) {
    let b = b.as_vec3();
    assert!((a - b).abs().max_element() < 1e-6, "{a} != {b}");
}

fn unit(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z).normalize()
}

#[test]
fn look_at_perspective_hand_computed() {
    let c = cam(|s| {
        s.eye = Some(DVec3::new(0.0, 0.0, 5.0));
        s.target = Some(DVec3::ZERO);
        s.fov = Some(90.0);
        s.size = Some([2, 2]);
    });
    // f = 1 / tan(45°) = 1, centre (1, 1): pixel (0,0) → camera (-0.5, -0.5, 1).
    let r = c.ray(0, 0);
    close(r.origin, DVec3::new(0.0, 0.0, 5.0));
    close(r.direction, unit(-0.5, 0.5, -1.0));
    close(c.ray(1, 1).direction, unit(0.5, -0.5, -1.0));
    assert_eq!((r.tmin, r.tmax), (0.0, f32::INFINITY));
}

#[test]
fn pixel_corners_with_pixel_center_0() {
    let c = cam(|s| {
        s.eye = Some(DVec3::new(0.0, 0.0, 5.0));
        s.target = Some(DVec3::ZERO);
        s.fov = Some(90.0);
        s.size = Some([2, 2]);
        s.pixel_center = Some(false);
    });
    close(c.ray(0, 0).direction, unit(-1.0, 1.0, -1.0));
    close(c.ray(1, 1).direction, unit(0.0, 0.0, -1.0));
}

#[test]
fn intrinsics_with_an_opencv_pose() {
    let c = cam(|s| {
        s.intrinsics = Some([100.0, 200.0, 50.0, 25.0]);
        s.size = Some([100, 50]);
        s.camera_to_world = Some(identity_with_origin([1.0, 2.0, 3.0]));
    });
    let r = c.ray(10, 20);
    close(r.origin, DVec3::new(1.0, 2.0, 3.0));
    close(
        r.direction,
        unit((10.5 - 50.0) / 100.0, (20.5 - 25.0) / 200.0, 1.0),
    );
}

fn identity_with_origin(o: [f64; 3]) -> [f64; 16] {
    [
        1.0, 0.0, 0.0, o[0], 0.0, 1.0, 0.0, o[1], 0.0, 0.0, 1.0, o[2], 0.0, 0.0, 0.0, 1.0,
    ]
}

/// A rotated, translated OpenCV pose, row-major.
fn some_pose() -> [f64; 16] {
    let q = Quat::from_euler(glam::EulerRot::YXZ, 0.7, -0.3, 0.2).as_dquat();
    let m = glam::DMat4::from_rotation_translation(q, DVec3::new(0.5, -1.0, 4.0));
    m.transpose().to_cols_array()
}

/// The same pose in the OpenGL frame: y and z axes negated.
fn to_opengl(m: [f64; 16]) -> [f64; 16] {
    let mut g = m;
    for row in 0..3 {
        g[row * 4 + 1] = -m[row * 4 + 1];
        g[row * 4 + 2] = -m[row * 4 + 2];
    }
    g
}

#[test]
fn opencv_and_opengl_poses_give_identical_rays() {
    let cv = cam(|s| {
        s.intrinsics = Some([40.0, 41.0, 16.0, 11.5]);
        s.size = Some([32, 24]);
        s.camera_to_world = Some(some_pose());
    });
    let gl = cam(|s| {
        s.intrinsics = Some([40.0, 41.0, 16.0, 11.5]);
        s.size = Some([32, 24]);
        s.camera_to_world = Some(to_opengl(some_pose()));
        s.opengl = true;
    });
    assert!(cv.rays().eq(gl.rays()));
    // And the OpenCV camera looks along the matrix's third column.
    let m = some_pose();
    close(cv.pose.forward.as_vec3(), DVec3::new(m[2], m[6], m[10]));
}

#[test]
fn world_to_camera_is_the_inverse_pose() {
    let m = some_pose();
    let inv = glam::DMat4::from_cols_array(&m)
        .transpose()
        .inverse()
        .transpose()
        .to_cols_array();
    let a = cam(|s| {
        s.camera_to_world = Some(m);
        s.size = Some([8, 6]);
    });
    let b = cam(|s| {
        s.world_to_camera = Some(inv);
        s.size = Some([8, 6]);
    });
    for (x, y) in a.rays().zip(b.rays()) {
        close(x.origin, y.origin.as_dvec3());
        close(x.direction, y.direction.as_dvec3());
    }
}

#[test]
fn a_pose_with_scale_keeps_its_rotation() {
    let mut m = some_pose();
    for row in 0..3 {
        for col in 0..3 {
            m[row * 4 + col] *= 3.0;
        }
    }
    let a = cam(|s| s.camera_to_world = Some(some_pose()));
    let b = cam(|s| s.camera_to_world = Some(m));
    close(a.ray(7, 9).direction, b.ray(7, 9).direction.as_dvec3());
}

#[test]
fn orthographic_hand_computed() {
    let c = cam(|s| {
        s.eye = Some(DVec3::new(0.0, 0.0, 5.0));
        s.target = Some(DVec3::ZERO);
        s.ortho = Some(2.0);
        s.size = Some([4, 2]);
    });
    // 2 world units per pixel, centre (2, 1): pixel (0,0) at (-3, +1) on the eye plane.
    let r = c.ray(0, 0);
    close(r.origin, DVec3::new(-3.0, 1.0, 5.0));
    close(r.direction, DVec3::new(0.0, 0.0, -1.0));
    close(c.ray(3, 1).origin, DVec3::new(3.0, -1.0, 5.0));
    assert_eq!(c.depth(&r, 2.5), 2.5);
}

#[test]
fn equirect_convention() {
    let c = cam(|s| {
        s.eye = Some(DVec3::new(1.0, 2.0, 3.0));
        s.equirect = true;
        s.size = Some([4, 2]);
    });
    // Top-left pixel centre: longitude -135°, latitude +45°; looking along -z.
    let r = c.ray(0, 0);
    close(r.origin, DVec3::new(1.0, 2.0, 3.0));
    let h = std::f64::consts::FRAC_1_SQRT_2;
    close(r.direction, DVec3::new(-0.5, h, 0.5));
    let centre = cam(|s| {
        s.eye = Some(DVec3::ZERO);
        s.equirect = true;
        s.size = Some([4, 2]);
        s.pixel_center = Some(false);
    });
    // Image centre looks forward (-z), a quarter to the right looks right (+x).
    close(centre.ray(2, 1).direction, DVec3::new(0.0, 0.0, -1.0));
    close(centre.ray(3, 1).direction, DVec3::new(1.0, 0.0, 0.0));
    close(centre.ray(2, 0).direction, DVec3::new(0.0, 1.0, 0.0));
    assert_eq!(c.size_default_check(), [4, 2]);
    assert_eq!(cam(|s| s.equirect = true).size_default_check(), [1024, 512]);
}

impl Camera {
    fn size_default_check(&self) -> [u32; 2] {
        [self.width, self.height]
    }
}

#[test]
fn z_is_range_times_cosine_to_the_axis() {
    let c = cam(|s| {
        s.eye = Some(DVec3::new(0.0, 1.0, 5.0));
        s.target = Some(DVec3::ZERO);
        s.fov = Some(60.0);
        s.size = Some([64, 48]);
    });
    for (x, y) in [(0, 0), (63, 47), (10, 30), (32, 24)] {
        let r = c.ray(x, y);
        let cos = r.direction.as_dvec3().dot(c.pose.forward);
        let z = c.depth(&r, 3.0);
        assert!((z as f64 - 3.0 * cos).abs() < 1e-6, "{z} vs {}", 3.0 * cos);
        assert!(z <= 3.0);
    }
    let p = cam(|s| s.equirect = true);
    let r = p.ray(3, 100);
    assert_eq!(p.depth(&r, 7.0), 7.0);
}

#[test]
fn rays_are_row_major_from_the_top_left() {
    let c = cam(|s| s.size = Some([3, 2]));
    let all: Vec<Ray> = c.rays().collect();
    assert_eq!(all.len(), 6);
    assert_eq!(all[4], c.ray(1, 1));
    assert_eq!(c.pixel_of(5), (2, 1));
    // Row 0 is the top: its rays point further up than row 1's.
    assert!(all[0].direction.y > all[3].direction.y);
    assert!(
        all[0].direction.dot(c.pose.right.as_vec3()) < all[2].direction.dot(c.pose.right.as_vec3())
    );
}

/// A scene with one triangle spanning [-1,1]² at z=0 and some cameras.
fn scene_with(cameras: Vec<SceneCamera>) -> Scene {
    crate::scene::SceneBuilder {
        triangles: vec![[
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
        ]],
        sources: vec![crate::scene::TriangleSource { part: 0, face: 0 }],
        parts: vec![crate::scene::Part::single()],
        cameras,
        ..Default::default()
    }
    .finish()
    .unwrap()
}

/// Modelled on the glTF sample "Cameras": a perspective and an orthographic
/// camera, both placed by a node translated to (0.5, 0.5, 3).
fn sample_cameras() -> Vec<SceneCamera> {
    let node = Mat4::from_translation(Vec3::new(0.5, 0.5, 3.0));
    vec![
        SceneCamera {
            name: Some("persp".into()),
            index: 0,
            node: Some(1),
            world_from_camera: node,
            projection: GltfProjection::Perspective {
                yfov: 0.7,
                aspect_ratio: Some(1.5),
                znear: 0.01,
                zfar: Some(100.0),
            },
        },
        SceneCamera {
            name: Some("ortho".into()),
            index: 1,
            node: Some(2),
            world_from_camera: node,
            projection: GltfProjection::Orthographic {
                xmag: 1.0,
                ymag: 0.5,
                znear: 0.01,
                zfar: 100.0,
            },
        },
    ]
}

fn gltf_cam(name: &str, size: Option<[u32; 2]>, center: bool) -> Camera {
    let scene = scene_with(sample_cameras());
    let s = spec(|s| {
        s.gltf_camera = Some(name.into());
        s.size = size;
        s.pixel_center = Some(center);
    });
    Camera::from_spec(&s, Some(&scene)).unwrap()
}

#[test]
fn gltf_perspective_follows_the_spec() {
    let c = gltf_cam("persp", None, false);
    // Height 512, width round(512 · 1.5).
    assert_eq!((c.width, c.height), (768, 512));
    let (tx, ty) = (1.5 * (0.35f64).tan(), (0.35f64).tan());
    // Left edge, middle row: x = -aspect·tan(yfov/2); top edge: y = +tan(yfov/2).
    close(c.ray(0, 256).direction, unit(-tx, 0.0, -1.0));
    close(c.ray(384, 0).direction, unit(0.0, ty, -1.0));
    close(c.ray(0, 0).origin, DVec3::new(0.5, 0.5, 3.0));
    // A given size keeps the spec's horizontal field (aspectRatio wins).
    let c = gltf_cam("0", Some([100, 100]), false);
    close(c.ray(0, 50).direction, unit(-tx, 0.0, -1.0));
}

#[test]
fn gltf_orthographic_follows_the_spec() {
    let c = gltf_cam("ortho", None, false);
    assert_eq!((c.width, c.height), (1024, 512));
    // xmag/ymag are half width/height: the top-left corner sits at (-1, +0.5).
    let r = c.ray(0, 0);
    close(r.origin, DVec3::new(-0.5, 1.0, 3.0));
    close(r.direction, DVec3::new(0.0, 0.0, -1.0));
    let c = gltf_cam("1", Some([10, 10]), true);
    close(c.ray(9, 9).origin, DVec3::new(0.5 + 0.9, 0.5 - 0.45, 3.0));
}

#[test]
fn gltf_camera_node_rotation_is_applied() {
    let node = Mat4::from_rotation_translation(
        Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
        Vec3::new(2.0, 0.0, 0.0),
    );
    let mut cams = sample_cameras();
    cams[0].world_from_camera = node;
    let scene = scene_with(cams);
    let s = spec(|s| {
        s.gltf_camera = Some("persp".into());
        s.size = Some([3, 3]);
    });
    let c = Camera::from_spec(&s, Some(&scene)).unwrap();
    // -z rotated 90° about +y is -x.
    close(c.ray(1, 1).direction, DVec3::new(-1.0, 0.0, 0.0));
}

#[test]
fn unknown_gltf_camera_lists_the_cameras() {
    let scene = scene_with(sample_cameras());
    let s = spec(|s| s.gltf_camera = Some("nope".into()));
    let e = Camera::from_spec(&s, Some(&scene)).unwrap_err().to_string();
    assert!(e.starts_with("--gltf-camera: no camera \"nope\""), "{e}");
    assert!(e.contains("0 \"persp\""), "{e}");
    let s = spec(|s| s.gltf_camera = Some("7".into()));
    assert!(Camera::from_spec(&s, Some(&scene)).is_err());
    let e = Camera::from_spec(&s, Some(&scene_with(vec![]))).unwrap_err();
    assert!(e.to_string().contains("no cameras"), "{e}");
}

#[test]
fn auto_frame_sees_the_whole_scene() {
    let scene = scene_with(vec![]);
    let c = Camera::from_spec(&Spec::default(), Some(&scene)).unwrap();
    assert_eq!((c.width, c.height), (512, 512));
    // Looks at the centre of the bounds, from the front-right-above.
    let centre = c.ray(256, 256);
    let to_centre = (DVec3::ZERO - centre.origin.as_dvec3()).normalize();
    assert!(to_centre.dot(centre.direction.as_dvec3()) > 0.9999);
    let eye = c.pose.origin;
    assert!(eye.x > 0.0 && eye.y > 0.0 && eye.z > 0.0, "{eye}");
    // Every corner of the bounds projects inside the image.
    for p in [
        [-1.0, -1.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
        [1.0, -1.0, 0.0],
    ] {
        let v = DVec3::from_array(p) - eye;
        let (x, y, z) = (
            v.dot(c.pose.right),
            v.dot(c.pose.down),
            v.dot(c.pose.forward),
        );
        let Projection::Pinhole { fx, fy, cx, cy } = c.projection else {
            panic!()
        };
        let (u, w) = (fx * x / z + cx, fy * y / z + cy);
        assert!(
            (0.0..512.0).contains(&u) && (0.0..512.0).contains(&w),
            "{u},{w}"
        );
    }
}

#[test]
fn auto_frame_without_a_scene_and_with_z_up() {
    let c = cam(|s| s.up = Some(DVec3::Z));
    assert!(
        c.pose.origin.z > 0.0 && c.pose.origin.y < 0.0,
        "{}",
        c.pose.origin
    );
    let c = cam(|s| s.ortho = Some(1.0));
    assert!(c.pose.origin.length() > 1.7);
}

#[test]
fn vertical_views_without_up_fall_back() {
    let c = cam(|s| {
        s.eye = Some(DVec3::new(0.0, 10.0, 0.0));
        s.target = Some(DVec3::ZERO);
    });
    close(c.pose.forward.as_vec3(), DVec3::new(0.0, -1.0, 0.0));
    // Looking down, the top of the image is -z.
    close(c.pose.down.as_vec3(), DVec3::new(0.0, 0.0, 1.0));
    assert!(c.rays().all(|r| r.direction.is_finite()));
}

#[test]
fn bad_specs_name_the_field() {
    let look = |s: &mut Spec| {
        s.eye = Some(DVec3::new(0.0, 0.0, 5.0));
        s.target = Some(DVec3::ZERO);
    };
    for fov in [0.0, -5.0, 180.0, 200.0] {
        let e = err(|s| {
            look(s);
            s.fov = Some(fov)
        });
        assert!(e.starts_with("--fov:"), "{e}");
    }
    let e = err(|s| {
        look(s);
        s.up = Some(DVec3::new(0.0, 0.0, 2.0))
    });
    assert!(e.starts_with("--up:") && e.contains("parallel"), "{e}");
    let e = err(|s| {
        look(s);
        s.up = Some(DVec3::ZERO)
    });
    assert!(e.starts_with("--up:"), "{e}");
    let e = err(|s| s.eye = Some(DVec3::ZERO));
    assert!(e.starts_with("--target:"), "{e}");
    for size in [[0, 10], [10, 0], [20000, 20000]] {
        let e = err(|s| s.size = Some(size));
        assert!(e.starts_with("--size:"), "{e}");
    }
    let mut singular = identity_with_origin([0.0; 3]);
    singular[5] = 0.0;
    let e = err(|s| s.camera_to_world = Some(singular));
    assert!(
        e.starts_with("--camera-to-world:") && e.contains("singular"),
        "{e}"
    );
    let e = err(|s| s.world_to_camera = Some([0.0; 16]));
    assert!(e.starts_with("--world-to-camera:"), "{e}");
    let mut mirrored = identity_with_origin([0.0; 3]);
    mirrored[0] = -1.0;
    let e = err(|s| s.camera_to_world = Some(mirrored));
    assert!(e.contains("mirror"), "{e}");
    let mut sheared = identity_with_origin([0.0; 3]);
    sheared[1] = 0.5;
    assert!(err(|s| s.camera_to_world = Some(sheared)).contains("perpendicular"));
    let mut projective = identity_with_origin([0.0; 3]);
    projective[14] = 0.3;
    assert!(err(|s| s.camera_to_world = Some(projective)).contains("last row"));
    let e = err(|s| s.ortho = Some(0.0));
    assert!(e.starts_with("--ortho:"), "{e}");
}

#[test]
fn conflicting_fields_are_errors() {
    let e = err(|s| {
        s.intrinsics = Some([1.0, 1.0, 0.0, 0.0]);
        s.eye = Some(DVec3::ONE);
    });
    assert!(
        e.starts_with("--intrinsics: cannot be combined with --eye"),
        "{e}"
    );
    let e = err(|s| s.intrinsics = Some([1.0, 1.0, 0.0, 0.0]));
    assert!(e.starts_with("--intrinsics: needs a pose"), "{e}");
    let e = err(|s| {
        s.intrinsics = Some([1.0, 1.0, 0.0, 0.0]);
        s.camera_to_world = Some(some_pose());
    });
    assert!(e.starts_with("--intrinsics: needs --size"), "{e}");
    let e = err(|s| {
        s.intrinsics = Some([0.0, 1.0, 0.0, 0.0]);
        s.camera_to_world = Some(some_pose());
        s.size = Some([4, 4]);
    });
    assert!(e.starts_with("--intrinsics: focal"), "{e}");
    assert!(err(|s| s.opengl = true).starts_with("--opengl:"));
    assert!(
        err(|s| {
            s.ortho = Some(1.0);
            s.equirect = true
        })
        .starts_with("--ortho: cannot be combined with --equirect")
    );
    assert!(
        err(|s| {
            s.gltf_camera = Some("0".into());
            s.eye = Some(DVec3::ONE)
        })
        .starts_with("--gltf-camera: cannot")
    );
    assert!(err(|s| s.gltf_camera = Some("0".into())).contains("needs a glTF file"));
}

#[test]
fn extreme_but_valid_numbers_never_make_nan_rays() {
    for (fx, cx) in [(1e-20, 0.0), (1e20, 1e9), (1.0, -1e9)] {
        let c = Camera::from_spec(
            &spec(|s| {
                s.intrinsics = Some([fx, fx, cx, cx]);
                s.camera_to_world = Some(some_pose());
                s.size = Some([5, 5]);
            }),
            None,
        );
        match c {
            Ok(c) => assert!(
                c.rays()
                    .all(|r| r.direction.is_finite() && r.origin.is_finite())
            ),
            Err(e) => assert!(e.to_string().contains("invalid ray"), "{e}"),
        }
    }
    let c = cam(|s| {
        s.eye = Some(DVec3::splat(1e30));
        s.target = Some(DVec3::ZERO);
        s.ortho = Some(1e30);
        s.size = Some([7, 3]);
    });
    assert!(
        c.rays()
            .all(|r| r.direction.is_finite() && r.origin.is_finite())
    );
}

#[test]
fn printed_rays_read_back_as_the_traced_rays() {
    let c = cam(|s| {
        s.camera_to_world = Some(some_pose());
        s.size = Some([64, 64]);
    });
    for i in 0..c.pixels() {
        let (x, y) = c.pixel_of(i);
        let (o, d) = c.printed(x, y);
        let parse = |v: f32| {
            let mut b = Vec::new();
            crate::output::push_f32(&mut b, v, false);
            std::str::from_utf8(&b).unwrap().parse::<f64>().unwrap()
        };
        let o2 = [parse(o.x), parse(o.y), parse(o.z)];
        let d2 = [parse(d.x), parse(d.y), parse(d.z)];
        let again = make_ray(o2, d2, None, None, &RayDefaults::default()).unwrap();
        assert_eq!(again, c.ray(x, y));
    }
}

#[test]
fn as_flags_recreates_the_camera() {
    for c in [
        cam(|_| {}),
        cam(|s| {
            s.ortho = Some(1.5);
            s.size = Some([20, 10]);
        }),
        cam(|s| {
            s.equirect = true;
            s.pixel_center = Some(false);
        }),
    ] {
        let flags = c.as_flags();
        let mut words = flags.split(' ');
        let mut spec = Spec::default();
        while let Some(flag) = words.next() {
            let field = FIELDS
                .iter()
                .find(|f| flag == format!("--{}", f.replace('_', "-")))
                .unwrap_or_else(|| panic!("{flag}"));
            let text = if flag == "--equirect" {
                "true"
            } else {
                words.next().unwrap()
            };
            spec.set_flag(field, text).unwrap();
        }
        let again = Camera::from_spec(&spec, None).unwrap();
        assert_eq!(
            (again.width, again.height, again.offset),
            (c.width, c.height, c.offset)
        );
        for (a, b) in c.rays().zip(again.rays()).step_by(97) {
            close(a.direction, b.direction.as_dvec3());
            close(a.origin, b.origin.as_dvec3());
        }
    }
}

/// Seeded random specs, sensible and absurd: every camera that builds gives
/// finite rays with unit directions, and nothing panics.
#[test]
fn random_specs_never_panic_or_make_nan_rays() {
    let mut rng = crate::random::SplitMix64::new(7);
    let mut pick = |choices: &[f64]| choices[(rng.next_u64() % choices.len() as u64) as usize];
    let values = [0.0, -1.0, 1.0, 1e-30, 1e30, 0.5, 3.0, 179.9, 180.0, 1e-7];
    let mut built = 0;
    for _ in 0..3000 {
        let mut v3 = || DVec3::new(pick(&values), pick(&values), pick(&values));
        let (eye, target, up) = (v3(), v3(), v3());
        let mut s = Spec::default();
        let flip = |k: f64| k > 0.5;
        if flip(pick(&[0.0, 1.0])) {
            s.eye = Some(eye);
        }
        if flip(pick(&[0.0, 1.0])) {
            s.target = Some(target);
        }
        if flip(pick(&[0.0, 1.0])) {
            s.up = Some(up);
        }
        match pick(&[0.0, 1.0, 2.0, 3.0]) as u8 {
            1 => s.fov = Some(pick(&values)),
            2 => s.ortho = Some(pick(&values)),
            3 => s.equirect = true,
            _ => {}
        }
        if flip(pick(&[0.0, 1.0])) {
            let mut m = [0.0; 16];
            for x in m.iter_mut() {
                *x = pick(&values);
            }
            m[15] = 1.0;
            (m[12], m[13], m[14]) = (0.0, 0.0, 0.0);
            s = Spec::default();
            s.camera_to_world = Some(m);
        }
        s.size = Some([pick(&[1.0, 2.0, 7.0]) as u32, pick(&[1.0, 3.0]) as u32]);
        s.pixel_center = Some(flip(pick(&[0.0, 1.0])));
        let Ok(c) = Camera::from_spec(&s, None) else {
            continue;
        };
        built += 1;
        for r in c.rays() {
            assert!(r.origin.is_finite() && r.direction.is_finite(), "{s:?}");
            assert!((r.direction.length() - 1.0).abs() < 1e-5, "{s:?}");
            assert!(c.depth(&r, 1.0).is_finite());
        }
    }
    assert!(built > 300, "{built}");
}
