//! Query points: CSV, JSON Lines and JSON files or pipes, for the questions asked
//! of points rather than rays (`raypick nearest MESH --points FILE|-`).
//!
//! A point source works as the ray sources of [`crate::rays`] do, and shares
//! their reading: it hands out points in chunks, in input order, so a command holds
//! one chunk at a time however many points come in (and a [`ReadAhead`] can read
//! them on a thread of their own). Each input point carries its data-line index,
//! its 1-based line number in the file (for messages) and the user's `id`, echoed
//! back verbatim. Lines are at most [`MAX_LINE`] bytes; the parsing of a chunk's
//! lines runs in parallel. A bad line is an [`InputPoint`] whose `point` is
//! `Err(message)`, and the caller decides whether it stops the run; what stops
//! reading altogether (I/O, a bad header, a JSON file that is not an array) is an
//! [`Error`].
//!
//! The formats, each described in its module:
//!
//! - [`csv`]: `x,y,z[,max_distance][,id]`, with or without a header, separated by
//!   commas or by spaces and tabs (so `.xyz` point clouds read as they are);
//! - [`json`]: JSON Lines, `{"point":[x,y,z],"max_distance":D,"id":...}` per line,
//!   or a JSON array of those objects.
//!
//! [`open`] picks the format from the file's extension (`.csv`, `.tsv`, `.txt`,
//! `.xyz`: CSV; `.jsonl`, `.ndjson`: JSON Lines; `.json`: JSON; any case), and on
//! stdin or any other extension from the first byte that is not whitespace: `{`
//! is JSON Lines, `[` JSON, anything else CSV.
//!
//! A point's `max_distance` bounds how far from it the answer may be: a number
//! from 0 to infinity, the point's own or else [`PointDefaults::max_distance`].
//! Coordinates keep full f64 precision: they are read as f64 and never rounded to
//! the 32-bit floats rays are traced in, so points far from the origin or closer
//! together than an f32 step stay apart.
//!
//! [`ReadAhead`]: crate::source::ahead::ReadAhead
//! [`MAX_LINE`]: crate::rays::MAX_LINE

pub mod csv;
pub mod json;

use crate::Error;
use crate::rays::{Num, RayId, extension, line_reader, open_input};
pub use crate::source::Source;
use glam::DVec3;
use std::io::Read;
use std::path::Path;

/// A query point: where, and how far to look (`--max-distance`, or the per-point column).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub position: DVec3,
    /// In [0, +inf]; +inf when neither the point nor the defaults bound it.
    pub max_distance: f64,
}

/// One data line of the input.
#[derive(Clone, Debug, PartialEq)]
pub struct InputPoint {
    /// Position among the data lines, from 0.
    pub index: u64,
    /// 1-based line number in the file (header included).
    pub line: u64,
    /// The user's id, kept as JSON text so it is echoed exactly.
    pub id: Option<RayId>,
    pub point: Result<Point, String>,
}

/// Point defaults that the command line sets: `--max-distance`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointDefaults {
    /// The `max_distance` of a point without its own; +inf by default.
    pub max_distance: f64,
}

impl Default for PointDefaults {
    fn default() -> Self {
        PointDefaults {
            max_distance: f64::INFINITY,
        }
    }
}

/// Anything that yields query points in input order, a chunk at a time: a
/// [`Source`] of [`InputPoint`]s (see there for the contract).
pub trait PointSource: Source<InputPoint> {}

impl<S: Source<InputPoint> + ?Sized> PointSource for S {}

/// Input formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointFormat {
    Csv,
    Jsonl,
    Json,
}

impl PointFormat {
    /// The format a file's extension names, if it names one.
    pub fn of_path(path: &Path) -> Option<PointFormat> {
        match extension(path)?.as_str() {
            "csv" | "tsv" | "txt" | "xyz" => Some(PointFormat::Csv),
            "jsonl" | "ndjson" => Some(PointFormat::Jsonl),
            "json" => Some(PointFormat::Json),
            _ => None,
        }
    }
}

