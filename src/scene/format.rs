//! Which reader a mesh file goes to: decided from the file's content first and its
//! extension second, and a refusal that names the file for everything else.
//!
//! The rules, in order (the first that applies wins):
//!
//! 1. An empty file is read by the reader its extension names (`.obj`, `.ply` and
//!    `.stl` load as empty scenes with a warning, as an empty OBJ always has; an
//!    empty `.gltf` or `.glb` is the glTF reader's error); without such an
//!    extension it is refused.
//! 2. Magic bytes: `glTF` is GLB, a first line `ply` is PLY. The magic numbers of
//!    formats raypick does not read are refused by name: FBX (`Kaydara FBX
//!    Binary`), USDC (`PXR-USDC`), ZIP (USDZ and 3MF by their extension), gzip,
//!    bzip2, xz, zstd, 7-Zip, RAR, PNG, JPEG, GIF, WebP, TIFF, OpenEXR, Radiance
//!    HDR, KTX, DDS, BMP and 3DS (when the length in their header is the file's),
//!    PDF, Blender, Draco and STEP.
//! 3. Binary STL: the file is exactly 84 + 50·n bytes long, n being the count at
//!    byte 80 (whatever the 80-byte header says, `solid` included).
//! 4. ASCII STL: the file starts with `solid` and the next word after that line is
//!    `facet` or `endsolid` (any case).
//! 5. Text formats raypick does not read are refused by name: ASCII FBX (`; FBX`),
//!    USDA (`#usda`), VRML (`#VRML`), XML (COLLADA, X3D or other), OFF.
//! 6. Text starting with `{` is glTF JSON.
//! 7. Text whose first statement (skipping blank lines and `#` comments) is an
//!    OBJ keyword (`v`, `vt`, `vn`, `f`, `o`, `g`, `s`, `mtllib`, `usemtl`, ...) is
//!    OBJ; so is text made only of comments and blank lines. UTF-16 with a byte
//!    order mark is decoded first.
//! 8. Otherwise the extension decides: `.obj` (text only), `.gltf`, `.glb`,
//!    `.ply` and `.stl` go to their reader, which reports what is wrong; the
//!    extension of a known unsupported format names it in the refusal.
//! 9. Anything else is refused as not a mesh file raypick reads.
//!
//! Every refusal names the file (through [`Error::mesh`]), the format recognised
//! if any, and the formats raypick reads ([`READS`]).

use super::{ply, stl};
use crate::Error;
use std::borrow::Cow;
use std::path::Path;

/// The formats raypick reads, as every refusal lists them.
pub const READS: &str = "OBJ, glTF/GLB, PLY, STL";

/// A mesh format raypick reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Obj,
    /// glTF JSON (`.gltf`).
    Gltf,
    /// Binary glTF (`.glb`).
    Glb,
    Ply,
    Stl,
}

impl Format {
    /// The format's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Format::Obj => "OBJ",
            Format::Gltf => "glTF",
            Format::Glb => "GLB",
            Format::Ply => "PLY",
            Format::Stl => "STL",
        }
    }

    /// Whether the format has scenes to choose from (`--scene`).
    pub fn has_scenes(self) -> bool {
        matches!(self, Format::Gltf | Format::Glb)
    }
}

/// Bytes of the file's start that detection looks at.
const HEAD: usize = 64 * 1024;

/// Decides which reader `path` goes to, reading at most its first 64 KiB. A file
/// raypick does not read is an [`Error::Mesh`] naming it.
pub fn detect(path: &Path) -> Result<Format, Error> {
    let (head, len) = read_head(path)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    classify(&head, len, ext.as_deref()).map_err(|m| Error::mesh(path, m))
}

/// [`detect`] on bytes already read: `head` is the start of a file of `len` bytes
/// (all of it when `len` is at most its length), `ext` its lower-case extension.
pub fn classify(head: &[u8], len: u64, ext: Option<&str>) -> Result<Format, String> {
    let by_ext = ext.and_then(supported_extension);
    if len == 0 {
        return by_ext.ok_or_else(|| not_mesh("the file is empty"));
    }
    if head.starts_with(b"glTF") {
        return Ok(Format::Glb);
    }
    if ply::has_magic(head) {
        return Ok(Format::Ply);
    }
    if let Some(what) = binary_magic(head, len, ext) {
        return Err(refuse(what));
    }
    if stl::binary_size_matches(head, len) || stl::looks_ascii(head) {
        return Ok(Format::Stl);
    }
    let whole = len <= head.len() as u64;
    let text = as_text(head);
    if let Some(text) = &text {
        if let Some(what) = text_signature(text) {
            return Err(refuse(what));
        }
        if text.trim_start().starts_with('{') {
            return Ok(Format::Gltf);
        }
        if first_statement(text, whole).is_none_or(is_obj_keyword) {
            return Ok(Format::Obj);
        }
    }
    match (by_ext, &text) {
        (Some(Format::Obj), None) => {
            return Err(not_mesh(
                "OBJ is text, but this file starts with binary data",
            ));
        }
        (Some(f), _) => return Ok(f),
        (None, _) => {}
    }
    if let Some(what) = ext.and_then(unsupported_extension) {
        return Err(refuse(&format!("{what} (by its extension)")));
    }
    Err(match &text {
        None => not_mesh("binary data of no known format"),
        Some(t) => {
            let line = first_statement(t, whole).unwrap_or_default();
            if line.split_whitespace().next() == Some("newmtl") {
                return Err(not_mesh(
                    "an OBJ material library (MTL); give raypick the .obj file that uses it",
                ));
            }
            let line: String = line.chars().take(40).collect();
            not_mesh(&format!(
                "text whose first line {line:?} is not an OBJ statement"
            ))
        }
    })
}

