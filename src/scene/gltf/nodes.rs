//! The scene graph: which nodes the chosen scene shows, their world transforms,
//! EXT_mesh_gpu_instancing instances, and cameras.
//!
//! The crate accepts node cycles and nodes with two parents, so the walk here is
//! iterative with a visited set: a node reached twice from the loaded scene is an
//! error, and hierarchy defects among nodes the scene does not use are warnings.
//! Transforms are composed in f64 (`parent × matrix`, or `T × R × S`).

use super::Report;
use super::accessors::{Doc, format};
use crate::Error;
use crate::scene::{LoadOptions, Projection, SceneCamera};
use glam::{DMat4, DQuat, DVec3};
use gltf::json::accessor::{ComponentType as C, Type};
use gltf::json::validation::Checked;
use std::path::Path;

/// One mesh instance placed in the world.
#[derive(Clone, Debug)]
pub(super) struct Placement {
    pub node: usize,
    pub mesh: usize,
    /// EXT_mesh_gpu_instancing instance index, else 0.
    pub instance: u32,
    pub world: DMat4,
    /// The node's skin (index into [`Placed::joint_matrices`]).
    pub skin: Option<usize>,
}

/// What the chosen scene shows.
#[derive(Debug, Default)]
pub(super) struct Placed {
    pub placements: Vec<Placement>,
    pub cameras: Vec<SceneCamera>,
    /// Per skin of the file, when a placed node uses it: for each joint, the
    /// joint's world matrix (its node transforms as stored, no animation) times its
    /// inverse bind matrix.
    pub joint_matrices: Vec<Option<Vec<DMat4>>>,
}

const INSTANCING: &str = "EXT_mesh_gpu_instancing";

/// More mesh instances than this (nodes × EXT_mesh_gpu_instancing) is refused.
const MAX_INSTANCES: usize = 1 << 22;

/// The (attribute name, accessor) pairs of a node's EXT_mesh_gpu_instancing.
pub(super) fn instancing_accessors(root: &gltf::json::Root, n: usize) -> Vec<(String, usize)> {
    let ext = root
        .nodes
        .get(n)
        .and_then(|node| node.extensions.as_ref())
        .and_then(|e| e.others.get(INSTANCING));
    let Some(attrs) = ext
        .and_then(|e| e.get("attributes"))
        .and_then(|a| a.as_object())
    else {
        return Vec::new();
    };
    attrs
        .iter()
        .filter_map(|(k, v)| Some((k.clone(), v.as_u64()? as usize)))
        .collect()
}

/// Places the chosen scene's meshes and cameras.
pub(super) fn place(
    path: &Path,
    doc: &Doc,
    options: &LoadOptions,
    report: &mut Report,
) -> Result<Placed, Error> {
    let root = doc.root;
    let roots = scene_roots(path, root, options, report)?;
    let mut walk = Walk {
        doc,
        visited: vec![false; root.nodes.len()],
        placed: Placed::default(),
        camera_placed: vec![false; root.cameras.len()],
    };
    for r in roots {
        walk.subtree(r, report);
    }
    check_unused(root, &walk.visited, report);
    let Walk {
        mut placed,
        camera_placed,
        ..
    } = walk;
    placed.joint_matrices = skins(doc, &placed.placements, report);
    for (c, done) in camera_placed.iter().enumerate() {
        if !done && let Some(cam) = camera(root, c, None, DMat4::IDENTITY, report) {
            placed.cameras.push(cam);
        }
    }
    Ok(placed)
}

