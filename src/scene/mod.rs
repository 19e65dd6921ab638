//! The scene: one flat list of world-space triangles with their provenance and
//! per-vertex attribute streams.
//!
//! Loaders (`obj`, `gltf`) fill a [`SceneBuilder`]; everything downstream (the BVH,
//! the kernels, the surface evaluation, the sinks) reads a finished [`Scene`] and
//! never sees a file format. Triangle ids are positions in [`Scene::triangles`], in
//! load order, stable across runs. Triangles that can never be hit (zero area,
//! non-finite vertices) stay in the list so ids do not shift, but are flagged
//! degenerate and left out of the BVH.

pub mod gltf;
pub mod obj;
pub mod triangulate;

use glam::Vec3;
use std::path::Path;

/// Marks an absent id or an absent attribute corner.
pub const NONE: u32 = u32::MAX;

/// What one part of the scene came from: a glTF (mesh, primitive, node, instance) or
/// an OBJ object/group. Triangles point at their part, so per-triangle provenance
/// costs eight bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub mesh: u32,
    pub primitive: u32,
    /// glTF node index, or [`NONE`] for OBJ.
    pub node: u32,
    pub instance: u32,
    /// Index into [`Scene::materials`], or [`NONE`].
    pub material: u32,
    /// The world matrix has a negative determinant: front and back swap (glTF spec).
    pub mirrored: bool,
}

/// Per-triangle provenance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TriangleSource {
    pub part: u32,
    /// The face within its source primitive, as the file counts faces.
    pub face: u32,
}

/// How an attribute behaves under interpolation and transforms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AttributeKind {
    /// Shading normal: renormalised after interpolation.
    Normal,
    /// Tangent (xyz renormalised, w kept).
    Tangent,
    /// Anything else: texcoords, colours, custom attributes.
    Generic,
}

/// One per-vertex attribute stream (`normal`, `texcoord_0`, `color_0`, `_temperature`...).
#[derive(Clone, Debug)]
pub struct Attribute {
    pub name: String,
    pub kind: AttributeKind,
    /// 1 to 4 components per value.
    pub components: usize,
    /// `components` floats per value.
    pub values: Vec<f32>,
    /// Per triangle, the value index of each corner; [`NONE`] where the triangle has
    /// no such attribute.
    pub corners: Vec<[u32; 3]>,
}

impl Attribute {
    pub fn new(name: &str, kind: AttributeKind, components: usize) -> Self {
        Attribute {
            name: name.to_string(),
            kind,
            components,
            values: Vec::new(),
            corners: Vec::new(),
        }
    }

    /// The value with index `i`.
    pub fn value(&self, i: u32) -> &[f32] {
        let s = i as usize * self.components;
        &self.values[s..s + self.components]
    }
}

/// A camera found in the file (glTF), for `info` and `--gltf-camera`.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneCamera {
    pub name: Option<String>,
    pub index: usize,
    /// The node that places it (its world matrix is `world_from_camera`).
    pub node: Option<usize>,
    pub world_from_camera: glam::Mat4,
    pub projection: Projection,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Projection {
    Perspective {
        yfov: f32,
        aspect_ratio: Option<f32>,
        znear: f32,
        zfar: Option<f32>,
    },
    Orthographic {
        xmag: f32,
        ymag: f32,
        znear: f32,
        zfar: f32,
    },
}

/// Primitives and triangles a loader did not turn into hittable triangles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Skipped {
    pub points: usize,
    pub lines: usize,
    pub degenerate: usize,
}

/// Names and counts a loader reports for `info`.
#[derive(Clone, Debug, Default)]
pub struct Tables {
    pub mesh_names: Vec<Option<String>>,
    pub node_names: Vec<Option<String>>,
    pub materials: Vec<String>,
    pub vertices: usize,
    pub primitives: usize,
    pub nodes: usize,
    pub instances: usize,
}

/// A loaded scene, ready for [`crate::bvh::Bvh::build`].
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// World-space vertices of every triangle, in load order.
    pub triangles: Vec<[Vec3; 3]>,
    pub sources: Vec<TriangleSource>,
    pub parts: Vec<Part>,
    pub attributes: Vec<Attribute>,
    pub tables: Tables,
    pub cameras: Vec<SceneCamera>,
    pub skipped: Skipped,
    pub warnings: Vec<String>,
    /// Per triangle: true when it can be hit (finite, non-zero area).
    pub valid: Vec<bool>,
}

/// Axis-aligned bounds of the valid triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    pub fn diagonal(&self) -> f32 {
        (self.max - self.min).length()
    }
}

