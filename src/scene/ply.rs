//! PLY (Stanford polygon format) reading: `ascii`, `binary_little_endian` and
//! `binary_big_endian`, written for raypick (no third-party parser).
//!
//! What is read:
//!
//! - The `vertex` element: `x`, `y`, `z` (any scalar type) are the position;
//!   `nx`, `ny`, `nz` become `normal`; the first pair of `s`/`t`, `u`/`v`,
//!   `texture_u`/`texture_v`, `texture_s`/`texture_t` or `texcoord_u`/`texcoord_v`
//!   becomes `texcoord_0`; `red`, `green`, `blue` (and `alpha`; or
//!   `diffuse_red`...) become `color_0`, unsigned integers scaled to 0..1 by their
//!   type's maximum (`uchar` by 255), other types as stored. Every other scalar
//!   property is a one-component attribute named after it (`ply_` is put in front
//!   of names that hit-record fields or standard attributes already use, such as
//!   `t` or `normal`). List properties of vertices are skipped with a warning.
//! - The `face` element: its `vertex_indices` (or `vertex_index`) list, with any
//!   integer count and index types. A polygon becomes `n - 2` triangles through
//!   [`super::triangulate::triangulate`] (the fan for convex polygons, ear clipping
//!   for the others), each with the polygon's index in the face element as
//!   its `face`. Faces of one or two corners are counted as points and lines, and
//!   faces of none are skipped with a warning. MeshLab's per-corner `texcoord`
//!   list (two floats per corner) becomes `texcoord_0` when the vertices have no
//!   texture coordinates; other face properties are skipped with a warning.
//! - Other elements (edges, materials, ...) are skipped with a warning, and so are
//!   `comment` and `obj_info` lines. A file without faces is a point cloud: it
//!   loads with no triangles, its vertices counted as skipped points.
//!
//! The file is one part: mesh 0 (unnamed: PLY does not name meshes), primitive 0,
//! no node, no material.
//!
//! Bad input: reading never panics and never loops without consuming input, and
//! memory stays bounded by the file's size: before anything is allocated, the
//! element counts of the header are checked against what the bytes after the
//! header can hold (a binary entry needs its fixed bytes, an ASCII entry at least
//! one line), and every list length against the bytes left. Errors name the header
//! line, or the element entry with its line (ASCII) or byte offset (binary):
//! `face 17 (line 8190): vertex index 9999 out of range (8171 vertices)`.
//! Non-finite coordinates are not errors: the triangles that use them are
//! degenerate (never hit), with a warning naming the first such vertex.

use super::{Attribute, AttributeKind, Part, SceneBuilder, TriangleSource};
use crate::Error;
use glam::Vec3;
use std::path::Path;

/// Loads a PLY file.
pub fn load(path: &Path) -> Result<SceneBuilder, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse(&bytes).map_err(|m| Error::mesh(path, m))
}

/// True when `head` starts with the PLY magic line (`ply`, then `\n` or `\r\n`).
pub fn has_magic(head: &[u8]) -> bool {
    let Some(rest) = head.strip_prefix(b"ply") else {
        return false;
    };
    let n = rest
        .iter()
        .take_while(|b| matches!(b, b' ' | b'\t'))
        .count();
    matches!(&rest[n..], [b'\n', ..] | [b'\r', b'\n', ..])
}

/// Parses a whole PLY file.
pub fn parse(bytes: &[u8]) -> Result<SceneBuilder, String> {
    if bytes.is_empty() {
        let mut scene = empty_scene();
        scene.warnings.push("the file is empty".into());
        return Ok(scene);
    }
    let header = Header::parse(bytes)?;
    header.check_counts(bytes.len() - header.data)?;
    let mut mesh = Mesh::default();
    match header.encoding {
        Encoding::Ascii => {
            let mut v = Ascii {
                b: bytes,
                pos: header.data,
                line: header.lines,
                cur: 0,
                end: 0,
                extra: 0,
                first_extra: None,
            };
            read_elements(&mut v, &header, &mut mesh)?;
            if let Some(line) = v.first_extra {
                mesh.warnings.push(format!(
                    "{} lines have more values than the header declares (the first: line {line}); the extra values were ignored",
                    v.extra
                ));
            }
            if let Some(line) = v.rest_is_text() {
                mesh.warnings
                    .push(format!("line {line}: text after the last element ignored"));
            }
        }
        Encoding::Binary { big } => {
            let mut v = Binary {
                b: bytes,
                pos: header.data,
                start: header.data,
                big,
            };
            read_elements(&mut v, &header, &mut mesh)?;
            let left = bytes.len() - v.pos;
            if left > 0 {
                mesh.warnings
                    .push(format!("{left} bytes after the last element ignored"));
            }
        }
    }
    let mut warnings = header.warnings;
    warnings.append(&mut mesh.warnings);
    mesh.warnings = warnings;
    Ok(mesh.build())
}

fn empty_scene() -> SceneBuilder {
    let mut scene = SceneBuilder {
        parts: vec![Part::single()],
        ..SceneBuilder::default()
    };
    scene.tables.mesh_names.push(None);
    scene.tables.primitives = 1;
    scene
}

// ---------------------------------------------------------------------------
// Header

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_int(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    fn name(self) -> &'static str {
        match self {
            Scalar::I8 => "char",
            Scalar::U8 => "uchar",
            Scalar::I16 => "short",
            Scalar::U16 => "ushort",
            Scalar::I32 => "int",
            Scalar::U32 => "uint",
            Scalar::F32 => "float",
            Scalar::F64 => "double",
        }
    }

    fn range(self) -> (i64, i64) {
        match self {
            Scalar::I8 => (i8::MIN as i64, i8::MAX as i64),
            Scalar::U8 => (0, u8::MAX as i64),
            Scalar::I16 => (i16::MIN as i64, i16::MAX as i64),
            Scalar::U16 => (0, u16::MAX as i64),
            Scalar::I32 => (i32::MIN as i64, i32::MAX as i64),
            Scalar::U32 => (0, u32::MAX as i64),
            Scalar::F32 | Scalar::F64 => (i64::MIN, i64::MAX),
        }
    }

    /// What a colour channel of this type is divided by to lie in 0..1.
    fn colour_scale(self) -> f32 {
        match self {
            Scalar::U8 => 1.0 / u8::MAX as f32,
            Scalar::U16 => 1.0 / u16::MAX as f32,
            Scalar::U32 => 1.0 / u32::MAX as f32,
            _ => 1.0,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

impl Element {
    fn is(&self, name: &str) -> bool {
        self.name.eq_ignore_ascii_case(name)
    }

    fn property(&self, name: &str) -> Option<usize> {
        self.properties
            .iter()
            .position(|p| p.name.eq_ignore_ascii_case(name))
    }

    /// The fewest bytes one entry takes: binary, its scalars and list counts;
    /// ASCII, a line of one-character values (`2·properties` with the breaks).
    fn min_bytes(&self, encoding: Encoding) -> u64 {
        match encoding {
            Encoding::Ascii => 2 * self.properties.len() as u64,
            Encoding::Binary { .. } => self
                .properties
                .iter()
                .map(|p| match p.kind {
                    Kind::Scalar(t) => t.size() as u64,
                    Kind::List { count, .. } => count.size() as u64,
                })
                .sum(),
        }
    }

    /// Bytes per entry when every property is a scalar.
    fn fixed_size(&self) -> Option<usize> {
        self.properties
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(t) => Some(t.size()),
                Kind::List { .. } => None,
            })
            .sum()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Binary { big: bool },
}

#[derive(Debug)]
struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    /// Byte offset of the data after `end_header`.
    data: usize,
    /// Lines of the header (the data's first line is `lines + 1`).
    lines: usize,
    warnings: Vec<String>,
}

