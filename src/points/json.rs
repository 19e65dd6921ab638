//! JSON Lines and JSON points: `{"point":[x,y,z],"max_distance":D,"id":...}`.
//!
//! JSON Lines is one object per line (blank lines skipped). JSON is an array of
//! those objects, streamed as JSON rays are ([`crate::rays::json`]): the array is
//! cut into elements as it is read, so memory holds one chunk, not the file. `point`
//! is required; `max_distance` may be a number (0 or more), null (the default) or
//! the string "inf" (JSON has no literal for infinity); `id` may be any JSON scalar
//! and is echoed back verbatim (`1.50` stays `1.50`). Unknown fields are ignored.
//! Numbers are read as f64, correctly rounded (the digits of a number written by
//! a shortest-round-trip printer read back as that number), and kept so.
//!
//! Messages speak of JSON and of these fields, never of the Rust types that read
//! them: a good line takes the fast typed path, and a bad one is looked at again
//! as plain JSON to say what is wrong with it. A syntax error is named at its own
//! line and column in the file.

use super::{InputPoint, PointDefaults, make_point};
use crate::rays::json::{
    JsonArray, JsonLines, NotAnArray, ObjectParser, id_error, json_id, refusal, what,
};
use crate::rays::{LineReader, parse_number};
use serde::Deserialize;
use serde_json::Value;
use serde_json::value::RawValue;

/// A point object as read on the fast path. Numbers stay JSON text until
/// [`number`] reads them, so they are correctly rounded: the JSON reader's own
/// float parsing may be one unit in the last place off.
#[derive(Deserialize)]
struct JsonPoint<'a> {
    #[serde(borrow)]
    point: [&'a RawValue; 3],
    #[serde(default, borrow)]
    max_distance: Option<&'a RawValue>,
    #[serde(default, borrow)]
    id: Option<&'a RawValue>,
}

/// The fields of a point object.
const FIELDS: [&str; 3] = ["point", "max_distance", "id"];

/// A JSON value that is a number, read as Rust's correctly rounded parser reads
/// it (a number beyond the f64 range is infinite); None for any other value.
fn number(raw: &RawValue) -> Option<f64> {
    let text = raw.get();
    // Valid JSON (the reader has checked) starting so is a number, whose grammar
    // Rust's parser accepts.
    if text.starts_with(|c: char| c == '-' || c.is_ascii_digit()) {
        text.parse().ok()
    } else {
        None
    }
}

/// The coordinates of `point`, or what is wrong with them.
fn coordinates(point: &[&RawValue; 3]) -> Result<[f64; 3], String> {
    let mut xyz = [0.0; 3];
    for (c, raw) in xyz.iter_mut().zip(point) {
        *c = number(raw).ok_or_else(|| {
            let v: Value = serde_json::from_str(&format!(
                "[{},{},{}]",
                point[0].get(),
                point[1].get(),
                point[2].get()
            ))
            .unwrap_or(Value::Null);
            format!("\"point\" must be an array of 3 numbers, got {}", what(&v))
        })?;
        if c.is_infinite() {
            // A number's text is ASCII: cut short at any byte.
            let text = raw.get();
            let text = match text.get(..40) {
                Some(start) if text.len() > 40 => format!("{start}..."),
                _ => text.to_string(),
            };
            return Err(format!(
                "a number in \"point\" is too large: {text} (beyond the 64-bit float range, \
                 about ±1.8e308)"
            ));
        }
    }
    Ok(xyz)
}

/// A `max_distance`: a number, or a string (`"inf"`, or a number in quotes).
fn distance(raw: &RawValue) -> Result<f64, String> {
    if let Some(d) = number(raw) {
        return Ok(d);
    }
    match serde_json::from_str::<Value>(raw.get()) {
        Ok(Value::String(s)) => text_distance(&s),
        Ok(v) => Err(distance_error(&v)),
        Err(_) => Err(distance_error(&Value::Null)),
    }
}

/// A `max_distance` given as a string: `"inf"`, or a number in quotes.
fn text_distance(s: &str) -> Result<f64, String> {
    parse_number(s)
        .filter(|x| !x.is_nan())
        .ok_or_else(|| distance_error(&Value::String(s.to_string())))
}

fn distance_error(got: &Value) -> String {
    format!(
        "\"max_distance\" must be a number, null or \"inf\", got {}",
        what(got)
    )
}

