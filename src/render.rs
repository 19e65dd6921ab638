//! Rendering a camera view: one ray per pixel, traced in parallel, into
//! [`PixelSample`]s that image sinks (EXR, PNG) turn into pictures.
//!
//! The image is traced in bands of whole rows: a band's pixels are traced in
//! parallel (rayon keeps their order) and handed to the sink, so memory holds one
//! band besides what the sink keeps, and the samples do not depend on the number of
//! threads. Every pixel is exactly one ray (the ray `raypick rays` prints for it):
//! depth, ids and positions are never blended.

use crate::bvh::Hit;
use crate::output::PixelSample;
use crate::output::exr::channels::Channel;
use crate::output::png::Pass;
use crate::query::Tracer;
use crate::rays::Ray;
use crate::rays::camera::Camera;
use crate::scene::Scene;
use crate::surface::{self, AttributeSet};
use rayon::prelude::*;

/// Pixels traced per band (rounded to whole rows).
const BAND_PIXELS: u64 = 1 << 16;

/// Which surface attributes the selected channels and the preview need.
pub struct Needs {
    pub attributes: AttributeSet,
    /// Position of `normal` / `texcoord_0` in `attributes`.
    pub normal: Option<usize>,
    pub uv: Option<usize>,
}

impl Needs {
    /// Resolves the needs against the scene (`uv` is dropped when the scene has no
    /// texcoord_0: the channel stays 0).
    pub fn resolve(spec: &Wants, scene: &Scene) -> Needs {
        let mut names = Vec::new();
        if spec.normal {
            names.push("normal");
        }
        if spec.uv && scene.attribute("texcoord_0").is_some() {
            names.push("texcoord_0");
        }
        let attributes = AttributeSet::named(scene, &names).expect("checked names exist");
        let find = |n: &str| attributes.entries.iter().position(|e| e.0 == n);
        Needs {
            normal: find("normal"),
            uv: find("texcoord_0"),
            attributes,
        }
    }
}

/// Whether the shading normal and texcoords are wanted, before seeing the scene.
pub struct Wants {
    pub normal: bool,
    pub uv: bool,
}

impl Wants {
    pub fn of(selected: &[Channel], pass: Option<Pass>) -> Wants {
        use Channel::*;
        Wants {
            normal: selected.iter().any(|c| matches!(c, NX | NY | NZ))
                || pass == Some(Pass::Normal),
            uv: selected.iter().any(|c| matches!(c, UvU | UvV)) || pass == Some(Pass::Uv),
        }
    }
}

/// Traces every pixel, band by band, handing each band's samples to `sink` in
/// row-major order, and calls `progress(rows done, rows)` after each band.
pub fn render_bands(
    tracer: &Tracer,
    camera: &Camera,
    wants: &Wants,
    mut progress: impl FnMut(u64, u64),
    mut sink: impl FnMut(&[PixelSample]),
) {
    let needs = Needs::resolve(wants, tracer.scene);
    let width = camera.width as u64;
    let rows_per_band = (BAND_PIXELS / width).max(1);
    let mut row = 0u64;
    while row < camera.height as u64 {
        let end = (row + rows_per_band).min(camera.height as u64);
        // Groups of neighbouring pixels, traced together (coherent rays go as
        // packets, see `Tracer::closest_many`).
        const GROUP: usize = 64;
        let (first, last) = ((row * width) as usize, (end * width) as usize);
        let mut samples = vec![PixelSample::MISS; last - first];
        samples
            .par_chunks_mut(GROUP)
            .enumerate()
            .for_each(|(g, out)| {
                let start = first + g * GROUP;
                let rays: Vec<Ray> = (start..start + out.len())
                    .map(|i| {
                        let (x, y) = camera.pixel_of(i as u64);
                        camera.ray(x, y)
                    })
                    .collect();
                let mut hits = [None; GROUP];
                let hits = &mut hits[..out.len()];
                tracer.closest_many(&rays, hits);
                for ((o, ray), hit) in out.iter_mut().zip(&rays).zip(hits.iter()) {
                    *o = sample_hit(tracer, camera, &needs, ray, *hit);
                }
            });
        sink(&samples);
        row = end;
        progress(row, camera.height as u64);
    }
}

/// What the ray of pixel (x, y) finds.
pub fn sample(tracer: &Tracer, camera: &Camera, needs: &Needs, x: u32, y: u32) -> PixelSample {
    let ray = camera.ray(x, y);
    sample_hit(tracer, camera, needs, &ray, tracer.closest(&ray))
}

