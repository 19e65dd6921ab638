//! CSV rays: `ox,oy,oz,dx,dy,dz[,tmin,tmax][,id]`.
//!
//! A header names the columns (any order, case-insensitive, extra columns ignored);
//! without one, a line of 6 numbers is `ox..dz` and a line of 8 adds `tmin,tmax`.
//! Whether the first data line is a header is decided by whether its cells are all
//! numbers. `#` lines and blank lines are skipped but counted for line numbers.
//! Quoted cells (RFC 4180, within one line) are understood, so ids may hold commas.

use super::{InputRay, LineReader, RayDefaults, RayId, RaySource, make_ray, parse_number};
use crate::Error;
use rayon::prelude::*;

/// Column positions of the fields raypick reads.
#[derive(Clone, Debug, PartialEq)]
struct Columns {
    o: [usize; 3],
    d: [usize; 3],
    tmin: Option<usize>,
    tmax: Option<usize>,
    id: Option<usize>,
    /// Minimum number of cells a line must have (None = exactly 6 or 8, headerless).
    headerless: bool,
}

pub struct CsvSource {
    reader: LineReader,
    defaults: RayDefaults,
    columns: Option<Columns>,
    index: u64,
    buf: Vec<u8>,
    /// The current chunk's lines, back to back (reused between chunks).
    text: Vec<u8>,
    pending: Option<(u64, String)>,
}

impl CsvSource {
    pub fn new(reader: LineReader, defaults: RayDefaults) -> CsvSource {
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

    fn fatal(&self, line: u64, message: String) -> Error {
        Error::Ray {
            source_name: self.reader.name().to_string(),
            line,
            message,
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
            let cells = split(t);
            if cells.iter().all(|c| parse_number(c).is_some()) {
                self.columns = Some(Columns {
                    o: [0, 1, 2],
                    d: [3, 4, 5],
                    tmin: Some(6),
                    tmax: Some(7),
                    id: None,
                    headerless: true,
                });
                self.pending = Some((line, text));
            } else {
                self.columns = Some(header_columns(&cells).map_err(|m| self.fatal(line, m))?);
            }
            return Ok(());
        }
        Ok(())
    }
}

fn header_columns(cells: &[String]) -> Result<Columns, String> {
    let find = |name: &str| {
        cells
            .iter()
            .position(|c| c.trim().eq_ignore_ascii_case(name))
    };
    let need = |name: &str| {
        find(name).ok_or_else(|| {
            format!(
                "the header has no {name:?} column (it needs ox,oy,oz,dx,dy,dz; found: {})",
                cells.join(",")
            )
        })
    };
    Ok(Columns {
        o: [need("ox")?, need("oy")?, need("oz")?],
        d: [need("dx")?, need("dy")?, need("dz")?],
        tmin: find("tmin"),
        tmax: find("tmax"),
        id: find("id"),
        headerless: false,
    })
}

impl RaySource for CsvSource {
    fn next_chunk(&mut self, max: usize, out: &mut Vec<InputRay>) -> Result<bool, Error> {
        if self.columns.is_none() {
            self.read_header()?;
            if self.columns.is_none() {
                return Ok(false);
            }
        }
        // The chunk's lines go into one buffer (no allocation per line); the
        // parsing of each line then runs in parallel over slices of it.
        let mut text = std::mem::take(&mut self.text);
        text.clear();
        let mut lines: Vec<(u64, u64, usize, usize)> = Vec::with_capacity(max.min(1 << 16));
        if let Some((line, t)) = self.pending.take() {
            text.extend_from_slice(t.as_bytes());
            lines.push((self.index, line, 0, text.len()));
            self.index += 1;
        }
        // A chunk ends where the buffered input ends: a co-process that writes one
        // ray and waits for its answer is not kept waiting for a full chunk.
        while lines.len() < max && (lines.is_empty() || self.reader.has_buffered()) {
            let start = text.len();
            let Some(line) = self.reader.append_line(&mut text)? else {
                break;
            };
            let (a, b) = trimmed(&text, start);
            if a == b || text[a] == b'#' {
                text.truncate(start);
                continue;
            }
            lines.push((self.index, line, a, b));
            self.index += 1;
        }
        if lines.is_empty() {
            self.text = text;
            return Ok(false);
        }
        let cols = self.columns.as_ref().expect("header read");
        let defaults = &self.defaults;
        let bytes = &text[..];
        out.par_extend(
            lines
                .par_iter()
                .with_min_len(512)
                .map(|&(index, line, a, b)| {
                    let raw = &bytes[a..b];
                    let t = match std::str::from_utf8(raw) {
                        Ok(t) => std::borrow::Cow::Borrowed(t),
                        Err(_) => String::from_utf8_lossy(raw),
                    };
                    parse_line(index, line, &t, cols, defaults)
                }),
        );
        self.text = text;
        Ok(true)
    }

