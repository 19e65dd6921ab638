//! Ray input, through the binary: CSV with a header in any column order (extra
//! columns ignored), headerless CSV, JSON Lines and JSON arrays giving the same
//! hits, a byte-order mark, and bad ray lines of every kind named by file and line
//! number (through BOMs, CRLF, comments, blanks, quotes and chunk boundaries),
//! stopping the run, skipped with a warning or recorded in place.

use crate::support::records::{HitRecord, records};
use crate::support::{Scratch, cast, raypick};

#[test]
fn csv_rays_with_a_header_in_any_order_give_full_records() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let out = cast(
        &m,
        &[],
        "id,dz,dy,dx,oz,oy,ox,extra\nfront,-1,0,0,5,0,0,x\nmiss,-1,0,0,5,3,0,y\n",
    )
    .success()
    .get_output()
    .stdout
    .clone();
    let r = records(&out);
    assert_eq!(r.len(), 2);
    assert_eq!(r[0].id, Some(serde_json::json!("front")));
    assert!(r[0].hit);
    let t = r[0].t.unwrap();
    assert!((4.0..4.01).contains(&t), "{t}");
    assert_eq!(r[0].front_facing, Some(true));
    assert!(r[0].geometric_normal.unwrap()[2] > 0.99);
    assert_eq!(r[0].mesh_name.as_deref(), Some("unnamed_object"));
    assert_eq!(r[0].node, None);
    assert_eq!(
        r[1],
        HitRecord {
            ray: 1,
            id: Some(serde_json::json!("miss")),
            hit: false,
            ..HitRecord::default()
        }
    );
    // The record's field order is the documented one (docs/hit-records.md).
    let line = String::from_utf8_lossy(&out)
        .lines()
        .next()
        .unwrap()
        .to_string();
    let order = [
        "\"ray\"",
        "\"id\"",
        "\"hit\"",
        "\"t\"",
        "\"position\"",
        "\"u\"",
        "\"v\"",
        "\"triangle\"",
        "\"face\"",
        "\"mesh\"",
        "\"mesh_name\"",
        "\"primitive\"",
        "\"node\"",
        "\"node_name\"",
        "\"instance\"",
        "\"material\"",
        "\"front_facing\"",
        "\"geometric_normal\"",
        "\"normal\"",
    ];
    let pos: Vec<usize> = order
        .iter()
        .map(|k| line.find(k).unwrap_or_else(|| panic!("{k} in {line}")))
        .collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{line}");
    assert!(!line.contains(' '), "compact JSON: {line}");
}

#[test]
fn headerless_csv_jsonl_and_json_give_the_same_hits() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let csv = "# a comment\n0.1,0.2,5,0,0,-1\n\n0,0,-5,0,0,1,0,100\n";
    let jsonl = "{\"origin\":[0.1,0.2,5],\"direction\":[0,0,-1]}\n\n{\"origin\":[0,0,-5],\"direction\":[0,0,1],\"tmin\":0,\"tmax\":100}\n";
    let json = "[\n {\"origin\":[0.1,0.2,5],\"direction\":[0,0,-1]},\n {\"origin\":[0,0,-5],\"direction\":[0,0,1],\"tmin\":0,\"tmax\":100}\n]\n";
    let a = records(&cast(&m, &[], csv).success().get_output().stdout);
    let b = records(&cast(&m, &[], jsonl).success().get_output().stdout);
    let json_out = cast(&m, &["--format", "json"], json)
        .success()
        .get_output()
        .stdout
        .clone();
    let c: Vec<HitRecord> = serde_json::from_slice(&json_out).unwrap();
    assert_eq!(a.len(), 2);
    assert_eq!(a, b);
    assert_eq!(a, c);
    let text = String::from_utf8(json_out).unwrap();
    assert!(
        text.starts_with("[\n{\"ray\":0,") && text.ends_with("}\n]\n"),
        "{text}"
    );
}

#[test]
fn bad_ray_lines_stop_with_the_file_and_line() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let rays = dir.file(
        "rays.csv",
        "ox,oy,oz,dx,dy,dz\n0,0,5,0,0,-1\n0,0,5,0,0,0\n0,0,5,0,0,-1\n",
    );
    let a = raypick()
        .arg("cast")
        .arg(&m)
        .arg("--rays")
        .arg(&rays)
        .assert()
        .code(2);
    let out = a.get_output();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("rays.csv:3:") && err.contains("direction is zero"),
        "{err}"
    );
    assert_eq!(records(&out.stdout).len(), 1, "what came before is written");
    // skip: warning, and ray numbers keep their data-line index.
    let a = raypick()
        .arg("cast")
        .arg(&m)
        .arg("--rays")
        .arg(&rays)
        .args(["--on-error", "skip"])
        .assert()
        .success();
    let r = records(&a.get_output().stdout);
    assert_eq!(r.iter().map(|r| r.ray).collect::<Vec<_>>(), [0, 2]);
    assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("rays.csv:3"));
    // record: an error record in place.
    let out = raypick()
        .arg("cast")
        .arg(&m)
        .arg("--rays")
        .arg(&rays)
        .args(["--on-error", "record"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let lines: Vec<String> = String::from_utf8(out)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines[1], "{\"ray\":1,\"error\":\"direction is zero\"}");
    let out = raypick()
        .arg("cast")
        .arg(&m)
        .arg("--rays")
        .arg(&rays)
        .args([
            "--on-error",
            "record",
            "--format",
            "csv",
            "--fields",
            "ray,hit",
        ])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(
        String::from_utf8(out).unwrap(),
        "ray,hit,error\n0,true,\n1,,direction is zero\n2,true,\n"
    );
}