impl Header {
    fn parse(bytes: &[u8]) -> Result<Header, String> {
        let mut pos = 0usize;
        let mut line_no = 0usize;
        let mut encoding = None;
        let mut elements: Vec<Element> = Vec::new();
        let mut warnings = Vec::new();
        loop {
            if pos >= bytes.len() {
                return Err(if line_no == 0 {
                    "not a PLY file: it does not start with the line \"ply\"".into()
                } else {
                    format!(
                        "the file ends in the header (after {line_no} lines): no end_header line"
                    )
                });
            }
            let end = memchr::memchr(b'\n', &bytes[pos..]).map_or(bytes.len(), |i| pos + i);
            let raw = &bytes[pos..end];
            pos = (end + 1).min(bytes.len());
            line_no += 1;
            let first_word = raw
                .split(|b| b.is_ascii_whitespace())
                .find(|w| !w.is_empty())
                .unwrap_or(b"");
            if line_no == 1 {
                if first_word != b"ply" || raw.trim_ascii() != b"ply" {
                    return Err("not a PLY file: it does not start with the line \"ply\"".into());
                }
                continue;
            }
            if first_word == b"comment" || first_word == b"obj_info" {
                continue;
            }
            let at = |m: String| format!("header line {line_no}: {m}");
            let Ok(line) = std::str::from_utf8(raw) else {
                return Err(at("not text (is the header cut short?)".into()));
            };
            let words: Vec<&str> = line.split_ascii_whitespace().collect();
            match words.as_slice() {
                [] => {}
                ["end_header"] => break,
                ["format", kind, version] => {
                    if encoding.is_some() {
                        return Err(at("a second format line".into()));
                    }
                    encoding = Some(match *kind {
                        "ascii" => Encoding::Ascii,
                        "binary_little_endian" => Encoding::Binary { big: false },
                        "binary_big_endian" => Encoding::Binary { big: true },
                        other => {
                            return Err(at(format!(
                                "unknown format {other:?} (ascii, binary_little_endian or binary_big_endian)"
                            )));
                        }
                    });
                    if *version != "1.0" {
                        warnings.push(format!(
                            "header line {line_no}: format version {version} read as 1.0"
                        ));
                    }
                }
                ["format", ..] => {
                    return Err(at(
                        "expected \"format <ascii|binary_little_endian|binary_big_endian> 1.0\""
                            .into(),
                    ));
                }
                ["element", name, count] => {
                    let count: u64 = count.parse().map_err(|_| {
                        at(format!(
                            "element {name}: {count:?} is not a count of entries"
                        ))
                    })?;
                    if elements.iter().any(|e| e.name == *name) {
                        return Err(at(format!("a second element {name}")));
                    }
                    elements.push(Element {
                        name: name.to_string(),
                        count,
                        properties: Vec::new(),
                    });
                }
                ["element", ..] => return Err(at("expected \"element <name> <count>\"".into())),
                ["property", rest @ ..] => {
                    let Some(element) = elements.last_mut() else {
                        return Err(at("a property before any element".into()));
                    };
                    let scalar = |s: &str| {
                        Scalar::parse(s).ok_or_else(|| at(format!("unknown property type {s:?}")))
                    };
                    let (kind, name) = match rest {
                        ["list", count, item, name] => {
                            let count = scalar(count)?;
                            if !count.is_int() {
                                return Err(at(format!(
                                    "the count type of list {name} is {}, not an integer type",
                                    count.name()
                                )));
                            }
                            (
                                Kind::List {
                                    count,
                                    item: scalar(item)?,
                                },
                                *name,
                            )
                        }
                        ["list", ..] => {
                            return Err(at(
                                "expected \"property list <count type> <item type> <name>\"".into(),
                            ));
                        }
                        [t, name] => (Kind::Scalar(scalar(t)?), *name),
                        _ => return Err(at("expected \"property <type> <name>\"".into())),
                    };
                    if element.properties.iter().any(|p| p.name == name) {
                        return Err(at(format!(
                            "property {name} declared twice in element {}",
                            element.name
                        )));
                    }
                    element.properties.push(Property {
                        name: name.to_string(),
                        kind,
                    });
                }
                [other, ..] => {
                    let other: String = other.chars().take(40).collect();
                    return Err(at(format!("unknown header keyword {other:?}")));
                }
            }
        }
        let Some(encoding) = encoding else {
            return Err("the header has no format line".into());
        };
        Ok(Header {
            encoding,
            elements,
            data: pos,
            lines: line_no,
            warnings,
        })
    }

