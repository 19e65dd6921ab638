//! Accessor data, decoded by hand: byte strides, every component type, normalized
//! integers, zero-filled and sparse accessors, matrix column padding.
//!
//! The crate's readers hit `unreachable!()` on component types they do not expect
//! (KHR_mesh_quantization) and trust byte ranges; here every read goes through
//! `get`, after [`super::validate`] has checked the ranges, so a file can never make
//! the loader index out of bounds or allocate more than it declares.

use gltf::json::accessor::{ComponentType, Type};
use gltf::json::validation::Checked;

/// Accessors without a buffer view are zeros; at most this many elements each, so a
/// tiny file cannot ask for terabytes.
pub(super) const MAX_ZERO_FILLED: u64 = 1 << 24;

/// The parsed document with its loaded buffers.
pub(super) struct Doc<'a> {
    pub root: &'a gltf::json::Root,
    /// Loaded buffers, `byteLength` bytes each (None when loading failed).
    pub buffers: Vec<Option<Vec<u8>>>,
    /// KHR_mesh_quantization is in use: integer positions, normals... are allowed.
    pub quantized: bool,
}

/// Type and component type of a valid accessor.
#[derive(Clone, Copy, Debug)]
pub(super) struct Format {
    pub ty: Type,
    pub ct: ComponentType,
    pub normalized: bool,
}

pub(super) fn format(acc: &gltf::json::Accessor) -> Option<Format> {
    match (&acc.type_, &acc.component_type) {
        (Checked::Valid(ty), Checked::Valid(ct)) => Some(Format {
            ty: *ty,
            ct: ct.0,
            normalized: acc.normalized,
        }),
        _ => None,
    }
}

pub(super) fn type_name(ty: Type) -> &'static str {
    match ty {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

pub(super) fn component_name(ct: ComponentType) -> &'static str {
    match ct {
        ComponentType::I8 => "BYTE",
        ComponentType::U8 => "UNSIGNED_BYTE",
        ComponentType::I16 => "SHORT",
        ComponentType::U16 => "UNSIGNED_SHORT",
        ComponentType::U32 => "UNSIGNED_INT",
        ComponentType::F32 => "FLOAT",
    }
}

impl Format {
    /// "VEC3 of normalized UNSIGNED_SHORT".
    pub fn describe(&self) -> String {
        let n = if self.normalized { "normalized " } else { "" };
        format!("{} of {n}{}", type_name(self.ty), component_name(self.ct))
    }

    /// (columns, rows): vectors are one column.
    fn shape(&self) -> (usize, usize) {
        match self.ty {
            Type::Scalar => (1, 1),
            Type::Vec2 => (1, 2),
            Type::Vec3 => (1, 3),
            Type::Vec4 => (1, 4),
            Type::Mat2 => (2, 2),
            Type::Mat3 => (3, 3),
            Type::Mat4 => (4, 4),
        }
    }

    pub fn components(&self) -> usize {
        let (c, r) = self.shape();
        c * r
    }

    /// Bytes between matrix columns (columns start on 4-byte boundaries).
    fn column_stride(&self) -> usize {
        let (cols, rows) = self.shape();
        let raw = rows * self.ct.size();
        if cols > 1 { raw.div_ceil(4) * 4 } else { raw }
    }

    /// Bytes one element occupies.
    pub fn element_size(&self) -> usize {
        self.shape().0 * self.column_stride()
    }

    /// Decodes element `e` starting at `bytes[at..]` into `out`.
    fn read_element(&self, bytes: &[u8], at: usize, out: &mut Vec<f32>) -> Option<()> {
        let (cols, rows) = self.shape();
        let size = self.ct.size();
        for c in 0..cols {
            for r in 0..rows {
                let o = at + c * self.column_stride() + r * size;
                out.push(self.component(bytes.get(o..o + size)?));
            }
        }
        Some(())
    }

