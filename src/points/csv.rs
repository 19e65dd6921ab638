//! CSV points: `x,y,z[,max_distance][,id]`, or the same columns separated by
//! spaces or tabs (`1.0 2.0 3.0`, as `.xyz` point clouds and `numpy.savetxt` write
//! them).
//!
//! The lines are read as CSV rays are ([`crate::rays::csv`]), with the same
//! helpers: the first line that is neither blank nor a comment decides the
//! separator for the whole file (a comma if it has one, else runs of spaces and
//! tabs), and it is a header when more of its cells are names than numbers.
//!
//! - **With a header**, the header names the columns: `x`, `y`, `z` are required,
//!   `max_distance` and `id` optional; any order, case-insensitive, and other
//!   columns are ignored (a point cloud's colours or normals may stay). A header
//!   without `x`, `y` or `z` stops the reading, naming what is missing and the
//!   cell that was probably meant (`pos_x`, `px`, `X_coord`).
//! - **Without a header**, a line is `x,y,z` (3 numbers), `x,y,z,max_distance` (4)
//!   or `x,y,z,max_distance,id` (5); any other number of cells makes that line a
//!   bad point. The first line says whether the file has ids: when it has 5 cells
//!   every line may have an id, and when it has fewer, a line with an id is a bad
//!   point (its id would have no column in the output).
//!
//! `#` lines and blank lines are skipped but counted for line numbers. Quoted
//! cells (RFC 4180, within one line) are understood, so ids may hold commas or
//! spaces. Numbers are what CSV rays accept (`1e-3`, `inf`, in any case), read as
//! f64 with no rounding to f32; a coordinate beyond the f64 range (`1e400`) is a
//! bad point that says so. An empty `max_distance` cell means the default, an
//! empty `id` cell no id; an `id` cell that is a finite JSON number is echoed as
//! that number, anything else as a string ([`RayId::from_text`]).

use super::{InputPoint, PointDefaults, Source, make_point};
use crate::Error;
use crate::rays::csv::{
    Separator, closest_cells, distance, is_header, missing_columns, normalised, number,
    separator_hint, shown, split_cells, with_cells,
};
use crate::rays::{LineReader, RayId};

/// Every column name raypick reads, in the order of the headerless layout.
const NAMES: [&str; 5] = ["x", "y", "z", "max_distance", "id"];

/// Column positions of the fields raypick reads.
#[derive(Clone, Debug, PartialEq)]
struct Columns {
    xyz: [usize; 3],
    max_distance: Option<usize>,
    id: Option<usize>,
    /// No header: a line has 3, 4 or 5 cells, and messages name columns by number
    /// as well.
    headerless: bool,
    sep: Separator,
}

/// CSV (or whitespace-separated) point input.
pub struct CsvSource {
    reader: LineReader,
    defaults: PointDefaults,
    columns: Option<Columns>,
    index: u64,
    buf: Vec<u8>,
    /// The current chunk's lines, back to back (reused between chunks).
    text: Vec<u8>,
    /// The first data line of a file without a header, read with the header.
    pending: Option<(u64, String)>,
}

impl CsvSource {
    pub fn new(reader: LineReader, defaults: PointDefaults) -> CsvSource {
        CsvSource {
            reader,
            defaults,
            columns: None,
            index: 0,
            buf: Vec::new(),
            text: Vec::new(),
            pending: None,
        }
    }

    /// Reads the first meaningful line: a header, or the first data line.
    fn read_header(&mut self) -> Result<(), Error> {
        while let Some(line) = self.reader.next_line(&mut self.buf)? {
            let text = String::from_utf8_lossy(&self.buf).into_owned();
            let t = text.trim();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            let sep = Separator::of(t);
            let cells = split_cells(t, sep);
            if is_header(&cells) {
                let columns = header_columns(&cells, sep).map_err(|message| Error::Ray {
                    source_name: self.reader.name().to_string(),
                    line,
                    message,
                })?;
                self.columns = Some(columns);
            } else {
                self.columns = Some(Columns {
                    xyz: [0, 1, 2],
                    max_distance: Some(3),
                    id: (cells.len() == 5).then_some(4),
                    headerless: true,
                    sep,
                });
                self.pending = Some((line, t.to_string()));
            }
            return Ok(());
        }
        Ok(())
    }
}