/// Parses one JSON object into a point; `id` is extracted even when the point is
/// bad. `column` is the 1-based column of the text's first byte on `line`: a JSON
/// syntax error is reported at its own line and column.
fn parse_object(
    index: u64,
    line: u64,
    column: u64,
    text: &str,
    defaults: &PointDefaults,
) -> InputPoint {
    let mut id = None;
    let mut line = line;
    let point = match serde_json::from_str::<JsonPoint>(text) {
        Ok(p) => (|| {
            if let Some(raw) = p.id {
                id = Some(json_id(raw)?);
            }
            let xyz = coordinates(&p.point)?;
            let max_distance = p.max_distance.map(distance).transpose()?;
            make_point(xyz, max_distance, defaults)
        })(),
        Err(typed) => {
            let (l, message, i) = refusal(text, &typed, line, column, diagnose, "point");
            (line, id) = (l, i);
            Err(message)
        }
    };
    InputPoint {
        index,
        line,
        id,
        point,
    }
}

/// The first thing wrong with `v` as a point object, in the order of [`FIELDS`];
/// None when nothing is.
fn diagnose(v: &Value) -> Option<String> {
    let Value::Object(m) = v else {
        return Some(format!(
            "expected a point object such as {{\"point\":[0,0,0]}}, got {}",
            what(v)
        ));
    };
    match m.get("point") {
        Some(Value::Array(a)) if a.len() == 3 && a.iter().all(Value::is_number) => {}
        Some(x) => {
            return Some(format!(
                "\"point\" must be an array of 3 numbers, got {}",
                what(x)
            ));
        }
        None => {}
    }
    match m.get("max_distance") {
        None | Some(Value::Null | Value::Number(_)) => {}
        Some(Value::String(s)) => {
            if let Err(message) = text_distance(s) {
                return Some(message);
            }
        }
        Some(x) => return Some(distance_error(x)),
    }
    match m.get("id") {
        Some(Value::Object(_)) => return Some(id_error("{")),
        Some(Value::Array(_)) => return Some(id_error("[")),
        _ => {}
    }
    if m.contains_key("point") {
        return None;
    }
    let mut message = "missing field \"point\"".to_string();
    let unknown: Vec<String> = m
        .keys()
        .filter(|k| !FIELDS.contains(&k.as_str()))
        .take(8)
        .map(|k| format!("{k:?}"))
        .collect();
    if !unknown.is_empty() {
        message += &format!(
            "; unknown field{} {} (fields: {})",
            if unknown.len() == 1 { "" } else { "s" },
            unknown.join(", "),
            FIELDS.join(", ")
        );
    }
    Some(message)
}

/// Point objects (`{"point":[x,y,z],...}`) with the run's defaults.
pub struct PointObjects(pub PointDefaults);

impl ObjectParser for PointObjects {
    type Item = InputPoint;

    fn parse(&self, index: u64, line: u64, column: u64, text: &str) -> InputPoint {
        parse_object(index, line, column, text, &self.0)
    }

    fn not_an_array(&self) -> NotAnArray {
        NotAnArray {
            object: "a JSON point file must be an array of point objects; one object per \
                     line is JSON Lines (a .jsonl name reads it)",
            other: "a JSON point file must be an array of point objects",
        }
    }
}

/// JSON Lines points.
pub type JsonlSource = JsonLines<PointObjects>;

impl JsonlSource {
    pub fn new(reader: LineReader, defaults: PointDefaults) -> JsonlSource {
        JsonLines::with_parser(reader, PointObjects(defaults))
    }
}

/// A JSON array of points, streamed element by element.
pub type JsonArraySource = JsonArray<PointObjects>;