/// The root nodes to walk: those of `--scene N`, the default scene, scene 0, or
/// (for a file without scenes) every node without a parent.
fn scene_roots(
    path: &Path,
    root: &gltf::json::Root,
    options: &LoadOptions,
    report: &mut Report,
) -> Result<Vec<usize>, Error> {
    let count = root.scenes.len();
    let chosen = match (options.scene, root.scene) {
        (Some(k), _) if k >= count => {
            let have = match count {
                0 => "no scenes".to_string(),
                1 => "only scene 0".to_string(),
                n => format!("{n} scenes (0 to {})", n - 1),
            };
            return Err(Error::usage(format!(
                "--scene {k}: {} has {have}",
                path.display()
            )));
        }
        (Some(k), _) => k,
        (None, Some(s)) if s.value() >= count => {
            report.error(format!(
                "the default scene (\"scene\": {}) does not exist: the file has {count} scenes",
                s.value()
            ));
            return Ok(Vec::new());
        }
        (None, Some(s)) => s.value(),
        (None, None) if count > 0 => 0,
        (None, None) => {
            let roots = parentless(root);
            if !roots.is_empty() {
                report.warn(format!(
                    "the file has no scenes: showing all {} nodes that have no parent",
                    roots.len()
                ));
            }
            return Ok(roots);
        }
    };
    let mut roots = Vec::new();
    for n in &root.scenes[chosen].nodes {
        if n.value() >= root.nodes.len() {
            report.error(format!(
                "scene {chosen} lists node {}, which does not exist (the file has {} nodes)",
                n.value(),
                root.nodes.len()
            ));
        } else {
            roots.push(n.value());
        }
    }
    Ok(roots)
}

fn parentless(root: &gltf::json::Root) -> Vec<usize> {
    let mut has_parent = vec![false; root.nodes.len()];
    for node in &root.nodes {
        for c in node.children.iter().flatten() {
            if let Some(h) = has_parent.get_mut(c.value()) {
                *h = true;
            }
        }
    }
    (0..root.nodes.len()).filter(|n| !has_parent[*n]).collect()
}

struct Walk<'a> {
    doc: &'a Doc<'a>,
    visited: Vec<bool>,
    placed: Placed,
    camera_placed: Vec<bool>,
}

impl Walk<'_> {
    /// Walks the subtree under `start` with an explicit stack.
    fn subtree(&mut self, start: usize, report: &mut Report) {
        let root = self.doc.root;
        let mut stack = vec![(start, DMat4::IDENTITY)];
        while let Some((n, parent)) = stack.pop() {
            if self.visited[n] {
                report.error(format!(
                    "node {n} is reached twice from the scene: the node hierarchy has a cycle or a node with two parents"
                ));
                return;
            }
            self.visited[n] = true;
            let node = &root.nodes[n];
            for p in node_problems(root, n) {
                report.error(p);
            }
            let world = parent * local(node, n, report);
            self.node_content(n, world, report);
            for c in node.children.iter().flatten().rev() {
                if c.value() < root.nodes.len() {
                    stack.push((c.value(), world));
                }
            }
        }
    }

    fn node_content(&mut self, n: usize, world: DMat4, report: &mut Report) {
        let root = self.doc.root;
        let node = &root.nodes[n];
        if let Some(c) = node
            .camera
            .map(|c| c.value())
            .filter(|c| *c < root.cameras.len())
        {
            self.camera_placed[c] = true;
            if let Some(cam) = camera(root, c, Some(n), world, report) {
                self.placed.cameras.push(cam);
            }
        }
        let instances = instances(self.doc, n, report);
        let Some(mesh) = node
            .mesh
            .map(|m| m.value())
            .filter(|m| *m < root.meshes.len())
        else {
            if instances.is_some() {
                report.warn(format!("node {n} has {INSTANCING} but no mesh; ignored"));
            }
            return;
        };
        let skin = node
            .skin
            .map(|s| s.value())
            .filter(|s| *s < root.skins.len());
        let mut instances = instances.unwrap_or_else(|| vec![DMat4::IDENTITY]);
        if skin.is_some() && instances.len() > 1 {
            report.warn(format!(
                "node {n} has both a skin and {INSTANCING}; the skinned mesh is placed once"
            ));
            instances.truncate(1);
        }
        if self.placed.placements.len() + instances.len() > MAX_INSTANCES {
            report.error(format!(
                "node {n}: the scene would place more than {MAX_INSTANCES} mesh instances"
            ));
            return;
        }
        for (i, m) in instances.iter().enumerate() {
            self.placed.placements.push(Placement {
                node: n,
                mesh,
                instance: i as u32,
                world: world * *m,
                skin,
            });
        }
    }
}