impl Source<InputPoint> for CsvSource {
    fn carries_ids(&self) -> Option<bool> {
        self.columns.as_ref().map(|c| c.id.is_some())
    }

    fn next_chunk(&mut self, max: usize, out: &mut Vec<InputPoint>) -> Result<bool, Error> {
        if self.columns.is_none() {
            self.read_header()?;
            if self.columns.is_none() {
                return Ok(false);
            }
        }
        // The chunk's lines go into one buffer (no allocation per line); the
        // parsing of each line then runs in parallel over slices of it.
        let cols = self.columns.as_ref().expect("header read");
        let defaults = &self.defaults;
        self.reader.read_csv_chunk(
            max,
            self.pending.take(),
            &mut self.index,
            &mut self.text,
            out,
            |l, t| parse_line(l.index, l.line, t, cols, defaults),
        )
    }

    fn name(&self) -> &str {
        self.reader.name()
    }
}

/// What the header message says a header has.
const NEEDS: &str = "a header needs x, y, z and may have max_distance, id";

fn header_columns(cells: &[String], sep: Separator) -> Result<Columns, String> {
    let find = |name: &str| cells.iter().position(|c| c.eq_ignore_ascii_case(name));
    let missing: Vec<&str> = NAMES[..3]
        .iter()
        .copied()
        .filter(|n| find(n).is_none())
        .collect();
    if !missing.is_empty() {
        return Err(missing_columns(
            cells,
            &missing,
            &suggestions(&missing, cells),
            NEEDS,
            " (this looks like JSON: a .jsonl or .json file name reads it as JSON)",
        ));
    }
    let at = |name: &str| find(name).expect("checked above");
    Ok(Columns {
        xyz: [at("x"), at("y"), at("z")],
        max_distance: find("max_distance"),
        id: find("id"),
        headerless: false,
        sep,
    })
}

/// Words a coordinate column's name may be spelt with, before or after its axis.
const WORDS: [&str; 5] = ["position", "point", "vertex", "coordinate", "location"];

/// The header cells the user probably meant for the `missing` axes, one each at
/// most, closest first: the axis with other punctuation (`_x`), with a word of
/// [`WORDS`] or its start before or after it (`pos_x`, `px`, `point.x`,
/// `x_coord`), else two characters one of which is the axis (`xx`, `x1`). Cells
/// that are themselves column names are not suggested.
fn suggestions<'a>(missing: &[&str], cells: &'a [String]) -> Vec<Option<&'a str>> {
    closest_cells(missing, cells, &NAMES, |axis, cell| {
        let norm = normalised(cell);
        // `pos` in `pos_x`, `coord` in `x_coord`: the start of a word.
        let word = |w: &str| !w.is_empty() && WORDS.iter().any(|full| full.starts_with(w));
        let spelt =
            norm.strip_suffix(axis).is_some_and(word) || norm.strip_prefix(axis).is_some_and(word);
        if norm == axis || spelt {
            Some(0)
        } else if norm.contains(axis) && distance(&norm, axis) == 1 {
            Some(1)
        } else {
            None
        }
    })
}

fn parse_line(
    index: u64,
    line: u64,
    text: &str,
    cols: &Columns,
    defaults: &PointDefaults,
) -> InputPoint {
    with_cells(text, cols.sep, |cells| {
        let mut id = None;
        let point = parse_cells(text, cells, cols, defaults, &mut id);
        InputPoint {
            index,
            line,
            id,
            point,
        }
    })
}

