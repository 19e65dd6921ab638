//! Assembles the flat [`SceneBuilder`] from the placed mesh instances.
//!
//! For each placement (node × EXT_mesh_gpu_instancing instance) and each of its
//! mesh's primitives: morph targets at their default weights (node.weights, else
//! mesh.weights, else 0), then the world matrix. Positions go through the matrix;
//! normals through its inverse transpose; tangents (surface directions) through
//! the matrix itself, with w negated for mirrored instances so that
//! `cross(normal, tangent) · w` stays the bitangent. All are renormalised.
//! Skinned meshes are shown as a viewer shows them without animation: linear blend
//! skinning with every joint at its node transform as stored in the file (its
//! world matrix times its inverse bind matrix, weights renormalised to sum 1); the
//! transform of the node holding the skinned mesh is ignored, as the glTF spec
//! says. Where the joints' rest pose is the bind pose this is the mesh as stored,
//! placed by the skeleton.

use super::Report;
use super::accessors::Doc;
use super::mesh::{Prim, VertexAttr, mode_name};
use super::nodes::{Placed, Placement};
use crate::scene::{Attribute, AttributeKind, NONE, Part, SceneBuilder, TriangleSource};
use glam::{DMat3, DVec3, Vec3};
use std::collections::{BTreeMap, HashSet};

/// More triangles than this (after instancing) is refused rather than allocated.
pub(super) const MAX_TRIANGLES: usize = 1 << 28;

pub(super) fn build(
    doc: &Doc,
    meshes: &[Vec<Option<Prim>>],
    placed: &Placed,
    report: &mut Report,
) -> SceneBuilder {
    let root = doc.root;
    let mut scene = SceneBuilder::default();
    fill_tables(&mut scene, doc, meshes, placed);
    let total: usize = placed
        .placements
        .iter()
        .flat_map(|p| meshes[p.mesh].iter().flatten())
        .map(Prim::triangle_count)
        .fold(0usize, |a, b| a.saturating_add(b));
    if total > MAX_TRIANGLES {
        report.error(format!(
            "the scene would have {total} triangles after instancing, more than raypick loads ({MAX_TRIANGLES})"
        ));
        return scene;
    }
    let mut streams = Streams::new(meshes, placed);
    let mut warned = HashSet::new();
    for placement in &placed.placements {
        let mesh = &root.meshes[placement.mesh];
        let weights = placement_weights(root, placement, mesh);
        for (p, prim) in meshes[placement.mesh].iter().enumerate() {
            let Some(prim) = prim else { continue };
            if prim.triangle_count() == 0 {
                skip(&mut scene, placement.mesh, p, prim, &mut warned, report);
                continue;
            }
            let xf = match vertex_transforms(placed, placement, p, prim, report) {
                Ok(xf) => xf,
                Err(e) => {
                    report.error(e);
                    continue;
                }
            };
            add_primitive(&mut scene, &mut streams, placement, p, prim, &weights, &xf);
        }
    }
    scene.attributes = streams.finish(scene.triangles.len());
    scene.cameras = placed.cameras.clone();
    scene
}

fn fill_tables(scene: &mut SceneBuilder, doc: &Doc, meshes: &[Vec<Option<Prim>>], placed: &Placed) {
    let root = doc.root;
    let t = &mut scene.tables;
    t.mesh_names = root.meshes.iter().map(|m| m.name.clone()).collect();
    t.node_names = root.nodes.iter().map(|n| n.name.clone()).collect();
    t.materials = root
        .materials
        .iter()
        .enumerate()
        .map(|(i, m)| m.name.clone().unwrap_or_else(|| format!("material_{i}")))
        .collect();
    t.nodes = root.nodes.len();
    t.primitives = root.meshes.iter().map(|m| m.primitives.len()).sum();
    t.instances = placed.placements.len();
    t.vertices = placed
        .placements
        .iter()
        .flat_map(|p| meshes[p.mesh].iter().flatten())
        .map(Prim::vertex_count)
        .sum();
}

/// node.weights, else mesh.weights, else zeros.
fn placement_weights(
    root: &gltf::json::Root,
    placement: &Placement,
    mesh: &gltf::json::Mesh,
) -> Vec<f32> {
    root.nodes[placement.node]
        .weights
        .clone()
        .or_else(|| mesh.weights.clone())
        .unwrap_or_default()
}

