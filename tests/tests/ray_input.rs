//! Ray input end to end, through the binary: whitespace-separated rays (as
//! `numpy.savetxt` writes them, `%g` columns, tabs, a whitespace header) give the
//! same records as the comma CSV of the same rays; a bad first row is a data error
//! and a wrong header a header error with a suggestion; JSON and JSON Lines errors
//! are in the user's terms and name the line; numbers in messages are short.

use assert_cmd::Command;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

fn raypick() -> Command {
    Command::cargo_bin("raypick").unwrap()
}

/// A closed unit icosphere at the origin, as OBJ in a temp dir.
fn mesh(dir: &tempfile::TempDir) -> PathBuf {
    let p = dir.path().join("sphere.obj");
    std::fs::write(&p, raypick::generate::icosphere(2, 1.0).to_obj()).unwrap();
    p
}

/// `raypick cast MESH --rays - ARGS` with `stdin` as the rays.
fn cast(mesh: &Path, args: &[&str], stdin: &str) -> Output {
    raypick()
        .arg("cast")
        .arg(mesh)
        .args(["--rays", "-"])
        .args(args)
        .write_stdin(stdin)
        .output()
        .unwrap()
}

fn stdout_of(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn stderr_of(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Rays around the sphere, some hitting it and some missing, with digits to spare.
fn rays() -> Vec<[f64; 6]> {
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..200)
        .map(|i| {
            let (x, y) = (next() * 1.4, next() * 1.4);
            let s = if i % 2 == 0 { 1.0 } else { -1.0 };
            // From a plane in front of the sphere (or behind it), towards -z (+z),
            // a little askew; tiny and large magnitudes for the number formats.
            [x, y, 3.0 * s, next() * 1e-3, next() * 1e-7, -s]
        })
        .collect()
}

/// numpy's `%.18e`: `-1.234500000000000000e+00`.
fn np_e(x: f64) -> String {
    let s = format!("{x:.18e}");
    let (m, e) = s.split_once('e').unwrap();
    let e: i32 = e.parse().unwrap();
    format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
}

/// C's `%g`: 6 significant digits, trailing zeros dropped, exponent form outside
/// [1e-4, 1e6).
fn c_g(x: f64) -> String {
    if x == 0.0 {
        return "0".to_string();
    }
    let s = format!("{x:.5e}");
    let (m, e) = s.split_once('e').unwrap();
    let e: i32 = e.parse().unwrap();
    let strip = |t: String| {
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    };
    if !(-4..6).contains(&e) {
        format!(
            "{}e{}{:02}",
            strip(m.to_string()),
            if e < 0 { '-' } else { '+' },
            e.abs()
        )
    } else {
        strip(format!("{x:.*}", (5 - e).max(0) as usize))
    }
}

/// One line per ray, its cells made by `cell` and joined by `sep`.
fn table(rays: &[[f64; 6]], cell: impl Fn(f64) -> String, sep: &str) -> String {
    rays.iter()
        .map(|r| r.iter().map(|x| cell(*x)).collect::<Vec<_>>().join(sep) + "\n")
        .collect()
}

/// Every record of `stdout`, checked to hold hits and misses both.
fn hits_and_misses(stdout: &str) -> &str {
    assert!(stdout.contains("\"hit\":true"), "{stdout}");
    assert!(stdout.contains("\"hit\":false"), "{stdout}");
    stdout
}

#[test]
fn numpy_style_whitespace_rays_give_the_comma_csv_records() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    let rays = rays();
    let comma = stdout_of(&cast(&m, &[], &table(&rays, |x| x.to_string(), ",")));
    hits_and_misses(&comma);
    // np.savetxt("rays.txt", arr): space-separated %.18e.
    let numpy = table(&rays, np_e, " ");
    assert!(numpy.starts_with(&np_e(rays[0][0])) && numpy.contains("e-0"));
    assert_eq!(stdout_of(&cast(&m, &[], &numpy)), comma);
    // np.savetxt(..., header="ox oy oz dx dy dz") comments its header out.
    let commented = format!("# ox oy oz dx dy dz\n{numpy}");
    let out = stdout_of(&cast(&m, &[], &commented));
    assert_eq!(out, comma);
    // Tabs (np.savetxt(..., delimiter="\t")).
    assert_eq!(stdout_of(&cast(&m, &[], &table(&rays, np_e, "\t"))), comma);
}

