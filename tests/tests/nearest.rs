//! `nearest`, `sdf` and `bench`'s point queries as processes: closest points,
//! signed distances, inside and winding numbers against hand-computed values and
//! f64 brute force; point input formats, ids and output formats; largest
//! distances and dropped misses; bad points under each `--on-error`; fields and
//! signs, and the fields of the other kind refused; byte-identical output for any
//! thread count; empty meshes; `sdf` grids read back from `.npy` and raw files and
//! compared with `nearest` at the documented cell centres; `bench` JSON; a closed
//! stdout.

use glam::DVec3;
use raypick::random::SplitMix64;
use serde_json::Value;
use std::io::{BufRead, Write};
use std::path::Path;

use crate::support::oracle::{closest_point_f64, winding_f64};
use crate::support::scenes::sphere_mesh;
use crate::support::{Scratch, fails, jsonl, ok, raypick, raypick_process, s};

/// The unit cube [0, 1]³ as six outward-facing quads (counter-clockwise seen
/// from outside): z = 0, z = 1, y = 0, x = 1, y = 1, x = 0.
const CUBE_OBJ: &str = "\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
";

/// `raypick nearest MESH ARGS` with `points` on stdin, expecting success: the
/// JSON Lines records.
fn nearest(mesh: &Path, args: &[&str], points: &str) -> Vec<Value> {
    jsonl(&nearest_bytes(mesh, args, points))
}

/// [`nearest`]'s raw stdout.
fn nearest_bytes(mesh: &Path, args: &[&str], points: &str) -> Vec<u8> {
    let out = raypick()
        .arg("nearest")
        .arg(mesh)
        .args(args)
        .write_stdin(points)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "nearest {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// `raypick nearest MESH ARGS` with `points` on stdin, expecting exit code 2:
/// stdout and stderr.
fn nearest_fails(mesh: &Path, args: &[&str], points: &str) -> (Vec<u8>, String) {
    let out = raypick()
        .arg("nearest")
        .arg(mesh)
        .args(args)
        .write_stdin(points)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "nearest {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        out.stdout,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn num(r: &Value, key: &str) -> f64 {
    r[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {r}"))
}

fn boolean(r: &Value, key: &str) -> bool {
    r[key]
        .as_bool()
        .unwrap_or_else(|| panic!("{key} is not a boolean in {r}"))
}

fn vec3(r: &Value, key: &str) -> DVec3 {
    let a = r[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} is not an array in {r}"));
    assert_eq!(a.len(), 3, "{key} in {r}");
    DVec3::new(
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    )
}

/// The keys of each JSON Lines record, in the order they are written
/// (`serde_json::Value` sorts them).
fn line_keys(bytes: &[u8]) -> Vec<Vec<String>> {
    struct Keys(Vec<String>);
    impl<'de> serde::Deserialize<'de> for Keys {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Keys, D::Error> {
            struct Visit;
            impl<'de> serde::de::Visitor<'de> for Visit {
                type Value = Keys;
                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("an object")
                }
                fn visit_map<A: serde::de::MapAccess<'de>>(
                    self,
                    mut m: A,
                ) -> Result<Keys, A::Error> {
                    let mut keys = Vec::new();
                    while let Some((k, _)) = m.next_entry::<String, serde::de::IgnoredAny>()? {
                        keys.push(k);
                    }
                    Ok(Keys(keys))
                }
            }
            d.deserialize_map(Visit)
        }
    }
    String::from_utf8_lossy(bytes)
        .lines()
        .map(|l| serde_json::from_str::<Keys>(l).unwrap().0)
        .collect()
}

/// Points as headerless CSV, in full f64 precision.
fn csv_points(points: &[DVec3]) -> String {
    points
        .iter()
        .map(|p| format!("{},{},{}\n", p.x, p.y, p.z))
        .collect()
}

/// The icosphere's triangles in f64.
fn sphere_triangles() -> Vec<[DVec3; 3]> {
    let m = sphere_mesh();
    m.triangles
        .iter()
        .map(|t| t.map(|i| m.positions[i as usize].as_dvec3()))
        .collect()
}

/// The distance from `p` to the nearest of `tris`, by brute force.
fn brute_distance(tris: &[[DVec3; 3]], p: DVec3) -> f64 {
    tris.iter()
        .map(|t| closest_point_f64(t, p).0)
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// The winding number of `tris` at `p`, summed triangle by triangle.
fn brute_winding(tris: &[[DVec3; 3]], p: DVec3) -> f64 {
    tris.iter().map(|t| winding_f64(t, p)).sum()
}

/// The cells of one CSV line, with RFC 4180 quotes.
fn csv_cells(line: &str) -> Vec<String> {
    let mut cells = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                chars.next();
                cells.last_mut().unwrap().push('"');
            }
            '"' => quoted = !quoted,
            ',' if !quoted => cells.push(String::new()),
            c => cells.last_mut().unwrap().push(c),
        }
    }
    cells
}