/// Builds a validated [`Point`], naming what is wrong: every coordinate must be
/// finite and within f32's range, and `max_distance` (the point's own, else the default) a number from 0
/// to +inf.
pub fn make_point(
    xyz: [f64; 3],
    max_distance: Option<f64>,
    defaults: &PointDefaults,
) -> Result<Point, String> {
    if !xyz.iter().all(|c| c.is_finite()) {
        return Err(format!(
            "point ({}, {}, {}) is not finite",
            Num(xyz[0]),
            Num(xyz[1]),
            Num(xyz[2])
        ));
    }
    // Distances are squared in f64 and rays are traced in f32: coordinates stay
    // within f32's range, so neither overflows.
    if xyz.iter().any(|c| c.abs() > f32::MAX as f64) {
        return Err(format!(
            "point ({}, {}, {}) is beyond the range of 32-bit floats (|x| ≤ 3.4e38)",
            Num(xyz[0]),
            Num(xyz[1]),
            Num(xyz[2])
        ));
    }
    let (d, whose) = match max_distance {
        Some(d) => (d, ""),
        None => (defaults.max_distance, "the default "),
    };
    if d.is_nan() || d < 0.0 {
        return Err(format!(
            "{whose}max_distance must be 0 or more (inf for no limit), got {}",
            Num(d)
        ));
    }
    Ok(Point {
        position: DVec3::from_array(xyz),
        // +0.0 turns -0.0 into +0.0.
        max_distance: d + 0.0,
    })
}

/// Opens `--points FILE|-` (None or `-` is stdin), choosing the format from
/// `format`, the extension, or (on stdin and unknown extensions) the first
/// non-blank byte.
pub fn open(
    path: Option<&Path>,
    format: Option<PointFormat>,
    defaults: PointDefaults,
) -> Result<Box<dyn PointSource>, Error> {
    let (name, reader) = open_input(path)?;
    open_reader(name, reader, path, format, defaults)
}