    /// Refuses element counts the `body` bytes after the header cannot hold, before
    /// anything is allocated for them.
    fn check_counts(&self, body: usize) -> Result<(), String> {
        let mut left = body as u128 + u128::from(self.encoding == Encoding::Ascii);
        for e in &self.elements {
            let min = e.min_bytes(self.encoding) as u128;
            let need = e.count as u128 * min;
            if need > left {
                let each = match self.encoding {
                    Encoding::Ascii => {
                        format!("each at least a line of {} values", e.properties.len())
                    }
                    Encoding::Binary { .. } => format!("at least {min} bytes each"),
                };
                return Err(format!(
                    "element {}: the header declares {} entries ({each}), but only {body} bytes follow the header",
                    e.name, e.count
                ));
            }
            left -= need;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Values: the ASCII and binary readers behind one interface

/// Why reading a value stopped.
enum Stop {
    /// The file ended before the entry began (ASCII) or inside it (binary).
    End,
    Bad(String),
}

trait Values {
    /// Starts the next entry (ASCII: its line).
    fn start(&mut self) -> Result<(), Stop>;
    fn float(&mut self, t: Scalar) -> Result<f32, Stop>;
    fn int(&mut self, t: Scalar) -> Result<i64, Stop>;
    fn skip(&mut self, t: Scalar) -> Result<(), Stop>;
    /// Reads a list's length and checks that its `item`s can be in the file.
    fn list_len(&mut self, count: Scalar, item: Scalar) -> Result<usize, Stop>;
    /// Ends the entry (ASCII: values left on its line are counted and ignored).
    fn finish(&mut self) -> Result<(), Stop>;
    /// Where the current entry is, for messages (`line 17`, `byte 300`).
    fn location(&self) -> String;
    /// Bytes not read yet.
    fn left(&self) -> usize;
    /// Skips `n` entries of an element whose entries are `fixed` bytes long, or
    /// returns false when it cannot skip them wholesale.
    fn skip_fixed(&mut self, n: u64, fixed: Option<usize>) -> Result<bool, Stop>;
}

struct Ascii<'a> {
    b: &'a [u8],
    /// Start of the next line.
    pos: usize,
    /// Number of the current line.
    line: usize,
    /// The unread part of the current line, `b[cur..end]`.
    cur: usize,
    end: usize,
    /// Lines with more values than the header declares (ignored), and the first.
    extra: usize,
    first_extra: Option<usize>,
}

impl<'a> Ascii<'a> {
    fn token(&mut self) -> Option<&'a [u8]> {
        let b = self.b;
        while self.cur < self.end && b[self.cur].is_ascii_whitespace() {
            self.cur += 1;
        }
        if self.cur == self.end {
            return None;
        }
        let s = self.cur;
        while self.cur < self.end && !b[self.cur].is_ascii_whitespace() {
            self.cur += 1;
        }
        Some(&b[s..self.cur])
    }

    fn text(&mut self) -> Result<&'a str, Stop> {
        let t = self.token().ok_or_else(|| {
            Stop::Bad("the line has fewer values than the header declares".into())
        })?;
        std::str::from_utf8(t).map_err(|_| Stop::Bad(format!("{:?} is not a number", lossy(t))))
    }

    /// The line of the first non-blank text after the current position, if any.
    fn rest_is_text(&self) -> Option<usize> {
        let mut line = self.line;
        for &c in &self.b[self.pos.min(self.b.len())..] {
            if c == b'\n' {
                line += 1;
            } else if !c.is_ascii_whitespace() {
                return Some(line + 1);
            }
        }
        None
    }
}

fn lossy(t: &[u8]) -> String {
    String::from_utf8_lossy(&t[..t.len().min(40)]).into_owned()
}

fn parse_int(s: &str, t: Scalar) -> Result<i64, Stop> {
    let v = match s.parse::<i64>() {
        Ok(v) => v,
        Err(_) => match s.parse::<f64>() {
            Ok(f) if f.fract() == 0.0 && f.abs() < 9.0e18 => f as i64,
            _ => {
                return Err(Stop::Bad(format!(
                    "{s:?} is not a number of type {}",
                    t.name()
                )));
            }
        },
    };
    let (lo, hi) = t.range();
    if v < lo || v > hi {
        return Err(Stop::Bad(format!("{v} does not fit in type {}", t.name())));
    }
    Ok(v)
}

impl Values for Ascii<'_> {
    fn start(&mut self) -> Result<(), Stop> {
        loop {
            if self.pos >= self.b.len() {
                return Err(Stop::End);
            }
            let end =
                memchr::memchr(b'\n', &self.b[self.pos..]).map_or(self.b.len(), |i| self.pos + i);
            self.cur = self.pos;
            self.end = end;
            self.pos = end + 1;
            self.line += 1;
            if self.b[self.cur..end]
                .iter()
                .any(|c| !c.is_ascii_whitespace())
            {
                return Ok(());
            }
        }
    }

    fn float(&mut self, t: Scalar) -> Result<f32, Stop> {
        let s = self.text()?;
        let v = match t {
            Scalar::F32 => s.parse::<f32>().ok(),
            Scalar::F64 => s.parse::<f64>().ok().map(|v| v as f32),
            _ => return parse_int(s, t).map(|v| v as f32),
        };
        v.ok_or_else(|| Stop::Bad(format!("{:?} is not a number", lossy(s.as_bytes()))))
    }

    fn int(&mut self, t: Scalar) -> Result<i64, Stop> {
        let s = self.text()?;
        parse_int(s, t)
    }

    fn skip(&mut self, _t: Scalar) -> Result<(), Stop> {
        self.text().map(|_| ())
    }

    fn list_len(&mut self, count: Scalar, _item: Scalar) -> Result<usize, Stop> {
        let n = self.int(count)?;
        if n < 0 {
            return Err(Stop::Bad(format!("a list of {n} values")));
        }
        // Each value takes at least two bytes of what is left of the line.
        if n as u64 > (self.end - self.cur) as u64 / 2 + 1 {
            return Err(Stop::Bad(format!(
                "a list of {n} values, but the line has only {} bytes left",
                self.end - self.cur
            )));
        }
        Ok(n as usize)
    }

    fn finish(&mut self) -> Result<(), Stop> {
        if self.token().is_some() {
            self.extra += 1;
            self.first_extra.get_or_insert(self.line);
        }
        Ok(())
    }

    fn location(&self) -> String {
        format!("line {}", self.line)
    }

    fn skip_fixed(&mut self, _n: u64, _fixed: Option<usize>) -> Result<bool, Stop> {
        Ok(false)
    }

    fn left(&self) -> usize {
        self.b.len().saturating_sub(self.pos) + (self.end - self.cur)
    }
}

struct Binary<'a> {
    b: &'a [u8],
    pos: usize,
    /// Where the current entry starts.
    start: usize,
    big: bool,
}

impl<'a> Binary<'a> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], Stop> {
        let s = self.b.get(self.pos..self.pos + N).ok_or(Stop::End)?;
        self.pos += N;
        Ok(s.try_into().expect("N bytes"))
    }

    fn raw(&mut self, t: Scalar) -> Result<Raw, Stop> {
        macro_rules! read {
            ($ty:ty, $n:literal) => {{
                let b = self.take::<$n>()?;
                if self.big {
                    <$ty>::from_be_bytes(b)
                } else {
                    <$ty>::from_le_bytes(b)
                }
            }};
        }
        Ok(match t {
            Scalar::I8 => Raw::Int(read!(i8, 1) as i64),
            Scalar::U8 => Raw::Int(read!(u8, 1) as i64),
            Scalar::I16 => Raw::Int(read!(i16, 2) as i64),
            Scalar::U16 => Raw::Int(read!(u16, 2) as i64),
            Scalar::I32 => Raw::Int(read!(i32, 4) as i64),
            Scalar::U32 => Raw::Int(read!(u32, 4) as i64),
            Scalar::F32 => Raw::Float(read!(f32, 4)),
            Scalar::F64 => Raw::Float(read!(f64, 8) as f32),
        })
    }
}

enum Raw {
    Int(i64),
    Float(f32),
}