    fn component(&self, b: &[u8]) -> f32 {
        let n = self.normalized;
        match self.ct {
            ComponentType::I8 => {
                let v = b[0] as i8 as f32;
                if n { (v / 127.0).max(-1.0) } else { v }
            }
            ComponentType::U8 => {
                let v = b[0] as f32;
                if n { v / 255.0 } else { v }
            }
            ComponentType::I16 => {
                let v = i16::from_le_bytes([b[0], b[1]]) as f32;
                if n { (v / 32767.0).max(-1.0) } else { v }
            }
            ComponentType::U16 => {
                let v = u16::from_le_bytes([b[0], b[1]]) as f32;
                if n { v / 65535.0 } else { v }
            }
            ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
            ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        }
    }
}

/// Where an accessor's (dense) elements lie in their buffer.
pub(super) struct Dense<'a> {
    pub bytes: &'a [u8],
    pub start: usize,
    pub stride: usize,
}

impl Doc<'_> {
    pub fn accessor(&self, i: usize) -> Result<&gltf::json::Accessor, String> {
        self.root
            .accessors
            .get(i)
            .ok_or_else(|| format!("accessor {i} does not exist"))
    }

    /// The bytes of buffer view `v` (its byteOffset applied) and its stride.
    pub fn view_bytes(&self, v: usize) -> Result<(&[u8], Option<usize>), String> {
        let view = self
            .root
            .buffer_views
            .get(v)
            .ok_or_else(|| format!("buffer view {v} does not exist"))?;
        let data = self
            .buffers
            .get(view.buffer.value())
            .and_then(|b| b.as_deref())
            .ok_or_else(|| format!("buffer view {v}: its buffer is not loaded"))?;
        let off = view.byte_offset.map_or(0, |o| o.0) as usize;
        let end = off.saturating_add(view.byte_length.0 as usize);
        let bytes = data
            .get(off..end)
            .ok_or_else(|| format!("buffer view {v} runs past the end of its buffer"))?;
        Ok((bytes, view.byte_stride.map(|s| s.0)))
    }

    fn dense(&self, acc: &gltf::json::Accessor, f: &Format) -> Result<Option<Dense<'_>>, String> {
        let Some(v) = acc.buffer_view else {
            return Ok(None);
        };
        let (bytes, stride) = self.view_bytes(v.value())?;
        Ok(Some(Dense {
            bytes,
            start: acc.byte_offset.map_or(0, |o| o.0) as usize,
            stride: stride.unwrap_or(f.element_size()),
        }))
    }

    /// Every element of accessor `i` as floats (`components()` per element),
    /// normalized integers mapped to [0, 1] or [-1, 1], sparse values applied.
    pub fn floats(&self, i: usize) -> Result<(Format, Vec<f32>), String> {
        let acc = self.accessor(i)?;
        let f = format(acc).ok_or_else(|| format!("accessor {i} has an invalid type"))?;
        let count = acc.count.0 as usize;
        let comps = f.components();
        let mut out = Vec::with_capacity(count.saturating_mul(comps).min(1 << 26));
        match self.dense(acc, &f)? {
            Some(d) => {
                for e in 0..count {
                    let at = d.start + e * d.stride;
                    f.read_element(d.bytes, at, &mut out)
                        .ok_or_else(|| format!("accessor {i} reads past its buffer view"))?;
                }
            }
            None => out.resize(count * comps, 0.0),
        }
        if let Some(sparse) = &acc.sparse {
            let idx = self.sparse_indices(i, acc)?;
            let (bytes, _) = self.view_bytes(sparse.values.buffer_view.value())?;
            let base = sparse.values.byte_offset.0 as usize;
            let mut vals = Vec::with_capacity(idx.len() * comps);
            for k in 0..idx.len() {
                f.read_element(bytes, base + k * f.element_size(), &mut vals)
                    .ok_or_else(|| {
                        format!("accessor {i}: sparse values run past their buffer view")
                    })?;
            }
            for (k, &target) in idx.iter().enumerate() {
                let t = target as usize * comps;
                out.get_mut(t..t + comps)
                    .ok_or_else(|| {
                        format!("accessor {i}: sparse index {target} is not below count {count}")
                    })?
                    .copy_from_slice(&vals[k * comps..(k + 1) * comps]);
            }
        }
        Ok((f, out))
    }

    /// The sparse indices of accessor `i` (checked to be below its count).
    pub fn sparse_indices(&self, i: usize, acc: &gltf::json::Accessor) -> Result<Vec<u32>, String> {
        let Some(sparse) = &acc.sparse else {
            return Ok(Vec::new());
        };
        let Checked::Valid(ct) = &sparse.indices.component_type else {
            return Err(format!(
                "accessor {i}: sparse indices have an invalid componentType (must be UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT)"
            ));
        };
        let f = Format {
            ty: Type::Scalar,
            ct: ct.0,
            normalized: false,
        };
        let (bytes, _) = self.view_bytes(sparse.indices.buffer_view.value())?;
        let base = sparse.indices.byte_offset.0 as usize;
        let n = sparse.count.0 as usize;
        let mut out = Vec::with_capacity(n.min(bytes.len()));
        for k in 0..n {
            let o = base + k * f.ct.size();
            let b = bytes.get(o..o + f.ct.size()).ok_or_else(|| {
                format!("accessor {i}: sparse indices run past their buffer view")
            })?;
            out.push(read_uint(f.ct, b));
        }
        let count = acc.count.0;
        if let Some(bad) = out.iter().find(|&&x| x as u64 >= count) {
            return Err(format!(
                "accessor {i}: sparse index {bad} is not below the accessor's count {count}"
            ));
        }
        Ok(out)
    }

    /// Every element of a SCALAR unsigned-integer accessor (indices).
    pub fn uints(&self, i: usize) -> Result<Vec<u32>, String> {
        let acc = self.accessor(i)?;
        let f = format(acc).ok_or_else(|| format!("accessor {i} has an invalid type"))?;
        let count = acc.count.0 as usize;
        let mut out = Vec::with_capacity(count.min(1 << 26));
        match self.dense(acc, &f)? {
            Some(d) => {
                let size = f.ct.size();
                for e in 0..count {
                    let o = d.start + e * d.stride;
                    let b = d
                        .bytes
                        .get(o..o + size)
                        .ok_or_else(|| format!("accessor {i} reads past its buffer view"))?;
                    out.push(read_uint(f.ct, b));
                }
            }
            None => out.resize(count, 0),
        }
        if let Some(sparse) = &acc.sparse {
            let idx = self.sparse_indices(i, acc)?;
            let (bytes, _) = self.view_bytes(sparse.values.buffer_view.value())?;
            let base = sparse.values.byte_offset.0 as usize;
            let size = f.ct.size();
            for (k, &target) in idx.iter().enumerate() {
                let o = base + k * size;
                let b = bytes.get(o..o + size).ok_or_else(|| {
                    format!("accessor {i}: sparse values run past their buffer view")
                })?;
                if let Some(slot) = out.get_mut(target as usize) {
                    *slot = read_uint(f.ct, b);
                }
            }
        }
        Ok(out)
    }
}