/// [`open`] of an already open reader named `name` (`path`, when it is a file,
/// for the format its extension names).
pub fn open_reader(
    name: String,
    reader: Box<dyn Read + Send>,
    path: Option<&Path>,
    format: Option<PointFormat>,
    defaults: PointDefaults,
) -> Result<Box<dyn PointSource>, Error> {
    let mut reader = line_reader(&name, reader)?;
    let format = match format.or_else(|| path.and_then(PointFormat::of_path)) {
        Some(f) => f,
        None => reader.sniff([PointFormat::Csv, PointFormat::Jsonl, PointFormat::Json])?,
    };
    Ok(match format {
        PointFormat::Csv => Box::new(csv::CsvSource::new(reader, defaults)),
        PointFormat::Jsonl => Box::new(json::JsonlSource::new(reader, defaults)),
        PointFormat::Json => Box::new(json::JsonArraySource::new(reader, defaults)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every point of `text` read as if from a file named `name`, and the source's
    /// `carries_ids` after its first chunk; a fatal error as its message.
    pub(crate) fn read(name: &str, text: &[u8]) -> Result<(Vec<InputPoint>, Option<bool>), String> {
        read_with(name, text, 3, PointDefaults::default())
    }

    /// [`read`] in chunks of `chunk` points, with `defaults`.
    pub(crate) fn read_with(
        name: &str,
        text: &[u8],
        chunk: usize,
        defaults: PointDefaults,
    ) -> Result<(Vec<InputPoint>, Option<bool>), String> {
        let reader = Box::new(std::io::Cursor::new(text.to_vec()));
        let path = Path::new(name);
        let mut source = open_reader(name.into(), reader, Some(path), None, defaults)
            .map_err(|e| e.to_string())?;
        assert_eq!(source.name(), name);
        let mut all = Vec::new();
        let mut ids = None;
        let mut first = true;
        loop {
            let mut v = Vec::new();
            let more = source
                .next_chunk(chunk, &mut v)
                .map_err(|e| e.to_string())?;
            assert!(v.len() <= chunk);
            if first {
                ids = source.carries_ids();
                first = false;
            }
            if !more {
                assert!(v.is_empty());
                break;
            }
            all.append(&mut v);
        }
        let indices: Vec<u64> = all.iter().map(|p| p.index).collect();
        assert_eq!(indices, (0..all.len() as u64).collect::<Vec<_>>());
        Ok((all, ids))
    }

    #[test]
    fn points_are_validated_naming_what_is_wrong() {
        let d = PointDefaults::default();
        let p = make_point([1.0, -2.5, 1e38], None, &d).unwrap();
        assert_eq!(p.position, DVec3::new(1.0, -2.5, 1e38));
        let far = make_point([1.0, -2.5, 1e300], None, &d).unwrap_err();
        assert!(far.contains("beyond the range of 32-bit floats"), "{far}");
        assert_eq!(p.max_distance, f64::INFINITY);
        assert_eq!(
            make_point([0.0; 3], Some(2.0), &d).unwrap().max_distance,
            2.0
        );
        let zero = make_point([0.0; 3], Some(-0.0), &d).unwrap().max_distance;
        assert!(zero == 0.0 && zero.is_sign_positive());
        assert_eq!(
            make_point([f64::NAN, 0.0, 1.0], None, &d).unwrap_err(),
            "point (NaN, 0, 1) is not finite"
        );
        assert_eq!(
            make_point([0.0, f64::NEG_INFINITY, 1e39], None, &d).unwrap_err(),
            "point (0, -inf, 1e39) is not finite"
        );
        assert_eq!(
            make_point([0.0; 3], Some(-1.0), &d).unwrap_err(),
            "max_distance must be 0 or more (inf for no limit), got -1"
        );
        assert_eq!(
            make_point([0.0; 3], Some(f64::NAN), &d).unwrap_err(),
            "max_distance must be 0 or more (inf for no limit), got NaN"
        );
        let bad = PointDefaults { max_distance: -2.0 };
        assert_eq!(
            make_point([0.0; 3], None, &bad).unwrap_err(),
            "the default max_distance must be 0 or more (inf for no limit), got -2"
        );
        assert!(make_point([0.0; 3], Some(1.0), &bad).is_ok());
        let near = PointDefaults { max_distance: 0.5 };
        assert_eq!(make_point([0.0; 3], None, &near).unwrap().max_distance, 0.5);
    }

    #[test]
    fn the_format_comes_from_the_extension_else_the_first_byte() {
        for (name, f) in [
            ("a.csv", Some(PointFormat::Csv)),
            ("a.TSV", Some(PointFormat::Csv)),
            ("a.txt", Some(PointFormat::Csv)),
            ("cloud.xyz", Some(PointFormat::Csv)),
            ("a.jsonl", Some(PointFormat::Jsonl)),
            ("a.NDJSON", Some(PointFormat::Jsonl)),
            ("a.json", Some(PointFormat::Json)),
            ("a.dat", None),
            ("-", None),
            ("points", None),
        ] {
            assert_eq!(PointFormat::of_path(Path::new(name)), f, "{name}");
        }
        let json_lines = b"\n  {\"point\":[1,2,3]}\n{\"point\":[4,5,6]}\n";
        let array = b" [{\"point\":[1,2,3]},\n{\"point\":[4,5,6]}]";
        let csv = b"1 2 3\n4 5 6\n";
        for (name, text) in [
            ("-", &json_lines[..]),
            ("p.dat", json_lines),
            ("-", array),
            ("p", array),
            ("<stdin>", csv),
            ("p.jsonl", json_lines),
            ("p.json", array),
            ("p.xyz", csv),
        ] {
            let (points, _) = read(name, text).unwrap();
            let xs: Vec<f64> = points
                .iter()
                .map(|p| p.point.as_ref().unwrap().position.x)
                .collect();
            assert_eq!(xs, [1.0, 4.0], "{name}");
        }
        // The extension wins over the content.
        let e = read("p.json", json_lines).unwrap_err();
        assert!(e.contains("must be an array of point objects"), "{e}");
    }

    #[test]
    fn a_byte_order_mark_is_skipped_in_every_format() {
        for (name, text) in [
            ("p.csv", &b"\xEF\xBB\xBFx,y,z\n1,2,3\n"[..]),
            ("-", b"\xEF\xBB\xBF1 2 3\n"),
            ("-", b"\xEF\xBB\xBF{\"point\":[1,2,3]}\n"),
            ("p.json", b"\xEF\xBB\xBF[{\"point\":[1,2,3]}]"),
        ] {
            let (points, _) = read(name, text).unwrap();
            assert_eq!(points.len(), 1, "{name}");
            assert_eq!(
                points[0].point.as_ref().unwrap().position,
                DVec3::new(1.0, 2.0, 3.0)
            );
        }
    }

    #[test]
    fn empty_inputs_have_no_points() {
        for name in ["p.csv", "-", "p.jsonl", "p.json", "p.xyz"] {
            for text in [&b""[..], b"\n\n  \n", b"\xEF\xBB\xBF"] {
                let (points, _) = read(name, text).unwrap();
                assert!(points.is_empty(), "{name} {text:?}");
            }
        }
    }

    #[test]
    fn a_point_source_is_read_ahead_like_a_ray_source() {
        use crate::source::ahead::ReadAhead;
        let text: String = (0..10).map(|i| format!("{i} 0 0 1 p{i}\n")).collect();
        let open = move || {
            let reader = Box::new(std::io::Cursor::new(text));
            open_reader(
                "cloud.xyz".into(),
                reader,
                None,
                None,
                PointDefaults::default(),
            )
        };
        let mut r = ReadAhead::open_and_spawn("cloud.xyz".into(), 4, 1, open).unwrap();
        let source: &mut dyn PointSource = &mut r;
        let mut all = Vec::new();
        let mut chunk = Vec::new();
        while source.next_chunk(4, &mut chunk).unwrap() {
            assert!(chunk.len() <= 4);
            all.append(&mut chunk);
        }
        assert_eq!(source.carries_ids(), Some(true));
        assert_eq!(source.name(), "cloud.xyz");
        let lines: Vec<u64> = all.iter().map(|p| p.line).collect();
        assert_eq!(lines, (1..=10).collect::<Vec<_>>());
        assert_eq!(all[9].id, Some(RayId("\"p9\"".into())));
        assert_eq!(all[9].point.as_ref().unwrap().max_distance, 1.0);
    }

    #[test]
    fn no_input_makes_a_source_panic() {
        // Random text from the characters the formats care about, in every format.
        const PIECES: [&str; 24] = [
            "0",
            "1.5",
            "-",
            "e9",
            ",",
            " ",
            "\t",
            "\n",
            "\r\n",
            "#",
            "\"",
            "x",
            "y,z",
            "id",
            "max_distance",
            "{",
            "}",
            "[",
            "]",
            ":",
            "\"point\"",
            "inf",
            "\u{e9}",
            "\\",
        ];
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for _ in 0..3000 {
            let n = next() % 60;
            let text: String = (0..n)
                .map(|_| PIECES[(next() % PIECES.len() as u64) as usize])
                .collect();
            for name in ["p.csv", "p.jsonl", "p.json", "-"] {
                let _ = read(name, text.as_bytes());
            }
        }
    }

    #[test]
    fn a_missing_file_is_an_error_naming_it() {
        let path = Path::new("/nonexistent/points.csv");
        let e = open(Some(path), None, PointDefaults::default())
            .err()
            .expect("no such file");
        assert!(
            e.to_string().starts_with("/nonexistent/points.csv: "),
            "{e}"
        );
    }
}