impl Values for Binary<'_> {
    fn start(&mut self) -> Result<(), Stop> {
        self.start = self.pos;
        if self.pos == self.b.len() {
            return Err(Stop::End);
        }
        Ok(())
    }

    fn float(&mut self, t: Scalar) -> Result<f32, Stop> {
        Ok(match self.raw(t)? {
            Raw::Int(v) => v as f32,
            Raw::Float(v) => v,
        })
    }

    fn int(&mut self, t: Scalar) -> Result<i64, Stop> {
        match self.raw(t)? {
            Raw::Int(v) => Ok(v),
            Raw::Float(_) => Err(Stop::Bad(format!("{} is not an integer type", t.name()))),
        }
    }

    fn skip(&mut self, t: Scalar) -> Result<(), Stop> {
        if self.b.len() - self.pos < t.size() {
            return Err(Stop::End);
        }
        self.pos += t.size();
        Ok(())
    }

    fn list_len(&mut self, count: Scalar, item: Scalar) -> Result<usize, Stop> {
        let n = self.int(count)?;
        if n < 0 {
            return Err(Stop::Bad(format!("a list of {n} values")));
        }
        let left = self.b.len() - self.pos;
        let need = n as u64 * item.size() as u64;
        if need > left as u64 {
            return Err(Stop::Bad(format!(
                "the file ends inside the list: {n} values of {} bytes need {need} bytes, {left} are left",
                item.size()
            )));
        }
        Ok(n as usize)
    }

    fn finish(&mut self) -> Result<(), Stop> {
        Ok(())
    }

    fn location(&self) -> String {
        format!("byte {}", self.start)
    }

    fn left(&self) -> usize {
        self.b.len() - self.pos
    }

    fn skip_fixed(&mut self, n: u64, fixed: Option<usize>) -> Result<bool, Stop> {
        let Some(size) = fixed else {
            return Ok(false);
        };
        let bytes = n as u128 * size as u128;
        if bytes > (self.b.len() - self.pos) as u128 {
            return Err(Stop::End);
        }
        self.pos += bytes as usize;
        Ok(true)
    }
}

// ---------------------------------------------------------------------------
// Elements

/// What the file holds, as read.
#[derive(Default)]
struct Mesh {
    positions: Vec<Vec3>,
    /// Declared number of vertices (what face indices are checked against).
    vertex_count: u64,
    has_vertices: bool,
    /// Per-vertex streams: (attribute, source).
    streams: Vec<Attribute>,
    /// Polygon corners (vertex indices), all faces one after the other.
    corners: Vec<u32>,
    /// Corners per face.
    arity: Vec<u32>,
    /// Per-corner texture coordinates from the face element, when used: two per
    /// corner, aligned with `corners`, and whether each face has them.
    face_tex: Option<(Vec<f32>, Vec<bool>)>,
    has_faces: bool,
    warnings: Vec<String>,
}

/// Where a vertex property goes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Slot {
    Skip,
    Position(usize),
    /// Component `k` of stream `s`, multiplied by `scale`.
    Stream {
        s: usize,
        k: usize,
        scale: f32,
    },
}

/// Hit-record fields and standard attribute names a PLY property may not take.
const RESERVED: &[&str] = &[
    "ray",
    "id",
    "pixel",
    "hit",
    "hit_index",
    "t",
    "position",
    "u",
    "v",
    "triangle",
    "face",
    "mesh",
    "mesh_name",
    "primitive",
    "node",
    "node_name",
    "instance",
    "material",
    "front_facing",
    "geometric_normal",
    "count",
    "error",
    "file",
    "normal",
    "tangent",
];

fn is_reserved(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    let numbered = |prefix: &str| {
        lower
            .strip_prefix(prefix)
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    RESERVED.contains(&lower.as_str())
        || numbered("texcoord_")
        || numbered("color_")
        || numbered("joints_")
        || numbered("weights_")
}

/// Texture coordinate property pairs, in order of preference.
const TEXCOORD_PAIRS: &[(&str, &str)] = &[
    ("s", "t"),
    ("u", "v"),
    ("texture_u", "texture_v"),
    ("texture_s", "texture_t"),
    ("texcoord_u", "texcoord_v"),
];

/// A scalar property of `el` by name (any case), with its index and type.
fn scalar_at(el: &Element, name: &str) -> Option<(usize, Scalar)> {
    let i = el.property(name)?;
    match el.properties[i].kind {
        Kind::Scalar(t) => Some((i, t)),
        Kind::List { .. } => None,
    }
}

/// Vertex properties mapped to positions and attribute streams, as they are found.
struct Plan {
    slots: Vec<Slot>,
    streams: Vec<Attribute>,
}

impl Plan {
    /// Makes attribute `attr` of the scalar properties `names` when all of them are
    /// there and none is taken; colours are scaled by their type.
    fn group(
        &mut self,
        el: &Element,
        names: &[&str],
        attr: &str,
        kind: AttributeKind,
        colour: bool,
    ) -> bool {
        let found: Option<Vec<(usize, Scalar)>> = names.iter().map(|n| scalar_at(el, n)).collect();
        let Some(found) = found else { return false };
        if found.iter().any(|(i, _)| self.slots[*i] != Slot::Skip) {
            return false;
        }
        let s = self.streams.len();
        self.streams.push(Attribute::new(attr, kind, found.len()));
        for (k, (i, t)) in found.into_iter().enumerate() {
            let scale = if colour { t.colour_scale() } else { 1.0 };
            self.slots[i] = Slot::Stream { s, k, scale };
        }
        true
    }
}

/// Maps the vertex element's properties to positions and attribute streams.
fn vertex_plan(
    el: &Element,
    warnings: &mut Vec<String>,
) -> Result<(Vec<Slot>, Vec<Attribute>), String> {
    let mut plan = Plan {
        slots: vec![Slot::Skip; el.properties.len()],
        streams: Vec::new(),
    };
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        match scalar_at(el, axis) {
            Some((i, _)) => plan.slots[i] = Slot::Position(k),
            None if el.count == 0 => {}
            None => {
                return Err(format!(
                    "element {}: no scalar property {axis} (vertex positions need x, y and z)",
                    el.name
                ));
            }
        }
    }
    let generic = AttributeKind::Generic;
    plan.group(
        el,
        &["nx", "ny", "nz"],
        "normal",
        AttributeKind::Normal,
        false,
    );
    for (a, b) in TEXCOORD_PAIRS {
        if plan.group(el, &[a, b], "texcoord_0", generic, false) {
            break;
        }
    }
    for [r, g, b, a] in [
        ["red", "green", "blue", "alpha"],
        [
            "diffuse_red",
            "diffuse_green",
            "diffuse_blue",
            "diffuse_alpha",
        ],
    ] {
        if plan.group(el, &[r, g, b, a], "color_0", generic, true)
            || plan.group(el, &[r, g, b], "color_0", generic, true)
        {
            break;
        }
    }
    let Plan {
        mut slots,
        mut streams,
    } = plan;
    let mut lists = Vec::new();
    let mut used: Vec<String> = streams.iter().map(|a| a.name.clone()).collect();
    for (i, p) in el.properties.iter().enumerate() {
        if slots[i] != Slot::Skip {
            continue;
        }
        if let Kind::List { .. } = p.kind {
            lists.push(p.name.clone());
            continue;
        }
        let mut name = p.name.clone();
        if is_reserved(&name) {
            let renamed = format!("ply_{name}");
            warnings.push(format!(
                "vertex property {name} is reported as attribute {renamed} ({name} names a hit-record field or a standard attribute)"
            ));
            name = renamed;
        }
        if used.iter().any(|u| u.eq_ignore_ascii_case(&name)) {
            warnings.push(format!(
                "vertex property {} ignored: attribute {name} exists already",
                p.name
            ));
            continue;
        }
        used.push(name.clone());
        let s = streams.len();
        streams.push(Attribute::new(&name, AttributeKind::Generic, 1));
        slots[i] = Slot::Stream {
            s,
            k: 0,
            scale: 1.0,
        };
    }
    if !lists.is_empty() {
        warnings.push(format!(
            "vertex list properties ignored: {}",
            lists.join(", ")
        ));
    }
    Ok((slots, streams))
}