/// The point of a line split into `cells`; its id goes to `id`, even when the point
/// is bad.
fn parse_cells(
    text: &str,
    cells: &[&str],
    cols: &Columns,
    defaults: &PointDefaults,
    id: &mut Option<RayId>,
) -> Result<super::Point, String> {
    let n = cells.len();
    if cols.headerless && !(3..=5).contains(&n) {
        let mut hint = separator_hint(text, cols.sep);
        if hint.is_empty() && n > 5 {
            hint = " (a header naming the x, y and z columns lets a line have others)";
        }
        return Err(format!(
            "expected 3 numbers (x,y,z), 4 (with max_distance) or 5 (with max_distance,id), \
             found {n} cell{}{hint}",
            if n == 1 { "" } else { "s" },
        ));
    }
    if cols.headerless && n == 5 && cols.id.is_none() && !cells[4].is_empty() {
        return Err(
            "this line has an id (its 5th cell), but the file's first line has none: \
             without a header, a file has ids only when its first line has 5 cells"
                .to_string(),
        );
    }
    if let Some(i) = cols.id {
        *id = cells
            .get(i)
            .filter(|c| !c.is_empty())
            .map(|c| RayId::from_text(c));
    }
    // A header names the column; without one, its number does.
    let name = |k: usize, col: usize| {
        if cols.headerless {
            format!("{} (column {})", NAMES[k], col + 1)
        } else {
            NAMES[k].to_string()
        }
    };
    // A line too short for the header is that, not a typo in its first cell.
    if let Some(k) = (0..3).find(|&k| cols.xyz[k] >= n) {
        return Err(format!(
            "missing {} (column {}){}",
            NAMES[k],
            cols.xyz[k] + 1,
            separator_hint(text, cols.sep)
        ));
    }
    let mut xyz = [0f64; 3];
    for (k, &col) in cols.xyz.iter().enumerate() {
        let cell = cells[col];
        let x = number(cell)
            .ok_or_else(|| format!("{} is not a number: {}", name(k, col), shown(cell)))?;
        if x.is_infinite() && !cell.to_ascii_lowercase().contains("inf") {
            return Err(format!(
                "{} is too large: {} (beyond the 64-bit float range, about ±1.8e308)",
                name(k, col),
                shown(cell)
            ));
        }
        xyz[k] = x;
    }
    let max_distance = match cols
        .max_distance
        .and_then(|c| cells.get(c).map(|cell| (c, cell)))
    {
        None => None,
        Some((_, cell)) if cell.trim().is_empty() => None,
        Some((col, cell)) => Some(
            number(cell)
                .ok_or_else(|| format!("{} is not a number: {}", name(3, col), shown(cell)))?,
        ),
    };
    make_point(xyz, max_distance, defaults)
}

#[cfg(test)]
mod tests {
    use super::super::Point;
    use super::super::tests::{read, read_with};
    use super::*;
    use glam::DVec3;

    fn at(x: f64, y: f64, z: f64) -> DVec3 {
        DVec3::new(x, y, z)
    }

    /// A good point: its line, position, max distance and id as JSON text.
    type Good = (u64, DVec3, f64, Option<String>);

    /// The points of a good file, and the source's `carries_ids`.
    fn good(name: &str, text: &str) -> (Vec<Good>, Option<bool>) {
        let (points, ids) = read(name, text.as_bytes()).unwrap();
        let points = points
            .into_iter()
            .map(|p| {
                let Point {
                    position,
                    max_distance,
                } = p.point.unwrap_or_else(|e| panic!("line {}: {e}", p.line));
                (
                    p.line,
                    position,
                    max_distance,
                    p.id.map(|i| i.0.to_string()),
                )
            })
            .collect();
        (points, ids)
    }

    /// The (line, message) of each bad point of `text`.
    fn bad(name: &str, text: &str) -> Vec<(u64, String)> {
        let (points, _) = read(name, text.as_bytes()).unwrap();
        points
            .into_iter()
            .filter_map(|p| p.point.err().map(|e| (p.line, e)))
            .collect()
    }

    const INF: f64 = f64::INFINITY;

    #[test]
    fn a_header_names_the_columns_in_any_order() {
        let text = "id,Max_Distance,colour,Z,y,X\n7,0.5,red,3,2,1\n\"a,b\",,blue,6,5,4\n";
        let (points, ids) = good("p.csv", text);
        assert_eq!(ids, Some(true));
        assert_eq!(
            points,
            [
                (2, at(1.0, 2.0, 3.0), 0.5, Some("7".into())),
                (3, at(4.0, 5.0, 6.0), INF, Some("\"a,b\"".into())),
            ]
        );
        let (points, ids) = good("p.csv", "z,y,x\n3,2,1\n");
        assert_eq!(ids, Some(false));
        assert_eq!(points, [(2, at(1.0, 2.0, 3.0), INF, None)]);
    }

