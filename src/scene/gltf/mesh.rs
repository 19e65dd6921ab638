//! Mesh primitives, decoded and checked: every primitive of every mesh, used or
//! not (like glTF-Validator), so a broken mesh is reported even when no node
//! shows it.
//!
//! Checked here: POSITION present, the component types each semantic allows (with
//! KHR_mesh_quantization's extra ones), equal attribute counts, index values below
//! the vertex count (and not the primitive-restart value), morph targets matching
//! the vertices. Primitive modes are expanded here in the spec's order.

use super::Report;
use super::accessors::{Doc, Format};
use super::validate::{accessor_label, roles};
use crate::scene::AttributeKind;
use gltf::json::accessor::{ComponentType as C, Type};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use std::collections::BTreeMap;

/// One vertex attribute of a primitive, as floats.
#[derive(Clone, Debug)]
pub(super) struct VertexAttr {
    pub name: String,
    pub kind: AttributeKind,
    pub components: usize,
    pub values: Vec<f32>,
}

/// Morph target deltas (xyz each), per vertex.
#[derive(Clone, Debug, Default)]
pub(super) struct Target {
    pub positions: Option<Vec<f32>>,
    pub normals: Option<Vec<f32>>,
    pub tangents: Option<Vec<f32>>,
}

/// A decoded primitive.
#[derive(Clone, Debug)]
pub(super) struct Prim {
    pub mode: Mode,
    /// xyz per vertex.
    pub positions: Vec<f32>,
    pub indices: Option<Vec<u32>>,
    pub attrs: Vec<VertexAttr>,
    pub targets: Vec<Target>,
    pub material: Option<usize>,
    /// Skin influences: per JOINTS_n/WEIGHTS_n set present in both, four joint
    /// indices and four weights per vertex.
    pub influences: Vec<Influence>,
}

/// One JOINTS_n/WEIGHTS_n pair: four joint indices and four weights per vertex.
pub(super) type Influence = (Vec<u32>, Vec<f32>);

impl Prim {
    pub fn vertex_count(&self) -> usize {
        self.positions.len() / 3
    }

    /// Number of vertex references (indices, or vertices when non-indexed).
    fn references(&self) -> usize {
        self.indices
            .as_ref()
            .map_or(self.vertex_count(), |i| i.len())
    }

    fn reference(&self, k: usize) -> u32 {
        self.indices.as_ref().map_or(k as u32, |i| i[k])
    }

    /// Triangles after strip/fan expansion, in the glTF spec's order: strips
    /// `(i, i+1, i+2)` with the first two swapped on odd `i`, fans `(i+1, i+2, 0)`.
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        let n = self.references();
        let r = |k| self.reference(k);
        match self.mode {
            Mode::Triangles => (0..n / 3)
                .map(|t| [r(3 * t), r(3 * t + 1), r(3 * t + 2)])
                .collect(),
            Mode::TriangleStrip => (0..n.saturating_sub(2))
                .map(|i| {
                    if i % 2 == 0 {
                        [r(i), r(i + 1), r(i + 2)]
                    } else {
                        [r(i), r(i + 2), r(i + 1)]
                    }
                })
                .collect(),
            Mode::TriangleFan => (0..n.saturating_sub(2))
                .map(|i| [r(i + 1), r(i + 2), r(0)])
                .collect(),
            _ => Vec::new(),
        }
    }

    /// How many triangles [`Prim::triangles`] gives, without building them.
    pub fn triangle_count(&self) -> usize {
        let n = self.references();
        match self.mode {
            Mode::Triangles => n / 3,
            Mode::TriangleStrip | Mode::TriangleFan => n.saturating_sub(2),
            _ => 0,
        }
    }

    /// Points or line segments of a non-triangle primitive: (points, lines).
    pub fn skipped(&self) -> (usize, usize) {
        let n = self.references();
        match self.mode {
            Mode::Points => (n, 0),
            Mode::Lines => (0, n / 2),
            Mode::LineStrip => (0, n.saturating_sub(1)),
            Mode::LineLoop => (0, if n >= 2 { n } else { 0 }),
            _ => (0, 0),
        }
    }
}