fn skip(
    scene: &mut SceneBuilder,
    m: usize,
    p: usize,
    prim: &Prim,
    warned: &mut HashSet<(usize, usize)>,
    report: &mut Report,
) {
    let (points, lines) = prim.skipped();
    scene.skipped.points += points;
    scene.skipped.lines += lines;
    if warned.insert((m, p)) {
        let what = match (points, lines) {
            (0, 0) => "no complete triangle".to_string(),
            (n, 0) => format!("{n} points"),
            (_, n) => format!("{n} line segments"),
        };
        report.warn(format!(
            "mesh {m} primitive {p} ({}, {what}) is skipped: raypick hits triangles only",
            mode_name(prim.mode)
        ));
    }
}

/// `base + Σ wᵢ·deltaᵢ` over the targets that have this stream.
fn morphed(base: &[f32], deltas: impl Iterator<Item = (f32, Option<Vec<f32>>)>) -> Vec<f32> {
    let mut out = base.to_vec();
    for (w, d) in deltas {
        let Some(d) = d.filter(|_| w != 0.0) else {
            continue;
        };
        for (o, x) in out.iter_mut().zip(d) {
            *o += w * x;
        }
    }
    out
}

/// The matrices one placement applies: positions, normals, tangents.
struct Transform {
    m: glam::DMat4,
    normal: DMat3,
    linear: DMat3,
    mirrored: bool,
}

impl Transform {
    fn new(m: glam::DMat4) -> Transform {
        let linear = DMat3::from_mat4(m);
        let det = linear.determinant();
        let normal = if det != 0.0 && det.is_finite() {
            linear.inverse().transpose()
        } else {
            let [a, b, c] = [linear.x_axis, linear.y_axis, linear.z_axis];
            DMat3::from_cols(b.cross(c), c.cross(a), a.cross(b))
        };
        Transform {
            m,
            normal,
            linear,
            mirrored: det < 0.0,
        }
    }

    fn point(&self, p: &[f32]) -> Vec3 {
        let v = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        self.m.transform_point3(v).as_vec3()
    }

    fn direction(&self, mat: &DMat3, v: &[f32]) -> [f32; 3] {
        let v = *mat * DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
        v.normalize_or_zero().as_vec3().to_array()
    }
}

/// One transform for the whole primitive, or one per vertex (skinned).
enum Xf {
    One(Box<Transform>),
    PerVertex(Vec<Transform>),
}

impl Xf {
    fn at(&self, v: usize) -> &Transform {
        match self {
            Xf::One(t) => t,
            Xf::PerVertex(ts) => &ts[v],
        }
    }

    fn mirrored(&self) -> bool {
        match self {
            Xf::One(t) => t.mirrored,
            Xf::PerVertex(ts) => ts.first().is_some_and(|t| t.mirrored),
        }
    }
}

/// The placement's matrix, or per-vertex skinning matrices when its node has a
/// skin and the primitive has JOINTS/WEIGHTS.
fn vertex_transforms(
    placed: &Placed,
    placement: &Placement,
    p: usize,
    prim: &Prim,
    report: &mut Report,
) -> Result<Xf, String> {
    let joints = placement
        .skin
        .and_then(|s| placed.joint_matrices.get(s))
        .and_then(|m| m.as_ref());
    let (Some(joints), false) = (joints, prim.influences.is_empty()) else {
        if placement.skin.is_some() {
            report.warn(format!(
                "mesh {} primitive {p} is skinned by node {} but has no JOINTS_0/WEIGHTS_0; placed by the node instead",
                placement.mesh, placement.node
            ));
        }
        return Ok(Xf::One(Box::new(Transform::new(placement.world))));
    };
    let mut out = Vec::with_capacity(prim.vertex_count());
    let mut unweighted = 0;
    for v in 0..prim.vertex_count() {
        let mut m = glam::DMat4::ZERO;
        let mut sum = 0.0;
        for (js, ws) in &prim.influences {
            for k in 4 * v..4 * v + 4 {
                let (j, w) = (js[k] as usize, ws[k] as f64);
                if w == 0.0 {
                    continue;
                }
                let jm = joints.get(j).ok_or_else(|| {
                    format!(
                        "mesh {} primitive {p}: vertex {v} uses joint {j}, but skin {} has {} joints",
                        placement.mesh,
                        placement.skin.unwrap_or(0),
                        joints.len()
                    )
                })?;
                m += *jm * w;
                sum += w;
            }
        }
        if sum > 0.0 {
            out.push(Transform::new(m * (1.0 / sum)));
        } else {
            unweighted += 1;
            out.push(Transform::new(placement.world));
        }
    }
    if unweighted > 0 {
        report.warn(format!(
            "mesh {} primitive {p}: {unweighted} vertices have no skin weight; placed by node {}",
            placement.mesh, placement.node
        ));
    }
    Ok(Xf::PerVertex(out))
}