    fn name(&self) -> &str {
        self.reader.name()
    }
}

/// The range of `text[start..]` without ASCII whitespace at either end.
pub(super) fn trimmed(text: &[u8], start: usize) -> (usize, usize) {
    let line = &text[start..];
    let t = line.trim_ascii_start();
    let a = start + (line.len() - t.len());
    (a, a + t.trim_ascii_end().len())
}

fn parse_line(
    index: u64,
    line: u64,
    text: &str,
    cols: &Columns,
    defaults: &RayDefaults,
) -> InputRay {
    // Lines without quotes (nearly all) split on commas in place; the cells are the
    // same as `split` gives (trimmed), without an allocation per cell.
    let owned;
    let mut inline: [&str; 16] = [""; 16];
    let mut heap: Vec<&str> = Vec::new();
    let cells: &[&str] = if text.contains('"') {
        owned = split(text);
        heap.extend(owned.iter().map(String::as_str));
        &heap
    } else {
        let mut n = 0;
        let mut a = 0;
        let bytes = text.as_bytes();
        for i in 0..=bytes.len() {
            if i < bytes.len() && bytes[i] != b',' {
                continue;
            }
            let c = trim(&text[a..i]);
            a = i + 1;
            if n < inline.len() {
                inline[n] = c;
            } else {
                if heap.is_empty() {
                    heap.extend_from_slice(&inline);
                }
                heap.push(c);
            }
            n += 1;
        }
        if heap.is_empty() { &inline[..n] } else { &heap }
    };
    let mut id = None;
    let ray = (|| {
        if cols.headerless && cells.len() != 6 && cells.len() != 8 {
            return Err(format!(
                "expected 6 numbers (ox,oy,oz,dx,dy,dz) or 8 (with tmin,tmax), found {} cells",
                cells.len()
            ));
        }
        if let Some(i) = cols.id {
            id = cells
                .get(i)
                .filter(|c| !c.is_empty())
                .map(|c| RayId::from_text(c));
        }
        let names = ["ox", "oy", "oz", "dx", "dy", "dz"];
        let mut v = [0f64; 6];
        for (k, col) in cols.o.iter().chain(&cols.d).enumerate() {
            let cell = cells
                .get(*col)
                .ok_or_else(|| format!("missing {} (column {})", names[k], col + 1))?;
            v[k] =
                number(cell).ok_or_else(|| format!("{} is not a number: {:?}", names[k], cell))?;
        }
        let opt = |col: Option<usize>, name: &str| -> Result<Option<f64>, String> {
            match col.and_then(|c| cells.get(c)) {
                None => Ok(None),
                Some(c) if c.trim().is_empty() => Ok(None),
                Some(c) => number(c)
                    .map(Some)
                    .ok_or_else(|| format!("{name} is not a number: {c:?}")),
            }
        };
        let tmin = opt(cols.tmin, "tmin")?;
        let tmax = opt(cols.tmax, "tmax")?;
        make_ray([v[0], v[1], v[2]], [v[3], v[4], v[5]], tmin, tmax, defaults)
    })();
    InputRay {
        index,
        line,
        id,
        pixel: None,
        ray,
    }
}

/// [`parse_number`] without its allocation in the common case: whatever Rust's
/// float parser accepts it reads the same way (plain decimals and exponents,
/// `inf`, `infinity`, `nan` in any case, with a sign); anything else goes to
/// `parse_number`.
#[inline]
fn number(s: &str) -> Option<f64> {
    let s = trim(s);
    if let Some(x) = plain_decimal(s) {
        return Some(x);
    }
    match s.parse::<f64>() {
        Ok(x) => Some(x),
        Err(_) => parse_number(s),
    }
}

/// `str::trim` without its work when the ends are visible ASCII (nearly always).
#[inline]
fn trim(s: &str) -> &str {
    match s.as_bytes() {
        [a, .., b] if a.is_ascii_graphic() && b.is_ascii_graphic() => s,
        [a] if a.is_ascii_graphic() => s,
        _ => s.trim(),
    }
}

/// Exact powers of ten in f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// A plain decimal (`-12.375`: a sign, digits, a point and digits) read exactly as
/// `str::parse::<f64>` reads it, or None for anything else, which then goes to the
/// general parser. Digits that make an integer up to 2^53 and at most 22 of them
/// after the point take Clinger's fast path: the integer and the power of ten are
/// exact in f64, so their quotient is the correctly rounded value, the one any
/// correct parser returns.
#[inline]
fn plain_decimal(s: &str) -> Option<f64> {
    let b = s.as_bytes();
    let (negative, b) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    let (mut m, mut digits, mut point) = (0u64, 0usize, None);
    for (i, &c) in b.iter().enumerate() {
        match c {
            b'0'..=b'9' => {
                digits += 1;
                if digits > 19 {
                    return None;
                }
                m = m * 10 + u64::from(c - b'0');
            }
            b'.' if point.is_none() => point = Some(i),
            _ => return None,
        }
    }
    // Digits on both sides of a point ("1." and ".5" go to the general parser).
    let after = match point {
        None if digits > 0 => 0,
        Some(p) if p > 0 && p + 1 < b.len() => b.len() - p - 1,
        _ => return None,
    };
    if m > 1 << 53 || after >= POW10.len() {
        return None;
    }
    let x = m as f64 / POW10[after];
    Some(if negative { -x } else { x })
}

/// Splits one CSV line into cells, honouring double quotes.
pub fn split(line: &str) -> Vec<String> {
    let mut cells = Vec::new();
    let mut cell = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', false) if cell.trim().is_empty() => {
                cell.clear();
                quoted = true;
            }
            ('"', true) => {
                if chars.peek() == Some(&'"') {
                    cell.push('"');
                    chars.next();
                } else {
                    quoted = false;
                }
            }
            (',', false) => cells.push(std::mem::take(&mut cell).trim().to_string()),
            (c, _) => cell.push(c),
        }
    }
    cells.push(cell.trim().to_string());
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_understands_quotes() {
        assert_eq!(
            split("1, 2 ,\"a,b\",\"x\"\"y\""),
            vec!["1", "2", "a,b", "x\"y"]
        );
        assert_eq!(split(""), vec![""]);
    }

    #[test]
    fn fast_and_quoted_splits_parse_alike() {
        let d = RayDefaults::default();
        let cols = Columns {
            o: [0, 1, 2],
            d: [3, 4, 5],
            tmin: Some(6),
            tmax: Some(7),
            id: Some(20),
            headerless: false,
        };
        let plain = "1, 2 ,3,0,0,-1,0.5,INF,a,b,c,d,e,f,g,h,i,j,k,l,id7";
        let quoted = "\"1\", 2 ,3,0,0,-1,0.5,INF,a,b,c,d,e,f,g,h,i,j,k,l,\"id7\"";
        let a = parse_line(0, 2, plain, &cols, &d);
        let b = parse_line(0, 2, quoted, &cols, &d);
        assert_eq!(a, b);
        let r = a.ray.unwrap();
        assert_eq!((r.tmin, r.tmax), (0.5, f32::INFINITY));
        assert_eq!(a.id.unwrap().as_text(), "id7");
        for cell in [
            "-inf",
            "+Infinity",
            "nan",
            "-NaN",
            "1e3",
            " 2.5 ",
            "x",
            "",
            "1_0",
        ] {
            let line = format!("0,0,{cell},0,0,1");
            let r = parse_line(0, 1, &line, &cols, &d).ray;
            assert_eq!(r.is_ok(), cell == "1e3" || cell == " 2.5 ", "{line}: {r:?}");
            let (x, y) = (number(cell), parse_number(cell));
            assert_eq!(x.map(|v| v.is_nan()), y.map(|v| v.is_nan()), "{cell}");
            if x.is_some_and(|v| !v.is_nan()) {
                assert_eq!(x, y, "{cell}");
            }
        }
    }

    #[test]
    fn plain_decimals_read_as_the_standard_parser_reads_them() {
        let mut cases: Vec<String> = [
            "0",
            "-0",
            "+0",
            "0.0",
            "-0.0",
            "1",
            "1.",
            ".5",
            "-.5",
            ".",
            "-",
            "+",
            "",
            "1.5",
            "-0.35714677",
            "0.86307144",
            "9007199254740992",
            "9007199254740993",
            "900719925474099.3",
            "1234567890123456789",
            "12345678901234567890",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "1.2.3",
            "1e5",
            "1-2",
            "--1",
            "+-1",
            "00012.50",
            "3.4028235677973366e38",
            "0.1",
            "0.2",
            "0.3",
            "123456.789",
            "4.35",
            "2.675",
            "1_0",
            " 1",
            "1 ",
            "٣",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        // Random decimals of every length and point position.
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..200_000 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let digits = (seed % 20 + 1) as usize;
            let mut s = String::new();
            if seed & (1 << 40) != 0 {
                s.push('-');
            }
            let mut r = seed >> 8;
            for _ in 0..digits {
                s.push((b'0' + (r % 10) as u8) as char);
                r = r / 10 + (seed >> 3);
            }
            let p = (seed >> 50) as usize % (digits + 2);
            if p <= digits && (seed >> 45) & 1 == 1 {
                s.insert(s.len() - digits + p, '.');
            }
            cases.push(s);
        }
        let mut fast = 0;
        for s in &cases {
            if let Some(x) = plain_decimal(s) {
                fast += 1;
                let want = s
                    .parse::<f64>()
                    .unwrap_or_else(|_| panic!("{s:?} is not a number"));
                assert_eq!(x.to_bits(), want.to_bits(), "{s:?}");
            }
            let n = number(s);
            let w = parse_number(s);
            assert_eq!(n.map(f64::to_bits), w.map(f64::to_bits), "{s:?}");
        }
        assert!(fast > 100_000, "{fast}");
        for s in [" 1.5", "1.5\u{a0}", "\u{b}2", "x", "\u{3000}7\t"] {
            assert_eq!(trim(s), s.trim(), "{s:?}");
        }
    }

    #[test]
    fn header_in_any_order() {
        let cells: Vec<String> = "id,dz,dy,dx,oz,oy,ox,extra"
            .split(',')
            .map(String::from)
            .collect();
        let c = header_columns(&cells).unwrap();
        assert_eq!(c.o, [6, 5, 4]);
        assert_eq!(c.d, [3, 2, 1]);
        assert_eq!(c.id, Some(0));
        let bad: Vec<String> = vec!["ox".into(), "oy".into()];
        assert!(header_columns(&bad).unwrap_err().contains("\"oz\""));
    }
}