/// Where reading stopped: before an entry began, or inside it.
#[derive(Clone, Copy)]
enum At {
    Before,
    Inside,
}

fn fail<V: Values>(v: &V, el: &Element, i: u64, stop: Stop, at: At) -> String {
    match (stop, at) {
        (Stop::End, At::Before) => format!(
            "{} {i}: the file ends after {i} of the {} entries the header declares",
            el.name, el.count
        ),
        (Stop::End, At::Inside) => format!(
            "{} {i} ({}): the file ends inside this entry",
            el.name,
            v.location()
        ),
        (Stop::Bad(m), _) => format!("{} {i} ({}): {m}", el.name, v.location()),
    }
}

/// `Stop::Bad` with the property's name in front.
fn in_property(name: &str) -> impl Fn(Stop) -> Stop + '_ {
    move |s| match s {
        Stop::Bad(m) => Stop::Bad(format!("property {name}: {m}")),
        end => end,
    }
}

fn read_elements<V: Values>(v: &mut V, header: &Header, mesh: &mut Mesh) -> Result<(), String> {
    if let Some(vertex) = header.elements.iter().find(|e| e.is("vertex")) {
        if vertex.count >= u32::MAX as u64 {
            return Err(format!(
                "element {}: {} vertices, more than raypick reads (2^32 - 1)",
                vertex.name, vertex.count
            ));
        }
        mesh.vertex_count = vertex.count;
    }
    for el in &header.elements {
        if el.is("vertex") {
            read_vertices(v, el, mesh)?;
        } else if el.is("face") {
            read_faces(v, el, mesh)?;
        } else {
            skip_element(v, el)?;
            if el.count > 0 {
                mesh.warnings.push(format!(
                    "element {} ({} entries) ignored: raypick reads vertex and face",
                    el.name, el.count
                ));
            }
        }
    }
    Ok(())
}

fn skip_element<V: Values>(v: &mut V, el: &Element) -> Result<(), String> {
    if el.properties.is_empty() {
        return Ok(());
    }
    match v.skip_fixed(el.count, el.fixed_size()) {
        Ok(true) => return Ok(()),
        Ok(false) => {}
        Err(_) => {
            return Err(format!(
                "element {}: the file ends inside its {} entries",
                el.name, el.count
            ));
        }
    }
    for i in 0..el.count {
        v.start().map_err(|s| fail(v, el, i, s, At::Before))?;
        for p in &el.properties {
            let r = match p.kind {
                Kind::Scalar(t) => v.skip(t),
                Kind::List { count, item } => v
                    .list_len(count, item)
                    .and_then(|n| (0..n).try_for_each(|_| v.skip(item))),
            };
            r.map_err(in_property(&p.name))
                .map_err(|s| fail(v, el, i, s, At::Inside))?;
        }
        v.finish().map_err(|s| fail(v, el, i, s, At::Inside))?;
    }
    Ok(())
}

fn read_vertices<V: Values>(v: &mut V, el: &Element, mesh: &mut Mesh) -> Result<(), String> {
    let (slots, mut streams) = vertex_plan(el, &mut mesh.warnings)?;
    let n = el.count as usize;
    mesh.has_vertices = true;
    // check_counts bounded n by the file's size.
    mesh.positions.reserve(n);
    for s in &mut streams {
        s.values.reserve(n * s.components);
    }
    let mut rows = vec![[0f32; 4]; streams.len()];
    let mut first_bad: Option<(u64, f32)> = None;
    let mut bad = 0usize;
    for i in 0..el.count {
        v.start().map_err(|s| fail(v, el, i, s, At::Before))?;
        let mut p = [0f32; 3];
        for (prop, slot) in el.properties.iter().zip(&slots) {
            let r = match (prop.kind, *slot) {
                (Kind::Scalar(t), Slot::Position(k)) => v.float(t).map(|x| p[k] = x),
                (Kind::Scalar(t), Slot::Stream { s, k, scale }) => {
                    v.float(t).map(|x| rows[s][k] = x * scale)
                }
                (Kind::Scalar(t), Slot::Skip) => v.skip(t),
                (Kind::List { count, item }, _) => v
                    .list_len(count, item)
                    .and_then(|n| (0..n).try_for_each(|_| v.skip(item))),
            };
            r.map_err(in_property(&prop.name))
                .map_err(|s| fail(v, el, i, s, At::Inside))?;
        }
        v.finish().map_err(|s| fail(v, el, i, s, At::Inside))?;
        for (a, row) in streams.iter_mut().zip(&rows) {
            a.values.extend_from_slice(&row[..a.components]);
        }
        if let Some(&x) = p.iter().find(|x| !x.is_finite()) {
            bad += 1;
            first_bad.get_or_insert((i, x));
        }
        mesh.positions.push(Vec3::from(p));
    }
    if let Some((i, x)) = first_bad {
        mesh.warnings.push(format!(
            "{} {i} has a non-finite coordinate ({x}); triangles that use it are degenerate ({bad} such vertices in all)",
            el.name
        ));
    }
    mesh.streams = streams;
    Ok(())
}

/// Where a face property goes.
#[derive(Clone, Copy, PartialEq)]
enum FaceSlot {
    Skip,
    Indices,
    Texcoord,
}