#[allow(clippy::too_many_arguments)]
fn add_primitive(
    scene: &mut SceneBuilder,
    streams: &mut Streams,
    placement: &Placement,
    p: usize,
    prim: &Prim,
    weights: &[f32],
    xf: &Xf,
) {
    let w = |t: usize| weights.get(t).copied().unwrap_or(0.0);
    let positions = morphed(
        &prim.positions,
        prim.targets
            .iter()
            .enumerate()
            .map(|(t, x)| (w(t), x.positions.clone())),
    );
    let world: Vec<Vec3> = positions
        .chunks_exact(3)
        .enumerate()
        .map(|(i, v)| xf.at(i).point(v))
        .collect();
    scene.parts.push(Part {
        mesh: placement.mesh as u32,
        primitive: p as u32,
        node: placement.node as u32,
        instance: placement.instance,
        material: prim.material.map_or(NONE, |m| m as u32),
        mirrored: xf.mirrored(),
    });
    let part = scene.parts.len() as u32 - 1;
    let tris = prim.triangles();
    for (face, t) in tris.iter().enumerate() {
        scene.triangles.push(t.map(|i| world[i as usize]));
        scene.sources.push(TriangleSource {
            part,
            face: face as u32,
        });
    }
    for attr in &prim.attrs {
        let values = attribute_values(attr, prim, xf, &w);
        streams.push(attr, &values, &tris);
    }
    streams.pad(scene.triangles.len());
}

/// An attribute's values after morphing and the transform.
fn attribute_values(attr: &VertexAttr, prim: &Prim, xf: &Xf, w: &dyn Fn(usize) -> f32) -> Vec<f32> {
    let deltas = |pick: fn(&super::mesh::Target) -> Option<Vec<f32>>| {
        prim.targets
            .iter()
            .enumerate()
            .map(move |(t, x)| (w(t), pick(x)))
    };
    match attr.kind {
        AttributeKind::Normal => {
            let n = morphed(&attr.values, deltas(|x| x.normals.clone()));
            n.chunks_exact(3)
                .enumerate()
                .flat_map(|(i, v)| {
                    let tf = xf.at(i);
                    tf.direction(&tf.normal, v)
                })
                .collect()
        }
        AttributeKind::Tangent => {
            let xyz: Vec<f32> = attr
                .values
                .chunks_exact(4)
                .flat_map(|v| [v[0], v[1], v[2]])
                .collect();
            let xyz = morphed(&xyz, deltas(|x| x.tangents.clone()));
            xyz.chunks_exact(3)
                .zip(attr.values.chunks_exact(4))
                .enumerate()
                .flat_map(|(i, (v, orig))| {
                    let tf = xf.at(i);
                    let sign = if tf.mirrored { -1.0 } else { 1.0 };
                    let [x, y, z] = tf.direction(&tf.linear, v);
                    [x, y, z, orig[3] * sign]
                })
                .collect()
        }
        AttributeKind::Generic => attr.values.clone(),
    }
}

/// The scene's attribute streams, filled primitive by primitive.
struct Streams {
    attrs: Vec<Attribute>,
    by_name: BTreeMap<String, usize>,
}

