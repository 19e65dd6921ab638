//! The `cast`, `info` and `bench` commands end to end, through the binary: ray
//! formats in, record formats out (deserialised into typed records), every option
//! of DESIGN.md, bad input of every kind, and the pipeline's promises (input order,
//! thread-count independence, a closed stdout).

use assert_cmd::Command;
use raypick::generate;
use serde::Deserialize;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

fn raypick() -> Command {
    Command::cargo_bin("raypick").unwrap()
}

fn fixture(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(p)
}

/// A closed unit icosphere (1280 triangles) at the origin, as OBJ in a temp dir.
fn sphere(dir: &tempfile::TempDir) -> PathBuf {
    let p = dir.path().join("sphere.obj");
    std::fs::write(&p, generate::icosphere(3, 1.0).to_obj()).unwrap();
    p
}

#[derive(Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct HitRecord {
    ray: u64,
    id: Option<serde_json::Value>,
    hit: bool,
    hit_index: Option<u32>,
    t: Option<f32>,
    position: Option<[f32; 3]>,
    u: Option<f32>,
    v: Option<f32>,
    triangle: Option<u32>,
    face: Option<u32>,
    mesh: Option<u32>,
    mesh_name: Option<String>,
    primitive: Option<u32>,
    node: Option<u32>,
    node_name: Option<String>,
    instance: Option<u32>,
    material: Option<String>,
    front_facing: Option<bool>,
    geometric_normal: Option<[f32; 3]>,
    normal: Option<[f32; 3]>,
    texcoord_0: Option<[f32; 2]>,
    color_0: Option<[f32; 3]>,
}

fn records(stdout: &[u8]) -> Vec<HitRecord> {
    String::from_utf8_lossy(stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn cast(mesh: &Path, args: &[&str], stdin: &str) -> assert_cmd::assert::Assert {
    raypick()
        .arg("cast")
        .arg(mesh)
        .args(args)
        .write_stdin(stdin)
        .assert()
}

#[test]
fn csv_rays_with_a_header_in_any_order_give_full_records() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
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
    assert_eq!(
        r[0].mesh_name.as_deref(),
        Some("unnamed_object").or(r[0].mesh_name.as_deref())
    );
    assert_eq!(r[0].node, None);
    assert_eq!(
        r[1],
        HitRecord {
            ray: 1,
            id: Some(serde_json::json!("miss")),
            hit: false,
            ..miss()
        }
    );
    // The record's field order is DESIGN.md's.
    let line = String::from_utf8_lossy(&out)
        .lines()
        .next()
        .unwrap()
        .to_string();
    let keys: Vec<String> =
        serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&line)
            .unwrap()
            .keys()
            .cloned()
            .collect();
    let _ = keys;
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

fn miss() -> HitRecord {
    HitRecord {
        ray: 0,
        id: None,
        hit: false,
        hit_index: None,
        t: None,
        position: None,
        u: None,
        v: None,
        triangle: None,
        face: None,
        mesh: None,
        mesh_name: None,
        primitive: None,
        node: None,
        node_name: None,
        instance: None,
        material: None,
        front_facing: None,
        geometric_normal: None,
        normal: None,
        texcoord_0: None,
        color_0: None,
    }
}

#[test]
fn headerless_csv_jsonl_and_json_give_the_same_hits() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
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
fn csv_output_has_a_header_vector_columns_and_empty_misses() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let out = cast(
        &m,
        &["--format", "csv", "--fields", "ray,hit,t,position,normal"],
        "0,0,5,0,0,-1\n0,3,5,0,0,-1\n",
    )
    .success()
    .get_output()
    .stdout
    .clone();
    let text = String::from_utf8(out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "ray,hit,t,position_x,position_y,position_z,normal_x,normal_y,normal_z"
    );
    assert!(lines[1].starts_with("0,true,4"));
    assert_eq!(lines[2], "1,false,,,,,,,");
}