/// CSV text as rows of (column name, cell) maps, by its header.
fn csv_rows(text: &str) -> (Vec<String>, Vec<std::collections::HashMap<String, String>>) {
    let mut lines = text.lines();
    let header = csv_cells(lines.next().expect("a header"));
    let rows = lines
        .map(|l| {
            let cells = csv_cells(l);
            assert_eq!(cells.len(), header.len(), "{l}");
            header.iter().cloned().zip(cells).collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn points_around_the_unit_cube_get_hand_computed_answers() {
    let dir = Scratch::new();
    let cube = dir.file("cube.obj", CUBE_OBJ);
    let half = 0.5f64.sqrt();
    // (point, distance, closest point, inside, the face's outward normal when the
    // closest point is inside a face)
    let cases: [(DVec3, f64, DVec3, bool, Option<DVec3>); 8] = [
        (
            DVec3::new(2.0, 0.5, 0.5),
            1.0,
            DVec3::new(1.0, 0.5, 0.5),
            false,
            Some(DVec3::X),
        ),
        (
            DVec3::new(0.5, 0.5, -3.0),
            3.0,
            DVec3::new(0.5, 0.5, 0.0),
            false,
            Some(DVec3::NEG_Z),
        ),
        (
            DVec3::new(0.5, 0.3, 0.4),
            0.3,
            DVec3::new(0.5, 0.0, 0.4),
            true,
            Some(DVec3::NEG_Y),
        ),
        (
            DVec3::new(0.2, 0.5, 0.55),
            0.2,
            DVec3::new(0.0, 0.5, 0.55),
            true,
            Some(DVec3::NEG_X),
        ),
        (
            DVec3::new(0.6, 0.7, 0.9),
            0.1,
            DVec3::new(0.6, 0.7, 1.0),
            true,
            Some(DVec3::Z),
        ),
        (
            DVec3::new(2.0, 2.0, 2.0),
            3f64.sqrt(),
            DVec3::ONE,
            false,
            None,
        ),
        (
            DVec3::new(-0.5, 1.5, 0.5),
            half,
            DVec3::new(0.0, 1.0, 0.5),
            false,
            None,
        ),
        (
            DVec3::new(1e4, 0.5, 0.5),
            9999.0,
            DVec3::new(1.0, 0.5, 0.5),
            false,
            Some(DVec3::X),
        ),
    ];
    let points: Vec<DVec3> = cases.iter().map(|c| c.0).collect();
    let records = nearest(&cube, &[], &csv_points(&points));
    assert_eq!(records.len(), cases.len());
    for (k, (r, (p, d, closest, inside, normal))) in records.iter().zip(cases).enumerate() {
        assert_eq!(r["index"], k, "{r}");
        assert!((vec3(r, "point") - p).length() < 1e-6, "{r}");
        assert!(boolean(r, "hit"), "{r}");
        let tol = 1e-6 * d.max(1.0);
        assert!((num(r, "distance") - d).abs() < tol, "{p}: {r}");
        let sign = if inside { -1.0 } else { 1.0 };
        assert!(
            (num(r, "signed_distance") - sign * d).abs() < tol,
            "{p}: {r}"
        );
        assert_eq!(boolean(r, "inside"), inside, "{p}: {r}");
        let w = num(r, "winding_number");
        assert!(
            (w - if inside { 1.0 } else { 0.0 }).abs() < 0.01,
            "{p}: {r}"
        );
        let at = vec3(r, "position");
        assert!((at - closest).length() < 1e-5, "{p}: {r}");
        assert!(((at - p).length() - num(r, "distance")).abs() < tol, "{r}");
        assert_eq!(boolean(r, "front_facing"), !inside, "{p}: {r}");
        if let Some(n) = normal {
            assert!((vec3(r, "geometric_normal") - n).length() < 1e-6, "{r}");
        }
    }
}

#[test]
fn sphere_points_match_brute_force_distances_and_winding_sums() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let tris = sphere_triangles();
    let mut rng = SplitMix64::new(11);
    // Radii well away from the surface (its faces lie within 0.01 of r = 1), and
    // the centre.
    let radii = [0.0, 0.25, 0.6, 0.9, 1.1, 1.5, 3.0, 40.0];
    let points: Vec<DVec3> = (0..120)
        .map(|i| rng.unit_vector().as_dvec3() * radii[i % radii.len()])
        .collect();
    let fast = nearest(&m, &[], &csv_points(&points));
    let exact = nearest(
        &m,
        &[
            "--winding",
            "exact",
            "--fields",
            "index,winding_number,inside",
        ],
        &csv_points(&points),
    );
    assert_eq!((fast.len(), exact.len()), (points.len(), points.len()));
    for ((p, r), e) in points.iter().zip(&fast).zip(&exact) {
        let p = *p;
        let want = brute_distance(&tris, p);
        let d = num(r, "distance");
        let tol = 1e-5 * want.max(1.0);
        assert!((d - want).abs() < tol, "{p}: {d} vs {want}");
        let inside = p.length() < 1.0;
        assert_eq!(boolean(r, "inside"), inside, "{p}: {r}");
        assert_eq!(boolean(e, "inside"), inside, "{p}: {e}");
        let sign = if inside { -1.0 } else { 1.0 };
        assert!((num(r, "signed_distance") - sign * want).abs() < tol, "{r}");
        // The closest point is on the reported triangle, at the distance.
        let at = vec3(r, "position");
        assert!(((at - p).length() - want).abs() < tol, "{p}: {r}");
        let tri = &tris[r["triangle"].as_u64().unwrap() as usize];
        assert!(closest_point_f64(tri, at).0.sqrt() < 1e-5, "{p}: {r}");
        assert!(
            (closest_point_f64(tri, p).0.sqrt() - want).abs() < tol,
            "{r}"
        );
        assert_eq!(boolean(r, "front_facing"), !inside, "{p}: {r}");
        let w = brute_winding(&tris, p);
        assert!(
            (w - if inside { 1.0 } else { 0.0 }).abs() < 1e-6,
            "{p}: {w}"
        );
        assert!(
            (num(e, "winding_number") - w).abs() < 1e-5,
            "{p}: {e} vs {w}"
        );
        assert!(
            (num(r, "winding_number") - w).abs() < 0.01,
            "{p}: {r} vs {w}"
        );
    }
}

#[test]
fn every_point_input_format_gives_the_same_records_and_echoes_ids() {
    let dir = Scratch::new();
    let cube = dir.file("cube.obj", CUBE_OBJ);
    let fields = ["--fields", "index,id,point,hit,distance,inside,position"];
    // The same three points (the second inside) and ids in every format.
    let csv_header =
        "id,z,y,x,colour\n\"a,b\",0.5,0.5,2,red\n7,0.25,0.5,0.5,blue\nc,0.5,-1,0.5,x\n";
    let headerless = "2,0.5,0.5,,\"a,b\"\n0.5,0.5,0.25,,7\n0.5,-1,0.5,,c\n";
    // Separated by spaces, the first id holds a space instead of a comma.
    let spaces = "# x y z max_distance id\n\n2 0.5\t0.5  inf \"a b\"\n  0.5 0.5 0.25 inf 7\n\n0.5 -1 0.5 inf c\n";
    let lines = "{\"point\":[2,0.5,0.5],\"id\":\"a,b\"}\n{\"id\":7,\"point\":[0.5,0.5,0.25]}\n\n{\"point\":[0.5,-1,0.5],\"id\":\"c\"}\n";
    let array = "[\n {\"point\":[2,0.5,0.5],\"id\":\"a,b\"},\n {\"point\":[0.5,0.5,0.25],\"id\":7},\n {\"point\":[0.5,-1,0.5],\"id\":\"c\"}\n]\n";
    let from_file = |name: &str, text: &str, extra: &[&str]| {
        let p = dir.file(name, text);
        let mut args = vec!["--points", s(&p)];
        args.extend_from_slice(extra);
        args.extend_from_slice(&fields);
        nearest(&cube, &args, "")
    };
    let runs = [
        ("csv header, stdin", nearest(&cube, &fields, csv_header)),
        ("csv header, -", {
            let mut a = vec!["--points", "-"];
            a.extend_from_slice(&fields);
            nearest(&cube, &a, csv_header)
        }),
        ("headerless csv", from_file("p.csv", headerless, &[])),
        ("spaces", from_file("cloud.xyz", spaces, &[])),
        ("spaces, stdin", nearest(&cube, &fields, spaces)),
        ("jsonl, stdin", nearest(&cube, &fields, lines)),
        ("jsonl", from_file("p.jsonl", lines, &[])),
        (
            "jsonl named",
            from_file("p.dat", lines, &["--input-format", "jsonl"]),
        ),
        ("json", from_file("p.json", array, &[])),
        ("json, stdin", nearest(&cube, &fields, array)),
    ];
    let want = &runs[0].1;
    assert_eq!(want.len(), 3);
    let ids: Vec<&Value> = want.iter().map(|r| &r["id"]).collect();
    assert_eq!(
        ids,
        [&Value::from("a,b"), &Value::from(7), &Value::from("c")]
    );
    let d: Vec<f64> = want.iter().map(|r| num(r, "distance")).collect();
    assert_eq!(d, [1.0, 0.25, 1.0]);
    let inside: Vec<bool> = want.iter().map(|r| boolean(r, "inside")).collect();
    assert_eq!(inside, [false, true, false]);
    assert_eq!(vec3(&want[1], "point"), DVec3::new(0.5, 0.5, 0.25));
    assert_eq!(vec3(&want[2], "position"), DVec3::new(0.5, 0.0, 0.5));
    let mut want_spaces = want.clone();
    want_spaces[0]["id"] = Value::from("a b");
    for (name, got) in &runs {
        if name.starts_with("spaces") {
            assert_eq!(got, &want_spaces, "{name}");
        } else {
            assert_eq!(got, want, "{name}");
        }
    }
    // Without ids there is no id field.
    let out = nearest_bytes(&cube, &[], "2,0.5,0.5\n");
    assert_eq!(line_keys(&out)[0][..3], ["index", "point", "hit"]);
}

#[test]
fn csv_and_json_output_hold_the_json_lines_records() {
    let dir = Scratch::new();
    let cube = dir.file("cube.obj", CUBE_OBJ);
    let points = "x,y,z,max_distance,id\n2,0.5,0.5,,\"a,b\"\n0.5,0.5,0.25,,7\n9,0.5,0.5,1,far\n";
    let records = nearest(&cube, &[], points);
    let out = dir.path("out.csv");
    let stdout = nearest_bytes(&cube, &["-o", s(&out)], points);
    assert!(stdout.is_empty());
    let text = std::fs::read_to_string(&out).unwrap();
    let (header, rows) = csv_rows(&text);
    assert_eq!(
        header[..28].join(","),
        "index,id,point_x,point_y,point_z,hit,distance,signed_distance,inside,\
         winding_number,position_x,position_y,position_z,u,v,triangle,face,mesh,\
         mesh_name,primitive,node,node_name,instance,material,front_facing,\
         geometric_normal_x,geometric_normal_y,geometric_normal_z"
    );
    assert_eq!(rows.len(), 3);
    for (row, r) in rows.iter().zip(&records) {
        assert_eq!(row["index"], r["index"].to_string());
        let id = match &r["id"] {
            Value::String(t) => t.clone(),
            v => v.to_string(),
        };
        assert_eq!(row["id"], id);
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let cell: f64 = row[&format!("point_{axis}")].parse().unwrap();
            assert_eq!(cell, vec3(r, "point")[k], "{row:?}");
        }
        for k in ["hit", "inside", "front_facing"] {
            let want = match r[k].as_bool() {
                Some(true) => "true",
                Some(false) => "false",
                None => "",
            };
            assert_eq!(row[k], want, "{k}: {row:?}");
        }
        for k in ["distance", "signed_distance", "winding_number", "triangle"] {
            match r[k].as_f64() {
                Some(x) => assert_eq!(row[k].parse::<f64>().unwrap(), x, "{k}"),
                None => assert_eq!(row[k], "", "{k}"),
            }
        }
    }
    assert_eq!(
        (rows[0]["hit"].as_str(), rows[0]["inside"].as_str()),
        ("true", "false")
    );
    assert_eq!(
        (rows[1]["inside"].as_str(), rows[1]["front_facing"].as_str()),
        ("true", "false")
    );
    assert_eq!(
        (rows[2]["hit"].as_str(), rows[2]["position_x"].as_str()),
        ("false", "")
    );
    // --format json: the same records as one array.
    let json = nearest_bytes(&cube, &["--format", "json"], points);
    let text = String::from_utf8(json).unwrap();
    assert!(
        text.starts_with("[\n{") && text.ends_with("}\n]\n"),
        "{text}"
    );
    let array: Vec<Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(array, records);
    // -o x.json is JSON too, and - is stdout.
    let out = dir.path("out.json");
    nearest_bytes(&cube, &["-o", s(&out)], points);
    let array: Vec<Value> = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(array, records);
    assert_eq!(jsonl(&nearest_bytes(&cube, &["-o", "-"], points)), records);
    // An -o that names no record format is refused before the mesh is read.
    let parquet = dir.path("out.parquet");
    let err = fails(&["nearest", "no/such/mesh.obj", "-o", s(&parquet)]);
    assert!(
        err.contains(s(&parquet)) && !err.contains("no/such"),
        "{err}"
    );
    assert!(!parquet.exists());
}

#[test]
fn beyond_the_largest_distance_a_point_has_no_closest_point_but_keeps_its_sign() {
    let dir = Scratch::new();
    let cube = dir.file("cube.obj", CUBE_OBJ);
    // Distances 1 (beyond 0.6), 0.5, 2 (the point's own 10 wins), 0.2 (its own
    // 0.1 wins, inside), 0.25.
    let points = "2,0.5,0.5\n0.5,0.5,0.5\n3,0.5,0.5,10\n0.5,0.5,0.8,0.1\n0.5,0.5,-0.25\n";
    let r = nearest(&cube, &["--max-distance", "0.6"], points);
    let hits: Vec<bool> = r.iter().map(|r| boolean(r, "hit")).collect();
    assert_eq!(hits, [false, true, true, false, true]);
    assert_eq!(num(&r[2], "distance"), 2.0);
    assert_eq!(num(&r[4], "distance"), 0.25);
    for miss in [&r[0], &r[3]] {
        for k in [
            "distance",
            "signed_distance",
            "position",
            "u",
            "v",
            "triangle",
            "face",
            "mesh",
            "front_facing",
            "geometric_normal",
        ] {
            assert!(miss[k].is_null(), "{k} in {miss}");
        }
        assert!(miss.get("point").is_some_and(Value::is_array), "{miss}");
    }
    assert!(!boolean(&r[0], "inside") && num(&r[0], "winding_number").abs() < 0.01);
    assert!(boolean(&r[3], "inside") && (num(&r[3], "winding_number") - 1.0).abs() < 0.01);
    // The same from JSON Lines' max_distance.
    let lines = "{\"point\":[2,0.5,0.5]}\n{\"point\":[0.5,0.5,0.5]}\n{\"point\":[3,0.5,0.5],\"max_distance\":10}\n{\"point\":[0.5,0.5,0.8],\"max_distance\":0.1}\n{\"point\":[0.5,0.5,-0.25]}\n";
    assert_eq!(nearest(&cube, &["--max-distance", "0.6"], lines), r);
    // Without --max-distance only the point's own limit counts.
    let all = nearest(&cube, &["--fields", "index,hit"], points);
    let hits: Vec<bool> = all.iter().map(|r| boolean(r, "hit")).collect();
    assert_eq!(hits, [true, true, true, false, true]);
    // Dropped misses leave the others, in input order.
    let kept = nearest(
        &cube,
        &["--max-distance", "0.6", "--misses", "drop"],
        points,
    );
    let idx: Vec<u64> = kept.iter().map(|r| r["index"].as_u64().unwrap()).collect();
    assert_eq!(idx, [1, 2, 4]);
    assert_eq!(kept, [r[1].clone(), r[2].clone(), r[4].clone()]);
    for bad in ["-1", "nan"] {
        let err = fails(&["nearest", s(&cube), &format!("--max-distance={bad}")]);
        assert!(err.contains("--max-distance"), "{err}");
    }
}

#[test]
fn bad_points_fail_skip_or_become_error_records() {
    let dir = Scratch::new();
    let cube = dir.file("cube.obj", CUBE_OBJ);
    // Data lines 0..5 on file lines 2..7: lines 3, 4 and 6 are bad.
    let text =
        "x,y,z,max_distance\n2,0.5,0.5,\nnan,0,0,\n1,abc,3,\n0.5,0.5,-2,\n4,5,6,-1\n0.5,-3,0.5,\n";
    let pts = dir.file("pts.csv", text);
    let path = s(&pts);
    let args = |mode: &'static str| {
        vec![
            "--points",
            path,
            "--on-error",
            mode,
            "--fields",
            "index,distance",
        ]
    };
    let (out, err) = nearest_fails(&cube, &args("fail"), "");
    assert!(err.contains(&format!("{path}:3:")), "{err}");
    assert!(err.contains("not finite"), "{err}");
    assert!(
        jsonl(&out).iter().all(|r| r["index"] == 0),
        "{}",
        String::from_utf8_lossy(&out)
    );
    let (_, err) = nearest_fails(&cube, &args("fail"), "");
    assert!(!err.contains("panicked"), "{err}");

    let out = raypick()
        .arg("nearest")
        .arg(&cube)
        .args(args("skip"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let warnings: Vec<&str> = err.lines().collect();
    assert_eq!(warnings.len(), 3, "{err}");
    for (w, line) in warnings.iter().zip([3, 4, 6]) {
        assert!(w.contains("warning"), "{w}");
        assert!(w.contains(&format!("{path}:{line}: skipped")), "{w}");
    }
    assert!(warnings[2].contains("max_distance"), "{err}");
    let r = jsonl(&out.stdout);
    let idx: Vec<u64> = r.iter().map(|r| r["index"].as_u64().unwrap()).collect();
    assert_eq!(idx, [0, 3, 5]);
    let d: Vec<f64> = r.iter().map(|r| num(r, "distance")).collect();
    assert_eq!(d, [1.0, 2.0, 3.0]);

    let out = ok(&[
        "nearest",
        s(&cube),
        "--points",
        path,
        "--on-error",
        "record",
    ]);
    let r = jsonl(&out);
    let order = line_keys(&out);
    assert_eq!(r.len(), 6);
    for (k, rec) in r.iter().enumerate() {
        assert_eq!(rec["index"], k);
        if [1, 2, 4].contains(&k) {
            assert_eq!(order[k], ["index", "error"], "{rec}");
            assert!(!rec["error"].as_str().unwrap().is_empty());
        } else {
            assert!(rec.get("error").is_none() && boolean(rec, "hit"), "{rec}");
        }
    }
    let message = |k: usize| r[k]["error"].as_str().unwrap();
    // A bad line's id is echoed with its error.
    let out = nearest_bytes(
        &cube,
        &["--on-error", "record", "--fields", "index,id,hit"],
        "x,y,z,id\n2,0.5,0.5,ok\nnan,1,1,k\n",
    );
    assert_eq!(
        line_keys(&out),
        [vec!["index", "id", "hit"], vec!["index", "id", "error"]]
    );
    assert_eq!(jsonl(&out)[1]["id"], "k");
    assert!(message(1).contains("not finite"), "{}", message(1));
    assert!(message(2).contains("abc"), "{}", message(2));
    assert!(message(4).contains("max_distance"), "{}", message(4));
    // CSV output gets an error column.
    let out = ok(&[
        "nearest",
        s(&cube),
        "--points",
        path,
        "--on-error",
        "record",
        "--format",
        "csv",
        "--fields",
        "index,distance",
    ]);
    let (header, rows) = csv_rows(&String::from_utf8(out).unwrap());
    assert_eq!(header, ["index", "distance", "error"]);
    assert_eq!(rows.len(), 6);
    assert_eq!(
        (rows[0]["distance"].as_str(), rows[0]["error"].as_str()),
        ("1", "")
    );
    assert!(rows[4]["error"].contains("max_distance"), "{:?}", rows[4]);

    // A negative max_distance alone stops a run that fails on bad points, and a
    // bad JSON Lines point names its line.
    let (_, err) = nearest_fails(&cube, &[], "2,0.5,0.5\n1,1,1,-0.5\n");
    assert!(
        err.contains("<stdin>:2:") && err.contains("max_distance"),
        "{err}"
    );
    let lines = dir.file(
        "p.jsonl",
        "{\"point\":[1,2,3]}\n\n{\"point\":[1,\"x\",3]}\n",
    );
    let (_, err) = nearest_fails(&cube, &["--points", s(&lines)], "");
    assert!(err.contains(&format!("{}:3:", s(&lines))), "{err}");
}

#[test]
fn fields_select_what_is_computed_and_the_sign_decides_which_exist() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let mut rng = SplitMix64::new(5);
    let points: Vec<DVec3> = (0..200)
        .map(|i| rng.unit_vector().as_dvec3() * [0.3, 0.8, 0.95, 1.05, 1.3, 2.5][i % 6])
        .collect();
    let text = csv_points(&points);
    let few = nearest_bytes(&m, &["--fields", "index,inside"], &text);
    let (few, few_keys) = (jsonl(&few), line_keys(&few));
    let full = nearest(&m, &[], &text);
    let rays = nearest_bytes(
        &m,
        &[
            "--sign",
            "rays",
            "--samples",
            "5",
            "--fields",
            "inside,index",
        ],
        &text,
    );
    let (rays, rays_keys) = (jsonl(&rays), line_keys(&rays));
    for (k, p) in points.iter().enumerate() {
        let inside = p.length() < 1.0;
        assert_eq!(few_keys[k], ["index", "inside"]);
        assert_eq!(few[k]["index"], k);
        assert_eq!(boolean(&few[k], "inside"), inside, "{p}");
        assert_eq!(boolean(&full[k], "inside"), inside, "{p}");
        assert_eq!(rays_keys[k], ["inside", "index"]);
        assert_eq!(boolean(&rays[k], "inside"), inside, "{p}");
    }
    // Default fields follow the sign.
    let r = &nearest(&m, &["--sign", "rays"], "0,0,0.2\n")[0];
    assert!(
        boolean(r, "inside") && num(r, "signed_distance") < 0.0,
        "{r}"
    );
    assert!(r.get("winding_number").is_none(), "{r}");
    let out = nearest_bytes(&m, &["--sign", "none"], "0,0,0.2\n");
    let r = &jsonl(&out)[0];
    for k in ["signed_distance", "inside", "winding_number"] {
        assert!(r.get(k).is_none(), "{k} in {r}");
    }
    assert!(num(r, "distance") > 0.7, "{r}");
    assert_eq!(
        line_keys(&out)[0][..5],
        ["index", "point", "hit", "distance", "position"]
    );
    for f in ["signed_distance", "index,inside"] {
        let (_, err) = nearest_fails(&m, &["--sign", "none", "--fields", f], "");
        assert!(err.contains("--sign none"), "{err}");
        let name = f.rsplit(',').next().unwrap();
        assert!(err.contains(name), "{err}");
    }
    // Ray fields are not point fields, and point fields not ray fields.
    for f in ["t", "ray", "pixel", "hit_index", "count"] {
        let (_, err) = nearest_fails(&m, &["--fields", &format!("index,{f}")], "");
        assert!(err.contains(&format!("{f:?} is a ray field")), "{f}: {err}");
    }
    for f in [
        "distance",
        "index",
        "point",
        "signed_distance",
        "inside",
        "winding_number",
    ] {
        let out = raypick()
            .args(["cast", s(&m), "--fields", &format!("ray,{f}")])
            .write_stdin("0,0,5,0,0,-1\n")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{f}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("{f:?} is a point field")),
            "{f}: {err}"
        );
    }
}