#[test]
fn percent_g_tab_and_mixed_whitespace_columns_read_as_their_comma_csv() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    let rays = rays();
    let reference = stdout_of(&cast(&m, &[], &table(&rays, c_g, ",")));
    hits_and_misses(&reference);
    assert!(table(&rays, c_g, " ").contains("e-0"), "%g exponents");
    for sep in [" ", "\t", "   ", " \t ", "\t\t"] {
        let text = table(&rays, c_g, sep);
        assert_eq!(stdout_of(&cast(&m, &[], &text)), reference, "{sep:?}");
    }
    // Runs that differ from line to line, leading and trailing blanks, CRLF.
    let ragged: String = rays
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let seps = [" ", "\t", "  \t", "    "];
            let mut line = String::from(["", "  ", "\t"][i % 3]);
            for (k, x) in r.iter().enumerate() {
                if k > 0 {
                    line.push_str(seps[(i + k) % seps.len()]);
                }
                line.push_str(&c_g(*x));
            }
            line + [" ", "\t", ""][i % 3] + "\r\n"
        })
        .collect();
    assert_eq!(stdout_of(&cast(&m, &[], &ragged)), reference);
}

#[test]
fn a_whitespace_header_names_columns_as_a_comma_header_does() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    let rays = rays();
    let rows = |sep: &str, id: &dyn Fn(usize) -> String| -> String {
        let mut s = ["id", "DZ", "dy", "dx", "weight", "oz", "oy", "ox", "tmax"].join(sep) + "\n";
        for (i, r) in rays.iter().enumerate() {
            let cells = [
                id(i),
                r[5].to_string(),
                r[4].to_string(),
                r[3].to_string(),
                "0.5".to_string(),
                r[2].to_string(),
                r[1].to_string(),
                r[0].to_string(),
                "10".to_string(),
            ];
            s += &(cells.join(sep) + "\n");
            if i % 50 == 7 {
                s += "\n# a comment\n   \n";
            }
        }
        s
    };
    let plain = |i: usize| format!("r{i}");
    let comma = stdout_of(&cast(&m, &[], &rows(",", &plain)));
    hits_and_misses(&comma);
    assert!(comma.contains("\"id\":\"r7\""));
    assert_eq!(stdout_of(&cast(&m, &[], &rows(" ", &plain))), comma);
    assert_eq!(stdout_of(&cast(&m, &[], &rows(" \t", &plain))), comma);
    // Quoted ids: with spaces in a whitespace file, with commas in a comma file.
    let spaced = stdout_of(&cast(&m, &[], &rows(" ", &|i| format!("\"r {i}\""))));
    assert_eq!(spaced.replace("\"r ", "\"r"), comma);
    let commas = stdout_of(&cast(&m, &[], &rows(",", &|i| format!("\"r,{i}\""))));
    assert_eq!(commas.replace("\"r,", "\"r"), comma);
}

#[test]
fn whitespace_rays_keep_line_numbers_and_on_error_modes() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    let text = "\u{feff}# rays\r\n\r\nox oy oz dx dy dz\r\n0 0 3 0 0 -1\r\n0 0 3 0 0 0\r\n\
                # more\r\n0 0 3 0 0 -1 \r\n0 0 3 nope 0 -1\r\n";
    let out = cast(&m, &[], text);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr_of(&out).contains("<stdin>:5: direction is zero"),
        "{}",
        stderr_of(&out)
    );
    assert_eq!(stdout_of_any(&out).lines().count(), 1, "what came before");
    let out = cast(&m, &["--on-error", "skip"], text);
    let err = stderr_of(&out);
    assert!(
        err.contains("<stdin>:5: skipped: direction is zero"),
        "{err}"
    );
    assert!(
        err.contains("<stdin>:8: skipped: dx is not a number: \"nope\""),
        "{err}"
    );
    assert_eq!(stdout_of(&out).lines().count(), 2);
    let out = stdout_of(&cast(&m, &["--on-error", "record"], text));
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[1], "{\"ray\":1,\"error\":\"direction is zero\"}");
    assert_eq!(lines.len(), 4);
}

