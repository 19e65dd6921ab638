//! Checks of the document before any data is read, in the spirit of glTF-Validator:
//! required extensions, every buffer view and every accessor, used or not.
//!
//! The gltf crate validates little of this (byte ranges, strides, counts) and
//! panics on some of what it does validate, so raypick checks it itself and says
//! in words what is wrong and where. Defects of buffer views no accessor uses are
//! warnings; everything else found here is an error.

use super::Report;
use super::accessors::{Doc, Format, MAX_ZERO_FILLED, format};
use gltf::json::Root;
use gltf::json::accessor::ComponentType;

/// Required extensions raypick honours: geometry ones it implements, and ones that
/// only change materials or textures, which raypick does not use.
fn supported(ext: &str) -> bool {
    matches!(
        ext,
        "KHR_mesh_quantization"
            | "EXT_mesh_gpu_instancing"
            | "KHR_texture_transform"
            | "KHR_texture_basisu"
            | "EXT_texture_webp"
            | "EXT_texture_avif"
            | "MSFT_texture_dds"
            | "KHR_lights_punctual"
    ) || ext.starts_with("KHR_materials_")
}

/// Checks `extensionsRequired`; returns whether KHR_mesh_quantization is in use.
pub(super) fn extensions(root: &Root, report: &mut Report) -> bool {
    let unsupported: Vec<&str> = root
        .extensions_required
        .iter()
        .map(String::as_str)
        .filter(|e| !supported(e))
        .collect();
    if !unsupported.is_empty() {
        let what = match unsupported.as_slice() {
            [one] => format!("the required extension {one} is"),
            many => format!("the required extensions {} are", many.join(", ")),
        };
        report.error(format!(
            "{what} not supported by raypick (the geometry cannot be read without it)"
        ));
    }
    let q = "KHR_mesh_quantization";
    let required = root.extensions_required.iter().any(|e| e == q);
    let used = root.extensions_used.iter().any(|e| e == q);
    if used && !required {
        report.warn(format!(
            "{q} is listed in extensionsUsed but not in extensionsRequired; quantized data is read anyway"
        ));
    }
    for ext in &root.extensions_required {
        if !root.extensions_used.contains(ext) {
            report.warn(format!(
                "extension {ext} is required but not listed in extensionsUsed"
            ));
        }
    }
    required || used
}

/// What each accessor is used for, for messages: "POSITION of mesh 0 primitive 1".
pub(super) fn roles(root: &Root) -> Vec<Vec<String>> {
    let mut roles = vec![Vec::new(); root.accessors.len()];
    let mut add = |i: usize, what: String| {
        if let Some(r) = roles.get_mut(i) {
            r.push(what);
        }
    };
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let at = format!("of mesh {m} primitive {p}");
            for (sem, acc) in &prim.attributes {
                add(
                    acc.value(),
                    format!("{} {at}", super::mesh::semantic_name(sem)),
                );
            }
            if let Some(i) = prim.indices {
                add(i.value(), format!("indices {at}"));
            }
            for (t, target) in prim.targets.iter().flatten().enumerate() {
                for (name, acc) in [
                    ("POSITION", target.positions),
                    ("NORMAL", target.normals),
                    ("TANGENT", target.tangents),
                ] {
                    if let Some(a) = acc {
                        add(a.value(), format!("morph target {t} {name} {at}"));
                    }
                }
            }
        }
    }
    for (s, skin) in root.skins.iter().enumerate() {
        if let Some(a) = skin.inverse_bind_matrices {
            add(a.value(), format!("inverseBindMatrices of skin {s}"));
        }
    }
    for (n, _) in root.nodes.iter().enumerate() {
        for (name, a) in super::nodes::instancing_accessors(root, n) {
            add(a, format!("{name} of EXT_mesh_gpu_instancing on node {n}"));
        }
    }
    roles
}

/// "accessor 3 (POSITION of mesh 0 primitive 0)".
pub(super) fn accessor_label(roles: &[Vec<String>], i: usize) -> String {
    match roles.get(i).and_then(|r| r.first()) {
        Some(r) => format!("accessor {i} ({r})"),
        None => format!("accessor {i}"),
    }
}

/// Checks every buffer view and accessor.
pub(super) fn structure(doc: &Doc, report: &mut Report) {
    let roles = roles(doc.root);
    let used = used_views(doc.root);
    for (v, used) in used.iter().enumerate() {
        for p in view_problems(doc.root, v) {
            if *used {
                report.error(p);
            } else {
                report.warn(format!("{p} (no accessor uses it, so it is ignored)"));
            }
        }
    }
    check_shared_views(doc.root, &mut *report);
    for i in 0..doc.root.accessors.len() {
        let label = accessor_label(&roles, i);
        if let Err(m) = accessor(doc, i, report) {
            report.error(format!("{label} {m}"));
        }
    }
}

