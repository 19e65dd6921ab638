//! The command line explaining itself and refusing mistakes: help, completions and
//! the man page; several meshes as one scene; a bad mesh reported while the rays
//! are still coming; flags that would give a quiet wrong answer are errors.

use crate::support::{Scratch, fails, fixture, jsonl, ok, raypick, raypick_process, s};
use std::io::Write;
use std::process::Stdio;
use std::time::{Duration, Instant};

const SUBCOMMANDS: [&str; 6] = ["info", "cast", "render", "pick", "rays", "bench"];

#[test]
fn every_subcommand_help_has_examples_and_no_internals() {
    for sub in SUBCOMMANDS {
        let help = String::from_utf8(ok(&[sub, "--help"])).unwrap();
        assert!(help.contains("Examples:"), "{sub}: {help}");
        for internal in ["[`", "notes", "seed document", "HAZARDS", "DESIGN", "::"] {
            assert!(!help.contains(internal), "{sub} help mentions {internal:?}");
        }
        if sub != "rays" {
            assert!(help.contains("OBJ, glTF"), "{sub}: MESH is described");
        }
    }
    let cast = String::from_utf8(ok(&["cast", "--help"])).unwrap();
    for needed in [
        "ox,oy,oz,dx,dy,dz",
        "geometric_normal",
        "texcoord_0",
        "hit_index",
    ] {
        assert!(cast.contains(needed), "cast help lacks {needed}");
    }
}

#[test]
fn completions_for_every_shell_and_a_man_page() {
    for shell in ["bash", "zsh", "fish", "powershell", "elvish"] {
        let script = String::from_utf8(ok(&["completions", shell])).unwrap();
        assert!(script.contains("raypick"), "{shell}");
        assert!(script.contains("render"), "{shell}: subcommands complete");
    }
    let man = String::from_utf8(ok(&["man"])).unwrap();
    assert!(man.contains(".TH raypick"), "{man}");
    assert!(man.contains("cast"));
    assert!(fails(&["completions", "tcsh"]).contains("possible values"));
}

#[test]
fn unknown_fields_and_attributes_get_a_suggestion() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let err = fails(&["cast", s(&sphere), "--fields", "ray,postion"]);
    assert!(err.contains("did you mean \"position\""), "{err}");
    let err = fails(&["cast", s(&sphere), "--attributes", "normals"]);
    assert!(err.contains("did you mean \"normal\""), "{err}");
}

#[test]
fn several_meshes_are_one_scene_with_file_ids_and_continuing_numbers() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let boxed = fixture("gltf/Box/glTF/Box.gltf");
    let spot = fixture("obj/spot/spot.obj");
    // The cow (file 1) reaches nearer to z = 5 than the unit box (file 0) does.
    let rays = "0,0,5,0,0,-1\n";
    let one = jsonl(&ok_stdin(
        &["cast", s(&spot), "--fields", "t,triangle"],
        rays,
    ));
    let both = jsonl(&ok_stdin(
        &[
            "cast",
            s(&boxed),
            s(&spot),
            "--fields",
            "file,t,triangle,mesh",
        ],
        rays,
    ));
    let info_box = info(&[s(&boxed)]);
    let boxed_triangles = info_box["triangles"].as_u64().unwrap();
    let boxed_meshes = info_box["meshes"].as_u64().unwrap();
    // The cow is hit at the same distance; its ids come after the box's.
    assert_eq!(both[0]["file"], 1);
    assert_eq!(both[0]["t"], one[0]["t"]);
    assert_eq!(
        both[0]["triangle"].as_u64().unwrap(),
        one[0]["triangle"].as_u64().unwrap() + boxed_triangles
    );
    assert_eq!(both[0]["mesh"].as_u64().unwrap(), boxed_meshes);
    // info adds the files up.
    let sum = info(&[s(&boxed), s(&spot), s(&sphere)]);
    let parts: Vec<serde_json::Value> = [&boxed, &spot, &sphere]
        .iter()
        .map(|p| info(&[s(p)]))
        .collect();
    for key in ["triangles", "meshes", "vertices"] {
        let want: u64 = parts.iter().map(|p| p[key].as_u64().unwrap()).sum();
        assert_eq!(sum[key].as_u64().unwrap(), want, "{key}");
    }
    // One file: no `file` field unless asked for.
    let single = jsonl(&ok_stdin(&["cast", s(&spot)], rays));
    assert!(single[0].get("file").is_none());
    // The default fields of several files include it.
    let default = jsonl(&ok_stdin(&["cast", s(&boxed), s(&spot)], rays));
    assert_eq!(default[0]["file"], 1);
}