fn stdout_of_any(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).unwrap()
}

#[test]
fn a_whitespace_co_process_gets_each_answer_before_sending_the_next_ray() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_raypick"))
        .arg("cast")
        .arg(&m)
        .args(["--rays", "-", "--fields", "ray,hit"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    for (i, ray) in ["0 0 3 0 0 -1", "0 5 3\t0 0 -1", "  0 0 -3 0 0 1"]
        .iter()
        .enumerate()
    {
        writeln!(stdin, "{ray}").unwrap();
        stdin.flush().unwrap();
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        let hit = i != 1;
        assert_eq!(line, format!("{{\"ray\":{i},\"hit\":{hit}}}\n"));
    }
    drop(stdin);
    assert!(child.wait().unwrap().success());
}

#[test]
fn a_bad_first_row_is_a_data_error_naming_its_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    for (text, want) in [
        (
            "1,2,x,0,0,1\n0,0,3,0,0,-1\n",
            "<stdin>:1: oz (column 3) is not a number: \"x\"",
        ),
        (
            "1 2 x 0 0 1\n0 0 3 0 0 -1\n",
            "<stdin>:1: oz (column 3) is not a number: \"x\"",
        ),
        (
            "# c\n\n0,0,3,0,0,-1,0,1e\n",
            "<stdin>:3: tmax (column 8) is not a number: \"1e\"",
        ),
        ("0,0,3,0,0\n", "<stdin>:1: expected 6 numbers"),
        ("1 2 3 0 0 1 7\n", "found 7 cells"),
    ] {
        let out = cast(&m, &[], text);
        assert_eq!(out.status.code(), Some(2), "{text:?}");
        let err = stderr_of(&out);
        assert!(err.contains(want), "{text:?}: {err}");
        assert!(!err.contains("header"), "{text:?}: {err}");
    }
    // It is a ray, so skipping it leaves the rays after it.
    let out = cast(&m, &["--on-error", "skip"], "1,2,x,0,0,1\n0,0,3,0,0,-1\n");
    assert_eq!(stdout_of(&out).lines().count(), 1);
    assert!(stdout_of(&out).starts_with("{\"ray\":1,\"hit\":true"));
    // A line in the other separator than the first says so.
    let out = cast(&m, &[], "0,0,3,0,0,-1\n0 0 3 0 0 -1\n");
    let err = stderr_of(&out);
    assert!(
        err.contains("<stdin>:2: expected 6 numbers")
            && err.contains("separated by commas, as on its first line"),
        "{err}"
    );
}

#[test]
fn a_header_with_wrong_names_lists_them_and_suggests_near_misses() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    let out = cast(&m, &[], "ox,oy,oz,dx,dy,d_z\n0,0,3,0,0,-1\n");
    assert_eq!(out.status.code(), Some(2));
    let err = stderr_of(&out);
    assert!(
        err.contains(
            "<stdin>:1: the header has no \"dz\" (did you mean \"d_z\"?) column; found: \"ox\", \
             \"oy\", \"oz\", \"dx\", \"dy\", \"d_z\"; a header needs ox, oy, oz, dx, dy, dz"
        ),
        "{err}"
    );
    let out = cast(&m, &[], "x y z dirx diry dirz\n0 0 3 0 0 -1\n");
    let err = stderr_of(&out);
    for want in [
        "\"ox\" (did you mean \"x\"?)",
        "\"dz\" (did you mean \"dirz\"?)",
    ] {
        assert!(err.contains(want), "{err}");
    }
    let out = cast(&m, &[], "OX\tOY\tOZ\tDX\tDY\tDZ\n0\t0\t3\t0\t0\t-1\n");
    assert!(stdout_of(&out).contains("\"hit\":true"));
}

/// Words that name Rust's types rather than the user's JSON.
const RUST_WORDS: [&str; 9] = [
    "struct", "JsonRay", "Bound", "enum", "sequence", "map", "::", "`", "f64",
];