#[test]
fn output_is_byte_identical_for_any_thread_count_and_in_input_order() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let mut rng = SplitMix64::new(42);
    let mut text = String::from("x,y,z,id\n");
    for i in 0..4000 {
        let p = (DVec3::new(rng.f64(), rng.f64(), rng.f64()) * 2.0 - 1.0) * 1.6;
        text.push_str(&format!("{},{},{},p{i}\n", p.x, p.y, p.z));
    }
    let pts = dir.file("pts.csv", &text);
    let run = |threads: &str, extra: &[&str]| {
        let mut args = vec!["--threads", threads, "nearest", s(&m), "--points", s(&pts)];
        args.extend_from_slice(extra);
        ok(&args)
    };
    let one = run("1", &[]);
    assert_eq!(one, run("2", &[]));
    let r = jsonl(&one);
    assert_eq!(r.len(), 4000);
    for (k, rec) in r.iter().enumerate() {
        assert_eq!(rec["index"], k);
        assert_eq!(rec["id"], format!("p{k}"));
    }
    let drop = [
        "--max-distance",
        "0.2",
        "--misses",
        "drop",
        "--format",
        "csv",
    ];
    let one = run("1", &drop);
    assert_eq!(one, run("2", &drop));
    let (_, rows) = csv_rows(&String::from_utf8(one).unwrap());
    assert!(rows.len() > 100 && rows.len() < 3000, "{}", rows.len());
    let idx: Vec<u64> = rows.iter().map(|r| r["index"].parse().unwrap()).collect();
    assert!(idx.windows(2).all(|w| w[0] < w[1]));
    assert!(rows.iter().all(|r| r["id"] == format!("p{}", r["index"])));
}