/// Joint matrices of every skin a placement uses.
fn skins(doc: &Doc, placements: &[Placement], report: &mut Report) -> Vec<Option<Vec<DMat4>>> {
    let root = doc.root;
    let mut out = vec![None; root.skins.len()];
    let parents = parent_map(root);
    for s in placements.iter().filter_map(|p| p.skin) {
        if out[s].is_some() {
            continue;
        }
        match joint_matrices(doc, s, &parents) {
            Ok(m) => out[s] = Some(m),
            Err(e) => {
                report.error(format!("skin {s}: {e}"));
                out[s] = Some(Vec::new());
            }
        }
    }
    out
}

fn parent_map(root: &gltf::json::Root) -> Vec<Option<usize>> {
    let mut parents = vec![None; root.nodes.len()];
    for (n, node) in root.nodes.iter().enumerate() {
        for c in node.children.iter().flatten() {
            if let Some(p) = parents.get_mut(c.value())
                && p.is_none()
            {
                *p = Some(n);
            }
        }
    }
    parents
}

/// A node's world matrix from its ancestors (at most one step per node, so a
/// cycle cannot loop forever).
fn world_of(root: &gltf::json::Root, parents: &[Option<usize>], n: usize) -> DMat4 {
    let mut quiet = Report::default();
    let mut m = local(&root.nodes[n], n, &mut quiet);
    let mut at = n;
    for _ in 0..root.nodes.len() {
        let Some(p) = parents[at] else { break };
        m = local(&root.nodes[p], p, &mut quiet) * m;
        at = p;
    }
    m
}

fn joint_matrices(doc: &Doc, s: usize, parents: &[Option<usize>]) -> Result<Vec<DMat4>, String> {
    let root = doc.root;
    let skin = &root.skins[s];
    if skin.joints.is_empty() {
        return Err("has no joints".into());
    }
    let ibm = match skin.inverse_bind_matrices {
        Some(a) => {
            let acc = doc.accessor(a.value())?;
            let f = format(acc).ok_or("inverseBindMatrices has an invalid type")?;
            if f.ty != Type::Mat4 || f.ct != C::F32 {
                return Err(format!(
                    "inverseBindMatrices (accessor {}) is {}; it must be MAT4 of FLOAT",
                    a.value(),
                    f.describe()
                ));
            }
            let (_, v) = doc.floats(a.value())?;
            if v.len() / 16 < skin.joints.len() {
                return Err(format!(
                    "inverseBindMatrices has {} matrices for {} joints",
                    v.len() / 16,
                    skin.joints.len()
                ));
            }
            v.chunks_exact(16)
                .map(|m| DMat4::from_cols_array(&std::array::from_fn(|k| m[k] as f64)))
                .collect()
        }
        None => vec![DMat4::IDENTITY; skin.joints.len()],
    };
    skin.joints
        .iter()
        .zip(ibm)
        .map(|(j, ibm)| {
            let j = j.value();
            if j >= root.nodes.len() {
                return Err(format!("joint node {j} does not exist"));
            }
            Ok(world_of(root, parents, j) * ibm)
        })
        .collect()
}

/// References of node `n` that point nowhere.
fn node_problems(root: &gltf::json::Root, n: usize) -> Vec<String> {
    let node = &root.nodes[n];
    let mut out = Vec::new();
    let mut check = |what: &str, i: Option<usize>, len: usize| {
        if let Some(i) = i.filter(|i| *i >= len) {
            out.push(format!(
                "node {n} refers to {what} {i}, which does not exist"
            ));
        }
    };
    check("mesh", node.mesh.map(|m| m.value()), root.meshes.len());
    check("camera", node.camera.map(|m| m.value()), root.cameras.len());
    check("skin", node.skin.map(|m| m.value()), root.skins.len());
    for c in node.children.iter().flatten() {
        check("child node", Some(c.value()), root.nodes.len());
    }
    out
}

