//! JSON Lines and JSON rays:
//! `{"origin":[x,y,z],"direction":[x,y,z],"tmin":0,"tmax":1e30,"id":...}`.
//!
//! JSON Lines is one object per line (blank lines skipped). JSON is an array of
//! those objects; it is streamed too: a small scanner cuts the array into elements
//! (tracking strings and nesting) so memory holds one chunk, not the file. `tmin` and
//! `tmax` may be numbers, null (the default), or the strings "inf" / "-inf". `id` may
//! be any JSON scalar and is echoed back verbatim. Unknown fields are ignored.

use super::{
    InputRay, LineReader, MAX_LINE, RayDefaults, RayId, RaySource, make_ray, parse_number,
};
use crate::Error;
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::value::RawValue;

#[derive(Deserialize)]
struct JsonRay<'a> {
    origin: [f64; 3],
    direction: [f64; 3],
    #[serde(default)]
    tmin: Option<Bound>,
    #[serde(default)]
    tmax: Option<Bound>,
    #[serde(default, borrow)]
    id: Option<&'a RawValue>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Bound {
    Number(f64),
    Text(String),
}

impl Bound {
    fn value(&self, name: &str) -> Result<f64, String> {
        match self {
            Bound::Number(x) => Ok(*x),
            Bound::Text(s) => parse_number(s)
                .filter(|x| !x.is_nan())
                .ok_or_else(|| format!("{name} is not a number: {s:?}")),
        }
    }
}

/// Parses one JSON object into a ray; `id` is extracted even when the ray is bad.
fn parse_object(index: u64, line: u64, text: &str, defaults: &RayDefaults) -> InputRay {
    let mut id = None;
    let ray = match serde_json::from_str::<JsonRay>(text) {
        Ok(r) => (|| {
            if let Some(raw) = r.id {
                let s = raw.get();
                if s.starts_with('{') || s.starts_with('[') {
                    return Err(
                        "id must be a JSON scalar (string, number, boolean or null)".to_string()
                    );
                }
                id = Some(RayId(s.into()));
            }
            let tmin = r.tmin.as_ref().map(|b| b.value("tmin")).transpose()?;
            let tmax = r.tmax.as_ref().map(|b| b.value("tmax")).transpose()?;
            make_ray(r.origin, r.direction, tmin, tmax, defaults)
        })(),
        Err(e) => Err(describe(&e)),
    };
    InputRay {
        index,
        line,
        id,
        pixel: None,
        ray,
    }
}

/// serde_json's message without its "at line 1" (the caller names the line).
fn describe(e: &serde_json::Error) -> String {
    let s = e.to_string();
    let msg = match s.find(" at line ") {
        Some(i) => format!("{} (column {})", &s[..i], e.column()),
        None => s,
    };
    format!("not a valid ray object: {msg}")
}

/// JSON Lines input.
pub struct JsonlSource {
    reader: LineReader,
    defaults: RayDefaults,
    index: u64,
    /// The current chunk's lines, back to back (reused between chunks).
    text: Vec<u8>,
}

impl JsonlSource {
    pub fn new(reader: LineReader, defaults: RayDefaults) -> JsonlSource {
        JsonlSource {
            reader,
            defaults,
            index: 0,
            text: Vec::new(),
        }
    }
}