fn read_faces<V: Values>(v: &mut V, el: &Element, mesh: &mut Mesh) -> Result<(), String> {
    let mut slots = vec![FaceSlot::Skip; el.properties.len()];
    let indices = el
        .property("vertex_indices")
        .or_else(|| el.property("vertex_index"));
    match indices.map(|i| (i, el.properties[i].kind)) {
        Some((i, Kind::List { item, .. })) if item.is_int() => slots[i] = FaceSlot::Indices,
        Some((i, Kind::List { item, .. })) => {
            return Err(format!(
                "element {}: {} is a list of {}, but vertex indices must be integers",
                el.name,
                el.properties[i].name,
                item.name()
            ));
        }
        Some((i, Kind::Scalar(_))) => {
            return Err(format!(
                "element {}: {} is a single value, not a list of vertex indices",
                el.name, el.properties[i].name
            ));
        }
        None if el.count == 0 => {}
        None => {
            return Err(format!("element {}: no vertex_indices list", el.name));
        }
    }
    if let Some(i) = el.property("texcoord")
        && matches!(el.properties[i].kind, Kind::List { .. })
    {
        slots[i] = FaceSlot::Texcoord;
    }
    let vertex_tex = mesh.streams.iter().any(|a| a.name == "texcoord_0");
    let use_tex = slots.contains(&FaceSlot::Texcoord) && !vertex_tex;
    let ignored: Vec<&str> = el
        .properties
        .iter()
        .zip(&slots)
        .filter(|(_, s)| **s == FaceSlot::Skip || (**s == FaceSlot::Texcoord && !use_tex))
        .map(|(p, _)| p.name.as_str())
        .collect();
    if !ignored.is_empty() && el.count > 0 {
        mesh.warnings.push(format!(
            "face properties ignored: {}{}",
            ignored.join(", "),
            if slots.contains(&FaceSlot::Texcoord) && !use_tex {
                " (the vertices have texture coordinates)"
            } else {
                ""
            }
        ));
    }
    if el.count >= u32::MAX as u64 {
        return Err(format!(
            "element {}: {} faces, more than raypick reads (2^32 - 1)",
            el.name, el.count
        ));
    }
    mesh.has_faces = true;
    mesh.arity.reserve(el.count as usize);
    mesh.corners
        .reserve((3 * el.count as usize).min(v.left() / 2));
    let nverts = mesh.vertex_count;
    let mut tex_values: Vec<f32> = Vec::new();
    let mut tex_ok: Vec<bool> = Vec::new();
    let mut scratch: Vec<f32> = Vec::new();
    let mut tex_mismatch = 0usize;
    for i in 0..el.count {
        v.start().map_err(|s| fail(v, el, i, s, At::Before))?;
        let before = mesh.corners.len();
        scratch.clear();
        for (prop, slot) in el.properties.iter().zip(&slots) {
            let r = match (prop.kind, *slot) {
                (Kind::List { count, item }, FaceSlot::Indices) => {
                    v.list_len(count, item).and_then(|n| {
                        for _ in 0..n {
                            let ix = v.int(item)?;
                            if ix < 0 || ix as u64 >= nverts {
                                return Err(Stop::Bad(format!(
                                    "vertex index {ix} out of range ({nverts} vertices)"
                                )));
                            }
                            mesh.corners.push(ix as u32);
                        }
                        Ok(())
                    })
                }
                (Kind::List { count, item }, FaceSlot::Texcoord) if use_tex => {
                    v.list_len(count, item).and_then(|n| {
                        for _ in 0..n {
                            scratch.push(v.float(item)?);
                        }
                        Ok(())
                    })
                }
                (Kind::Scalar(t), _) => v.skip(t),
                (Kind::List { count, item }, _) => v
                    .list_len(count, item)
                    .and_then(|n| (0..n).try_for_each(|_| v.skip(item))),
            };
            r.map_err(in_property(&prop.name))
                .map_err(|s| fail(v, el, i, s, At::Inside))?;
        }
        v.finish().map_err(|s| fail(v, el, i, s, At::Inside))?;
        let n = mesh.corners.len() - before;
        if mesh.corners.len() >= u32::MAX as usize {
            return Err(format!(
                "{} {i} ({}): more than 2^32 - 1 polygon corners in all",
                el.name,
                v.location()
            ));
        }
        mesh.arity.push(n as u32);
        if use_tex {
            let ok = scratch.len() == 2 * n;
            if ok {
                tex_values.extend_from_slice(&scratch);
            } else {
                tex_values.resize(tex_values.len() + 2 * n, 0.0);
                if n > 0 {
                    tex_mismatch += 1;
                }
            }
            tex_ok.push(ok);
        }
    }
    if tex_mismatch > 0 {
        mesh.warnings.push(format!(
            "{tex_mismatch} faces have a texcoord list that is not two values per corner: no texcoord_0 for them"
        ));
    }
    if use_tex {
        mesh.face_tex = Some((tex_values, tex_ok));
    }
    Ok(())
}