/// The distance from `p` to the surface of the unit cube, by hand.
fn cube_distance(p: DVec3) -> f64 {
    let outside = (-p).max(p - DVec3::ONE).max(DVec3::ZERO);
    if outside != DVec3::ZERO {
        outside.length()
    } else {
        p.min(DVec3::ONE - p).min_element()
    }
}

#[test]
fn dropped_misses_across_chunks_keep_input_order_for_any_thread_count() {
    // More points than one chunk holds, few of them kept.
    let dir = Scratch::new();
    let cube = dir.file("cube.obj", CUBE_OBJ);
    let mut rng = SplitMix64::new(8);
    let points: Vec<DVec3> = (0..70_000)
        .map(|_| DVec3::new(rng.f64(), rng.f64(), rng.f64()) * 3.0 - 1.0)
        .collect();
    let pts = dir.file("pts.csv", csv_points(&points));
    let run = |threads: &str| {
        ok(&[
            "--threads",
            threads,
            "nearest",
            s(&cube),
            "--points",
            s(&pts),
            "--fields",
            "index,distance",
            "--max-distance",
            "0.3",
            "--misses",
            "drop",
        ])
    };
    let one = run("1");
    assert_eq!(one, run("2"));
    let kept: Vec<(usize, f64)> = jsonl(&one)
        .iter()
        .map(|r| (r["index"].as_u64().unwrap() as usize, num(r, "distance")))
        .collect();
    let want: Vec<usize> = (0..points.len())
        .filter(|&i| cube_distance(points[i]) <= 0.3)
        .collect();
    let got: Vec<usize> = kept.iter().map(|k| k.0).collect();
    assert_eq!(got, want);
    assert!(
        *got.last().unwrap() > 65_536,
        "the last chunk has kept points"
    );
    for (i, d) in kept {
        assert!((d - cube_distance(points[i])).abs() < 1e-6, "{}", points[i]);
    }
}