impl RaySource for JsonlSource {
    fn next_chunk(&mut self, max: usize, out: &mut Vec<InputRay>) -> Result<bool, Error> {
        // The chunk's lines go into one buffer (no allocation per line); each line
        // is then parsed in parallel from a slice of it.
        let mut text = std::mem::take(&mut self.text);
        text.clear();
        let mut lines: Vec<(u64, u64, usize, usize)> = Vec::with_capacity(max.min(1 << 16));
        // A chunk ends where the buffered input ends: a co-process that writes one
        // ray and waits for its answer is not kept waiting for a full chunk.
        while lines.len() < max && (lines.is_empty() || self.reader.has_buffered()) {
            let start = text.len();
            let Some(line) = self.reader.append_line(&mut text)? else {
                break;
            };
            let (a, b) = super::csv::trimmed(&text, start);
            if a == b {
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
        let defaults = &self.defaults;
        let bytes = &text[..];
        out.par_extend(lines.par_iter().with_min_len(512).map(|&(i, l, a, b)| {
            let raw = &bytes[a..b];
            let t = match std::str::from_utf8(raw) {
                Ok(t) => std::borrow::Cow::Borrowed(t),
                Err(_) => String::from_utf8_lossy(raw),
            };
            parse_object(i, l, &t, defaults)
        }));
        self.text = text;
        Ok(true)
    }

    fn name(&self) -> &str {
        self.reader.name()
    }
}

/// A JSON array of ray objects, streamed element by element.
pub struct JsonArraySource {
    reader: LineReader,
    defaults: RayDefaults,
    index: u64,
    state: ArrayState,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ArrayState {
    /// Before the opening `[`.
    Start,
    /// Inside the array, before an element or a `]`.
    Inside,
    Done,
}

impl JsonArraySource {
    pub fn new(reader: LineReader, defaults: RayDefaults) -> JsonArraySource {
        JsonArraySource {
            reader,
            defaults,
            index: 0,
            state: ArrayState::Start,
        }
    }

    fn error(&self, message: impl Into<String>) -> Error {
        Error::Ray {
            source_name: self.reader.name().to_string(),
            line: self.reader.line() + 1,
            message: message.into(),
        }
    }

    /// Skips whitespace; returns the next byte without consuming it.
    fn peek(&mut self) -> Result<Option<u8>, Error> {
        loop {
            let buf = self.reader.fill()?;
            if buf.is_empty() {
                return Ok(None);
            }
            match buf.iter().position(|b| !b.is_ascii_whitespace()) {
                Some(i) => {
                    let nl = buf[..i].iter().filter(|b| **b == b'\n').count() as u64;
                    let b = buf[i];
                    self.reader.consume(i);
                    self.reader.add_lines(nl);
                    return Ok(Some(b));
                }
                None => {
                    let (n, nl) = (
                        buf.len(),
                        buf.iter().filter(|b| **b == b'\n').count() as u64,
                    );
                    self.reader.consume(n);
                    self.reader.add_lines(nl);
                }
            }
        }
    }

    /// Reads one element (an object or any value) up to the `,` or `]` after it.
    /// Returns (line of its first byte, text).
    fn element(&mut self) -> Result<(u64, String), Error> {
        let line = self.reader.line() + 1;
        let mut text = Vec::new();
        let (mut depth, mut in_str, mut esc) = (0i32, false, false);
        loop {
            let buf = self.reader.fill()?;
            if buf.is_empty() {
                return Err(self.error("the JSON array is not closed with ]"));
            }
            let mut used = 0;
            let mut end = false;
            for &b in buf {
                if !in_str && depth == 0 && (b == b',' || b == b']') {
                    end = true;
                    break;
                }
                used += 1;
                match (in_str, esc, b) {
                    (true, true, _) => esc = false,
                    (true, false, b'\\') => esc = true,
                    (true, false, b'"') => in_str = false,
                    (false, _, b'"') => in_str = true,
                    (false, _, b'{') | (false, _, b'[') => depth += 1,
                    (false, _, b'}') | (false, _, b']') => depth -= 1,
                    _ => {}
                }
            }
            let nl = buf[..used].iter().filter(|b| **b == b'\n').count() as u64;
            text.extend_from_slice(&buf[..used]);
            self.reader.consume(used);
            self.reader.add_lines(nl);
            if text.len() > MAX_LINE {
                return Err(self.error(format!("an array element is longer than {MAX_LINE} bytes")));
            }
            if end {
                return Ok((line, String::from_utf8_lossy(&text).trim().to_string()));
            }
        }
    }
}

impl RaySource for JsonArraySource {
    fn next_chunk(&mut self, max: usize, out: &mut Vec<InputRay>) -> Result<bool, Error> {
        if self.state == ArrayState::Start {
            match self.peek()? {
                Some(b'[') => {
                    self.reader.consume(1);
                    self.state = ArrayState::Inside;
                    if self.peek()? == Some(b']') {
                        self.reader.consume(1);
                        self.state = ArrayState::Done;
                    }
                }
                None => self.state = ArrayState::Done,
                Some(_) => {
                    return Err(self.error("a JSON ray file must be an array of ray objects"));
                }
            }
        }
        let mut items: Vec<(u64, u64, String)> = Vec::new();
        while self.state == ArrayState::Inside && items.len() < max {
            self.peek()?;
            let (line, text) = self.element()?;
            items.push((self.index, line, text));
            self.index += 1;
            match self.peek()? {
                Some(b',') => self.reader.consume(1),
                Some(b']') => {
                    self.reader.consume(1);
                    self.state = ArrayState::Done;
                    if self.peek()?.is_some() {
                        return Err(self.error("unexpected data after the closing ]"));
                    }
                }
                _ => return Err(self.error("expected , or ] in the JSON array")),
            }
        }
        if items.is_empty() {
            return Ok(false);
        }
        let defaults = &self.defaults;
        out.par_extend(
            items
                .into_par_iter()
                .map(|(i, l, t)| parse_object(i, l, &t, defaults)),
        );
        Ok(true)
    }

    fn name(&self) -> &str {
        self.reader.name()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objects_parse_with_ids_and_bounds() {
        let d = RayDefaults::default();
        let r = parse_object(
            0,
            1,
            r#"{"origin":[0,0,0],"direction":[0,0,2],"tmax":"inf","id":"a"}"#,
            &d,
        );
        assert_eq!(r.id, Some(RayId("\"a\"".into())));
        let ray = r.ray.unwrap();
        assert_eq!(ray.direction.z, 1.0);
        assert_eq!(ray.tmax, f32::INFINITY);
        let bad = parse_object(0, 1, r#"{"origin":[0,0],"direction":[0,0,1]}"#, &d);
        assert!(bad.ray.unwrap_err().contains("not a valid ray object"));
        let nested = parse_object(
            0,
            1,
            r#"{"origin":[0,0,0],"direction":[0,0,1],"id":[1]}"#,
            &d,
        );
        assert!(nested.ray.unwrap_err().contains("scalar"));
    }
}