#[test]
fn every_json_error_is_in_the_users_terms_and_names_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    let good = r#"{"origin":[0,0,3],"direction":[0,0,-1]}"#;
    let cases = [
        (
            r#"{"origin":"a","direction":[0,0,1]}"#,
            r#""origin" must be an array of 3 numbers, got a string ("a")"#,
        ),
        (
            r#"{"origin":[0,0],"direction":[0,0,1]}"#,
            r#""origin" must be an array of 3 numbers, got [0,0]"#,
        ),
        (
            r#"{"origin":[0,0,0,0],"direction":[0,0,1]}"#,
            r#""origin" must be an array of 3 numbers, got [0,0,0,0]"#,
        ),
        (
            r#"{"origin":[0,0,0],"direction":{"x":1}}"#,
            r#""direction" must be an array of 3 numbers, got an object"#,
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,true,1]}"#,
            r#""direction" must be an array of 3 numbers, got [0,true,1]"#,
        ),
        (
            r#"{"origin":[0,0,0],"direction":null}"#,
            r#""direction" must be an array of 3 numbers, got null"#,
        ),
        (r#"{"origin":[0,0,0]}"#, r#"missing field "direction""#),
        (
            r#"{"orign":[0,0,0],"direction":[0,0,1]}"#,
            r#"missing field "origin"; unknown field "orign" (fields: origin, direction, tmin, tmax, id)"#,
        ),
        (r#"{"id":5}"#, r#"missing fields "origin" and "direction""#),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1],"tmin":[0]}"#,
            r#""tmin" must be a number, null, "inf" or "-inf", got [0]"#,
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1],"tmax":"far"}"#,
            r#""tmax" must be a number, null, "inf" or "-inf", got a string ("far")"#,
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1],"id":[1,2]}"#,
            r#""id" must be a string, a number, true, false or null, got an array"#,
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1],"direction":[0,0,1]}"#,
            r#"the field "direction" is given twice"#,
        ),
        (
            "[1, 2]",
            "expected a ray object such as {\"origin\":[0,0,0],\"direction\":[0,0,1]}, got [1,2]",
        ),
        (
            "\"ray\"",
            "expected a ray object such as {\"origin\":[0,0,0],\"direction\":[0,0,1]}, got a string (\"ray\")",
        ),
        (
            "true",
            "expected a ray object such as {\"origin\":[0,0,0],\"direction\":[0,0,1]}, got true",
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1]} {}"#,
            "not valid JSON: unexpected text after the value (column 40)",
        ),
        (
            r#"{"origin":[0,0,0] "direction":[0,0,1]}"#,
            r#"not valid JSON: expected "," or "}" after a field (column 19)"#,
        ),
        (
            r#"{"origin":[0,0,0,"direction":[0,0,1]}"#,
            r#"not valid JSON: expected "," or "]" after an array element (column 29)"#,
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1],}"#,
            "not valid JSON: a comma before ] or }",
        ),
        (
            r#"{origin:[0,0,0],"direction":[0,0,1]}"#,
            "not valid JSON: field names must be strings in double quotes (column 2)",
        ),
        (
            r#"{"origin":[1e999,0,0],"direction":[0,0,1]}"#,
            "not valid JSON: a number is too large",
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1],"id":nil}"#,
            "not valid JSON: expected true, false or null",
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1],"id":}"#,
            "not valid JSON: expected a value",
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1]"#,
            "not valid JSON: an object is not closed with }",
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1],"id":"a"#,
            "not valid JSON: a string is not closed",
        ),
        (
            r#"{"origin":[0,0,0],"direction":[0,0,1"#,
            "not valid JSON: an array is not closed with ]",
        ),
    ];
    for (bad, want) in cases {
        // JSON Lines: the bad object on line 2.
        let out = cast(
            &m,
            &["--input-format", "jsonl"],
            &format!("{good}\n{bad}\n"),
        );
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = stderr_of(&out);
        assert!(err.contains(&format!("<stdin>:2: {want}")), "{bad}: {err}");
        for word in RUST_WORDS {
            assert!(!err.contains(word), "{bad}: {err}");
        }
        // A JSON array, pretty-printed: the bad element on line 3 (unless it
        // breaks the array itself, which the array's own errors cover).
        if bad.matches('{').count() != bad.matches('}').count()
            || bad.matches('[').count() != bad.matches(']').count()
            || bad.contains("} {")
            || bad.contains('"') && bad.matches('"').count() % 2 == 1
        {
            continue;
        }
        let out = cast(
            &m,
            &["--input-format", "json"],
            &format!("[\n  {good},\n  {bad}\n]\n"),
        );
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = stderr_of(&out);
        // Columns in the array count from the start of the line, two spaces in.
        let want = match want.rsplit_once("(column ") {
            Some((head, n)) => {
                let n: u32 = n.trim_end_matches(')').parse().unwrap();
                format!("{head}(column {})", n + 2)
            }
            None => want.to_string(),
        };
        assert!(err.contains(&format!("<stdin>:3: {want}")), "{bad}: {err}");
        for word in RUST_WORDS {
            assert!(!err.contains(word), "{bad}: {err}");
        }
    }
}