fn ok_stdin(args: &[&str], stdin: &str) -> Vec<u8> {
    let out = raypick().args(args).write_stdin(stdin).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn info(meshes: &[&str]) -> serde_json::Value {
    let mut args = vec!["info", "--json"];
    args.extend_from_slice(meshes);
    serde_json::from_slice(&ok(&args)).unwrap()
}

/// A mistyped mesh path is reported at once, while stdin stays open and has sent
/// nothing; the old pipeline waited for the first bytes of the pipe.
#[test]
fn regression_a_bad_mesh_is_reported_while_stdin_stays_open() {
    let mut child = raypick_process()
        .args(["cast", "no/such/mesh.obj"])
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdin = child.stdin.take().unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if started.elapsed() > Duration::from_secs(20) {
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let Some(status) = status else {
        child.kill().unwrap();
        panic!("cast waited for stdin before reporting the missing mesh");
    };
    drop(stdin);
    assert_eq!(status.code(), Some(2));
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(err.contains("no/such/mesh.obj"), "{err}");
}

#[test]
fn an_output_extension_raypick_cannot_write_is_an_error() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let out = fx.path("hits.parquet");
    // Refused before any ray is read, so before stdin is touched.
    let err = fails(&["cast", s(&sphere), "-o", s(&out)]);
    assert!(
        err.contains("hits.parquet") && err.contains(".jsonl"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written");
    // An explicit --format writes what it names, whatever the extension.
    let rays = "0,0,5,0,0,-1\n";
    raypick()
        .args(["cast", s(&sphere), "-o", s(&out), "--format", "csv"])
        .write_stdin(rays)
        .assert()
        .success();
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("ray,"));
}

#[test]
fn rays_without_a_mesh_need_a_whole_camera() {
    let err = fails(&["rays", "--size", "2x2"]);
    assert!(err.contains("--eye and --target"), "{err}");
    let err = fails(&["rays", "--gltf-camera", "0"]);
    assert!(err.contains("--gltf-camera"), "{err}");
    let rays = ok(&[
        "rays", "--size", "2x2", "--eye", "0,0,5", "--target", "0,0,0",
    ]);
    assert_eq!(String::from_utf8(rays).unwrap().lines().count(), 5);
}

#[test]
fn bench_takes_every_query_and_culling() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "bench",
            s(&sphere),
            "--random",
            "500",
            "--repeat",
            "1",
            "-q",
        ];
        args.extend_from_slice(extra);
        let out = String::from_utf8(ok(&args)).unwrap();
        serde_json::from_str(out.lines().last().unwrap()).unwrap()
    };
    for q in ["closest", "any", "all", "count"] {
        let r = run(&["--query", q]);
        assert_eq!(r["query"], q);
        assert_eq!(r["rays"], 500);
    }
    // Random rays start outside the sphere: culling front faces leaves only the
    // hits on the far side's back faces, culling back faces the near front faces;
    // both see the same rays hit.
    let front = run(&["--cull", "front"]);
    let back = run(&["--cull", "back"]);
    let none = run(&[]);
    assert_eq!(front["hits"], none["hits"]);
    assert_eq!(back["hits"], none["hits"]);
    let count = run(&["--query", "count"]);
    assert_eq!(count["hits"], none["hits"], "every hit ray crosses twice");
}