/// Sort key: normal, tangent, texcoords, colours, then custom names.
fn order(name: &str) -> (u8, u32, String) {
    let num = |p: &str| name.strip_prefix(p).and_then(|n| n.parse().ok());
    match name {
        "normal" => (0, 0, String::new()),
        "tangent" => (1, 0, String::new()),
        _ if num("texcoord_").is_some() => (2, num("texcoord_").unwrap_or(0), String::new()),
        _ if num("color_").is_some() => (3, num("color_").unwrap_or(0), String::new()),
        _ => (4, 0, name.to_string()),
    }
}

impl Streams {
    /// One stream per attribute name the placed primitives have, with the largest
    /// component count any of them uses.
    fn new(meshes: &[Vec<Option<Prim>>], placed: &Placed) -> Streams {
        let mut found: BTreeMap<String, (AttributeKind, usize)> = BTreeMap::new();
        let used: HashSet<usize> = placed.placements.iter().map(|p| p.mesh).collect();
        for m in used {
            for prim in meshes[m]
                .iter()
                .flatten()
                .filter(|p| p.triangle_count() > 0)
            {
                for a in &prim.attrs {
                    let e = found
                        .entry(a.name.clone())
                        .or_insert((a.kind, a.components));
                    e.1 = e.1.max(a.components);
                }
            }
        }
        let mut names: Vec<_> = found.into_iter().collect();
        names.sort_by_key(|(n, _)| order(n));
        let attrs: Vec<Attribute> = names
            .iter()
            .map(|(n, (k, c))| Attribute::new(n, *k, *c))
            .collect();
        let by_name = names
            .iter()
            .enumerate()
            .map(|(i, (n, _))| (n.clone(), i))
            .collect();
        Streams { attrs, by_name }
    }

    fn push(&mut self, attr: &VertexAttr, values: &[f32], tris: &[[u32; 3]]) {
        let Some(&i) = self.by_name.get(&attr.name) else {
            return;
        };
        let s = &mut self.attrs[i];
        let base = (s.values.len() / s.components) as u32;
        let fill = if attr.name.starts_with("color_") {
            1.0
        } else {
            0.0
        };
        for v in values.chunks_exact(attr.components) {
            s.values.extend_from_slice(v);
            for _ in attr.components..s.components {
                s.values.push(fill);
            }
        }
        s.corners.extend(tris.iter().map(|t| t.map(|x| base + x)));
    }

    /// Corners of triangles without an attribute are NONE.
    fn pad(&mut self, triangles: usize) {
        for a in &mut self.attrs {
            a.corners.resize(triangles, [NONE; 3]);
        }
    }

    fn finish(mut self, triangles: usize) -> Vec<Attribute> {
        self.pad(triangles);
        self.attrs
            .into_iter()
            .filter(|a| a.corners.iter().any(|c| c[0] != NONE))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DMat4;

    #[test]
    fn normals_use_the_inverse_transpose_and_tangents_the_matrix() {
        // a shear-free non-uniform scale: the plane x + y = 1 becomes 2x + y = 2,
        // whose normal is (1, 2, 0)/√5; the in-plane tangent (1, -1, 0) becomes
        // (2, -1, 0)/√5.
        let tf = Transform::new(DMat4::from_scale(DVec3::new(2.0, 1.0, 1.0)));
        let s = 5f32.sqrt();
        let n = tf.direction(&tf.normal, &[1.0, 1.0, 0.0]);
        assert!((Vec3::from(n) - Vec3::new(1.0, 2.0, 0.0) / s).length() < 1e-6);
        let t = tf.direction(&tf.linear, &[1.0, -1.0, 0.0]);
        assert!((Vec3::from(t) - Vec3::new(2.0, -1.0, 0.0) / s).length() < 1e-6);
        assert!(!tf.mirrored);
    }

    #[test]
    fn mirroring_is_detected_and_singular_matrices_do_not_make_nan() {
        let tf = Transform::new(DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0)));
        assert!(tf.mirrored);
        assert_eq!(tf.direction(&tf.normal, &[1.0, 0.0, 0.0]), [-1.0, 0.0, 0.0]);
        let flat = Transform::new(DMat4::from_scale(DVec3::new(1.0, 1.0, 0.0)));
        let n = flat.direction(&flat.normal, &[0.0, 0.0, 1.0]);
        assert!(n.iter().all(|x| x.is_finite()));
        assert_eq!(n, [0.0, 0.0, 1.0]);
    }
}