/// Defects among nodes the scene does not use are warnings.
fn check_unused(root: &gltf::json::Root, visited: &[bool], report: &mut Report) {
    for n in (0..root.nodes.len()).filter(|n| !visited[*n]) {
        for p in node_problems(root, n) {
            report.warn(format!(
                "{p} (the node is not in the loaded scene, so it is ignored)"
            ));
        }
    }
    let mut reached = vec![false; root.nodes.len()];
    let mut parents = vec![0usize; root.nodes.len()];
    let mut stack = parentless(root);
    while let Some(n) = stack.pop() {
        if std::mem::replace(&mut reached[n], true) {
            continue;
        }
        for c in root.nodes[n].children.iter().flatten() {
            if c.value() < root.nodes.len() {
                parents[c.value()] += 1;
                stack.push(c.value());
            }
        }
    }
    let bad: Vec<String> = (0..root.nodes.len())
        .filter(|n| !visited[*n] && (!reached[*n] || parents[*n] > 1))
        .map(|n| n.to_string())
        .collect();
    if !bad.is_empty() {
        report.warn(format!(
            "nodes {} are part of a cycle or have two parents; they are not in the loaded scene, so they are ignored",
            bad.join(", ")
        ));
    }
}

/// The node's local matrix (its `matrix`, or T × R × S).
fn local(node: &gltf::json::Node, n: usize, report: &mut Report) -> DMat4 {
    if let Some(m) = node.matrix {
        if node.translation.is_some() || node.rotation.is_some() || node.scale.is_some() {
            report.warn(format!(
                "node {n} has both a matrix and translation/rotation/scale; the matrix is used"
            ));
        }
        return DMat4::from_cols_array(&m.map(f64::from));
    }
    let t = node
        .translation
        .map_or(DVec3::ZERO, |t| DVec3::from(t.map(f64::from)));
    let s = node
        .scale
        .map_or(DVec3::ONE, |s| DVec3::from(s.map(f64::from)));
    let r = node.rotation.map_or(DQuat::IDENTITY, |q| {
        rotation(q.0.map(f64::from), &format!("node {n}"), report)
    });
    DMat4::from_scale_rotation_translation(s, r, t)
}

/// A unit quaternion from [x, y, z, w], renormalised with a warning when needed.
fn rotation(q: [f64; 4], what: &str, report: &mut Report) -> DQuat {
    let q = DQuat::from_array(q);
    let len = q.length();
    if !(len.is_finite() && len > 0.0) {
        report.warn(format!(
            "{what}: rotation {q} is not a rotation; identity used"
        ));
        return DQuat::IDENTITY;
    }
    if (len - 1.0).abs() > 1e-3 {
        report.warn(format!(
            "{what}: rotation quaternion has length {len}; renormalised"
        ));
    }
    q / len
}

/// EXT_mesh_gpu_instancing matrices of node `n` (None without the extension).
fn instances(doc: &Doc, n: usize, report: &mut Report) -> Option<Vec<DMat4>> {
    let attrs = instancing_accessors(doc.root, n);
    if attrs.is_empty() {
        return None;
    }
    match read_instances(doc, n, &attrs, report) {
        Ok(m) => Some(m),
        Err(e) => {
            report.error(format!("{INSTANCING} on node {n}: {e}"));
            Some(Vec::new())
        }
    }
}

fn read_instances(
    doc: &Doc,
    n: usize,
    attrs: &[(String, usize)],
    report: &mut Report,
) -> Result<Vec<DMat4>, String> {
    let mut t = None;
    let mut r = None;
    let mut s = None;
    for (name, acc) in attrs {
        let slot = match name.as_str() {
            "TRANSLATION" => &mut t,
            "ROTATION" => &mut r,
            "SCALE" => &mut s,
            _ => continue,
        };
        *slot = Some(instance_attribute(doc, name, *acc)?);
    }
    let counts: Vec<usize> = [(&t, 3), (&r, 4), (&s, 3)]
        .iter()
        .filter_map(|(x, c)| x.as_ref().map(|v| v.len() / c))
        .collect();
    let Some(&count) = counts.first() else {
        return Err("has no TRANSLATION, ROTATION or SCALE accessor".into());
    };
    if count > MAX_INSTANCES {
        return Err(format!(
            "has {count} instances, more than raypick places ({MAX_INSTANCES})"
        ));
    }
    if counts.iter().any(|c| *c != count) {
        return Err(format!("its accessors have different counts {counts:?}"));
    }
    let get3 = |x: &Option<Vec<f32>>, i: usize, d: DVec3| {
        x.as_ref().map_or(d, |v| {
            DVec3::from_array([v[3 * i], v[3 * i + 1], v[3 * i + 2]].map(f64::from))
        })
    };
    let mut quiet = Report::default();
    let out = (0..count)
        .map(|i| {
            let rot = r.as_ref().map_or(DQuat::IDENTITY, |v| {
                let q = [v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]].map(f64::from);
                rotation(q, "", &mut quiet)
            });
            DMat4::from_scale_rotation_translation(
                get3(&s, i, DVec3::ONE),
                rot,
                get3(&t, i, DVec3::ZERO),
            )
        })
        .collect();
    if !quiet.warnings.is_empty() {
        report.warn(format!(
            "{INSTANCING} on node {n}: {} instance rotations were not unit quaternions; renormalised",
            quiet.warnings.len()
        ));
    }
    Ok(out)
}