#[test]
fn a_mesh_without_triangles_has_no_closest_point_anywhere() {
    let dir = Scratch::new();
    let empty = dir.file("points_only.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    let out = raypick()
        .arg("nearest")
        .arg(&empty)
        .write_stdin("0,0,0\n5,5,5\n0.1,0.1,0\n")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("warning"));
    let r = jsonl(&out.stdout);
    assert_eq!(r.len(), 3);
    for rec in &r {
        assert!(!boolean(rec, "hit"), "{rec}");
        assert!(
            rec["distance"].is_null() && rec["triangle"].is_null(),
            "{rec}"
        );
        assert!(!boolean(rec, "inside"), "{rec}");
    }
    let out = ok(&[
        "nearest",
        s(&empty),
        "--misses",
        "drop",
        "--points",
        s(&dir.file("p.csv", "1,2,3\n")),
    ]);
    assert!(out.is_empty(), "{}", String::from_utf8_lossy(&out));
}

/// A `.npy` file read back by its header.
struct Npy {
    descr: String,
    fortran_order: bool,
    shape: Vec<usize>,
    data: Vec<u8>,
}

fn read_npy(path: &Path) -> Npy {
    parse_npy(std::fs::read(path).unwrap())
}

fn parse_npy(b: Vec<u8>) -> Npy {
    assert_eq!(&b[..6], b"\x93NUMPY");
    assert_eq!((b[6], b[7]), (1, 0), "version 1.0");
    let len = u16::from_le_bytes([b[8], b[9]]) as usize;
    assert_eq!((10 + len) % 64, 0, "the values start at a multiple of 64");
    let header = std::str::from_utf8(&b[10..10 + len]).unwrap();
    assert!(header.ends_with('\n'), "{header:?}");
    let after = |key: &str| {
        let at = header
            .find(key)
            .unwrap_or_else(|| panic!("{key} in {header}"));
        &header[at + key.len()..]
    };
    let descr = after("'descr': '").split('\'').next().unwrap().to_string();
    let fortran = after("'fortran_order': ");
    let fortran_order = if fortran.starts_with("False") {
        false
    } else {
        assert!(fortran.starts_with("True"), "{header}");
        true
    };
    let shape = after("'shape': (")
        .split(')')
        .next()
        .unwrap()
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().unwrap())
        .collect();
    Npy {
        descr,
        fortran_order,
        shape,
        data: b[10 + len..].to_vec(),
    }
}