fn refuse(what: &str) -> String {
    format!("{what} is not a format raypick reads (raypick reads {READS})")
}

fn not_mesh(why: &str) -> String {
    format!("not a mesh file raypick reads: {why} (raypick reads {READS})")
}

fn supported_extension(ext: &str) -> Option<Format> {
    Some(match ext {
        "obj" => Format::Obj,
        "gltf" => Format::Gltf,
        "glb" => Format::Glb,
        "ply" => Format::Ply,
        "stl" => Format::Stl,
        _ => return None,
    })
}

/// The formats people bring by extension, for a refusal whose content said nothing.
fn unsupported_extension(ext: &str) -> Option<&'static str> {
    Some(match ext {
        "fbx" => "FBX",
        "usd" | "usda" | "usdc" => "USD",
        "usdz" => "USDZ",
        "dae" => "COLLADA (DAE)",
        "3ds" => "3DS",
        "max" => "3ds Max",
        "blend" => "Blender",
        "3mf" => "3MF",
        "amf" => "AMF",
        "off" => "OFF",
        "step" | "stp" => "STEP",
        "iges" | "igs" => "IGES",
        "x3d" => "X3D",
        "wrl" | "vrml" => "VRML",
        "abc" => "Alembic",
        "dxf" => "DXF",
        "drc" => "Draco",
        "ma" | "mb" => "Maya",
        "c4d" => "Cinema 4D",
        "lwo" => "LightWave",
        "png" | "jpg" | "jpeg" | "gif" | "bmp" | "tif" | "tiff" | "webp" | "exr" | "hdr"
        | "tga" | "ktx" | "ktx2" | "dds" => "an image",
        "zip" | "gz" | "tgz" | "bz2" | "xz" | "zst" | "7z" | "rar" | "tar" => {
            "an archive or compressed file"
        }
        _ => return None,
    })
}

/// Names the format of a file raypick does not read, from its first bytes.
fn binary_magic(head: &[u8], len: u64, ext: Option<&str>) -> Option<&'static str> {
    const MAGIC: &[(&[u8], &str)] = &[
        (b"Kaydara FBX Binary", "FBX (binary)"),
        (b"PXR-USDC", "USD (binary USDC)"),
        (b"\x89PNG\r\n\x1a\n", "a PNG image"),
        (b"\xFF\xD8\xFF", "a JPEG image"),
        (b"GIF87a", "a GIF image"),
        (b"GIF89a", "a GIF image"),
        (b"II*\0", "a TIFF image"),
        (b"MM\0*", "a TIFF image"),
        (b"\x76\x2F\x31\x01", "an OpenEXR image"),
        (b"#?RADIANCE", "a Radiance HDR image"),
        (b"#?RGBE", "a Radiance HDR image"),
        (b"\xABKTX", "a KTX texture"),
        (b"DDS ", "a DDS texture"),
        (b"\x1F\x8B", "a gzip-compressed file (decompress it first)"),
        (b"BZh", "a bzip2-compressed file (decompress it first)"),
        (b"\xFD7zXZ\0", "an xz-compressed file (decompress it first)"),
        (
            b"\x28\xB5\x2F\xFD",
            "a zstd-compressed file (decompress it first)",
        ),
        (b"7z\xBC\xAF\x27\x1C", "a 7-Zip archive"),
        (b"Rar!\x1A\x07", "a RAR archive"),
        (b"%PDF", "a PDF document"),
        (b"BLENDER", "a Blender file"),
        (b"DRACO", "Draco-compressed geometry"),
        (b"ISO-10303-21", "STEP"),
    ];
    if let Some((_, what)) = MAGIC.iter().find(|(m, _)| head.starts_with(m)) {
        return Some(what);
    }
    if head.starts_with(b"PK\x03\x04") || head.starts_with(b"PK\x05\x06") {
        return Some(match ext {
            Some("usdz") => "USDZ (USD in a ZIP archive)",
            Some("3mf") => "3MF (a ZIP archive)",
            _ => "a ZIP archive",
        });
    }
    if head.starts_with(b"RIFF") && head.get(8..12) == Some(b"WEBP") {
        return Some("a WebP image");
    }
    // BMP and 3DS have two-byte magics; the length after them must be the file's.
    let length_at_2 = head
        .get(2..6)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64);
    if head.starts_with(b"BM") && length_at_2 == Some(len) {
        return Some("a BMP image");
    }
    if head.starts_with(&[0x4D, 0x4D]) && (length_at_2 == Some(len) || ext == Some("3ds")) {
        return Some("3DS");
    }
    None
}