/// The sample of `ray` given its closest hit.
fn sample_hit(
    tracer: &Tracer,
    camera: &Camera,
    needs: &Needs,
    ray: &Ray,
    hit: Option<Hit>,
) -> PixelSample {
    let Some(hit) = hit else {
        return PixelSample::MISS;
    };
    let s = surface::evaluate(tracer.scene, &hit, ray.direction, &needs.attributes);
    let attr = |i: Option<usize>| i.and_then(|i| s.attributes[i]);
    let normal = attr(needs.normal).map_or([0.0; 3], |n| [n[0], n[1], n[2]]);
    let uv = attr(needs.uv).map_or([0.0; 2], |t| [t[0], t[1]]);
    PixelSample {
        hit: true,
        z: camera.depth(ray, s.t),
        range: s.t,
        position: s.position.to_array(),
        normal,
        geometric_normal: s.geometric_normal.to_array(),
        uv,
        bary: [s.u, s.v],
        triangle: s.triangle,
        mesh: s.mesh,
        instance: s.instance,
        facing: if s.front_facing { 1.0 } else { -1.0 },
    }
}

#[cfg(test)]
mod tests {
    //! The glTF sample "Cameras" rebuilt by hand: a unit square [0,1]² rotated -45°
    //! about x by its node, and a perspective (aspectRatio 1, yfov 0.7) and an
    //! orthographic (xmag = ymag = 1) camera, both translated to (0.5, 0.5, 3).
    use super::*;
    use crate::bvh::{BuildQuality, Bvh};
    use crate::rays::camera::Spec;
    use crate::scene::{NONE, Part, Projection as P, SceneCamera, TriangleSource};
    use glam::{Mat4, Quat, Vec3};

    fn cameras_sample() -> Scene {
        let node = Mat4::from_quat(Quat::from_xyzw(-0.383, 0.0, 0.0, 0.92375).normalize());
        let v = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ]
        .map(|p| node.transform_point3(Vec3::from_array(p)));
        let place = Mat4::from_translation(Vec3::new(0.5, 0.5, 3.0));
        let camera = |index, projection| SceneCamera {
            name: None,
            index,
            node: Some(index + 1),
            world_from_camera: place,
            projection,
        };
        crate::scene::SceneBuilder {
            triangles: vec![[v[0], v[1], v[2]], [v[0], v[2], v[3]]],
            sources: vec![
                TriangleSource { part: 0, face: 0 },
                TriangleSource { part: 0, face: 1 },
            ],
            parts: vec![Part {
                mesh: 0,
                primitive: 0,
                node: 0,
                instance: 0,
                material: NONE,
                mirrored: false,
            }],
            cameras: vec![
                camera(
                    0,
                    P::Perspective {
                        yfov: 0.7,
                        aspect_ratio: Some(1.0),
                        znear: 0.01,
                        zfar: Some(100.0),
                    },
                ),
                camera(
                    1,
                    P::Orthographic {
                        xmag: 1.0,
                        ymag: 1.0,
                        znear: 0.01,
                        zfar: 100.0,
                    },
                ),
            ],
            ..Default::default()
        }
        .finish()
        .unwrap()
    }

    fn sample_at(scene: &Scene, camera: &str, x: u32, y: u32) -> (Camera, PixelSample) {
        let mut spec = Spec::default();
        spec.gltf_camera = Some(camera.into());
        spec.pixel_center = Some(false);
        let cam = Camera::from_spec(&spec, Some(scene)).unwrap();
        let bvh = Bvh::build(scene, BuildQuality::Fastest);
        let tracer = Tracer::new(scene, &bvh);
        let wants = Wants {
            normal: true,
            uv: true,
        };
        let s = sample(&tracer, &cam, &Needs::resolve(&wants, scene), x, y);
        (cam, s)
    }

    #[test]
    fn gltf_cameras_sample_views() {
        let scene = cameras_sample();
        // The optical axis (0.5, 0.5, 3) → -z meets the tilted square at z = -0.5.
        for camera in ["0", "1"] {
            let (cam, s) = sample_at(&scene, camera, 256, 256);
            assert_eq!((cam.width, cam.height), (512, 512));
            assert!(s.hit, "camera {camera}");
            assert!((s.range - 3.5).abs() < 2e-3, "{}", s.range);
            assert!((s.z - s.range).abs() < 1e-6);
            assert!((s.position[1] - 0.5).abs() < 1e-5 && (s.position[2] + 0.5).abs() < 2e-3);
            assert_eq!(s.facing, 1.0);
        }
        // Orthographic: the top-left corner is (-0.5, 1.5), off the square.
        let (_, s) = sample_at(&scene, "1", 0, 0);
        assert_eq!(s, PixelSample::MISS);
        // Perspective: the top edge is tan(0.35) above the axis at unit depth, so
        // the top-centre ray passes over the square (whose top edge is at y 0.71).
        let (_, s) = sample_at(&scene, "0", 256, 0);
        assert!(!s.hit);
        let (_, s) = sample_at(&scene, "0", 256, 300);
        assert!(s.hit && s.z < s.range);
    }
}