impl Scene {
    /// World-space vertices of every triangle, in load order (triangle ids index it).
    pub fn triangles(&self) -> &[[Vec3; 3]] {
        &self.triangles
    }

    /// Per triangle: whether it can be hit (finite vertices, non-zero area).
    pub fn valid(&self) -> &[bool] {
        &self.valid
    }

    /// Per triangle: its part and its face in the source file.
    pub fn sources(&self) -> &[TriangleSource] {
        &self.sources
    }

    /// The parts (mesh, primitive, node, instance, material) triangles come from.
    pub fn parts(&self) -> &[Part] {
        &self.parts
    }

    /// The per-vertex attribute streams, in load order.
    pub fn attributes(&self) -> &[Attribute] {
        &self.attributes
    }

    /// Names and counts for `info`.
    pub fn tables(&self) -> &Tables {
        &self.tables
    }

    /// Cameras found in the file.
    pub fn cameras(&self) -> &[SceneCamera] {
        &self.cameras
    }

    /// What the loader did not turn into hittable triangles.
    pub fn skipped(&self) -> &Skipped {
        &self.skipped
    }

    /// What the loader warns about, in words.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Loads OBJ or glTF by extension (`.obj`, `.gltf`, `.glb`), or by sniffing.
    pub fn load(path: &Path, options: &LoadOptions) -> Result<Scene, crate::Error> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let mut scene = match ext.as_deref() {
            Some("obj") => obj::load(path)?,
            Some("gltf") | Some("glb") => gltf::load(path, options)?,
            _ => {
                let head = read_head(path)?;
                if head.starts_with(b"glTF") || head.trim_ascii_start().starts_with(b"{") {
                    gltf::load(path, options)?
                } else {
                    obj::load(path)?
                }
            }
        };
        scene.finish();
        Ok(scene)
    }

    /// Flags degenerate triangles and counts them. Loaders call nothing else.
    pub fn finish(&mut self) {
        self.valid = self.triangles.iter().map(is_hittable).collect();
        self.skipped.degenerate = self.valid.iter().filter(|v| !**v).count();
        if self.triangles.is_empty() {
            self.warnings
                .push("the scene has no triangles: every ray misses".to_string());
        } else if self.skipped.degenerate == self.triangles.len() {
            self.warnings.push(
                "every triangle is degenerate (zero area or non-finite): every ray misses"
                    .to_string(),
            );
        }
    }

    /// Bounds of the hittable triangles, or None when there are none.
    pub fn bounds(&self) -> Option<Bounds> {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for (tri, ok) in self.triangles.iter().zip(&self.valid) {
            if *ok {
                for p in tri {
                    min = min.min(*p);
                    max = max.max(*p);
                }
            }
        }
        (min.x <= max.x).then_some(Bounds { min, max })
    }

    pub fn part_of(&self, triangle: u32) -> &Part {
        &self.parts[self.sources[triangle as usize].part as usize]
    }

    pub fn attribute(&self, name: &str) -> Option<&Attribute> {
        self.attributes.iter().find(|a| a.name == name)
    }

    pub fn mesh_name(&self, mesh: u32) -> Option<&str> {
        self.tables
            .mesh_names
            .get(mesh as usize)
            .and_then(|n| n.as_deref())
    }

    pub fn node_name(&self, node: u32) -> Option<&str> {
        self.tables
            .node_names
            .get(node as usize)
            .and_then(|n| n.as_deref())
    }

    pub fn material_name(&self, material: u32) -> Option<&str> {
        self.tables
            .materials
            .get(material as usize)
            .map(|s| s.as_str())
    }
}

/// Options that change what a loader produces.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// glTF scene index (`--scene N`); None = the default scene.
    pub scene: Option<usize>,
}

/// A triangle can be hit when its vertices are finite and it has non-zero area in
/// f32 (the precision the kernels work in: edges around 1e19 overflow it, edges
/// around 1e-30 underflow it, and such triangles could never be hit).
pub fn is_hittable(tri: &[Vec3; 3]) -> bool {
    let [a, b, c] = *tri;
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return false;
    }
    let n = (b - a).cross(c - a);
    n.is_finite() && n != Vec3::ZERO
}

fn read_head(path: &Path) -> Result<Vec<u8>, crate::Error> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| crate::Error::io(path, e))?;
    let mut buf = vec![0u8; 64];
    let n = f.read(&mut buf).map_err(|e| crate::Error::io(path, e))?;
    buf.truncate(n);
    Ok(buf)
}