    #[test]
    fn without_a_header_lines_have_3_4_or_5_columns() {
        let (points, ids) = good("p.csv", "1,2,3\n4,5,6,0.25\n7,8,9,,\n");
        assert_eq!(ids, Some(false));
        assert_eq!(
            points,
            [
                (1, at(1.0, 2.0, 3.0), INF, None),
                (2, at(4.0, 5.0, 6.0), 0.25, None),
                (3, at(7.0, 8.0, 9.0), INF, None),
            ]
        );
        let e = bad("p.csv", "1,2,3\n4,5,6,0.25\n7,8,9,,\n");
        assert!(e.is_empty(), "{e:?}");
        let (points, ids) = good("p.csv", "1,2,3,1,first\n4,5,6\n7,8,9,inf,17\n1,1,1,2,\n");
        assert_eq!(ids, Some(true));
        assert_eq!(
            points,
            [
                (1, at(1.0, 2.0, 3.0), 1.0, Some("\"first\"".into())),
                (2, at(4.0, 5.0, 6.0), INF, None),
                (3, at(7.0, 8.0, 9.0), INF, Some("17".into())),
                (4, at(1.0, 1.0, 1.0), 2.0, None),
            ]
        );
        assert_eq!(
            bad("p.csv", "1,2\n1,2,3,4,5,6\n1,2,3\n1,2,3,4,id\n"),
            [
                (
                    1,
                    "expected 3 numbers (x,y,z), 4 (with max_distance) or 5 (with \
                     max_distance,id), found 2 cells"
                        .to_string()
                ),
                (
                    2,
                    "expected 3 numbers (x,y,z), 4 (with max_distance) or 5 (with \
                     max_distance,id), found 6 cells (a header naming the x, y and z columns \
                     lets a line have others)"
                        .to_string()
                ),
                (
                    4,
                    "this line has an id (its 5th cell), but the file's first line has \
                     none: without a header, a file has ids only when its first line has 5 \
                     cells"
                        .to_string()
                ),
            ]
        );
    }

    #[test]
    fn whitespace_separated_point_clouds() {
        let text = "# exported cloud\n1.0 2.0 3.0\n\t-4.5\t5e-1  6 \n\n7 8 9 10\n";
        for name in ["cloud.xyz", "cloud.txt", "cloud.tsv", "-"] {
            let (points, ids) = good(name, text);
            assert_eq!(ids, Some(false));
            assert_eq!(
                points,
                [
                    (2, at(1.0, 2.0, 3.0), INF, None),
                    (3, at(-4.5, 0.5, 6.0), INF, None),
                    (5, at(7.0, 8.0, 9.0), 10.0, None),
                ],
                "{name}"
            );
        }
        let (points, ids) = good("c.xyz", "X Y Z r g b\n1 2 3 255 0 0\n");
        assert_eq!(ids, Some(false));
        assert_eq!(points, [(2, at(1.0, 2.0, 3.0), INF, None)]);
        let (points, ids) = good("c.txt", "x y z id\n1 2 3 \"the one\"\n");
        assert_eq!(ids, Some(true));
        assert_eq!(points[0].3.as_deref(), Some("\"the one\""));
        // A line with the other separator says so.
        assert_eq!(
            bad("c.xyz", "1 2 3\n4,5,6\n"),
            [(
                2,
                "expected 3 numbers (x,y,z), 4 (with max_distance) or 5 (with max_distance,id), \
                 found 1 cell (cells in this file are separated by spaces or tabs, as on its \
                 first line)"
                    .to_string()
            )]
        );
        let e = bad("c.csv", "x,y,z\n1 2 3\n");
        assert_eq!(e[0].0, 2);
        assert!(e[0].1.contains("separated by commas"), "{e:?}");
    }

    #[test]
    fn comments_and_blank_lines_keep_their_line_numbers() {
        let text = "\n# points\n   # indented comment\nx,y,z\n\n1,2,3\n# more\n4,5,x\n";
        let (points, _) = read("p.csv", text.as_bytes()).unwrap();
        let lines: Vec<u64> = points.iter().map(|p| p.line).collect();
        assert_eq!(lines, [6, 8]);
        assert_eq!(points[1].point, Err("z is not a number: \"x\"".to_string()));
        assert_eq!(points[1].index, 1);
    }