#[test]
fn json_array_errors_name_the_line_and_column_in_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    let good = r#"{"origin":[0,0,3],"direction":[0,0,-1]}"#;
    // One line, the second element broken: its column counts from the line start.
    let text = format!("[{good}, {{\"origin\":[0,0,0] \"direction\":[0,0,1]}}]");
    let err = stderr_of(&cast(&m, &[], &text));
    assert!(
        err.contains(
            "<stdin>:1: not valid JSON: expected \",\" or \"}\" after a field (column 61)"
        ),
        "{err}"
    );
    // An element over several lines: a syntax error at its own line, a wrong value
    // at the element's first line.
    let text = format!("[\n{good},\n  {{\"origin\":[0,0,0],\n   \"direction\":[0,0 1]}}\n]");
    let err = stderr_of(&cast(&m, &[], &text));
    assert!(
        err.contains(
            "<stdin>:4: not valid JSON: expected \",\" or \"]\" after an array element (column 21)"
        ),
        "{err}"
    );
    let text = format!("[\n{good},\n  {{\"origin\":[0,0,0],\n   \"direction\":\"up\"}}\n]");
    let err = stderr_of(&cast(&m, &[], &text));
    assert!(err.contains("<stdin>:3: \"direction\" must be"), "{err}");
    // A trailing comma, an object where an array belongs, a stray brace.
    let err = stderr_of(&cast(
        &m,
        &["--input-format", "json"],
        &format!("[{good},]"),
    ));
    assert!(err.contains("<stdin>:1: an empty array element"), "{err}");
    let err = stderr_of(&cast(&m, &["--input-format", "json"], &format!("{good}\n")));
    assert!(err.contains("--input-format jsonl"), "{err}");
    let out = cast(&m, &["--on-error", "skip"], &format!("[{good}}},\n{good}]"));
    assert!(stderr_of(&out).contains("<stdin>:1: skipped: not valid JSON"));
    assert_eq!(stdout_of(&out).lines().count(), 1, "the element after it");
    // A bad ray keeps its id in an error record.
    let out = stdout_of(&cast(
        &m,
        &["--on-error", "record"],
        "{\"origin\":\"a\",\"direction\":[0,0,1],\"id\":1.50}\n",
    ));
    assert!(
        out.starts_with("{\"ray\":0,\"id\":1.50,\"error\":"),
        "{out}"
    );
}

#[test]
fn large_and_tiny_numbers_in_messages_are_short() {
    let dir = tempfile::tempdir().unwrap();
    let m = mesh(&dir);
    for (text, want) in [
        (
            "1e39,0,0,0,0,1\n",
            "<stdin>:1: origin (1e39, 0, 0) is not finite",
        ),
        (
            "1e39 0 0 0 0 1\n",
            "<stdin>:1: origin (1e39, 0, 0) is not finite",
        ),
        (
            "{\"origin\":[1e39,0,0],\"direction\":[0,0,1]}\n",
            "<stdin>:1: origin (1e39, 0, 0) is not finite",
        ),
        (
            "0,0,0,1e300,2.5e-300,1\n",
            "direction (1e300, 2.5e-300, 1) is not finite",
        ),
        (
            "0,0,0,0,0,1,1e30,1e-30\n",
            "tmin (1e30) is greater than tmax (1e-30)",
        ),
    ] {
        let err = stderr_of(&cast(&m, &[], text));
        assert!(err.contains(want), "{text:?}: {err}");
        assert!(!err.contains("00000000"), "{err}");
    }
}