#[test]
fn every_kind_of_bad_ray_is_named() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let cases = [
        ("0,0,nan,0,0,1\n", "origin"),
        ("0,0,0,inf,0,1\n", "direction"),
        ("0,0,0,0,0,1,5,1\n", "tmin"),
        ("0,0,0,0,0\n", "expected 6 numbers"),
        ("0,0,0,0,0,1,2\n", "expected 6 numbers"),
        (
            "{\"origin\":[0,0],\"direction\":[0,0,1]}\n",
            "must be an array of 3 numbers",
        ),
        ("{\"origin\":[0,0,0]}\n", "direction"),
        (
            "{\"origin\":[0,0,0],\"direction\":[0,0,1]}\n{oops\n",
            "<stdin>:2:",
        ),
        ("[{\"origin\":[0,0,0],\"direction\":[0,0,1]}", "not closed"),
        ("ox,oy,oz,dx,dy\n", "\"dz\""),
        ("ox,oy,oz,dx,dy,dz\n1,2,x,0,0,1\n", "oz is not a number"),
    ];
    for (input, want) in cases {
        let a = cast(&m, &[], input).code(2);
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(err.contains(want), "{input:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("internal error"),
            "{err}"
        );
    }
    cast(&m, &["--tmin", "2", "--tmax", "1"], "")
        .code(2)
        .stderr(predicates::str::contains("--tmin"));
    cast(&m, &[], "").success().stdout("");
}

#[test]
fn line_numbers_survive_bom_crlf_comments_blanks_and_quotes() {
    let dir = Scratch::new();
    let m = dir.sphere();
    // Enough rays for several chunks, so that lines are cut where chunks end.
    let mut text = String::from("\u{feff}# rays\r\n\r\nox,oy,oz,dx,dy,dz,id\r\n");
    let mut line = 3;
    let mut bad = Vec::new();
    for i in 0..70_000u32 {
        line += 1;
        match i % 9_973 {
            1 => {
                text.push_str("   \r\n# comment, \"quoted\"\r\n");
                line += 2;
                text.push_str(&format!("0,0,5,0,0,-1,\"a,{i}\"\r\n"));
            }
            2 => {
                text.push_str(&format!("0, \"0\" ,5,0,0,0,{i}\r\n"));
                bad.push((i, line, "direction is zero", "direction is zero"));
            }
            3 => {
                text.push_str(&format!("0,0,five,0,0,-1,{i}\r\n"));
                bad.push((
                    i,
                    line,
                    "oz is not a number: \"five\"",
                    "\"oz is not a number: \"\"five\"\"\"",
                ));
            }
            _ => text.push_str(&format!("0,0,5,0,0.{},-1,{i}\r\n", i % 10)),
        }
    }
    let rays = dir.file("rays.csv", &text);
    let run = |threads: &str, on_error: &str| {
        raypick()
            .args(["--threads", threads, "cast"])
            .arg(&m)
            .arg("--rays")
            .arg(&rays)
            .args(["--on-error", on_error, "--format", "csv"])
            .args(["--fields", "ray,id,hit"])
            .output()
            .unwrap()
    };
    let (first, first_line, first_msg, _) = bad[0];
    for threads in ["1", "2"] {
        let out = run(threads, "fail");
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("rays.csv:{first_line}: {first_msg}")),
            "{err}"
        );
        let stdout = String::from_utf8(out.stdout).unwrap();
        assert_eq!(stdout.lines().count(), 1 + first as usize, "all before it");

        let out = run(threads, "skip");
        assert!(out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        let warnings: Vec<&str> = err.lines().collect();
        assert_eq!(warnings.len(), bad.len(), "{err}");
        for (w, (_, l, msg, _)) in warnings.iter().zip(&bad) {
            assert!(w.contains(&format!("rays.csv:{l}: skipped: {msg}")), "{w}");
        }
        let stdout = String::from_utf8(out.stdout).unwrap();
        assert_eq!(stdout.lines().count(), 1 + 70_000 - bad.len());
        assert!(stdout.contains("\n9974,\"a,9974\",true\n"), "quoted ids");

        let out = run(threads, "record");
        assert!(out.status.success());
        let stdout = String::from_utf8(out.stdout).unwrap();
        let rows: Vec<&str> = stdout.lines().collect();
        assert_eq!(rows.len(), 1 + 70_000);
        for (i, _, _, cell) in &bad {
            assert_eq!(rows[1 + *i as usize], format!("{i},{i},,{cell}"));
        }
    }
    // A line too long to be a ray is named by its number, in any chunk.
    let mut text = String::from("ox,oy,oz,dx,dy,dz\n");
    for _ in 0..40_000 {
        text.push_str("0,0,5,0,0,-1\n");
    }
    text.push_str(&"1,".repeat(600_000));
    text.push_str("\n0,0,5,0,0,-1\n");
    std::fs::write(&rays, &text).unwrap();
    let out = run("2", "skip");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("rays.csv:40002: line is longer than 1048576 bytes"),
        "{err}"
    );
}

#[test]
fn regression_a_byte_order_mark_before_rays_is_skipped() {
    // QA B3: Excel's "CSV UTF-8" and PowerShell write a BOM.
    let dir = Scratch::new();
    let m = dir.sphere();
    for input in [
        "\u{feff}ox,oy,oz,dx,dy,dz\n0,0,5,0,0,-1\n",
        "\u{feff}0,0,5,0,0,-1\n",
        "\u{feff}{\"origin\":[0,0,5],\"direction\":[0,0,-1]}\n",
        "\u{feff}[{\"origin\":[0,0,5],\"direction\":[0,0,-1]}]\n",
    ] {
        let r = records(&cast(&m, &[], input).success().get_output().stdout);
        assert!(r.len() == 1 && r[0].hit, "{input:?}");
    }
}