/// One EXT_mesh_gpu_instancing attribute, checked against the formats the
/// extension allows.
fn instance_attribute(doc: &Doc, name: &str, acc: usize) -> Result<Vec<f32>, String> {
    let a = doc.accessor(acc)?;
    let f = format(a).ok_or_else(|| format!("accessor {acc} has an invalid type"))?;
    let ok = match name {
        "ROTATION" => {
            f.ty == Type::Vec4 && (f.ct == C::F32 || f.normalized && matches!(f.ct, C::I8 | C::I16))
        }
        _ => f.ty == Type::Vec3 && f.ct == C::F32,
    };
    if !ok {
        return Err(format!(
            "{name} accessor {acc} is {}, which the extension does not allow",
            f.describe()
        ));
    }
    Ok(doc.floats(acc)?.1)
}

/// Camera `c` as placed by `node` (or unplaced, identity).
fn camera(
    root: &gltf::json::Root,
    c: usize,
    node: Option<usize>,
    world: DMat4,
    report: &mut Report,
) -> Option<SceneCamera> {
    use gltf::json::camera::Type as T;
    let cam = &root.cameras[c];
    let projection = match (&cam.type_, &cam.perspective, &cam.orthographic) {
        (Checked::Valid(T::Perspective), Some(p), _) => Projection::Perspective {
            yfov: p.yfov,
            aspect_ratio: p.aspect_ratio,
            znear: p.znear,
            zfar: p.zfar,
        },
        (Checked::Valid(T::Orthographic), _, Some(o)) => Projection::Orthographic {
            xmag: o.xmag,
            ymag: o.ymag,
            znear: o.znear,
            zfar: o.zfar,
        },
        _ => {
            report.warn(format!(
                "camera {c} has no valid type with matching perspective/orthographic parameters; ignored"
            ));
            return None;
        }
    };
    if let Some(problem) = camera_problem(&projection) {
        report.warn(format!("camera {c}: {problem}"));
    }
    Some(SceneCamera {
        name: cam.name.clone(),
        index: c,
        node,
        world_from_camera: world.as_mat4(),
        projection,
    })
}

/// Parameters the glTF spec forbids (the camera is still listed).
fn camera_problem(p: &Projection) -> Option<String> {
    match *p {
        Projection::Perspective {
            yfov,
            aspect_ratio,
            znear,
            zfar,
        } => {
            if !(yfov > 0.0 && yfov < std::f32::consts::PI) {
                Some(format!("yfov {yfov} is not between 0 and π"))
            } else if znear <= 0.0 {
                Some(format!("znear {znear} is not positive"))
            } else if zfar.is_some_and(|f| f <= znear) {
                Some(format!("zfar {zfar:?} is not beyond znear {znear}"))
            } else if aspect_ratio.is_some_and(|a| a <= 0.0) {
                Some(format!("aspectRatio {aspect_ratio:?} is not positive"))
            } else {
                None
            }
        }
        Projection::Orthographic {
            xmag,
            ymag,
            znear,
            zfar,
        } => {
            if xmag == 0.0 || ymag == 0.0 {
                Some(format!("xmag {xmag} / ymag {ymag} must not be zero"))
            } else if !(znear >= 0.0 && zfar > znear) {
                Some(format!(
                    "znear {znear} / zfar {zfar} must satisfy 0 <= znear < zfar"
                ))
            } else {
                None
            }
        }
    }
}