/// Names a text format raypick does not read, from its first line.
fn text_signature(text: &str) -> Option<&'static str> {
    let t = text.trim_start();
    let first = t.lines().next().unwrap_or("");
    if first.starts_with(';') && first.contains("FBX") {
        return Some("FBX (ASCII)");
    }
    if t.starts_with("#usda") {
        return Some("USD (text USDA)");
    }
    if t.starts_with("#VRML") {
        return Some("VRML");
    }
    if t.starts_with('<') {
        let head = &t[..t.len().min(4096)];
        return Some(if head.contains("<COLLADA") {
            "COLLADA (DAE)"
        } else if head.contains("<X3D") {
            "X3D"
        } else {
            "XML"
        });
    }
    let word = first.split_whitespace().next().unwrap_or("");
    if matches!(
        word,
        "OFF" | "COFF" | "NOFF" | "CNOFF" | "STOFF" | "4OFF" | "nOFF"
    ) {
        return Some("OFF");
    }
    None
}

/// The head as text, or None when it is binary: a NUL byte, or more than one in
/// a hundred control characters other than tab, line feed, form feed and carriage
/// return. UTF-16 with a byte order mark is decoded; invalid UTF-8 is replaced.
fn as_text(head: &[u8]) -> Option<Cow<'_, str>> {
    let text = match head {
        [0xFE, 0xFF, rest @ ..] => Cow::Owned(super::obj::utf16_lossy(rest, true)),
        [0xFF, 0xFE, rest @ ..] => Cow::Owned(super::obj::utf16_lossy(rest, false)),
        [0xEF, 0xBB, 0xBF, rest @ ..] => String::from_utf8_lossy(rest),
        _ => String::from_utf8_lossy(head),
    };
    let mut control = 0usize;
    for c in text.chars() {
        match c {
            '\0' => return None,
            '\t' | '\n' | '\r' | '\x0B' | '\x0C' => {}
            c if c.is_control() && (c as u32) < 0x80 => control += 1,
            _ => {}
        }
    }
    (control * 100 <= text.len()).then_some(text)
}

/// The first line that is not blank and not a `#` comment, trimmed; when `whole`
/// is false the text is cut short, and its last (partial) line is not looked at.
fn first_statement(text: &str, whole: bool) -> Option<&str> {
    let complete = if whole {
        text
    } else {
        text.rfind('\n').map_or("", |i| &text[..i])
    };
    complete
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
}

/// True when the line starts with a statement keyword of the OBJ format.
fn is_obj_keyword(line: &str) -> bool {
    const KEYWORDS: &[&str] = &[
        "v",
        "vt",
        "vn",
        "vp",
        "f",
        "fo",
        "l",
        "p",
        "o",
        "g",
        "s",
        "mg",
        "mtllib",
        "usemtl",
        "maplib",
        "usemap",
        "cstype",
        "deg",
        "bmat",
        "step",
        "curv",
        "curv2",
        "surf",
        "parm",
        "trim",
        "hole",
        "scrv",
        "sp",
        "end",
        "con",
        "lod",
        "bevel",
        "c_interp",
        "d_interp",
        "shadow_obj",
        "trace_obj",
        "ctech",
        "stech",
        "call",
        "csh",
    ];
    let word = line.split_whitespace().next().unwrap_or("");
    KEYWORDS.contains(&word)
}

