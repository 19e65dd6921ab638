//! STL reading, ASCII and binary, written for raypick (no third-party parser).
//!
//! Which kind a file is: a file of exactly 84 + 50·n bytes, n being the count
//! at byte 80, is binary, whatever its 80-byte header says (many binary files
//! start with `solid`); a file that starts with `solid` followed, on a later line,
//! by `facet` or `endsolid` is ASCII; any other file of at least 84 bytes is read
//! as binary whose count disagrees with its size (see below).
//!
//! - ASCII: `solid name`, facets of `facet normal nx ny nz`, `outer loop`,
//!   `vertex x y z` lines, `endloop`, `endfacet`, then `endsolid`. Keywords in any
//!   case, words split by any white space. Each solid is one part and one mesh,
//!   named after the solid (null when the `solid` line names none); several solids
//!   in one file are meshes 0, 1, ... A loop of more than three vertices is split
//!   by [`super::triangulate::triangulate`]; fewer than three is an error. A file
//!   that ends without its `endsolid` loads with a warning, and so does text
//!   after the last `endsolid`.
//! - Binary: the 80-byte header is ignored (it names nothing), as are the two
//!   attribute bytes of each facet (some programs keep colours there). The file
//!   is one part, mesh 0, unnamed. A count larger than the facets the file holds
//!   is an error that says how many it holds; bytes beyond the counted facets
//!   are ignored with a warning.
//! - `face` is the facet's index within its solid. The vertex order is kept as
//!   stored: the front side is the one that sees it counter-clockwise, as
//!   everywhere in raypick, and the geometric normal comes from the vertices. The
//!   stored facet normals are only compared with it: when some point the other
//!   way, one warning counts them (nothing is flipped).
//! - STL shares no vertices: `info` counts three per facet, or, with
//!   [`super::LoadOptions::weld`], the distinct positions (bit-identical
//!   coordinates, -0 and +0 the same). Nothing else in raypick depends on it.
//!
//! Reading never panics, never loops without consuming input and allocates only
//! for facets the file holds; errors name the line (ASCII) or the sizes (binary).

use super::{Part, SceneBuilder, TriangleSource};
use crate::Error;
use glam::Vec3;
use std::collections::HashSet;
use std::path::Path;

/// Loads an STL file; `weld` counts distinct vertex positions instead of three
/// per facet.
pub fn load(path: &Path, weld: bool) -> Result<SceneBuilder, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse(&bytes, weld).map_err(|m| Error::mesh(path, m))
}

/// Bytes of a binary STL before its facets: header and count.
const PREFIX: usize = 84;
/// Bytes per binary facet.
const FACET: usize = 50;

/// True when the file (`head` its start, `len` its size) is exactly as long as a
/// binary STL with the facet count at byte 80.
pub fn binary_size_matches(head: &[u8], len: u64) -> bool {
    binary_count(head).is_some_and(|n| PREFIX as u64 + FACET as u64 * n as u64 == len)
}