pub(super) fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        Mode::Triangles => "TRIANGLES",
        Mode::TriangleStrip => "TRIANGLE_STRIP",
        Mode::TriangleFan => "TRIANGLE_FAN",
    }
}

/// The semantic as the file spells it.
pub(super) fn semantic_name(s: &Checked<Semantic>) -> String {
    match s {
        Checked::Valid(Semantic::Positions) => "POSITION".into(),
        Checked::Valid(Semantic::Normals) => "NORMAL".into(),
        Checked::Valid(Semantic::Tangents) => "TANGENT".into(),
        Checked::Valid(Semantic::Colors(n)) => format!("COLOR_{n}"),
        Checked::Valid(Semantic::TexCoords(n)) => format!("TEXCOORD_{n}"),
        Checked::Valid(Semantic::Joints(n)) => format!("JOINTS_{n}"),
        Checked::Valid(Semantic::Weights(n)) => format!("WEIGHTS_{n}"),
        Checked::Valid(Semantic::Extras(n)) => format!("_{n}"),
        Checked::Invalid => "an attribute with an invalid name".into(),
    }
}

/// Which formats each semantic allows (core glTF, plus KHR_mesh_quantization's).
fn allowed(sem: &Semantic, f: &Format, quantized: bool) -> Result<(), &'static str> {
    let ints = |norm_only: bool, set: &[C]| set.contains(&f.ct) && (f.normalized || !norm_only);
    let q = quantized;
    let ok = match sem {
        Semantic::Positions => {
            f.ty == Type::Vec3
                && (f.ct == C::F32 || q && ints(false, &[C::I8, C::U8, C::I16, C::U16]))
        }
        Semantic::Normals => {
            f.ty == Type::Vec3 && (f.ct == C::F32 || q && ints(true, &[C::I8, C::I16]))
        }
        Semantic::Tangents => {
            f.ty == Type::Vec4 && (f.ct == C::F32 || q && ints(true, &[C::I8, C::I16]))
        }
        Semantic::TexCoords(_) => {
            f.ty == Type::Vec2
                && (f.ct == C::F32
                    || ints(true, &[C::U8, C::U16])
                    || q && ints(false, &[C::I8, C::U8, C::I16, C::U16]))
        }
        Semantic::Colors(_) => {
            matches!(f.ty, Type::Vec3 | Type::Vec4)
                && (f.ct == C::F32 || ints(true, &[C::U8, C::U16]))
        }
        Semantic::Joints(_) => {
            f.ty == Type::Vec4 && !f.normalized && matches!(f.ct, C::U8 | C::U16)
        }
        Semantic::Weights(_) => {
            f.ty == Type::Vec4 && (f.ct == C::F32 || ints(true, &[C::U8, C::U16]))
        }
        Semantic::Extras(_) => true,
    };
    if ok {
        return Ok(());
    }
    Err(match sem {
        Semantic::Positions if q => {
            "POSITION must be VEC3 of FLOAT, BYTE, UNSIGNED_BYTE, SHORT or UNSIGNED_SHORT"
        }
        Semantic::Positions => {
            "POSITION must be VEC3 of FLOAT (integer positions need KHR_mesh_quantization)"
        }
        Semantic::Normals => {
            "NORMAL must be VEC3 of FLOAT (or normalized BYTE/SHORT with KHR_mesh_quantization)"
        }
        Semantic::Tangents => {
            "TANGENT must be VEC4 of FLOAT (or normalized BYTE/SHORT with KHR_mesh_quantization)"
        }
        Semantic::TexCoords(_) => {
            "TEXCOORD must be VEC2 of FLOAT or normalized UNSIGNED_BYTE/UNSIGNED_SHORT"
        }
        Semantic::Colors(_) => {
            "COLOR must be VEC3 or VEC4 of FLOAT or normalized UNSIGNED_BYTE/UNSIGNED_SHORT"
        }
        Semantic::Joints(_) => "JOINTS must be VEC4 of UNSIGNED_BYTE or UNSIGNED_SHORT",
        Semantic::Weights(_) => {
            "WEIGHTS must be VEC4 of FLOAT or normalized UNSIGNED_BYTE/UNSIGNED_SHORT"
        }
        Semantic::Extras(_) => "",
    })
}