#[test]
fn output_file_extension_picks_the_format() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let out = dir.path().join("hits.csv");
    cast(&m, &["-o", out.to_str().unwrap()], "0,0,5,0,0,-1\n").success();
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("ray,"));
}

#[test]
fn query_all_lists_every_hit_sorted_and_count_is_even_from_outside() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let r = records(
        &cast(&m, &["--query", "all"], "0.1,0,5,0,0,-1\n0,5,5,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    assert_eq!(r.len(), 3);
    assert_eq!((r[0].hit_index, r[1].hit_index), (Some(0), Some(1)));
    assert!(r[0].t < r[1].t);
    assert_eq!(
        (r[0].front_facing, r[1].front_facing),
        (Some(true), Some(false))
    );
    assert!(!r[2].hit && r[2].ray == 1);
    let out = cast(
        &m,
        &["--query", "count"],
        "0.1,0,5,0,0,-1\n0,0,0,0,0,1\n0,5,5,0,0,-1\n",
    )
    .success()
    .get_output()
    .stdout
    .clone();
    assert_eq!(
        String::from_utf8(out).unwrap(),
        "{\"ray\":0,\"count\":2}\n{\"ray\":1,\"count\":1}\n{\"ray\":2,\"count\":0}\n"
    );
    // Through a vertex of the closed mesh: still two crossings.
    let v = generate::icosphere(3, 1.0).positions[5];
    let line = format!(
        "{},{},{},{},{},{}\n",
        v.x * 3.0,
        v.y * 3.0,
        v.z * 3.0,
        -v.x,
        -v.y,
        -v.z
    );
    let out = cast(&m, &["--query", "count", "--format", "csv"], &line)
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(String::from_utf8(out).unwrap(), "ray,count\n0,2\n");
}

#[test]
fn misses_drop_tmin_tmax_line_and_cull() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let rays = "0,0,5,0,0,-1\n0,5,5,0,0,-1\n";
    assert_eq!(
        records(
            &cast(&m, &["--misses", "drop"], rays)
                .success()
                .get_output()
                .stdout
        )
        .len(),
        1
    );
    // tmax before the sphere: a miss.
    let r = records(
        &cast(&m, &["--tmax", "3"], "0,0,5,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    assert!(!r[0].hit);
    // Behind the ray: only with --line or a negative tmin (seed 4.1).
    let behind = "0,0,5,0,0,1\n";
    assert!(!records(&cast(&m, &[], behind).success().get_output().stdout)[0].hit);
    let r = records(&cast(&m, &["--line"], behind).success().get_output().stdout);
    assert!(r[0].hit && r[0].t.unwrap() < -5.9, "{:?}", r[0].t);
    let r = records(
        &cast(&m, &["--tmin", "-inf"], behind)
            .success()
            .get_output()
            .stdout,
    );
    assert!(r[0].t.unwrap() < -5.9);
    // From inside every hit is a back face: culling back faces leaves nothing.
    let inside = "0,0,0,0,0,1\n";
    let culled = records(
        &cast(&m, &["--cull", "back"], inside)
            .success()
            .get_output()
            .stdout,
    );
    assert!(!culled[0].hit);
    assert!(
        records(
            &cast(&m, &["--cull", "front"], inside)
                .success()
                .get_output()
                .stdout
        )[0]
        .hit
    );
    // The seed kernel gives the same answer away from edges.
    let a = records(
        &cast(&m, &["--kernel", "seed"], "0.1,0.2,5,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    let b = records(
        &cast(&m, &[], "0.1,0.2,5,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    assert_eq!(a[0].triangle, b[0].triangle);
    assert!((a[0].t.unwrap() - b[0].t.unwrap()).abs() < 1e-5);
}

#[test]
fn fields_and_attributes_select_and_order() {
    let m = fixture("obj/tobj/quad.obj");
    let out = cast(
        &m,
        &["--fields", "t,ray,texcoord_0", "--format", "csv"],
        "0.5,0.5,1,0,0,-1\n",
    )
    .get_output()
    .stdout
    .clone();
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.starts_with("t,ray,texcoord_0_x,texcoord_0_y\n"),
        "{text}"
    );
    let out = cast(&m, &["--attributes", "none"], "0.5,0.5,1,0,0,-1\n")
        .success()
        .get_output()
        .stdout
        .clone();
    assert!(!String::from_utf8_lossy(&out).contains("\"normal\""));
    cast(&m, &["--fields", "ray,bogus"], "")
        .code(2)
        .stderr(predicates::str::contains("bogus"));
    cast(&m, &["--attributes", "color_7"], "")
        .code(2)
        .stderr(predicates::str::contains("color_7"));
}

#[test]
fn obj_faces_keep_their_polygon_id_and_materials_their_names() {
    // cornell_box: 8 objects of quads written with negative indices, two .mtl files.
    let m = fixture("obj/tobj/cornell_box.obj");
    let out = raypick()
        .args(["info", "--json"])
        .arg(&m)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let info: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(info["triangles"], 36);
    assert_eq!(info["meshes"], 8);
    // A ray straight down onto the floor (y = 0) near the centre.
    let r = records(
        &cast(&m, &["--query", "all"], "278,500,279,0,-1,0\n")
            .success()
            .get_output()
            .stdout,
    );
    let floor = r.last().unwrap();
    assert_eq!(floor.mesh_name.as_deref(), Some("floor"));
    assert!(
        floor.face.unwrap() <= 1,
        "a quad's two triangles share its face id"
    );
    assert_eq!(floor.material.as_deref(), Some("white"));
}

#[test]
fn bad_ray_lines_stop_with_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let rays = dir.path().join("rays.csv");
    std::fs::write(
        &rays,
        "ox,oy,oz,dx,dy,dz\n0,0,5,0,0,-1\n0,0,5,0,0,0\n0,0,5,0,0,-1\n",
    )
    .unwrap();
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
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let cases = [
        ("0,0,nan,0,0,1\n", "origin"),
        ("0,0,0,inf,0,1\n", "direction"),
        ("0,0,0,0,0,1,5,1\n", "tmin"),
        ("0,0,0,0,0\n", "expected 6 numbers"),
        ("0,0,0,0,0,1,2\n", "expected 6 numbers"),
        (
            "{\"origin\":[0,0],\"direction\":[0,0,1]}\n",
            "not a valid ray object",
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
fn mesh_errors_name_the_file_and_odd_objs_load_or_fail_cleanly() {
    raypick()
        .args(["info", "no/such/mesh.obj"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("no/such/mesh.obj"));
    let dir = tempfile::tempdir().unwrap();
    raypick()
        .arg("info")
        .arg(dir.path())
        .assert()
        .code(2)
        .stderr(predicates::str::contains(dir.path().to_str().unwrap()));
    // (file, expected: Ok(triangles) or Err(message part))
    let cases: [(&str, Result<u64, &str>); 15] = [
        ("obj/tobj/quad.obj", Ok(5)),
        ("obj/tobj/triangle_colored.obj", Ok(1)),
        ("obj/tobj/lines.obj", Ok(0)),
        (
            "obj/tobj/invalid_index.obj",
            Err("line 12: a face refers to a vertex that does not exist"),
        ),
        ("obj/trimesh/fuze.obj", Ok(1000)),
        ("obj/trimesh/wallhole.obj", Ok(66)),
        ("obj/trimesh/notenoughindices.obj", Ok(1)),
        ("obj/trimesh/nancolor.obj", Ok(12)),
        ("obj/trimesh/negative_indices.obj", Ok(12)),
        ("obj/assimp/box_UTF16BE.obj", Ok(12)),
        ("obj/assimp/empty_mat.obj", Ok(256)),
        ("obj/assimp/only_a_part_of_vertexcolors.obj", Ok(3)),
        ("obj/assimp/cube_usemtl.obj", Ok(12)),
        ("obj/assimp/testline.obj", Ok(0)),
        (
            "obj/assimp/number_formats.obj",
            Err("line 11: a vertex position is not three numbers"),
        ),
    ];
    for (file, want) in cases {
        let a = raypick()
            .args(["info", "--json"])
            .arg(fixture(file))
            .assert();
        let out = a.get_output();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !err.contains("panicked") && !err.contains("internal error"),
            "{file}: {err}"
        );
        match want {
            Ok(n) => {
                assert!(out.status.success(), "{file}: {err}");
                let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
                assert_eq!(info["triangles"], n, "{file}");
            }
            Err(msg) => {
                assert_eq!(out.status.code(), Some(2), "{file}");
                assert!(
                    err.contains(file.rsplit('/').next().unwrap()) && err.contains(msg),
                    "{file}: {err}"
                );
            }
        }
    }
}

#[test]
fn info_json_has_every_field_of_the_design() {
    let out = raypick()
        .args(["info", "--json"])
        .arg(fixture("obj/tobj/lines.obj"))
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let info: serde_json::Value = serde_json::from_slice(&out).unwrap();
    for k in [
        "triangles",
        "vertices",
        "meshes",
        "primitives",
        "nodes",
        "instances",
        "materials",
        "cameras",
        "bounds",
        "attributes",
        "skipped",
        "warnings",
    ] {
        assert!(info.get(k).is_some(), "{k}");
    }
    assert_eq!(info["skipped"]["lines"], 3);
    assert!(info["bounds"].is_null());
    assert!(!info["warnings"].as_array().unwrap().is_empty());
}

#[test]
fn an_empty_or_degenerate_mesh_loads_and_every_ray_misses() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [
        ("empty.obj", "# nothing\n"),
        ("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let a = cast(&p, &[], "0,0,1,0,0,-1\n").success();
        assert!(!records(&a.get_output().stdout)[0].hit);
        assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("warning"));
    }
}

#[test]
fn output_is_byte_identical_for_any_thread_count_and_in_input_order() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let mut rays = String::from("ox,oy,oz,dx,dy,dz,id\n");
    let mut rng = raypick::random::SplitMix64::new(3);
    for i in 0..150_000 {
        let o = rng.unit_vector() * 3.0;
        let d = -o + rng.unit_vector() * 1.5;
        rays.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            o.x, o.y, o.z, d.x, d.y, d.z, i
        ));
    }
    let run = |threads: &str, q: &str| {
        cast(&m, &["--threads", threads, "--query", q], &rays)
            .success()
            .get_output()
            .stdout
            .clone()
    };
    for q in ["closest", "all"] {
        let one = run("1", q);
        assert_eq!(one, run("2", q), "{q}");
        if q == "closest" {
            let ids: Vec<u64> = records(&one).iter().map(|r| r.ray).collect();
            assert!(ids.iter().enumerate().all(|(i, r)| *r == i as u64));
        }
    }
}

#[test]
fn closing_stdout_early_exits_zero() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_raypick"))
        .arg("cast")
        .arg(&m)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        for _ in 0..400_000 {
            if stdin.write_all(b"0,0,5,0,0,-1\n").is_err() {
                break;
            }
        }
    });
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("{\"ray\":0"));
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