fn f32s(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn u32s(data: &[u8]) -> Vec<u32> {
    data.chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

/// The cell centres of a grid over `lo..hi`, in C order, as docs/grids.md has them.
fn cell_centres(lo: DVec3, hi: DVec3, n: [usize; 3]) -> Vec<DVec3> {
    let axis = |a: usize, i: usize| lo[a] + ((i as f64 + 0.5) * (hi[a] - lo[a])) / n[a] as f64;
    let mut out = Vec::new();
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                out.push(DVec3::new(axis(0, i), axis(1, j), axis(2, k)));
            }
        }
    }
    out
}

/// The icosphere's bounds grown by 0.1 of their largest side (sdf's default box).
fn default_box() -> (DVec3, DVec3) {
    let m = sphere_mesh();
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for p in &m.positions {
        lo = lo.min(p.as_dvec3());
        hi = hi.max(p.as_dvec3());
    }
    let pad = 0.1 * (hi - lo).max_element();
    (lo - pad, hi + pad)
}

#[test]
fn sdf_grids_hold_nearest_at_the_cell_centres() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let tris = sphere_triangles();
    let (grid, occ, tri) = (
        dir.path("sdf.npy"),
        dir.path("occ.npy"),
        dir.path("tri.npy"),
    );
    ok(&[
        "sdf",
        s(&m),
        "--grid",
        "8,6,4",
        "-o",
        s(&grid),
        "--occupancy",
        s(&occ),
        "--closest-triangle",
        s(&tri),
    ]);
    let sdf = read_npy(&grid);
    assert_eq!(
        (sdf.descr.as_str(), sdf.fortran_order, &sdf.shape[..]),
        ("<f4", false, &[8, 6, 4][..])
    );
    assert_eq!(sdf.data.len(), 8 * 6 * 4 * 4);
    let values = f32s(&sdf.data);
    let occ = read_npy(&occ);
    assert_eq!(
        (occ.descr.as_str(), occ.fortran_order, &occ.shape[..]),
        ("|b1", false, &[8, 6, 4][..])
    );
    assert_eq!(occ.data.len(), 8 * 6 * 4);
    let tri = read_npy(&tri);
    assert_eq!(
        (tri.descr.as_str(), tri.fortran_order, &tri.shape[..]),
        ("<u4", false, &[8, 6, 4][..])
    );
    let triangles = u32s(&tri.data);
    assert_eq!(triangles.len(), 8 * 6 * 4);

    let (lo, hi) = default_box();
    let centres = cell_centres(lo, hi, [8, 6, 4]);
    let records = nearest(
        &m,
        &["--fields", "index,signed_distance,inside,triangle"],
        &csv_points(&centres),
    );
    assert_eq!(records.len(), centres.len());
    let mut inside = 0;
    for (c, p) in centres.iter().enumerate() {
        let r = &records[c];
        let v = values[c] as f64;
        assert!(
            (v - num(r, "signed_distance")).abs() < 1e-6,
            "{c} {p}: {v} {r}"
        );
        let want = brute_distance(&tris, *p);
        assert!((v.abs() - want).abs() < 1e-5, "{c} {p}: {v} vs {want}");
        let is_inside = p.length() < 1.0;
        assert_eq!(v < 0.0, is_inside, "{c} {p}: {v}");
        assert_eq!(occ.data[c], is_inside as u8, "{c} {p}");
        assert_eq!(boolean(r, "inside"), is_inside, "{c}");
        inside += is_inside as usize;
        // The same triangle, or one exactly as close.
        let t = triangles[c];
        if u64::from(t) != r["triangle"].as_u64().unwrap() {
            let d = closest_point_f64(&tris[t as usize], *p).0.sqrt();
            assert!((d - want).abs() < 1e-9, "{c} {p}: triangle {t} at {d}, {r}");
        }
    }
    assert!(inside > 8, "{inside} cells inside");

    // An odd count puts a sample at the centre of a box about the origin.
    let centre = dir.path("centre.npy");
    ok(&[
        "sdf",
        s(&m),
        "--grid",
        "3",
        "--bounds",
        "-1.5,-1.5,-1.5,1.5,1.5,1.5",
        "-o",
        s(&centre),
    ]);
    let c = read_npy(&centre);
    assert_eq!(c.shape, [3, 3, 3]);
    let v = f32s(&c.data);
    let at_centre = v[(3 + 1) * 3 + 1] as f64;
    let want = brute_distance(&tris, DVec3::ZERO);
    assert!(
        want > 0.9 && (at_centre + want).abs() < 1e-6,
        "{at_centre} vs {want}"
    );
    let corner = v[0] as f64;
    let want = brute_distance(&tris, DVec3::splat(-1.0));
    assert!((corner - want).abs() < 1e-6, "{corner} vs {want}");

    // `-o -` writes the same .npy to stdout.
    let stdout = ok(&["sdf", s(&m), "--grid", "8,6,4", "-o", "-"]);
    assert_eq!(stdout, std::fs::read(&grid).unwrap());
    // Ray parity agrees with the winding number away from the surface.
    let rays_occ = dir.path("rays_occ.npy");
    let stdout = ok(&[
        "sdf",
        s(&m),
        "--grid",
        "8,6,4",
        "--sign",
        "rays",
        "--samples",
        "5",
        "-o",
        "-",
        "--occupancy",
        s(&rays_occ),
    ]);
    let by_rays = parse_npy(stdout);
    assert_eq!(by_rays.shape, [8, 6, 4]);
    let rays_occ = read_npy(&rays_occ).data;
    let mut away = 0;
    for (c, (a, b)) in f32s(&by_rays.data).iter().zip(&values).enumerate() {
        assert!((a.abs() - b.abs()).abs() < 1e-6, "{c}: {a} {b}");
        if b.abs() > 0.01 {
            away += 1;
            assert!((a - b).abs() < 1e-6, "{c}: {a} {b}");
            assert_eq!(rays_occ[c], occ.data[c], "{c}");
        }
    }
    assert!(away > 150, "{away} samples away from the surface");
    // Unsigned: the same magnitudes, never negative.
    let unsigned = dir.path("unsigned.npy");
    ok(&[
        "sdf",
        s(&m),
        "--grid",
        "8,6,4",
        "--sign",
        "none",
        "-o",
        s(&unsigned),
    ]);
    let u = f32s(&read_npy(&unsigned).data);
    assert_eq!(u.len(), values.len());
    for (a, b) in u.iter().zip(&values) {
        assert!(*a >= 0.0 && (a - b.abs()).abs() < 1e-6, "{a} {b}");
    }
}