fn binary_count(head: &[u8]) -> Option<u32> {
    let b = head.get(80..84)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// True when `head` starts with `solid`, the first word on a later line is
/// `facet` or `endsolid` (any case), and it holds no NUL byte (binary facets
/// almost always do, text never).
pub fn looks_ascii(head: &[u8]) -> bool {
    if memchr::memchr(0, head).is_some() {
        return false;
    }
    let b = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let b = b.trim_ascii_start();
    if b.len() < 5 || !b[..5].eq_ignore_ascii_case(b"solid") {
        return false;
    }
    if b.get(5).is_some_and(|c| !c.is_ascii_whitespace()) {
        return false;
    }
    let Some(nl) = memchr::memchr(b'\n', b) else {
        return false;
    };
    let rest = b[nl + 1..].trim_ascii_start();
    let word = rest
        .iter()
        .position(|c| c.is_ascii_whitespace())
        .map_or(rest, |i| &rest[..i]);
    word.eq_ignore_ascii_case(b"facet") || word.eq_ignore_ascii_case(b"endsolid")
}

/// Parses a whole STL file.
pub fn parse(bytes: &[u8], weld: bool) -> Result<SceneBuilder, String> {
    let mut out = Out {
        keep_positions: weld,
        ..Out::default()
    };
    if bytes.is_empty() {
        out.scene.warnings.push("the file is empty".into());
        out.new_part(None);
    } else if binary_size_matches(bytes, bytes.len() as u64) || !looks_ascii(bytes) {
        binary(bytes, &mut out)?;
    } else {
        ascii(bytes, &mut out)?;
    }
    Ok(out.finish(weld))
}

/// The scene under construction.
#[derive(Default)]
struct Out {
    scene: SceneBuilder,
    /// Vertices as stored (three or more per facet).
    vertices: usize,
    /// Every vertex position, kept only to count distinct ones when welding.
    positions: Vec<Vec3>,
    keep_positions: bool,
    /// Facets whose stored normal points against their vertex order: how many,
    /// and the first (part, facet).
    against: usize,
    first_against: Option<(u32, u32)>,
    scratch: Vec<[usize; 3]>,
}

impl Out {
    fn new_part(&mut self, name: Option<String>) -> u32 {
        let s = &mut self.scene;
        let mesh = s.parts.len() as u32;
        s.parts.push(Part {
            mesh,
            ..Part::single()
        });
        s.tables.mesh_names.push(name);
        mesh
    }

    /// Adds one facet (a triangle, or a polygon loop) of `part`.
    fn facet(&mut self, part: u32, face: u32, normal: Vec3, loop_: &[Vec3]) {
        self.vertices += loop_.len();
        if self.keep_positions {
            self.positions.extend_from_slice(loop_);
        }
        let [a, b, c] = [loop_[0], loop_[1], loop_[2]];
        let geometric = (b - a).cross(c - a);
        if normal.is_finite() && geometric.is_finite() && normal.dot(geometric) < 0.0 {
            self.against += 1;
            self.first_against.get_or_insert((part, face));
        }
        if loop_.len() == 3 {
            self.scene.triangles.push([a, b, c]);
            self.scene.sources.push(TriangleSource { part, face });
            return;
        }
        self.scratch.clear();
        super::triangulate::triangulate(loop_, &mut self.scratch);
        for &[i, j, k] in &self.scratch {
            self.scene.triangles.push([loop_[i], loop_[j], loop_[k]]);
            self.scene.sources.push(TriangleSource { part, face });
        }
    }

    fn finish(mut self, weld: bool) -> SceneBuilder {
        let s = &mut self.scene;
        s.tables.primitives = s.parts.len();
        s.tables.vertices = if weld {
            let mut seen: HashSet<[u32; 3]> = HashSet::with_capacity(self.positions.len() / 4);
            for p in &self.positions {
                // -0 and +0 are one position.
                seen.insert(p.to_array().map(|x| (x + 0.0).to_bits()));
            }
            seen.len()
        } else {
            self.vertices
        };
        if self.against > 0 {
            let (part, face) = self.first_against.expect("counted");
            let name = match s.tables.mesh_names.get(part as usize) {
                Some(Some(n)) => format!("solid {n:?} "),
                _ if s.parts.len() > 1 => format!("solid {part} "),
                _ => String::new(),
            };
            s.warnings.push(format!(
                "{} facets (the first: {name}facet {face}) have a stored normal that points against their vertex order; raypick ignores stored normals and keeps the vertex order (the front side sees it counter-clockwise)",
                self.against
            ));
        }
        self.scene
    }
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn vec_at(b: &[u8], at: usize) -> Vec3 {
    Vec3::new(f32_at(b, at), f32_at(b, at + 4), f32_at(b, at + 8))
}

fn binary(bytes: &[u8], out: &mut Out) -> Result<(), String> {
    let Some(count) = binary_count(bytes) else {
        return Err(format!(
            "not an STL file: it is not ASCII STL (\"solid\", then \"facet\" or \"endsolid\"), and at {} bytes it is shorter than a binary STL's 84-byte header and count",
            bytes.len()
        ));
    };
    let body = bytes.len() - PREFIX;
    let holds = body / FACET;
    if count as usize > holds {
        return Err(format!(
            "binary STL: the header says {count} facets ({} bytes), but the file has {} bytes, room for {holds} facets",
            PREFIX as u64 + FACET as u64 * count as u64,
            bytes.len()
        ));
    }
    let extra = body - count as usize * FACET;
    if extra > 0 {
        out.scene.warnings.push(format!(
            "binary STL: {extra} bytes after the {count} facets the header declares were ignored"
        ));
    }
    let part = out.new_part(None);
    let n = count as usize;
    out.scene.triangles.reserve(n);
    out.scene.sources.reserve(n);
    for (face, f) in bytes[PREFIX..PREFIX + n * FACET]
        .chunks_exact(FACET)
        .enumerate()
    {
        let normal = vec_at(f, 0);
        let v = [vec_at(f, 12), vec_at(f, 24), vec_at(f, 36)];
        out.facet(part, face as u32, normal, &v);
    }
    Ok(())
}

/// Words of ASCII STL with their line numbers.
struct Words<'a> {
    b: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Words<'a> {
    fn next(&mut self) -> Option<&'a [u8]> {
        while self.pos < self.b.len() && self.b[self.pos].is_ascii_whitespace() {
            if self.b[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos == self.b.len() {
            return None;
        }
        let s = self.pos;
        while self.pos < self.b.len() && !self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        Some(&self.b[s..self.pos])
    }

    /// The rest of the current line, trimmed (the line break is left unread).
    fn rest_of_line(&mut self) -> &'a [u8] {
        let s = self.pos;
        let end = memchr::memchr(b'\n', &self.b[s..]).map_or(self.b.len(), |i| s + i);
        self.pos = end;
        self.b[s..end].trim_ascii()
    }

    fn number(&mut self, what: &str) -> Result<f32, String> {
        let w = self.next().ok_or_else(|| self.ended(what))?;
        std::str::from_utf8(w)
            .ok()
            .and_then(|s| s.parse::<f32>().ok())
            .ok_or_else(|| {
                format!(
                    "line {}: {:?} is not a number ({what})",
                    self.line,
                    String::from_utf8_lossy(&w[..w.len().min(40)])
                )
            })
    }

    fn vec3(&mut self, what: &str) -> Result<Vec3, String> {
        Ok(Vec3::new(
            self.number(what)?,
            self.number(what)?,
            self.number(what)?,
        ))
    }

    fn ended(&self, what: &str) -> String {
        format!("the file ends inside a facet ({what} expected)")
    }

    /// Reads `keyword` (any case) or says what came instead.
    fn expect(&mut self, keyword: &str) -> Result<(), String> {
        match self.next() {
            Some(w) if w.eq_ignore_ascii_case(keyword.as_bytes()) => Ok(()),
            Some(w) => Err(format!(
                "line {}: expected {keyword}, found {:?}",
                self.line,
                String::from_utf8_lossy(&w[..w.len().min(40)])
            )),
            None => Err(self.ended(keyword)),
        }
    }
}

fn is(w: &[u8], keyword: &str) -> bool {
    w.eq_ignore_ascii_case(keyword.as_bytes())
}

fn ascii(bytes: &[u8], out: &mut Out) -> Result<(), String> {
    let b = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut w = Words { b, pos: 0, line: 1 };
    let mut loop_: Vec<Vec3> = Vec::with_capacity(3);
    let mut solids = 0usize;
    'solids: while let Some(word) = w.next() {
        if !is(word, "solid") {
            if solids == 0 {
                return Err(format!("line {}: expected solid", w.line));
            }
            out.scene.warnings.push(format!(
                "line {}: text after the last endsolid ignored",
                w.line
            ));
            break;
        }
        let name = w.rest_of_line();
        let name = (!name.is_empty()).then(|| String::from_utf8_lossy(name).into_owned());
        let part = out.new_part(name);
        solids += 1;
        let mut face: u32 = 0;
        loop {
            let Some(word) = w.next() else {
                out.scene.warnings.push(format!(
                    "the file ends without endsolid (after {face} facets of its last solid)"
                ));
                break 'solids;
            };
            if is(word, "endsolid") {
                w.rest_of_line();
                break;
            }
            if !is(word, "facet") {
                return Err(format!(
                    "line {}: expected facet or endsolid, found {:?}",
                    w.line,
                    String::from_utf8_lossy(&word[..word.len().min(40)])
                ));
            }
            let start = w.line;
            let mut normal = Vec3::ZERO;
            match w.next() {
                Some(n) if is(n, "normal") => {
                    normal = w.vec3("a facet normal")?;
                    w.expect("outer")?;
                }
                Some(o) if is(o, "outer") => {}
                Some(o) => {
                    return Err(format!(
                        "line {}: expected normal or outer loop after facet, found {:?}",
                        w.line,
                        String::from_utf8_lossy(&o[..o.len().min(40)])
                    ));
                }
                None => return Err(w.ended("normal")),
            }
            w.expect("loop")?;
            loop_.clear();
            loop {
                match w.next() {
                    Some(v) if is(v, "vertex") => loop_.push(w.vec3("a vertex coordinate")?),
                    Some(e) if is(e, "endloop") => break,
                    Some(o) => {
                        return Err(format!(
                            "line {}: expected vertex or endloop, found {:?}",
                            w.line,
                            String::from_utf8_lossy(&o[..o.len().min(40)])
                        ));
                    }
                    None => return Err(w.ended("vertex or endloop")),
                }
            }
            w.expect("endfacet")?;
            if loop_.len() < 3 {
                return Err(format!(
                    "line {start}: facet {face} has {} vertices; a facet needs three",
                    loop_.len()
                ));
            }
            out.facet(part, face, normal, &loop_);
            face = face
                .checked_add(1)
                .ok_or("more than 2^32 facets in one solid")?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO: &str = "solid first\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n\
        vertex 1 0 0\n      vertex 0 1 0\n    endloop\n  endfacet\nendsolid first\n\
        SOLID\nFacet Normal 0 0 -1\nOuter Loop\nVertex 0 0 1\nVertex 1 0 1\nVertex 0 1 1\n\
        EndLoop\nEndFacet\nfacet normal 0 0 0 outer loop vertex 0 0 2 vertex 1 0 2 vertex 1 1 2 \
        vertex 0 1 2 endloop endfacet\nENDSOLID\n";

    fn binary_file(tris: &[[Vec3; 3]], count: u32, header: &[u8]) -> Vec<u8> {
        let mut b = header.to_vec();
        b.resize(80, b' ');
        b.extend_from_slice(&count.to_le_bytes());
        for t in tris {
            b.extend_from_slice(&[0; 12]);
            for v in t {
                for x in v.to_array() {
                    b.extend_from_slice(&x.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0; 2]);
        }
        b
    }

    #[test]
    fn ascii_solids_are_parts_named_after_them() {
        let s = parse(TWO.as_bytes(), false).unwrap();
        assert_eq!(s.tables.mesh_names, vec![Some("first".into()), None]);
        assert_eq!(s.parts.len(), 2);
        assert_eq!(s.parts[1].mesh, 1);
        assert_eq!(s.triangles.len(), 4);
        assert_eq!(
            s.sources,
            vec![
                TriangleSource { part: 0, face: 0 },
                TriangleSource { part: 1, face: 0 },
                TriangleSource { part: 1, face: 1 },
                TriangleSource { part: 1, face: 1 },
            ]
        );
        assert_eq!(s.triangles[0], [Vec3::ZERO, Vec3::X, Vec3::Y]);
        // The second solid's first facet says -z but winds towards +z.
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("1 facets") && w.contains("solid 1 facet 0")),
            "{:?}",
            s.warnings
        );
        assert_eq!(s.tables.vertices, 10);
        assert_eq!(parse(TWO.as_bytes(), true).unwrap().tables.vertices, 10);
        s.finish().unwrap();
    }

    #[test]
    fn binary_is_told_by_its_size_even_with_a_solid_header() {
        let t = [
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::X, Vec3::ONE, Vec3::Y],
        ];
        let b = binary_file(&t, 2, b"solid pretending\nendsolid");
        assert!(looks_ascii(&b[..80]) && binary_size_matches(&b, b.len() as u64));
        let s = parse(&b, false).unwrap();
        assert_eq!(s.triangles, t.to_vec());
        assert_eq!(s.tables.mesh_names, vec![None]);
        assert_eq!(s.tables.vertices, 6);
        assert_eq!(parse(&b, true).unwrap().tables.vertices, 4);
        let mut longer = b.clone();
        longer.extend_from_slice(b"xyz");
        let s = parse(&longer, false).unwrap();
        assert_eq!(s.triangles.len(), 2);
        assert!(s.warnings.iter().any(|w| w.contains("3 bytes after")));
    }

    #[test]
    fn counts_the_file_cannot_hold_are_errors() {
        let b = binary_file(&[], u32::MAX, b"");
        assert_eq!(b.len(), 84);
        let e = parse(&b, false).unwrap_err();
        assert!(
            e.contains("4294967295 facets") && e.contains("room for 0"),
            "{e}"
        );
        let e = parse(b"garbage", false).unwrap_err();
        assert!(e.contains("not an STL file"), "{e}");
        let s = parse(&binary_file(&[], 0, b""), false).unwrap();
        assert!(s.triangles.is_empty() && s.parts.len() == 1);
    }

    #[test]
    fn bad_ascii_names_the_line() {
        let cases = [
            (
                "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n",
                "line 4: \"zero\" is not a number",
            ),
            (
                "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\n",
                "line 2: facet 0 has 2 vertices",
            ),
            (
                "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n",
                "the file ends inside a facet",
            ),
            (
                "solid x\nfacet normal 0 0 1\ninner loop\n",
                "line 3: expected outer",
            ),
            (
                "solid x\nendsolid\nsolid y\nfacet\nhello\n",
                "line 5: expected normal or outer loop",
            ),
        ];
        for (text, want) in cases {
            let e = parse(text.as_bytes(), false).unwrap_err();
            assert!(e.contains(want), "{want}: {e}");
        }
        let s = parse(b"solid x\nendsolid x\n\ntrailing words\n", false).unwrap();
        assert!(
            s.warnings.iter().any(|w| w.contains("line 4: text after")),
            "{:?}",
            s.warnings
        );
        let s = parse(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n", false).unwrap();
        assert_eq!(s.triangles.len(), 1);
        assert!(s.warnings.iter().any(|w| w.contains("without endsolid")));
    }

    #[test]
    fn ascii_detection_needs_facet_or_endsolid_after_the_solid_line() {
        assert!(looks_ascii(b"solid x\nfacet normal 0 0 1"));
        assert!(looks_ascii(b"\xEF\xBB\xBF  solid\r\n\r\n  ENDSOLID"));
        assert!(looks_ascii(b"solid Empty\nendsolid Empty"));
        assert!(!looks_ascii(b"solid x\n\x01\x02\x03"));
        assert!(!looks_ascii(b"solidx\nfacet"));
        assert!(!looks_ascii(b"solid x facet"));
        assert!(!looks_ascii(b"solid x\nendsolid\0"));
    }
}