/// Schema-inferring readers (pandas, Spark) see every column in every record:
/// a miss carries the hit's fields as null, and a ray without an id gets a null
/// id when the input has ids.
#[test]
fn regression_miss_records_carry_every_requested_field_as_null() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let rays = "ox,oy,oz,dx,dy,dz,id\n0,0,5,0,0,-1,a\n0,5,5,0,0,-1,b\n0,0,5,0,0,-1,\n";
    let records = jsonl(&ok_stdin(&["cast", s(&sphere)], rays));
    let keys =
        |r: &serde_json::Value| -> Vec<String> { r.as_object().unwrap().keys().cloned().collect() };
    assert_eq!(records[0]["hit"], true);
    assert_eq!(records[1]["hit"], false);
    assert_eq!(
        keys(&records[1]),
        keys(&records[0]),
        "a miss has the hit's keys"
    );
    assert!(records[1]["t"].is_null() && records[1]["triangle"].is_null());
    assert!(records[1]["normal"].is_null());
    let asked = jsonl(&ok_stdin(&["cast", s(&sphere), "--fields", "t"], rays));
    assert_eq!(asked[1], serde_json::json!({"t": null}));
    let asked = jsonl(&ok_stdin(
        &[
            "cast",
            s(&sphere),
            "--fields",
            "ray,hit,t",
            "--query",
            "all",
        ],
        "0,5,5,0,0,-1\n",
    ));
    assert_eq!(
        asked[0],
        serde_json::json!({"ray": 0, "hit": false, "t": null})
    );
}

#[test]
fn scene_on_a_file_without_scenes_is_an_error() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let err = fails(&["info", s(&sphere), "--scene", "3"]);
    assert!(err.contains("--scene 3") && err.contains("OBJ"), "{err}");
    let multiple = fixture("gltf/MultipleScenes/glTF/MultipleScenes.gltf");
    ok(&["info", s(&multiple), "--scene", "1"]);
}

#[test]
fn weld_counts_shared_stl_vertices_once() {
    let cube = fixture("stl/trimesh/7_8ths_cube.stl");
    let plain = info(&[s(&cube)]);
    let welded = info(&["--weld", s(&cube)]);
    assert_eq!(plain["triangles"], welded["triangles"]);
    assert_eq!(
        plain["vertices"].as_u64().unwrap(),
        3 * plain["triangles"].as_u64().unwrap()
    );
    assert_eq!(welded["vertices"], 14);
}

/// The progress line needs a terminal: run `cast` under `script`, which gives it
/// one, with and without `TERM=dumb`.
#[test]
fn progress_shows_a_percentage_on_a_terminal_and_nothing_for_dumb_terminals() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let rays: String = std::iter::once("ox,oy,oz,dx,dy,dz\n".to_string())
        .chain((0..20_000).map(|i| format!("{},0,5,0,0,-1\n", (i % 100) as f32 * 0.01)))
        .collect();
    let file = fx.file("rays.csv", rays);
    let out = fx.path("hits.jsonl");
    let run = |term: &str| -> String {
        let command = format!(
            "{} cast {} --rays {} -o {}",
            env!("CARGO_BIN_EXE_raypick"),
            s(&sphere),
            s(&file),
            s(&out)
        );
        let done = std::process::Command::new("script")
            .args(["-q", "-e", "-c", &command, "/dev/null"])
            .env("TERM", term)
            .output()
            .expect("script (util-linux) gives the command a terminal");
        assert!(done.status.success(), "{term}: {done:?}");
        String::from_utf8_lossy(&done.stdout).into_owned()
    };
    let shown = run("xterm");
    assert!(shown.contains("100% 20000 rays"), "{shown:?}");
    let dumb = run("dumb");
    assert!(!dumb.contains("rays,") && !dumb.contains('%'), "{dumb:?}");
}