#[test]
fn sdf_raw_files_have_a_json_sidecar() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let (npy, raw, occ) = (
        dir.path("sdf.npy"),
        dir.path("sdf.raw"),
        dir.path("occ.bin"),
    );
    ok(&["sdf", s(&m), "--grid", "5,3,2", "-o", s(&npy)]);
    ok(&[
        "sdf",
        s(&m),
        "--grid",
        "5,3,2",
        "-o",
        s(&raw),
        "--occupancy",
        s(&occ),
    ]);
    let bytes = std::fs::read(&raw).unwrap();
    assert_eq!(bytes, read_npy(&npy).data, "the .npy's values, bare");
    let meta: Value =
        serde_json::from_slice(&std::fs::read(dir.path("sdf.raw.json")).unwrap()).unwrap();
    assert_eq!(meta["shape"], serde_json::json!([5, 3, 2]));
    assert_eq!(
        (meta["dtype"].as_str(), meta["descr"].as_str()),
        (Some("float32"), Some("<f4"))
    );
    assert_eq!(
        (meta["order"].as_str(), meta["byte_order"].as_str()),
        (Some("C"), Some("little"))
    );
    let (lo, hi) = default_box();
    let (min, max) = (vec3(&meta, "min"), vec3(&meta, "max"));
    assert!((min - lo).abs().max_element() < 1e-12, "{min} vs {lo}");
    assert!((max - hi).abs().max_element() < 1e-12, "{max} vs {hi}");
    let first = cell_centres(min, max, [5, 3, 2])[0];
    assert!((vec3(&meta, "first_point") - first).abs().max_element() < 1e-12);
    let spacing = (max - min) / DVec3::new(5.0, 3.0, 2.0);
    assert!((vec3(&meta, "spacing") - spacing).abs().max_element() < 1e-12);
    let occ_meta: Value =
        serde_json::from_slice(&std::fs::read(dir.path("occ.bin.json")).unwrap()).unwrap();
    assert_eq!(
        (occ_meta["dtype"].as_str(), occ_meta["descr"].as_str()),
        (Some("bool"), Some("|b1"))
    );
    assert_eq!(occ_meta["shape"], meta["shape"]);
    let occupancy = std::fs::read(&occ).unwrap();
    let values = f32s(&bytes);
    assert_eq!(occupancy.len(), values.len());
    for (o, v) in occupancy.iter().zip(&values) {
        assert_eq!(*o, (*v < 0.0) as u8, "{v}");
    }
}