    #[test]
    fn bad_lines_say_where_and_why() {
        let text = "1,2,3\n1,2,x\n1,2,3,-1\n1,2,3,far\nnan,0,0\n1,2,3,nan\n";
        assert_eq!(
            bad("p.csv", text),
            [
                (2, "z (column 3) is not a number: \"x\"".to_string()),
                (
                    3,
                    "max_distance must be 0 or more (inf for no limit), got -1".to_string()
                ),
                (
                    4,
                    "max_distance (column 4) is not a number: \"far\"".to_string()
                ),
                (5, "point (NaN, 0, 0) is not finite".to_string()),
                (
                    6,
                    "max_distance must be 0 or more (inf for no limit), got NaN".to_string()
                ),
            ]
        );
        let text = "x,y,z,max_distance,id\n1,2\n,2,3\n1,2,3,-0.5,a\n";
        let (points, _) = read("p.csv", text.as_bytes()).unwrap();
        let errors: Vec<_> = points
            .iter()
            .map(|p| p.point.clone().unwrap_err())
            .collect();
        assert_eq!(
            errors,
            [
                "missing z (column 3)",
                "x is not a number: \"\"",
                "max_distance must be 0 or more (inf for no limit), got -0.5",
            ]
        );
        // A bad point keeps its id.
        assert_eq!(points[2].id, Some(RayId("\"a\"".into())));
        let long = format!("1,2,{}", "y".repeat(100));
        let e = &bad("p.csv", &long)[0].1;
        assert!(e.len() < 100 && e.ends_with("yyy\"..."), "{e}");
    }

    #[test]
    fn numbers_keep_full_precision_and_huge_ones_are_named() {
        let text = "0.1,-1234567.891011121314,1e-320\n\
                    1e38,-3.4e38,9007199254740993\n\
                    1e400,0,0\n0,-1E+400,0\n1,2,3,1e400\ninf,0,0\n";
        let (points, _) = read("p.csv", text.as_bytes()).unwrap();
        let p = points[0].point.as_ref().unwrap().position;
        assert_eq!(p.x.to_bits(), "0.1".parse::<f64>().unwrap().to_bits());
        assert_eq!(
            p.y.to_bits(),
            "-1234567.891011121314".parse::<f64>().unwrap().to_bits()
        );
        assert_eq!(p.z, 1e-320);
        let p = points[1].point.as_ref().unwrap().position;
        assert_eq!(p, at(1e38, -3.4e38, 9007199254740992.0));
        assert_eq!(
            points[2].point,
            Err(
                "x (column 1) is too large: \"1e400\" (beyond the 64-bit float range, about \
                 ±1.8e308)"
                    .to_string()
            )
        );
        assert!(
            points[3]
                .point
                .as_ref()
                .unwrap_err()
                .starts_with("y (column 2) is too large"),
            "{:?}",
            points[3].point
        );
        assert_eq!(points[4].point.as_ref().unwrap().max_distance, INF);
        assert_eq!(
            points[5].point,
            Err("point (inf, 0, 0) is not finite".to_string())
        );
        // Values closer together than an f32 step stay apart.
        let (points, _) = read("p.csv", b"1000000.01,0,0\n1000000.02,0,0\n").unwrap();
        let xs: Vec<f64> = points
            .iter()
            .map(|p| p.point.as_ref().unwrap().position.x)
            .collect();
        assert_eq!(xs, [1000000.01, 1000000.02]);
    }