impl Mesh {
    /// Triangulates the faces into a scene of one part.
    fn build(self) -> SceneBuilder {
        let mut scene = empty_scene();
        scene.warnings = self.warnings;
        scene.tables.vertices = self.positions.len();
        if !self.has_faces || self.arity.is_empty() {
            if !self.positions.is_empty() {
                scene.skipped.points = self.positions.len();
                scene.warnings.push(format!(
                    "no faces: the {} vertices are a point cloud, which rays cannot hit",
                    self.positions.len()
                ));
            }
            return scene;
        }
        let positions = self.positions;
        let mut streams = self.streams;
        let mut face_tex = self.face_tex.map(|(values, ok)| {
            let mut a = Attribute::new("texcoord_0", AttributeKind::Generic, 2);
            a.values = values;
            (a, ok)
        });
        let triangles_estimate: usize = self
            .arity
            .iter()
            .map(|&n| (n as usize).saturating_sub(2))
            .sum();
        scene.triangles.reserve(triangles_estimate);
        scene.sources.reserve(triangles_estimate);
        for s in &mut streams {
            s.corners.reserve(triangles_estimate);
        }
        let mut points = Vec::new();
        let mut local = Vec::new();
        let mut start = 0usize;
        let mut empty = 0usize;
        for (face, &n) in self.arity.iter().enumerate() {
            let n = n as usize;
            let corners = &self.corners[start..start + n];
            match n {
                0 => empty += 1,
                1 => scene.skipped.points += 1,
                2 => scene.skipped.lines += 1,
                _ => {
                    points.clear();
                    points.extend(corners.iter().map(|&c| positions[c as usize]));
                    local.clear();
                    super::triangulate::triangulate(&points, &mut local);
                    for &[a, b, c] in &local {
                        scene.triangles.push([points[a], points[b], points[c]]);
                        scene.sources.push(TriangleSource {
                            part: 0,
                            face: face as u32,
                        });
                        let vc = [corners[a], corners[b], corners[c]];
                        for s in &mut streams {
                            s.corners.push(vc);
                        }
                        if let Some((t, ok)) = &mut face_tex {
                            t.corners.push(if ok[face] {
                                [a, b, c].map(|k| (start + k) as u32)
                            } else {
                                [super::NONE; 3]
                            });
                        }
                    }
                }
            }
            start += n;
        }
        if empty > 0 {
            scene
                .warnings
                .push(format!("{empty} faces without corners skipped"));
        }
        let mut attributes = Vec::new();
        // normal, texcoord_0, color_0 first, then the file's own properties.
        let rank = |a: &Attribute| match a.name.as_str() {
            "normal" => 0,
            "texcoord_0" => 1,
            "color_0" => 2,
            _ => 3,
        };
        if let Some((t, _)) = face_tex {
            streams.push(t);
        }
        streams.sort_by_key(rank);
        attributes.extend(streams);
        scene.attributes = attributes;
        scene
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(text: &[u8]) -> SceneBuilder {
        parse(text).unwrap_or_else(|e| panic!("{e}"))
    }

    fn err(text: &[u8]) -> String {
        match parse(text) {
            Ok(_) => panic!("loaded: {}", String::from_utf8_lossy(text)),
            Err(e) => e,
        }
    }

    const QUAD: &str = "ply\nformat ascii 1.0\ncomment hi\nobj_info x\nelement vertex 4\n\
        property float x\nproperty float y\nproperty float z\n\
        property float nx\nproperty float ny\nproperty float nz\n\
        property float u\nproperty float v\n\
        property uchar red\nproperty uchar green\nproperty uchar blue\n\
        property float quality\nproperty float t\n\
        element face 1\nproperty list uchar int vertex_indices\nend_header\n\
        0 0 0 0 0 1 0 0 255 0 0 1 5\n1 0 0 0 0 1 1 0 0 255 0 2 6\n\
        1 1 0 0 0 1 1 1 0 0 255 3 7\n0 1 0 0 0 1 0 1 255 255 255 4 8\n4 0 1 2 3\n";

    /// The same quad as binary, little- or big-endian, with other integer types.
    fn binary_quad(big: bool) -> Vec<u8> {
        let mut b = format!(
            "ply\nformat binary_{}_endian 1.0\nelement vertex 4\nproperty double x\n\
             property float y\nproperty int z\nproperty ushort red\nproperty ushort green\n\
             property ushort blue\nelement edge 2\nproperty int vertex1\nproperty int vertex2\n\
             element face 1\nproperty list uint ushort vertex_index\nend_header\n",
            if big { "big" } else { "little" }
        )
        .into_bytes();
        macro_rules! put {
            ($v:expr) => {
                if big {
                    b.extend_from_slice(&$v.to_be_bytes())
                } else {
                    b.extend_from_slice(&$v.to_le_bytes())
                }
            };
        }
        for (x, y, c) in [
            (0.0f64, 0.0f32, 65535u16),
            (1.0, 0.0, 0),
            (1.0, 1.0, 0),
            (0.0, 1.0, 65535),
        ] {
            put!(x);
            put!(y);
            put!(0i32);
            put!(c);
            put!(0u16);
            put!(c);
        }
        for e in [0i32, 1, 1, 2] {
            put!(e);
        }
        put!(4u32);
        for i in [0u16, 1, 2, 3] {
            put!(i);
        }
        b
    }

    #[test]
    fn ascii_quad_with_every_kind_of_attribute() {
        let s = ok(QUAD.as_bytes());
        assert_eq!(s.triangles.len(), 2);
        assert_eq!(
            s.triangles[0],
            [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)]
        );
        assert_eq!(
            s.triangles[1],
            [Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]
        );
        assert_eq!(
            s.sources,
            vec![
                TriangleSource { part: 0, face: 0 },
                TriangleSource { part: 0, face: 0 }
            ]
        );
        let names: Vec<&str> = s.attributes.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(
            names,
            ["normal", "texcoord_0", "color_0", "quality", "ply_t"]
        );
        let colour = &s.attributes[2];
        assert_eq!(colour.components, 3);
        assert_eq!(colour.value(3), &[1.0, 1.0, 1.0]);
        assert_eq!(colour.value(0), &[1.0, 0.0, 0.0]);
        assert_eq!(s.attributes[1].value(2), &[1.0, 1.0]);
        assert_eq!(s.attributes[3].value(1), &[2.0]);
        assert_eq!(s.attributes[0].corners, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(s.tables.vertices, 4);
        assert_eq!(s.tables.mesh_names, vec![None]);
        assert!(
            s.warnings.iter().any(|w| w.contains("ply_t")),
            "{:?}",
            s.warnings
        );
        s.finish().unwrap();
    }

    #[test]
    fn binary_little_and_big_endian_agree() {
        for big in [false, true] {
            let s = ok(&binary_quad(big));
            assert_eq!(s.triangles.len(), 2, "big {big}");
            assert_eq!(
                s.triangles[0],
                [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)]
            );
            let colour = &s.attributes[0];
            assert_eq!(colour.name, "color_0");
            assert_eq!(colour.value(0), &[1.0, 0.0, 1.0]);
            assert!(
                s.warnings.iter().any(|w| w.contains("element edge")),
                "{:?}",
                s.warnings
            );
            s.finish().unwrap();
        }
    }