impl JsonArraySource {
    pub fn new(reader: LineReader, defaults: PointDefaults) -> JsonArraySource {
        JsonArray::with_parser(reader, PointObjects(defaults))
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{read, read_with};
    use super::*;
    use crate::rays::RayId;
    use glam::DVec3;

    fn error_of(text: &str) -> String {
        parse_object(0, 1, 1, text, &PointDefaults::default())
            .point
            .unwrap_err()
    }

    #[test]
    fn objects_parse_with_ids_and_distances() {
        let d = PointDefaults::default();
        let p = parse_object(0, 1, 1, r#"{"point":[1,2.5,-3],"id":"a"}"#, &d);
        assert_eq!(p.id, Some(RayId("\"a\"".into())));
        let point = p.point.unwrap();
        assert_eq!(point.position, DVec3::new(1.0, 2.5, -3.0));
        assert_eq!(point.max_distance, f64::INFINITY);
        let spaced = "{ \"point\" : [ 1 ,\t2.5 , -3e0 ] , \"max_distance\" : 2 , \"id\" : 4 }";
        let p = parse_object(0, 1, 1, spaced, &d);
        assert_eq!(p.id, Some(RayId("4".into())));
        let point = p.point.unwrap();
        assert_eq!(point.position, DVec3::new(1.0, 2.5, -3.0));
        assert_eq!(point.max_distance, 2.0);
        for (field, want) in [
            (r#""max_distance":0.25"#, 0.25),
            (r#""max_distance":0"#, 0.0),
            (r#""max_distance":null"#, f64::INFINITY),
            (r#""max_distance":"inf""#, f64::INFINITY),
            (r#""max_distance":"Infinity""#, f64::INFINITY),
            (r#""max_distance":"2""#, 2.0),
            (r#""max_distance":1e308"#, 1e308),
            (r#""max_distance":1e400"#, f64::INFINITY),
            (r#""max_distance":"1e400""#, f64::INFINITY),
        ] {
            let text = format!(r#"{{"point":[0,0,0],{field},"extra":[1,{{}}]}}"#);
            let p = parse_object(0, 1, 1, &text, &d).point.unwrap();
            assert_eq!(p.max_distance, want, "{text}");
        }
        for (raw, id) in [
            ("1.50", "1.50"),
            ("true", "true"),
            ("\"x\\\"y\"", "\"x\\\"y\""),
            ("-7e3", "-7e3"),
        ] {
            let text = format!(r#"{{"id":{raw},"point":[0,0,0]}}"#);
            assert_eq!(parse_object(0, 1, 1, &text, &d).id, Some(RayId(id.into())));
        }
        // A null id is no id, as for rays.
        let p = parse_object(0, 1, 1, r#"{"id":null,"point":[0,0,0]}"#, &d);
        assert_eq!(p.id, None);
    }

    #[test]
    fn errors_speak_of_json_and_the_fields_never_of_rust_types() {
        let cases = [
            (
                r#"{"point":"a"}"#,
                r#""point" must be an array of 3 numbers, got a string ("a")"#,
            ),
            (
                r#"{"point":[0,0]}"#,
                r#""point" must be an array of 3 numbers, got [0,0]"#,
            ),
            (
                r#"{"point":[0,0,0,0]}"#,
                r#""point" must be an array of 3 numbers, got [0,0,0,0]"#,
            ),
            (
                r#"{"point":{"x":1,"y":2,"z":3}}"#,
                r#""point" must be an array of 3 numbers, got an object"#,
            ),
            (r#"{"point":[0,0,"1"]}"#, r#"got [0,0,"1"]"#),
            (r#"{"point":null}"#, "got null"),
            (r#"{}"#, r#"missing field "point""#),
            (
                r#"{"position":[0,0,0],"max_dist":1}"#,
                r#"missing field "point"; unknown fields "max_dist", "position" (fields: point, max_distance, id)"#,
            ),
            (
                r#"{"point":[0,0,0],"max_distance":true}"#,
                r#""max_distance" must be a number, null or "inf", got true"#,
            ),
            (
                r#"{"point":[0,0,0],"max_distance":"far"}"#,
                r#""max_distance" must be a number, null or "inf", got a string ("far")"#,
            ),
            (
                r#"{"point":[0,0,0],"max_distance":"nan"}"#,
                r#"got a string ("nan")"#,
            ),
            (
                r#"{"point":[0,0,0],"max_distance":[1]}"#,
                r#""max_distance" must be a number, null or "inf", got [1]"#,
            ),
            (
                r#"{"point":[0,0,0],"max_distance":-1}"#,
                "max_distance must be 0 or more (inf for no limit), got -1",
            ),
            (
                r#"{"point":[0,0,0],"max_distance":"-inf"}"#,
                "max_distance must be 0 or more (inf for no limit), got -inf",
            ),
            (
                r#"{"point":[0,0,0],"id":{"a":1}}"#,
                r#""id" must be a string, a number, true, false or null, got an object"#,
            ),
            (
                r#"{"point":[0,0,0],"id":[1]}"#,
                r#""id" must be a string, a number, true, false or null, got an array"#,
            ),
            (
                r#"{"point":[0,0,0],"point":[0,0,0]}"#,
                r#"the field "point" is given twice"#,
            ),
            (
                "[1,2,3]",
                "expected a point object such as {\"point\":[0,0,0]}, got [1,2,3]",
            ),
            ("\"p\"", "got a string (\"p\")"),
            ("17", "got a number (17)"),
            (
                r#"{"point":[0,0,0]} x"#,
                "not valid JSON: unexpected text after the value (column 19)",
            ),
            (
                r#"{"point":[0,0,0] "id":1}"#,
                r#"not valid JSON: expected "," or "}" after a field (column 18)"#,
            ),
            (
                r#"{"point":[0,0,0]"#,
                "not valid JSON: an object is not closed with }",
            ),
            (r#"{"point":[0,0,0],}"#, "no trailing comma"),
            (
                r#"{point:[0,0,0]}"#,
                "field names must be strings in double quotes",
            ),
            (
                r#"{"point":[0,-1e400,0]}"#,
                r#"a number in "point" is too large: -1e400 (beyond the 64-bit float range, about ±1.8e308)"#,
            ),
            (
                r#"{"point":[0,0,0],"max_distance":{}}"#,
                r#""max_distance" must be a number, null or "inf", got an object"#,
            ),
            (r#"{"point":[NaN,0,0]}"#, "not valid JSON: expected a value"),
            (
                &format!(r#"{{"point":[0,0,1{}]}}"#, "0".repeat(400)),
                &format!("too large: 1{}... (beyond", "0".repeat(39)),
            ),
            ("", "an empty array element"),
        ];
        for (text, want) in cases {
            let e = error_of(text);
            assert!(e.contains(want), "{text}: {e}");
            for word in [
                "struct",
                "JsonPoint",
                "Distance",
                "enum",
                "sequence",
                "map",
                "::",
                "`",
                "f64",
                "EOF",
                "a ray",
                "ray object",
            ] {
                assert!(!e.contains(word), "{text}: {e}");
            }
        }
    }

    #[test]
    fn json_lines_with_ids_blank_lines_and_bad_lines() {
        let text = "{\"point\":[1,2,3],\"id\":7}\n\n  {\"point\":[4,5,6],\"max_distance\":2,\"id\":\"b\"}\r\n\
                    {\"point\":[7,8]}\n{\"point\":[0,0,0] \"id\":3}\n{\"point\":[9,9,9]}";
        let (points, ids) = read("p.jsonl", text.as_bytes()).unwrap();
        assert_eq!(ids, None);
        let lines: Vec<u64> = points.iter().map(|p| p.line).collect();
        assert_eq!(lines, [1, 3, 4, 5, 6]);
        assert_eq!(points[0].id, Some(RayId("7".into())));
        assert_eq!(points[1].id, Some(RayId("\"b\"".into())));
        let p = points[1].point.as_ref().unwrap();
        assert_eq!(
            (p.position, p.max_distance),
            (DVec3::new(4.0, 5.0, 6.0), 2.0)
        );
        assert_eq!(
            points[2].point,
            Err("\"point\" must be an array of 3 numbers, got [7,8]".to_string())
        );
        // The column counts from the start of the line.
        assert_eq!(
            points[3].point,
            Err("not valid JSON: expected \",\" or \"}\" after a field (column 18)".to_string())
        );
        assert!(points[4].point.is_ok());
        // Indented: the column is the file's, not the trimmed line's.
        let (points, _) = read("p.jsonl", b"   {\"point\" [0,0,0]}\n").unwrap();
        assert!(
            points[0]
                .point
                .as_ref()
                .unwrap_err()
                .ends_with("(column 13)"),
            "{:?}",
            points[0].point
        );
    }

    #[test]
    fn a_json_array_is_streamed_with_ids() {
        let text = "[\n  {\"point\":[1,2,3],\"id\":\"a\"},\n  {\"point\":[4,5,6],\"id\":1.50,\
                    \"max_distance\":\"inf\"},\n  {\"point\":[7,8,9]}, {\"point\":[0,0,0]}\n]\n";
        for chunk in [1, 2, 100] {
            let (points, ids) =
                read_with("p.json", text.as_bytes(), chunk, PointDefaults::default()).unwrap();
            assert_eq!(ids, None);
            let lines: Vec<u64> = points.iter().map(|p| p.line).collect();
            assert_eq!(lines, [2, 3, 4, 4]);
            let ids: Vec<Option<&str>> = points
                .iter()
                .map(|p| p.id.as_ref().map(|i| &*i.0))
                .collect();
            assert_eq!(ids, [Some("\"a\""), Some("1.50"), None, None]);
            assert!(points.iter().all(|p| p.point.is_ok()));
            assert_eq!(points[3].point.as_ref().unwrap().position, DVec3::ZERO);
        }
        let (points, _) = read("p.json", b"[]").unwrap();
        assert!(points.is_empty());
        let (points, _) = read("p.json", b"  [ \n ]  \n").unwrap();
        assert!(points.is_empty());
    }

    #[test]
    fn a_json_syntax_error_is_named_at_its_line_and_column() {
        // The third element, broken on the second of its lines.
        let text = "[{\"point\":[1,2,3]},\n {\"point\":[4,5,6]}, {\"point\":\n   [7,8 9], \"id\":\"c\"},\n {\"point\":[0,0,0],\"id\":\"d\"}]";
        let (points, _) = read("p.json", text.as_bytes()).unwrap();
        assert_eq!(points.len(), 4);
        assert_eq!(points[2].line, 3);
        assert_eq!(
            points[2].point,
            Err("not valid JSON: expected \",\" or \"]\" after an array element (column 9)".into())
        );
        assert_eq!(points[3].line, 4);
        assert!(points[3].point.is_ok());
        // On the element's own line, the column counts from the start of that line.
        let (points, _) = read(
            "p.json",
            b"[{\"point\":[1,2,3]}, {\"point\":[4,5,6] \"id\":2}]",
        )
        .unwrap();
        assert_eq!(
            points[1].point,
            Err("not valid JSON: expected \",\" or \"}\" after a field (column 38)".into())
        );
        // A bad point that is valid JSON keeps its id.
        let (points, _) = read("p.json", b"[{\"point\":[1,2],\"id\":\"k\"}]").unwrap();
        assert_eq!(points[0].id, Some(RayId("\"k\"".into())));
        assert!(points[0].point.is_err());
    }

    #[test]
    fn what_is_not_an_array_stops_the_reading() {
        let e = read("p.json", b"{\"point\":[1,2,3]}\n").unwrap_err();
        assert_eq!(
            e,
            "p.json:1: a JSON point file must be an array of point objects; one object per \
             line is JSON Lines (a .jsonl name reads it)"
        );
        let e = read("p.json", b"\n\n17").unwrap_err();
        assert_eq!(
            e,
            "p.json:3: a JSON point file must be an array of point objects"
        );
        let e = read("p.json", b"[{\"point\":[1,2,3]},\n{\"point\":[4,5,6]}").unwrap_err();
        assert_eq!(e, "p.json:2: the JSON array is not closed with ]");
        let e = read("p.json", b"[{\"point\":[1,2,3]}] []").unwrap_err();
        assert_eq!(e, "p.json:1: unexpected data after the closing ]");
        // An empty element is a bad point, not the end.
        let (points, _) = read("p.json", b"[{\"point\":[1,2,3]},,{\"point\":[1,2,3]}]").unwrap();
        assert_eq!(points.len(), 3);
        assert_eq!(
            points[1].point,
            Err("an empty array element (one comma too many?)".into())
        );
    }

    #[test]
    fn json_numbers_keep_full_precision() {
        // Random 17-digit decimals read exactly as Rust's parser (correctly rounded)
        // reads them.
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut text = String::new();
        let mut want = Vec::new();
        for _ in 0..3000 {
            let mut xyz = [String::new(), String::new(), String::new()];
            for c in &mut xyz {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let mantissa = seed % 100_000_000_000_000_000;
                let exp = (seed >> 59) as i32 - 30;
                *c = format!("{mantissa}e{exp}");
            }
            want.push(xyz.clone().map(|c| c.parse::<f64>().unwrap()));
            text += &format!("{{\"point\":[{},{},{}]}}\n", xyz[0], xyz[1], xyz[2]);
        }
        text += "{\"point\":[1e38,-3.4e38,9007199254740993]}\n";
        want.push([1e38, -3.4e38, 9007199254740992.0]);
        let (points, _) = read("p.jsonl", text.as_bytes()).unwrap();
        for (p, w) in points.iter().zip(&want) {
            let got = p.point.as_ref().unwrap().position.to_array();
            assert_eq!(
                got.map(f64::to_bits),
                w.map(f64::to_bits),
                "line {}",
                p.line
            );
        }
        assert_eq!(points.len(), want.len());
    }
}