fn read_head(path: &Path) -> Result<(Vec<u8>, u64), Error> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut head = Vec::with_capacity(HEAD.min(8192));
    (&file)
        .take(HEAD as u64)
        .read_to_end(&mut head)
        .map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let len = len.max(head.len() as u64);
    Ok((head, len))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn of(bytes: &[u8], ext: Option<&str>) -> Result<Format, String> {
        classify(bytes, bytes.len() as u64, ext)
    }

    #[test]
    fn supported_formats_are_recognised_from_their_content() {
        assert_eq!(of(b"glTF\x02\0\0\0", None), Ok(Format::Glb));
        assert_eq!(of(b"ply\nformat ascii 1.0\n", None), Ok(Format::Ply));
        assert_eq!(
            of(b"ply\r\nformat ascii 1.0\r\n", Some("obj")),
            Ok(Format::Ply)
        );
        assert_eq!(of(b"  {\"asset\":{}}", None), Ok(Format::Gltf));
        assert_eq!(of(b"\xEF\xBB\xBF{}", None), Ok(Format::Gltf));
        assert_eq!(of(b"solid x\nfacet normal 0 0 1\n", None), Ok(Format::Stl));
        assert_eq!(of(b"SOLID\n\n  EndSolid", None), Ok(Format::Stl));
        let mut bin = b"solid but binary".to_vec();
        bin.resize(80, b' ');
        bin.extend_from_slice(&1u32.to_le_bytes());
        bin.extend_from_slice(&[0; 50]);
        assert_eq!(of(&bin, None), Ok(Format::Stl));
        for obj in [
            "v 0 0 0\nf 1 2 3\n",
            "# comment only\n\n",
            "\n\n",
            "mtllib a.mtl\n",
            "  o thing\n",
            "g\n",
            "usemtl\n",
            "vn 0 0 1\n",
            "s off\n",
        ] {
            assert_eq!(of(obj.as_bytes(), None), Ok(Format::Obj), "{obj:?}");
        }
        let mut utf16 = vec![0xFE, 0xFF];
        for u in "# c\nv 1 2 3\n".encode_utf16() {
            utf16.extend_from_slice(&u.to_be_bytes());
        }
        assert_eq!(of(&utf16, None), Ok(Format::Obj));
    }

    #[test]
    fn the_extension_breaks_ties() {
        assert_eq!(of(b"", Some("obj")), Ok(Format::Obj));
        assert_eq!(of(b"", Some("ply")), Ok(Format::Ply));
        assert_eq!(of(b"", Some("gltf")), Ok(Format::Gltf));
        assert_eq!(of(b"\x01\x02garbage", Some("glb")), Ok(Format::Glb));
        assert_eq!(of(b"\x01\x02garbage", Some("stl")), Ok(Format::Stl));
        assert_eq!(of(b"hello world\n", Some("obj")), Ok(Format::Obj));
        assert_eq!(of(b"plywood\n", Some("ply")), Ok(Format::Ply));
        let e = of(b"\x01\x02\0garbage", Some("obj")).unwrap_err();
        assert!(e.contains("binary data") && e.contains(READS), "{e}");
    }

    #[test]
    fn other_formats_are_refused_by_name() {
        let cases: &[(&[u8], Option<&str>, &str)] = &[
            (b"Kaydara FBX Binary  \0\x1a\0", Some("fbx"), "FBX (binary)"),
            (b"; FBX 7.4.0 project file\n", None, "FBX (ASCII)"),
            (b"#usda 1.0\n", Some("usda"), "USDA"),
            (b"PXR-USDC\0\0", None, "USDC"),
            (b"PK\x03\x04\0\0", Some("usdz"), "USDZ"),
            (b"PK\x03\x04\0\0", None, "ZIP"),
            (b"\x89PNG\r\n\x1a\n\0\0", None, "PNG"),
            (b"\xFF\xD8\xFF\xE0\0\x10JFIF", None, "JPEG"),
            (b"\x1F\x8B\x08\0", Some("gz"), "gzip"),
            (
                b"<?xml version=\"1.0\"?>\n<COLLADA>",
                Some("dae"),
                "COLLADA",
            ),
            (b"<?xml version=\"1.0\"?>\n<root/>", None, "XML"),
            (b"OFF\n3 1 0\n", None, "OFF"),
            (b"MM\x08\0\0\0\0\0", None, "3DS"),
        ];
        for (bytes, ext, name) in cases {
            let e = of(bytes, *ext).unwrap_err();
            assert!(e.contains(name) && e.contains(READS), "{name}: {e}");
        }
        for (bytes, ext) in [
            (&b""[..], None),
            (b"", Some("fbx")),
            (b"\x13\x37\0\xAA\xBB", None),
            (b"hello world\n", None),
            (b"1,2,3\n", Some("csv")),
            (b"# materials\nnewmtl red\nKd 1 0 0\n", Some("mtl")),
        ] {
            let e = of(bytes, ext).unwrap_err();
            assert!(e.contains("not a mesh file") && e.contains(READS), "{e}");
        }
        let e = of(b"\x13\x37\0\xAA", Some("fbx")).unwrap_err();
        assert!(e.contains("FBX (by its extension)"), "{e}");
    }

    #[test]
    fn a_cut_head_ignores_its_partial_last_line() {
        let text = b"# c\nv 1 2 3\nxyz";
        assert_eq!(classify(text, 1 << 20, None), Ok(Format::Obj));
        assert!(classify(b"# c\nxyz", 1 << 20, None).is_ok());
        assert!(classify(b"# c\nxyz", 7, None).is_err());
    }
}