    #[test]
    fn polygons_fan_and_short_faces_are_counted() {
        let text = b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n\
            property float z\nelement face 4\nproperty list uchar uint vertex_indices\nend_header\n\
            0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 2 0\n5 0 1 2 3 4\n1 0\n2 0 1\n0\n";
        let s = ok(text);
        assert_eq!(s.triangles.len(), 3);
        assert!(s.sources.iter().all(|t| t.face == 0));
        assert_eq!((s.skipped.points, s.skipped.lines), (1, 1));
        assert!(s.warnings.iter().any(|w| w.contains("without corners")));
        let mut out = Vec::new();
        super::super::triangulate::triangulate(&[Vec3::ZERO; 5], &mut out);
        assert_eq!(out, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        super::super::triangulate::triangulate(&[Vec3::ZERO; 2], &mut out);
        assert_eq!(out.len(), 3);
    }

    #[test]
    fn point_clouds_and_empty_files_load() {
        let s = ok(
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
            property float z\nend_header\n0 0 0\n1 1 1\n",
        );
        assert_eq!((s.triangles.len(), s.skipped.points), (0, 2));
        assert!(s.warnings.iter().any(|w| w.contains("point cloud")));
        let s = ok(b"ply\nformat ascii 1.0\nend_header\n");
        assert!(s.triangles.is_empty() && s.parts.len() == 1);
        let s = ok(b"");
        assert!(s.warnings.iter().any(|w| w.contains("empty")));
        let s = ok(b"ply\r\nformat binary_little_endian 1.0\r\nelement vertex 0\r\n\
            property float x\r\nelement face 0\r\nproperty list uchar int vertex_indices\r\nend_header\r\n");
        assert_eq!(s.tables.vertices, 0);
    }

    #[test]
    fn face_texcoord_lists_become_texcoord_0() {
        let text = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
            property list uchar float texcoord\nproperty uchar red\nend_header\n\
            0 0 0\n1 0 0\n0 1 0\n3 0 1 2 6 0 0 1 0 0 1 7\n";
        let s = ok(text);
        let t = &s.attributes[0];
        assert_eq!(t.name, "texcoord_0");
        assert_eq!(t.corners, vec![[0, 1, 2]]);
        assert_eq!(t.value(1), &[1.0, 0.0]);
        assert!(
            s.warnings.iter().any(|w| w.contains("red")),
            "{:?}",
            s.warnings
        );
        s.finish().unwrap();
    }

    #[test]
    fn bad_headers_name_their_line() {
        let cases: &[(&[u8], &str)] = &[
            (b"plx\n", "does not start"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n", "header line 4: unknown property type \"flaot\""),
            (b"ply\nformat ascii 1.0\nproperty float x\nend_header\n", "header line 3: a property before any element"),
            (b"ply\nformat ebcdic 1.0\nend_header\n", "header line 2: unknown format"),
            (b"ply\nelement vertex 1\nend_header\n", "no format line"),
            (b"ply\nformat ascii 1.0\nelement vertex -1\nend_header\n", "is not a count"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\n", "no end_header"),
            (b"ply\nformat ascii 1.0\nelemnt vertex 1\nend_header\n", "unknown header keyword \"elemnt\""),
            (b"ply\nformat ascii 1.0\nelement face 1\nproperty list float int vertex_indices\nend_header\n", "not an integer type"),
            (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n", "declared twice"),
        ];
        for (text, want) in cases {
            let e = err(text);
            assert!(e.contains(want), "{want}: {e}");
        }
    }

    #[test]
    fn hostile_counts_are_refused_before_allocating() {
        let e = err(
            b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n\
            property float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0",
        );
        assert!(
            e.contains("element vertex") && e.contains("4000000000"),
            "{e}"
        );
        let e = err(
            b"ply\nformat ascii 1.0\nelement vertex 18446744073709551615\n\
            property float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
        );
        assert!(e.contains("element vertex"), "{e}");
        let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
            property float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n"
            .to_vec();
        b.extend_from_slice(&[0; 36]);
        b.extend_from_slice(&u32::MAX.to_le_bytes());
        b.extend_from_slice(&[0; 12]);
        let e = err(&b);
        assert!(
            e.contains("face 0 (byte") && e.contains("4294967295"),
            "{e}"
        );
        let e = err(
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n\
            0 0 0\n1 0 0\n0 1 0\n4000000000 0 1 2\n",
        );
        assert!(e.contains("face 0 (line 13)"), "{e}");
        // An element without properties takes no time, whatever its count.
        let s = ok(b"ply\nformat binary_little_endian 1.0\nelement nothing 18446744073709551615\nend_header\n");
        assert!(s.triangles.is_empty());
    }

    #[test]
    fn bad_bodies_name_the_entry() {
        let head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
        let cases = [
            (
                "0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n",
                "face 0 (line 13): property vertex_indices: vertex index 9 out of range (3 vertices)",
            ),
            (
                "0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n",
                "vertex index -1 out of range",
            ),
            (
                "0 0 0\n1 0 0\n0 x 0\n3 0 1 2\n",
                "vertex 2 (line 12): property y: \"x\" is not a number",
            ),
            (
                "0 0 0\n1 0 0\n0 1\n3 0 1 2\n",
                "vertex 2 (line 12): property z: the line has fewer values",
            ),
            (
                "0.000 0.000 0.000\n1.000 0.0 0.0\n",
                "vertex 2: the file ends after 2 of the 3 entries",
            ),
            ("0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "fewer values"),
            (
                "0 0 0\n1 0 0\n0 1 0\n300 0 1\n",
                "300 does not fit in type uchar",
            ),
        ];
        for (body, want) in cases {
            let e = err(format!("{head}{body}").as_bytes());
            assert!(e.contains(want), "{want}: {e}");
        }
        let mut b = binary_quad(false);
        b.truncate(b.len() - 3);
        let e = err(&b);
        assert!(
            e.contains("face 0 (byte") && e.contains("the file ends"),
            "{e}"
        );
        let e = err(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nend_header\n0\n");
        assert!(e.contains("no scalar property x"), "{e}");
        let e = err(
            b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nelement face 1\n\
            property list uchar float vertex_indices\nend_header\n0\n",
        );
        assert!(e.contains("must be integers"), "{e}");
    }

    #[test]
    fn non_finite_coordinates_make_degenerate_triangles() {
        let s = ok(
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n",
        );
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("vertex 1 has a non-finite")),
            "{:?}",
            s.warnings
        );
        let scene = s.finish().unwrap();
        assert_eq!(scene.skipped().degenerate, 1);
    }

    #[test]
    fn trailing_data_is_a_warning() {
        let s = ok(
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0 7\n1 0 0\n0 1 0 8 9\n3 0 1 2 1 1 1\n",
        );
        assert_eq!(s.triangles.len(), 1);
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("3 lines have more values") && w.contains("line 10")),
            "{:?}",
            s.warnings
        );
        let s = ok(format!("{QUAD}\n\nextra\n").as_bytes());
        assert!(
            s.warnings.iter().any(|w| w.contains("line 29: text after")),
            "{:?}",
            s.warnings
        );
        let mut b = binary_quad(true);
        b.extend_from_slice(b"xyz");
        let s = ok(&b);
        assert!(
            s.warnings.iter().any(|w| w.contains("3 bytes after")),
            "{:?}",
            s.warnings
        );
    }

    #[test]
    fn vertex_lists_are_skipped_and_faces_may_come_first() {
        let text = b"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n\
            element vertex 3\nproperty float x\nproperty list uchar float weights\nproperty float y\n\
            property float z\nproperty short label\nend_header\n3 0 1 2\n0 2 7 8 0 0 -3\n1 0 0 0 4\n\
            0 1 1 1 0 5\n";
        let s = ok(text);
        assert_eq!(s.triangles, vec![[Vec3::ZERO, Vec3::X, Vec3::Y]]);
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("vertex list properties ignored: weights")),
            "{:?}",
            s.warnings
        );
        let label = &s.attributes[0];
        assert_eq!(
            (label.name.as_str(), label.values.as_slice()),
            ("label", &[-3.0, 4.0, 5.0][..])
        );
        s.finish().unwrap();
    }

    #[test]
    fn magic_needs_a_line_break() {
        assert!(has_magic(b"ply\n"));
        assert!(has_magic(b"ply \r\n"));
        assert!(!has_magic(b"plyx\n"));
        assert!(!has_magic(b"ply"));
    }
}