fn read_uint(ct: ComponentType, b: &[u8]) -> u32 {
    match ct {
        ComponentType::U8 | ComponentType::I8 => b[0] as u32,
        ComponentType::U16 | ComponentType::I16 => u16::from_le_bytes([b[0], b[1]]) as u32,
        _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_columns_are_padded() {
        let f = |ty, ct| Format {
            ty,
            ct,
            normalized: false,
        };
        assert_eq!(f(Type::Mat2, ComponentType::U8).element_size(), 8);
        assert_eq!(f(Type::Mat3, ComponentType::U8).element_size(), 12);
        assert_eq!(f(Type::Mat3, ComponentType::I16).element_size(), 24);
        assert_eq!(f(Type::Mat4, ComponentType::F32).element_size(), 64);
        assert_eq!(f(Type::Vec3, ComponentType::U16).element_size(), 6);
    }

    #[test]
    fn normalized_integers() {
        let f = Format {
            ty: Type::Scalar,
            ct: ComponentType::I8,
            normalized: true,
        };
        assert_eq!(f.component(&[0x80]), -1.0);
        assert_eq!(f.component(&[127]), 1.0);
        let f = Format {
            ct: ComponentType::U16,
            ..f
        };
        assert_eq!(f.component(&[0xff, 0xff]), 1.0);
    }
}