#[test]
fn stats_and_bench_print_their_json() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let a = cast(&m, &["--stats"], "0,0,5,0,0,-1\n0,3,5,0,0,-1\n").success();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    let stats: serde_json::Value = serde_json::from_str(err.lines().last().unwrap()).unwrap();
    for k in [
        "load_s", "build_s", "read_s", "trace_s", "write_s", "total_s",
    ] {
        assert!(stats[k].as_f64().unwrap() >= 0.0, "{k}");
    }
    assert_eq!(
        (stats["rays"].as_u64(), stats["hits"].as_u64()),
        (Some(2), Some(1))
    );
    let out = raypick()
        .arg("bench")
        .arg(&m)
        .args(["--random", "2000", "--repeat", "2", "-q"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let b: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(b["rays"], 2000);
    assert_eq!(b["triangles"], 1280);
    for k in ["threads", "query", "build_s", "trace_s", "mrays_per_s"] {
        assert!(b.get(k).is_some(), "{k}");
    }
    assert!(
        b["hits"].as_u64().unwrap() > 100,
        "random rays aim at the bounds"
    );
}

#[test]
fn regression_a_ray_grazing_near_a_vertex_counts_both_crossings() {
    // QA B1: entering and leaving 5e-6 apart near a vertex was merged into one crossing.
    let ray = "0.056322671473026276,-2.691520929336548,1.3238366842269897,-0.5696981549263,2.04494309425354,-1.8880908489227295\n";
    let out = cast(&fixture("obj/graze_patch.obj"), &["--query", "count"], ray)
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(String::from_utf8(out).unwrap(), "{\"ray\":0,\"count\":2}\n");
}

#[test]
fn regression_a_byte_order_mark_before_rays_is_skipped() {
    // QA B3: Excel's "CSV UTF-8" and PowerShell write a BOM.
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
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

#[test]
fn regression_bench_with_a_closed_stdout_exits_zero() {
    // QA B2: bench's last line was a println! that panicked on a closed pipe.
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_raypick"))
        .arg("bench")
        .arg(&m)
        .args(["--random", "100", "--repeat", "1", "-q"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end at once.
    let mut child = child;
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn regression_closed_stdout_and_stderr_with_skip_warnings_exit_zero() {
    // `--on-error skip ... 2>&1 | head` printed warnings with eprintln!, which
    // panicked on the closed pipe and aborted (exit 134).
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let mut text = String::from("ox,oy,oz,dx,dy,dz\n");
    for i in 0..200_000u32 {
        text.push_str(if i % 3 == 0 {
            "0,0,5,0,0,0\n"
        } else {
            "0,0,5,0,0,-1\n"
        });
    }
    let rays = dir.path().join("rays.csv");
    std::fs::write(&rays, &text).unwrap();
    let (reader, writer) = std::io::pipe().unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_raypick"))
        .arg("cast")
        .arg(&m)
        .arg("--rays")
        .arg(&rays)
        .args(["--on-error", "skip", "--format", "csv"])
        .stdout(writer.try_clone().unwrap())
        .stderr(writer)
        .spawn()
        .unwrap();
    // Read a little of the shared pipe, then close it: both streams are closed.
    let mut first = [0u8; 64];
    std::io::Read::read_exact(&mut &reader, &mut first).unwrap();
    drop(reader);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status:?}");
}

#[test]
fn regression_obj_faces_without_vt_or_vn_do_not_borrow_them() {
    // QA B6: tobj gives faces without vt/vn another vertex's indices.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("mixed.obj");
    std::fs::write(
        &p,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0.1 0.2\nvt 0.3 0.4\nvt 0.5 0.6\nvn 0 1 0\n\
         f 1/1/1 2/2/1 3/3/1\nf 2 4 3\n",
    )
    .unwrap();
    let r = records(
        &cast(&p, &["-q"], "0.2,0.2,1,0,0,-1\n0.8,0.8,1,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    assert!(r[0].texcoord_0.is_some());
    assert_eq!(
        r[0].normal,
        Some([0.0, 1.0, 0.0]),
        "the file's normal where the face has one"
    );
    assert_eq!(r[1].triangle, Some(1));
    assert_eq!(r[1].texcoord_0, None, "no borrowed texcoord");
    assert_eq!(
        r[1].normal,
        Some([0.0, 0.0, 1.0]),
        "the geometric normal where the face has none"
    );
}

#[test]
fn regression_absurd_thread_counts_are_refused() {
    // QA B5: --threads 100000 aborted the process.
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    for n in ["0", "100000"] {
        raypick()
            .args(["--threads", n, "cast"])
            .arg(&m)
            .write_stdin("")
            .assert()
            .code(2)
            .stderr(predicates::str::contains("--threads"));
    }
}

#[test]
fn regression_json_output_stopped_by_a_bad_ray_is_still_an_array() {
    // QA M5: the array was left open.
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let a = cast(
        &m,
        &["--format", "json", "--fields", "ray,hit"],
        "0,0,5,0,0,-1\n0,0,5,0,0,0\n",
    )
    .code(2);
    let v: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).expect("valid JSON");
    assert_eq!(v, serde_json::json!([{"ray": 0, "hit": true}]));
}

#[test]
fn regression_a_co_process_gets_each_answer_before_sending_the_next_ray() {
    // A chunk used to wait for 65536 rays (or EOF); with one thread the read-ahead
    // could deadlock the build. An editor sends one ray and waits for its hit.
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    for threads in ["1", "2"] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_raypick"))
            .args(["--threads", threads, "cast"])
            .arg(&m)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let stdout = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines() {
                if tx.send(line.unwrap()).is_err() {
                    break;
                }
            }
        });
        for k in 0..3 {
            stdin.write_all(b"0,0,5,0,0,-1\n").unwrap();
            stdin.flush().unwrap();
            let got = rx
                .recv_timeout(std::time::Duration::from_secs(20))
                .expect("an answer before the next ray");
            assert!(
                got.starts_with(&format!("{{\"ray\":{k},\"hit\":true")),
                "{got}"
            );
        }
        drop(stdin);
        assert!(child.wait().unwrap().success());
    }
}

#[test]
fn a_bad_mesh_ends_the_run_at_once_while_the_rays_are_still_coming() {
    // The rays are read on a thread of their own from the start; one blocked on a
    // stdin that stays open must not keep the process alive, and the mesh error
    // comes first even when the rays are bad too.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nf 1 2 3\n").unwrap();
    for threads in ["1", "2"] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_raypick"))
            .args(["--threads", threads, "cast"])
            .arg(&bad)
            .stdin(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        stdin.write_all(b"ox,oy,oz,dx,dy\n").unwrap();
        stdin.flush().unwrap();
        let started = std::time::Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            assert!(
                started.elapsed() < std::time::Duration::from_secs(20),
                "raypick waits for stdin after a bad mesh"
            );
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        drop(stdin);
        assert_eq!(status.code(), Some(2));
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(err.contains("bad.obj") && !err.contains("\"dz\""), "{err}");
    }
}

#[test]
fn line_numbers_survive_bom_crlf_comments_blanks_and_quotes() {
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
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
    let rays = dir.path().join("rays.csv");
    std::fs::write(&rays, &text).unwrap();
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
fn a_closed_stdout_stops_the_writer_thread_and_the_warnings_with_it() {
    // Chunks are written on a thread of their own, each after its skip warnings;
    // a closed stdout ends the run with exit 0 and the warnings printed are the
    // first ones of the input, in order, with no panic.
    let dir = tempfile::tempdir().unwrap();
    let m = sphere(&dir);
    let mut text = String::from("ox,oy,oz,dx,dy,dz\n");
    let mut bad_lines = Vec::new();
    for i in 0..300_000u32 {
        if i % 20_000 == 7 {
            text.push_str("0,0,5,0,0,0\n");
            bad_lines.push(i + 2);
        } else {
            text.push_str("0,0,5,0,0,-1\n");
        }
    }
    let rays = dir.path().join("rays.csv");
    std::fs::write(&rays, &text).unwrap();
    for threads in ["1", "2"] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_raypick"))
            .args(["--threads", threads, "cast"])
            .arg(&m)
            .arg("--rays")
            .arg(&rays)
            .args(["--on-error", "skip", "--format", "csv"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
        let mut header = String::new();
        stdout.read_line(&mut header).unwrap();
        assert!(header.starts_with("ray,hit,"), "{header}");
        drop(stdout);
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(0));
        let err = String::from_utf8(out.stderr).unwrap();
        let got: Vec<&str> = err.lines().collect();
        assert!(got.len() <= bad_lines.len(), "{err}");
        for (w, line) in got.iter().zip(&bad_lines) {
            assert!(
                w.ends_with(&format!("rays.csv:{line}: skipped: direction is zero")),
                "{w}"
            );
        }
    }
}