/// Decodes every primitive of every mesh; problems go to `report`.
pub(super) fn decode_all(doc: &Doc, report: &mut Report) -> Vec<Vec<Option<Prim>>> {
    let roles = roles(doc.root);
    let mut out = Vec::with_capacity(doc.root.meshes.len());
    for (m, mesh) in doc.root.meshes.iter().enumerate() {
        if mesh.primitives.is_empty() {
            report.error(format!("mesh {m} has no primitives"));
        }
        let mut prims = Vec::new();
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let ctx = Ctx {
                doc,
                roles: &roles,
                m,
                p,
            };
            match ctx.decode(prim, mesh, report) {
                Ok(d) => prims.push(Some(d)),
                Err(e) => {
                    report.error(format!("mesh {m} primitive {p}: {e}"));
                    prims.push(None);
                }
            }
        }
        out.push(prims);
    }
    out
}

/// JOINTS_n and WEIGHTS_n sets that come in pairs.
fn pair_influences(
    mut joints: BTreeMap<u32, Vec<u32>>,
    mut weights: BTreeMap<u32, Vec<f32>>,
    m: usize,
    p: usize,
    report: &mut Report,
) -> Vec<Influence> {
    let sets: Vec<u32> = joints.keys().chain(weights.keys()).copied().collect();
    let mut out = Vec::new();
    let mut seen = Vec::new();
    for n in sets {
        if seen.contains(&n) {
            continue;
        }
        seen.push(n);
        match (joints.remove(&n), weights.remove(&n)) {
            (Some(j), Some(w)) => out.push((j, w)),
            _ => report.warn(format!(
                "mesh {m} primitive {p}: JOINTS_{n} and WEIGHTS_{n} must come together; the set is ignored"
            )),
        }
    }
    out
}

struct Ctx<'a> {
    doc: &'a Doc<'a>,
    roles: &'a [Vec<String>],
    m: usize,
    p: usize,
}