fn used_views(root: &Root) -> Vec<bool> {
    let mut used = vec![false; root.buffer_views.len()];
    let mut mark = |v: usize| {
        if let Some(u) = used.get_mut(v) {
            *u = true;
        }
    };
    for a in &root.accessors {
        if let Some(v) = a.buffer_view {
            mark(v.value());
        }
        if let Some(s) = &a.sparse {
            mark(s.indices.buffer_view.value());
            mark(s.values.buffer_view.value());
        }
    }
    for img in &root.images {
        if let Some(v) = img.buffer_view {
            mark(v.value());
        }
    }
    used
}

fn view_problems(root: &Root, v: usize) -> Vec<String> {
    let view = &root.buffer_views[v];
    let mut out = Vec::new();
    let b = view.buffer.value();
    let off = view.byte_offset.map_or(0, |o| o.0);
    let len = view.byte_length.0;
    match root.buffers.get(b) {
        None => out.push(format!(
            "buffer view {v} refers to buffer {b}, which does not exist"
        )),
        Some(buf) if off.saturating_add(len) > buf.byte_length.0 => out.push(format!(
            "buffer view {v} covers bytes {off}..{} but buffer {b} has only {} bytes",
            off.saturating_add(len),
            buf.byte_length.0
        )),
        Some(_) => {}
    }
    if len == 0 {
        out.push(format!("buffer view {v} has byteLength 0"));
    }
    if let Some(s) = view.byte_stride.map(|s| s.0) {
        if !(4..=252).contains(&s) || s % 4 != 0 {
            out.push(format!(
                "buffer view {v} has byteStride {s}; it must be a multiple of 4 between 4 and 252"
            ));
        } else if s as u64 > len {
            out.push(format!(
                "buffer view {v} has byteStride {s}, more than its byteLength {len}"
            ));
        }
    }
    out
}

/// Vertex accessors that share a buffer view without a byteStride must not
/// overlap (glTF-Validator asks for a byteStride whenever a view is shared;
/// raypick only refuses views where the elements would really overlap, unless
/// both accessors read the same bytes the same way). Index accessors must not lie
/// in a view with a byteStride.
fn check_shared_views(root: &Root, report: &mut Report) {
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); root.buffer_views.len()];
    for mesh in &root.meshes {
        for prim in &mesh.primitives {
            for acc in prim.attributes.values() {
                let a = acc.value();
                let view = root.accessors.get(a).and_then(|x| x.buffer_view);
                if let Some(u) = view.and_then(|v| users.get_mut(v.value()))
                    && !u.contains(&a)
                {
                    u.push(a);
                }
            }
            check_index_view(root, prim, report);
        }
    }
    for (v, u) in users.iter().enumerate() {
        if root.buffer_views[v].byte_stride.is_some() {
            continue;
        }
        if let Some((a, b)) = overlapping(root, u) {
            report.error(format!(
                "buffer view {v} is shared by vertex accessors {a} and {b} whose elements overlap, and it has no byteStride"
            ));
        }
    }
}

/// Two accessors among `accs` (tightly packed) whose byte ranges overlap: a sweep
/// over the ranges sorted by start. Accessors that start at the same byte with the
/// same format read the same data and do not count.
fn overlapping(root: &Root, accs: &[usize]) -> Option<(usize, usize)> {
    let mut spans: Vec<(u64, u64, String, usize)> = accs
        .iter()
        .filter_map(|&i| {
            let a = &root.accessors[i];
            let f = format(a)?;
            let off = a.byte_offset.map_or(0, |o| o.0);
            let end = off.saturating_add(a.count.0.saturating_mul(f.element_size() as u64));
            Some((off, end, f.describe(), i))
        })
        .collect();
    spans.sort();
    let mut reach: Option<&(u64, u64, String, usize)> = None;
    for s in &spans {
        if let Some(r) = reach {
            let same = r.0 == s.0 && r.2 == s.2;
            if s.0 < r.1 && !same {
                return Some((r.3, s.3));
            }
            if s.1 > r.1 {
                reach = Some(s);
            }
        } else {
            reach = Some(s);
        }
    }
    None
}