#[test]
fn sdf_refuses_bad_boxes_and_outputs_before_any_work() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let grid = dir.path("grid.npy");
    for bounds in ["0,0,0,1,-1,1", "0,0,0,1,1,0", "2,0,0,1,1,1"] {
        let err = fails(&[
            "sdf",
            s(&m),
            "--grid",
            "4",
            "--bounds",
            bounds,
            "-o",
            s(&grid),
        ]);
        assert!(err.contains("--bounds"), "{bounds}: {err}");
    }
    let err = fails(&[
        "sdf",
        s(&m),
        "--grid",
        "4",
        "--bounds",
        "-1,-1,-1,1,1,1",
        "--margin",
        "0.2",
        "-o",
        s(&grid),
    ]);
    assert!(
        err.contains("--margin") && err.contains("--bounds"),
        "{err}"
    );
    // A refused output extension is an error before the mesh is even read.
    let txt = dir.path("grid.txt");
    let err = fails(&["sdf", "no/such/mesh.obj", "--grid", "4", "-o", s(&txt)]);
    assert!(err.contains(s(&txt)) && !err.contains("no/such"), "{err}");
    let png = dir.path("occ.png");
    let err = fails(&[
        "sdf",
        s(&m),
        "--grid",
        "4",
        "-o",
        s(&grid),
        "--occupancy",
        s(&png),
    ]);
    assert!(
        err.contains(s(&png)) && err.contains("--occupancy"),
        "{err}"
    );
    // Two arrays never share a file or stdout.
    let err = fails(&[
        "sdf",
        s(&m),
        "--grid",
        "4",
        "-o",
        s(&grid),
        "--occupancy",
        s(&grid),
    ]);
    assert!(err.contains("-o and --occupancy both write to"), "{err}");
    let err = fails(&[
        "sdf",
        s(&m),
        "--grid",
        "4",
        "-o",
        "-",
        "--closest-triangle",
        "-",
    ]);
    assert!(err.contains("stdout"), "{err}");
    assert!(!grid.exists());
    let err = fails(&[
        "sdf",
        s(&m),
        "--grid",
        "4",
        "-o",
        s(&grid),
        "--closest-triangle",
        s(&txt),
    ]);
    assert!(err.contains(s(&txt)), "{err}");
    let occ = dir.path("occ.npy");
    let err = fails(&[
        "sdf",
        s(&m),
        "--grid",
        "4",
        "--sign",
        "none",
        "-o",
        s(&grid),
        "--occupancy",
        s(&occ),
    ]);
    assert!(err.contains("--occupancy") && err.contains("none"), "{err}");
    for p in [&grid, &txt, &png, &occ] {
        assert!(!p.exists(), "{} was written", p.display());
    }
}

#[test]
fn bench_measures_point_queries_and_refuses_mismatched_options() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let report = |args: &[&str]| -> Value {
        let mut a = vec!["bench", s(&m)];
        a.extend_from_slice(args);
        let text = String::from_utf8(ok(&a)).unwrap();
        serde_json::from_str(text.lines().last().unwrap()).unwrap()
    };
    let b = report(&["--random", "2000", "--query", "nearest", "-q"]);
    assert_eq!(b["points"], 2000);
    assert_eq!(b["triangles"], 1280);
    assert_eq!(b["query"], "nearest");
    assert!(b["mpoints_per_s"].as_f64().unwrap() > 0.0, "{b}");
    assert!(b["query_s"].as_f64().unwrap() > 0.0, "{b}");
    assert_eq!(b["hits"], 2000, "every point has a closest point");
    // Uniform points in 1.5 times the bounds: about 4π/81 of them inside.
    let b = report(&[
        "--random", "2000", "--query", "inside", "--repeat", "1", "-q",
    ]);
    let inside = b["hits"].as_u64().unwrap();
    assert!((200..=450).contains(&inside), "{b}");
    let pts = dir.file("pts.csv", "0,0,0\n0,0,3\n0.2,0.1,0\n");
    let b = report(&[
        "--points",
        s(&pts),
        "--query",
        "winding",
        "--repeat",
        "1",
        "-q",
    ]);
    assert_eq!(b["points"], 3);
    for q in ["inside", "signed-distance"] {
        let err = fails(&[
            "bench",
            s(&m),
            "--random",
            "10",
            "--query",
            q,
            "--sign",
            "none",
        ]);
        assert!(err.contains("--sign"), "{err}");
    }
    let err = fails(&["bench", s(&m), "--points", s(&pts), "--query", "closest"]);
    assert!(err.contains("--points"), "{err}");
    let rays = dir.file("rays.csv", "0,0,5,0,0,-1\n");
    let err = fails(&["bench", s(&m), "--rays", s(&rays), "--query", "nearest"]);
    assert!(err.contains("--rays"), "{err}");
}

#[test]
fn closing_stdout_early_exits_zero() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let mut child = raypick_process()
        .arg("nearest")
        .arg(&m)
        .args(["--fields", "index,distance"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        for _ in 0..400_000 {
            if stdin.write_all(b"0,0,5\n").is_err() {
                break;
            }
        }
    });
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let first: Value = serde_json::from_str(&first).unwrap();
    assert_eq!(first["index"], 0);
    assert!((num(&first, "distance") - 4.0).abs() < 1e-6, "{first}");
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert!(
        out.status.success(),
        "{:?} {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `--misses drop` drops the points with no closest point within their distance
/// even when no printed field needs the closest point.
#[test]
fn dropped_misses_do_not_depend_on_the_fields() {
    let dir = Scratch::new();
    let cube = dir.file("cube.obj", CUBE_OBJ);
    let pts = "2,0.5,0.5\n0.5,0.5,0.5\n";
    for fields in ["index,inside", "index,hit,inside", "index"] {
        let recs = nearest(
            &cube,
            &[
                "--fields",
                fields,
                "--misses",
                "drop",
                "--max-distance",
                "0.6",
            ],
            pts,
        );
        let idx: Vec<u64> = recs.iter().map(|r| r["index"].as_u64().unwrap()).collect();
        assert_eq!(idx, vec![1], "{fields}");
    }
}

/// Coordinates beyond the range of 32-bit floats are bad points, not overflows.
#[test]
fn points_beyond_the_f32_range_are_bad_points() {
    let dir = Scratch::new();
    let cube = dir.file("cube.obj", CUBE_OBJ);
    let (_, err) = nearest_fails(&cube, &[], "1e300,0,0\n");
    assert!(err.contains("<stdin>:1:") && err.contains("range"), "{err}");
    let recs = nearest(&cube, &["--fields", "index,distance"], "1e30,0,0\n");
    assert!(num(&recs[0], "distance") > 9.9e29, "{recs:?}");
}