    #[test]
    fn a_wrong_header_lists_what_is_missing_and_suggests_near_misses() {
        let err = |text: &str| read("p.csv", text.as_bytes()).unwrap_err();
        assert_eq!(
            err("\n# c\npos_x,pos_y,z,max_distance\n1,2,3,4\n"),
            "p.csv:3: the header has no \"x\" (did you mean \"pos_x\"?) or \"y\" (did you mean \
             \"pos_y\"?) column; found: \"pos_x\", \"pos_y\", \"z\", \"max_distance\"; a header \
             needs x, y, z and may have max_distance, id"
        );
        let e = err("px py pz\n");
        assert!(
            e.contains(
                "\"x\" (did you mean \"px\"?), \"y\" (did you mean \"py\"?) or \"z\" \
                        (did you mean \"pz\"?)"
            ),
            "{e}"
        );
        let e = err("X_coord,Point.Y,vertex z,id\n");
        assert!(e.contains("\"x\" (did you mean \"X_coord\"?)"), "{e}");
        assert!(e.contains("\"y\" (did you mean \"Point.Y\"?)"), "{e}");
        assert!(e.contains("\"z\" (did you mean \"vertex z\"?)"), "{e}");
        let e = err("x,y,zz\n");
        assert!(e.contains("no \"z\" (did you mean \"zz\"?) column"), "{e}");
        // Far from any name: no guess; known names are never suggested.
        let e = err("x,y,id,max_distance,weight\n");
        assert!(
            e.starts_with("p.csv:1: the header has no \"z\" column;"),
            "{e}"
        );
        let e = err("lat,lon,height\n");
        assert!(e.contains("no \"x\", \"y\" or \"z\" column"), "{e}");
        let e = err("{\"point\":[1,2,3]}\n");
        assert!(e.contains("this looks like JSON"), "{e}");
        // A ray file is not a point file.
        let e = err("ox,oy,oz,dx,dy,dz\n");
        assert!(e.contains("a header needs x, y, z"), "{e}");
    }

    #[test]
    fn a_file_with_only_a_header_has_no_points() {
        for text in ["x,y,z,id\n", "x,y,z,id", "# c\nx y z id\r\n\r\n"] {
            let (points, ids) = read("p.csv", text.as_bytes()).unwrap();
            assert!(points.is_empty());
            assert_eq!(ids, Some(true), "{text:?}");
        }
        let (points, ids) = read("p.csv", b"").unwrap();
        assert!(points.is_empty());
        assert_eq!(ids, None);
        let (points, ids) = read("p.csv", b"# only a comment\n\n").unwrap();
        assert!(points.is_empty());
        assert_eq!(ids, None);
    }

    #[test]
    fn crlf_line_ends_and_a_last_line_without_one() {
        let text = "x,y,z,id\r\n1,2,3,a\r\n\r\n4,5,6,b";
        let (points, _) = good("p.csv", text);
        assert_eq!(
            points,
            [
                (2, at(1.0, 2.0, 3.0), INF, Some("\"a\"".into())),
                (4, at(4.0, 5.0, 6.0), INF, Some("\"b\"".into())),
            ]
        );
        let (points, _) = good("c.xyz", "1 2 3\r\n4 5 6\r\n");
        assert_eq!(points.len(), 2);
    }

    #[test]
    fn chunks_hold_at_most_what_is_asked_and_the_defaults_apply() {
        let text: String = (0..10).map(|i| format!("{i},0,0\n")).collect();
        let near = PointDefaults { max_distance: 2.5 };
        for chunk in [1, 3, 10, 100] {
            let (points, _) = read_with("p.csv", text.as_bytes(), chunk, near).unwrap();
            assert_eq!(points.len(), 10);
            assert!(
                points
                    .iter()
                    .all(|p| p.point.as_ref().unwrap().max_distance == 2.5)
            );
            assert_eq!(points[9].line, 10);
        }
    }

    #[test]
    fn an_over_long_line_is_an_error_not_an_allocation() {
        let mut text = b"1,2,3\n".to_vec();
        text.extend(std::iter::repeat_n(b' ', crate::rays::MAX_LINE + 10));
        text.extend_from_slice(b"4,5,6\n");
        let e = read("p.csv", &text).unwrap_err();
        assert!(e.starts_with("p.csv:2: line is longer than"), "{e}");
    }

    #[test]
    fn bytes_that_are_not_utf8_are_replaced() {
        let (points, _) = read("p.csv", b"x,y,z,id\n1,2,3,caf\xe9\n").unwrap();
        assert_eq!(points[0].id, Some(RayId("\"caf\u{fffd}\"".into())));
        assert!(points[0].point.is_ok());
    }
}