/// A CSV header with an `id` column gives every record an id column, however
/// the input arrives: the first chunk of a slow pipe may hold one ray without an
/// id (it used to decide that there were none).
#[test]
fn regression_id_columns_come_from_the_header_not_the_first_chunk() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let mut child = raypick_process()
        .args([
            "cast",
            s(&sphere),
            "--format",
            "csv",
            "--fields",
            "ray,id,hit",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    stdin
        .write_all(b"ox,oy,oz,dx,dy,dz,id\n0,0,5,0,0,-1,\n")
        .unwrap();
    stdin.flush().unwrap();
    std::thread::sleep(Duration::from_millis(500));
    stdin.write_all(b"0,0,5,0,0,-1,seven\n").unwrap();
    drop(stdin);
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text, "ray,id,hit\n0,,true\n1,seven,true\n");
}

#[test]
fn merged_files_number_instances_on_and_count_files_without_triangles() {
    let fx = Scratch::new();
    let boxed = fixture("gltf/Box/glTF/Box.gltf");
    let spot = fixture("obj/spot/spot.obj");
    let instances = |files: &[&str]| -> Vec<(u64, u64)> {
        let mut args = vec!["cast"];
        args.extend_from_slice(files);
        args.extend_from_slice(&["--query", "all", "--fields", "file,instance"]);
        let mut seen: Vec<(u64, u64)> = jsonl(&ok_stdin(&args, "0,0,5,0,0,-1\n"))
            .iter()
            .map(|r| (r["file"].as_u64().unwrap(), r["instance"].as_u64().unwrap()))
            .collect();
        seen.sort();
        seen.dedup();
        seen
    };
    // Each file's instances start after the files before it, in either order.
    assert_eq!(instances(&[s(&boxed), s(&boxed)]), [(0, 0), (1, 1)]);
    assert_eq!(instances(&[s(&spot), s(&boxed)]), [(0, 0), (1, 1)]);
    assert_eq!(instances(&[s(&boxed), s(&spot)]), [(0, 0), (1, 1)]);
    // A file without triangles still counts as a file, and says so in words that
    // fit: the other file's triangles are hit.
    let empty = fx.file(
        "empty.gltf",
        r#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[]}],"scene":0}"#,
    );
    let out = raypick()
        .args(["cast", s(&boxed), s(&empty)])
        .write_stdin("0,0,5,0,0,-1\n")
        .output()
        .unwrap();
    assert!(out.status.success());
    let records = jsonl(&out.stdout);
    assert_eq!(records[0]["file"], 0);
    assert_eq!(records[0]["hit"], true);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("the file has no triangles"), "{err}");
    assert!(!err.contains("every ray misses"), "{err}");
}

/// `pick` reading pixels from stdin answers each one before the next arrives,
/// as `cast` does for rays.
#[test]
fn regression_pick_answers_a_co_process_pixel_by_pixel() {
    use std::io::BufRead;
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let mut child = raypick_process()
        .args(["pick", s(&sphere), "--size", "8x8", "--fields", "pixel,hit"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let (lines_to, lines) = std::sync::mpsc::channel();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            if lines_to.send(line.unwrap()).is_err() {
                break;
            }
        }
    });
    for (x, y) in [(4, 4), (0, 0)] {
        writeln!(stdin, "{x},{y}").unwrap();
        stdin.flush().unwrap();
        let line = lines
            .recv_timeout(Duration::from_secs(20))
            .expect("the answer comes while stdin stays open");
        assert!(line.contains(&format!("[{x},{y}]")), "{line}");
    }
    drop(stdin);
    assert!(child.wait().unwrap().success());
}

#[test]
fn bench_refuses_camera_options_it_would_ignore() {
    let fx = Scratch::new();
    let sphere = fx.sphere();
    let err = fails(&["bench", s(&sphere), "--random", "10", "--eye", "1,2,3"]);
    assert!(err.contains("--eye"), "{err}");
}