fn check_index_view(root: &Root, prim: &gltf::json::mesh::Primitive, report: &mut Report) {
    let Some(i) = prim.indices.map(|i| i.value()) else {
        return;
    };
    let view = root
        .accessors
        .get(i)
        .and_then(|a| a.buffer_view)
        .map(|v| v.value());
    if let Some(v) = view
        && let Some(s) = root.buffer_views.get(v).and_then(|x| x.byte_stride)
    {
        report.error(format!(
            "accessor {i} holds indices but lies in buffer view {v}, which has byteStride {} (index buffer views must not have one)",
            s.0
        ));
    }
}

/// Checks one accessor: its format, count, byte range and sparse part.
fn accessor(doc: &Doc, i: usize, report: &mut Report) -> Result<(), String> {
    let acc = &doc.root.accessors[i];
    let f = format(acc).ok_or("has an invalid type or componentType")?;
    let count = acc.count.0;
    if count == 0 {
        return Err("has count 0 (glTF requires at least 1)".into());
    }
    match acc.buffer_view {
        Some(v) => dense_range(doc, acc, v.value(), &f, i, report)?,
        None if count > MAX_ZERO_FILLED => {
            return Err(format!(
                "has no buffer view and count {count}: more zero-filled elements than raypick allows ({MAX_ZERO_FILLED})"
            ));
        }
        None => {}
    }
    if let Some(sparse) = &acc.sparse {
        let n = sparse.count.0;
        if n == 0 || n > count {
            return Err(format!(
                "has a sparse count of {n}; it must be between 1 and the accessor's count {count}"
            ));
        }
        let (ibytes, _) = doc.view_bytes(sparse.indices.buffer_view.value())?;
        let (vbytes, _) = doc.view_bytes(sparse.values.buffer_view.value())?;
        let need = sparse
            .values
            .byte_offset
            .0
            .saturating_add(n.saturating_mul(f.element_size() as u64));
        if need > vbytes.len() as u64 {
            return Err(format!(
                "has sparse values reading bytes ..{need} but their buffer view has only {} bytes",
                vbytes.len()
            ));
        }
        let _ = ibytes;
        let idx = doc.sparse_indices(i, acc).map_err(strip_accessor)?;
        if idx.windows(2).any(|w| w[0] >= w[1]) {
            report.warn(format!(
                "accessor {i}: sparse indices do not strictly increase; applied in file order"
            ));
        }
    }
    check_bounds(acc, &f, i, report);
    if acc.normalized && matches!(f.ct, ComponentType::F32 | ComponentType::U32) {
        report.warn(format!(
            "accessor {i} is {}, but only 8- and 16-bit integers can be normalized; read as plain values",
            f.describe()
        ));
    }
    Ok(())
}

fn strip_accessor(m: String) -> String {
    match m.split_once(": ") {
        Some((head, tail)) if head.starts_with("accessor ") => tail.to_string(),
        _ => m,
    }
}

fn dense_range(
    doc: &Doc,
    acc: &gltf::json::Accessor,
    v: usize,
    f: &Format,
    i: usize,
    report: &mut Report,
) -> Result<(), String> {
    let view = doc
        .root
        .buffer_views
        .get(v)
        .ok_or_else(|| format!("refers to buffer view {v}, which does not exist"))?;
    let elem = f.element_size() as u64;
    let stride = view.byte_stride.map_or(elem, |s| s.0 as u64);
    if stride < elem {
        return Err(format!(
            "is {} ({elem}-byte elements), but buffer view {v} has byteStride {stride}, smaller than one element",
            f.describe()
        ));
    }
    let off = acc.byte_offset.map_or(0, |o| o.0);
    let end = off
        .saturating_add(stride.saturating_mul(acc.count.0 - 1))
        .saturating_add(elem);
    let len = view.byte_length.0;
    if end > len {
        return Err(format!(
            "reads bytes {off}..{end} but buffer view {v} has only {len} bytes"
        ));
    }
    let size = f.ct.size() as u64;
    let view_off = view.byte_offset.map_or(0, |o| o.0);
    if !off.is_multiple_of(size) || !(view_off + off).is_multiple_of(size) {
        report.warn(format!(
            "accessor {i} starts at byte {} of its buffer, not a multiple of its {size}-byte components; read anyway",
            view_off + off
        ));
    }
    Ok(())
}

/// `min`/`max`, when present, must have one number per component.
fn check_bounds(acc: &gltf::json::Accessor, f: &Format, i: usize, report: &mut Report) {
    for (name, v) in [("min", &acc.min), ("max", &acc.max)] {
        let Some(v) = v else { continue };
        let n = v
            .as_array()
            .map(|a| a.iter().filter(|x| x.is_number()).count());
        if n != Some(f.components()) {
            report.warn(format!(
                "accessor {i}: {name} should hold {} numbers for {}, but it is {v}; ignored",
                f.components(),
                f.describe()
            ));
        }
    }
}
