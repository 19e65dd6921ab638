//! The file container: a .gltf (JSON) or a .glb (header, JSON chunk, BIN chunk).
//!
//! The gltf crate's GLB reader trusts the header's length field (a value under 12
//! panics, a huge one allocates 4 GiB), so the GLB is split here, every length
//! checked against the number of bytes the file really has before anything is
//! sliced. The JSON is then deserialised into `gltf::json::Root` (serde only; the
//! crate's validation, which panics on some files, is never called).

use crate::Error;
use std::path::Path;

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// The JSON text and, for a GLB, its BIN chunk.
pub(super) struct Container {
    pub json: Vec<u8>,
    pub bin: Option<Vec<u8>>,
}

/// Reads the file and splits it.
pub(super) fn read(path: &Path) -> Result<Container, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let is_glb_name = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if bytes.is_empty() {
        return Err(Error::mesh(path, "the file is empty"));
    }
    if bytes.starts_with(GLB_MAGIC) {
        return split_glb(&bytes).map_err(|m| Error::mesh(path, m));
    }
    if is_glb_name && !bytes.trim_ascii_start().starts_with(b"{") {
        let head: Vec<String> = bytes.iter().take(4).map(|b| format!("{b:02x}")).collect();
        return Err(Error::mesh(
            path,
            format!(
                "not a GLB file: it starts with bytes {} instead of the magic \"glTF\"",
                head.join(" ")
            ),
        ));
    }
    Ok(Container {
        json: bytes,
        bin: None,
    })
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB into JSON and BIN, checking the header and chunk lengths.
fn split_glb(bytes: &[u8]) -> Result<Container, String> {
    let actual = bytes.len();
    if actual < 12 {
        return Err(format!(
            "the GLB header is cut short: the file has {actual} bytes, a header needs 12"
        ));
    }
    let version = u32_at(bytes, 4).unwrap_or(0);
    if version != 2 {
        return Err(format!(
            "GLB version {version} is not supported (raypick reads glTF 2.0, GLB version 2)"
        ));
    }
    let declared = u32_at(bytes, 8).unwrap_or(0) as usize;
    if declared != actual {
        return Err(format!(
            "the GLB header says the file is {declared} bytes long, but it has {actual} bytes"
        ));
    }
    let mut json = None;
    let mut bin = None;
    let mut at = 12usize;
    let mut index = 0;
    while at < actual {
        let (Some(len), Some(kind)) = (u32_at(bytes, at), u32_at(bytes, at + 4)) else {
            return Err(format!(
                "GLB chunk {index} at byte {at} is cut short: its 8-byte header needs {} more bytes",
                at + 8 - actual
            ));
        };
        let start = at + 8;
        let len = len as usize;
        let end = start.checked_add(len).filter(|e| *e <= actual).ok_or_else(|| {
            format!(
                "GLB chunk {index} ({}) at byte {at} declares {len} bytes but only {} remain in the file",
                chunk_name(kind),
                actual - start
            )
        })?;
        match (index, kind) {
            (0, CHUNK_JSON) => json = Some(bytes[start..end].to_vec()),
            (0, _) => {
                return Err(format!(
                    "the first GLB chunk must be JSON, but it is of type {}",
                    chunk_name(kind)
                ));
            }
            (_, CHUNK_BIN) if bin.is_none() => bin = Some(bytes[start..end].to_vec()),
            (_, CHUNK_JSON) => return Err("the GLB has more than one JSON chunk".into()),
            _ => {}
        }
        at = end;
        index += 1;
    }
    let json = json.ok_or("the GLB has no JSON chunk")?;
    Ok(Container { json, bin })
}

fn chunk_name(kind: u32) -> String {
    match kind {
        CHUNK_JSON => "JSON".into(),
        CHUNK_BIN => "BIN".into(),
        other => format!("0x{other:08x}"),
    }
}

/// Deserialises the JSON document (serde only, under `catch_unwind` as a last line
/// of defence).
pub(super) fn parse_json(path: &Path, json: &[u8]) -> Result<gltf::json::Root, Error> {
    let text = json.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(json);
    // some writers pad the GLB JSON chunk with NULs instead of spaces
    let end = text.iter().rposition(|b| *b != 0).map_or(0, |i| i + 1);
    let text = &text[..end];
    if text.trim_ascii().is_empty() {
        return Err(Error::mesh(path, "the glTF JSON is empty"));
    }
    let parsed = crate::error::catch_panic(|| serde_json::from_slice::<gltf::json::Root>(text));
    match parsed {
        Some(Ok(root)) => Ok(root),
        Some(Err(e)) => Err(Error::mesh(path, json_problem(text, e))),
        None => Err(Error::mesh(
            path,
            "not a valid glTF JSON document (the JSON reader failed)",
        )),
    }
}

/// Says what is wrong with JSON that is not a glTF document.
fn json_problem(text: &[u8], e: serde_json::Error) -> String {
    let kind = match serde_json::from_slice::<serde_json::Value>(text) {
        Ok(serde_json::Value::Array(_)) => Some("an array"),
        Ok(serde_json::Value::String(_)) => Some("a string"),
        Ok(serde_json::Value::Number(_)) => Some("a number"),
        Ok(serde_json::Value::Bool(_)) => Some("a boolean"),
        Ok(serde_json::Value::Null) => Some("null"),
        _ => None,
    };
    match kind {
        Some(k) => format!("not a glTF document: the top-level JSON value is {k}, not an object"),
        None if e.is_syntax() || e.is_eof() => format!("not valid JSON: {e}"),
        None => format!("not a valid glTF document: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(declared: u32, chunks: &[(u32, &[u8])]) -> Vec<u8> {
        let mut v = b"glTF".to_vec();
        v.extend_from_slice(&2u32.to_le_bytes());
        v.extend_from_slice(&declared.to_le_bytes());
        for (kind, data) in chunks {
            v.extend_from_slice(&(data.len() as u32).to_le_bytes());
            v.extend_from_slice(&kind.to_le_bytes());
            v.extend_from_slice(data);
        }
        v
    }

    #[test]
    fn huge_length_field_is_an_error_not_an_allocation() {
        let mut v = glb(0, &[(CHUNK_JSON, b"{}  ")]);
        let n = v.len() as u32;
        v[8..12].copy_from_slice(&n.to_le_bytes());
        v[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = split_glb(&v).err().unwrap();
        assert!(e.contains("declares 4294967295 bytes"), "{e}");
        let e = split_glb(&glb(u32::MAX, &[])).err().unwrap();
        assert!(e.contains("4294967295"), "{e}");
    }

    #[test]
    fn json_and_bin_are_split() {
        let mut v = glb(0, &[(CHUNK_JSON, b"{}  "), (CHUNK_BIN, &[1, 2, 3, 4])]);
        let n = v.len() as u32;
        v[8..12].copy_from_slice(&n.to_le_bytes());
        let c = split_glb(&v).unwrap();
        assert_eq!(c.json, b"{}  ");
        assert_eq!(c.bin.as_deref(), Some(&[1u8, 2, 3, 4][..]));
    }
}