impl Ctx<'_> {
    fn label(&self, acc: usize) -> String {
        accessor_label(self.roles, acc)
    }

    fn decode(
        &self,
        prim: &gltf::json::mesh::Primitive,
        mesh: &gltf::json::Mesh,
        report: &mut Report,
    ) -> Result<Prim, String> {
        let Checked::Valid(mode) = prim.mode else {
            return Err("has an invalid mode (must be 0 to 6)".into());
        };
        let pos_acc = prim
            .attributes
            .get(&Checked::Valid(Semantic::Positions))
            .ok_or("has no POSITION attribute")?
            .value();
        let positions = self.attribute(&Semantic::Positions, pos_acc)?.1;
        let vertices = positions.len() / 3;
        self.warn_non_finite(&positions, pos_acc, report);
        let (attrs, influences) = self.vertex_streams(prim, vertices, report)?;
        let indices = match prim.indices {
            Some(i) => Some(self.indices(i.value(), vertices)?),
            None => None,
        };
        let targets = self.targets(prim, vertices)?;
        if let Some(w) = &mesh.weights
            && w.len() != targets.len()
            && self.p == 0
        {
            report.warn(format!(
                "mesh {}: weights has {} values for {} morph targets; missing weights are 0",
                self.m,
                w.len(),
                targets.len()
            ));
        }
        let material = prim.material.map(|x| x.value());
        if let Some(x) = material
            && x >= self.doc.root.materials.len()
        {
            return Err(format!("refers to material {x}, which does not exist"));
        }
        let prim = Prim {
            mode,
            positions,
            indices,
            attrs,
            targets,
            material,
            influences,
        };
        self.check_mode(&prim, report);
        Ok(prim)
    }

    /// Every attribute but POSITION: surface attributes, and skin influences.
    fn vertex_streams(
        &self,
        prim: &gltf::json::mesh::Primitive,
        vertices: usize,
        report: &mut Report,
    ) -> Result<(Vec<VertexAttr>, Vec<Influence>), String> {
        let mut attrs = Vec::new();
        let mut joints = BTreeMap::new();
        let mut weights = BTreeMap::new();
        for (sem, acc) in &prim.attributes {
            let Checked::Valid(sem) = sem else {
                report.warn(format!(
                    "mesh {} primitive {}: an attribute with an invalid name (not POSITION, NORMAL, TANGENT, TEXCOORD_n, COLOR_n, JOINTS_n, WEIGHTS_n or _CUSTOM) is ignored",
                    self.m, self.p
                ));
                continue;
            };
            if *sem == Semantic::Positions {
                continue;
            }
            let (f, values) = self.attribute(sem, acc.value())?;
            if values.len() / f.components() != vertices {
                return Err(format!(
                    "{} has {} elements but POSITION has {vertices}",
                    self.label(acc.value()),
                    values.len() / f.components()
                ));
            }
            match sem {
                Semantic::Joints(n) => {
                    joints.insert(*n, values.iter().map(|x| *x as u32).collect::<Vec<u32>>());
                }
                Semantic::Weights(n) => {
                    weights.insert(*n, values);
                }
                Semantic::TexCoords(n) if self.doc.quantized && f.ct != C::F32 => {
                    let values = self.dequantize_texcoords(*n, values, prim);
                    if let Some(a) = self.vertex_attr(sem, f, values, acc.value(), report) {
                        attrs.push(a);
                    }
                }
                _ => {
                    if let Some(a) = self.vertex_attr(sem, f, values, acc.value(), report) {
                        attrs.push(a);
                    }
                }
            }
        }
        let influences = pair_influences(joints, weights, self.m, self.p, report);
        Ok((attrs, influences))
    }

    fn attribute(&self, sem: &Semantic, acc: usize) -> Result<(Format, Vec<f32>), String> {
        let a = self.doc.accessor(acc)?;
        let f = super::accessors::format(a)
            .ok_or_else(|| format!("{} has an invalid type", self.label(acc)))?;
        allowed(sem, &f, self.doc.quantized)
            .map_err(|rule| format!("{} is {}; {rule}", self.label(acc), f.describe()))?;
        self.doc.floats(acc)
    }

    /// Quantized (integer) texture coordinates under KHR_mesh_quantization are
    /// meant to be mapped by the KHR_texture_transform of the material's textures
    /// that read this set: that mapping is applied, so `texcoord_n` is in texture
    /// space. Float texture coordinates are always reported as stored.
    fn dequantize_texcoords(
        &self,
        set: u32,
        mut values: Vec<f32>,
        prim: &gltf::json::mesh::Primitive,
    ) -> Vec<f32> {
        let material = prim
            .material
            .and_then(|m| self.doc.root.materials.get(m.value()));
        let Some(material) = material else {
            return values;
        };
        let pbr = &material.pbr_metallic_roughness;
        let infos = [
            pbr.base_color_texture.as_ref(),
            pbr.metallic_roughness_texture.as_ref(),
            material.emissive_texture.as_ref(),
        ];
        let transform = infos.into_iter().flatten().find_map(|info| {
            let ext = info
                .extensions
                .as_ref()?
                .others
                .get("KHR_texture_transform")?;
            let tc = ext
                .get("texCoord")
                .and_then(|v| v.as_u64())
                .unwrap_or(info.tex_coord as u64);
            (tc == set as u64).then_some(ext)
        });
        let Some(ext) = transform else {
            return values;
        };
        let pair = |k: &str, d: f32| -> [f32; 2] {
            let a = ext.get(k).and_then(|v| v.as_array());
            let at = |i: usize| {
                a.and_then(|a| a.get(i))
                    .and_then(|v| v.as_f64())
                    .map_or(d, |x| x as f32)
            };
            [at(0), at(1)]
        };
        let [ox, oy] = pair("offset", 0.0);
        let [sx, sy] = pair("scale", 1.0);
        let r = ext.get("rotation").and_then(|v| v.as_f64()).unwrap_or(0.0) as f32;
        let (sin, cos) = r.sin_cos();
        for uv in values.chunks_exact_mut(2) {
            let (u, v) = (uv[0] * sx, uv[1] * sy);
            uv[0] = cos * u - sin * v + ox;
            uv[1] = sin * u + cos * v + oy;
        }
        values
    }

    fn warn_non_finite(&self, positions: &[f32], acc: usize, report: &mut Report) {
        let bad = positions
            .chunks(3)
            .filter(|p| p.iter().any(|x| !x.is_finite()))
            .count();
        if bad > 0 {
            report.warn(format!(
                "{} has {bad} non-finite vertices; triangles using them can never be hit",
                self.label(acc)
            ));
        }
    }

    fn vertex_attr(
        &self,
        sem: &Semantic,
        f: Format,
        values: Vec<f32>,
        acc: usize,
        report: &mut Report,
    ) -> Option<VertexAttr> {
        let components = f.components();
        let (name, kind) = match sem {
            Semantic::Normals => ("normal".to_string(), AttributeKind::Normal),
            Semantic::Tangents => ("tangent".to_string(), AttributeKind::Tangent),
            Semantic::TexCoords(n) => (format!("texcoord_{n}"), AttributeKind::Generic),
            Semantic::Colors(n) => (format!("color_{n}"), AttributeKind::Generic),
            Semantic::Extras(n) if components <= 4 => (format!("_{n}"), AttributeKind::Generic),
            Semantic::Extras(n) => {
                report.warn(format!(
                    "mesh {} primitive {}: attribute _{n} is a {}; only 1 to 4 components are reported, so it is ignored",
                    self.m, self.p, f.describe()
                ));
                return None;
            }
            _ => return None,
        };
        if kind == AttributeKind::Normal {
            let zero = values
                .chunks(3)
                .filter(|n| n.iter().all(|x| *x == 0.0))
                .count();
            if zero > 0 {
                report.warn(format!(
                    "{} has {zero} zero-length normals; hits there report the geometric normal",
                    self.label(acc)
                ));
            }
        }
        Some(VertexAttr {
            name,
            kind,
            components,
            values,
        })
    }

    fn indices(&self, acc: usize, vertices: usize) -> Result<Vec<u32>, String> {
        let a = self.doc.accessor(acc)?;
        let f = super::accessors::format(a)
            .ok_or_else(|| format!("{} has an invalid type", self.label(acc)))?;
        if f.ty != Type::Scalar || !matches!(f.ct, C::U8 | C::U16 | C::U32) {
            return Err(format!(
                "{} is {}; indices must be SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                self.label(acc),
                f.describe()
            ));
        }
        if let Some(v) = a.buffer_view
            && let Some(view) = self.doc.root.buffer_views.get(v.value())
            && let Some(s) = view.byte_stride
        {
            return Err(format!(
                "{} lies in buffer view {} which has byteStride {}; index buffer views must not have one",
                self.label(acc),
                v.value(),
                s.0
            ));
        }
        let idx = self.doc.uints(acc)?;
        let restart = match f.ct {
            C::U8 => u8::MAX as u32,
            C::U16 => u16::MAX as u32,
            _ => u32::MAX,
        };
        if let Some((k, bad)) = idx
            .iter()
            .enumerate()
            .find(|(_, x)| **x as usize >= vertices || **x == restart)
        {
            let why = if *bad == restart && (*bad as usize) < vertices {
                " (the primitive-restart value, which glTF forbids)".to_string()
            } else {
                format!(", but POSITION has only {vertices} vertices")
            };
            return Err(format!(
                "{} holds index {bad} at position {k}{why}",
                self.label(acc)
            ));
        }
        Ok(idx)
    }

    fn targets(
        &self,
        prim: &gltf::json::mesh::Primitive,
        vertices: usize,
    ) -> Result<Vec<Target>, String> {
        let mut out = Vec::new();
        for t in prim.targets.iter().flatten() {
            let mut target = Target::default();
            for (slot, acc, normal) in [
                (&mut target.positions, t.positions, false),
                (&mut target.normals, t.normals, true),
                (&mut target.tangents, t.tangents, true),
            ] {
                let Some(acc) = acc else { continue };
                let acc = acc.value();
                let a = self.doc.accessor(acc)?;
                let f = super::accessors::format(a)
                    .ok_or_else(|| format!("{} has an invalid type", self.label(acc)))?;
                let q = self.doc.quantized
                    && matches!(f.ct, C::I8 | C::I16)
                    && (f.normalized || !normal);
                if f.ty != Type::Vec3 || !(f.ct == C::F32 || q) {
                    return Err(format!(
                        "{} is {}; morph target deltas must be VEC3 of FLOAT (or BYTE/SHORT with KHR_mesh_quantization)",
                        self.label(acc),
                        f.describe()
                    ));
                }
                let (_, values) = self.doc.floats(acc)?;
                if values.len() / 3 != vertices {
                    return Err(format!(
                        "{} has {} elements but POSITION has {vertices}",
                        self.label(acc),
                        values.len() / 3
                    ));
                }
                *slot = Some(values);
            }
            out.push(target);
        }
        Ok(out)
    }

    fn check_mode(&self, prim: &Prim, report: &mut Report) {
        let n = prim.references();
        let what = if prim.indices.is_some() {
            "indices"
        } else {
            "vertices"
        };
        let (bad, need) = match prim.mode {
            Mode::Triangles => (!n.is_multiple_of(3), "a multiple of 3"),
            Mode::TriangleStrip | Mode::TriangleFan => (n < 3, "at least 3"),
            Mode::Lines => (!n.is_multiple_of(2), "a multiple of 2"),
            Mode::LineLoop | Mode::LineStrip => (n < 2, "at least 2"),
            Mode::Points => (false, ""),
        };
        if bad {
            report.warn(format!(
                "mesh {} primitive {} ({}) has {n} {what}, which is not {need}; the incomplete rest is ignored",
                self.m,
                self.p,
                mode_name(prim.mode)
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prim(mode: Mode, n: u32) -> Prim {
        Prim {
            mode,
            positions: vec![0.0; n as usize * 3],
            indices: None,
            attrs: Vec::new(),
            targets: Vec::new(),
            material: None,
            influences: Vec::new(),
        }
    }

    #[test]
    fn strips_and_fans_follow_the_spec() {
        let s = prim(Mode::TriangleStrip, 5).triangles();
        assert_eq!(s, vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
        let f = prim(Mode::TriangleFan, 5).triangles();
        assert_eq!(f, vec![[1, 2, 0], [2, 3, 0], [3, 4, 0]]);
        assert_eq!(prim(Mode::Triangles, 7).triangles().len(), 2);
        assert_eq!(prim(Mode::LineLoop, 4).skipped(), (0, 4));
        assert_eq!(prim(Mode::LineStrip, 4).skipped(), (0, 3));
        assert_eq!(prim(Mode::Points, 4).skipped(), (4, 0));
    }
}
