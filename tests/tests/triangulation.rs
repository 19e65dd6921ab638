//! OBJ faces that are not convex, end to end through the `raypick` binary: concave
//! outlines (L, U, comb, star), keyhole rings (an outline that runs round a hole and
//! visits its bridge twice), two bridged holes, a tilted plane and clockwise winding.
//! A grid of rays straight down is cast at them, and every ray's hit or miss is
//! checked against an even-odd point-in-polygon test of where it crosses the face
//! (rays close to an edge are skipped), together with the face id, the facing, the
//! interpolated `texcoord_0` and `color_0` (linear in position, so any correct
//! triangulation with the right corners interpolates them exactly), and that no ray
//! hits two triangles inside both (an overlap).
//!
//! The same generator writes `fixtures/obj/polygons/{keyhole,concave}.obj`; a test
//! checks they are its output (`RAYPICK_WRITE_FIXTURES=1` rewrites them).

use assert_cmd::Command;
use std::collections::BTreeMap;
use std::f64::consts::TAU;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

type P = [f64; 2];

/// One face: its corners' (x, y) in order, in the plane z = a x + b y + c.
struct Face {
    corners: Vec<P>,
    plane: [f64; 3],
}

impl Face {
    fn flat(corners: Vec<P>) -> Face {
        Face {
            corners,
            plane: [0.0, 0.0, 0.0],
        }
    }

    fn z(&self, p: P) -> f64 {
        self.plane[0] * p[0] + self.plane[1] * p[1] + self.plane[2]
    }
}

/// What the file holds: coordinates rounded as they are written, then read as f32
/// (raypick reads f32), so the checks see the same polygon raypick does.
fn written(x: f64) -> String {
    format!("{x:.6}")
}

fn as_read(x: f64) -> f64 {
    written(x).parse::<f32>().unwrap() as f64
}

fn ring(center: P, r: f64, n: usize, clockwise: bool) -> Vec<P> {
    (0..n)
        .map(|i| {
            let a = i as f64 * TAU / n as f64;
            let a = if clockwise { -a } else { a };
            [center[0] + r * a.cos(), center[1] + r * a.sin()]
        })
        .collect()
}

/// The outer ring counter-clockwise, back to its first corner, in along the bridge,
/// the hole clockwise and back to the hole's first corner (the outline closes out
/// along the bridge): `n_out + n_in + 2` corners.
fn keyhole(center: P, r_out: f64, r_in: f64, n_out: usize, n_in: usize) -> Vec<P> {
    let mut p = ring(center, r_out, n_out, false);
    p.push(p[0]);
    let hole = ring(center, r_in, n_in, true);
    p.extend_from_slice(&hole);
    p.push(hole[0]);
    p
}

fn star(center: P, points: usize, r_in: f64, r_out: f64) -> Vec<P> {
    (0..2 * points)
        .map(|i| {
            // Started at an inner corner, which sees little of the star.
            let a = (i as f64 + 1.0) * TAU / (2 * points) as f64;
            let r = if i % 2 == 0 { r_in } else { r_out };
            [center[0] + r * a.cos(), center[1] + r * a.sin()]
        })
        .collect()
}

fn shifted(corners: &[P], by: P) -> Vec<P> {
    corners
        .iter()
        .map(|p| [p[0] + by[0], p[1] + by[1]])
        .collect()
}

/// The 66-corner keyhole ring (32 + 32 + 2), as CAD and DCC tools export an annulus.
fn keyhole_faces() -> Vec<Face> {
    vec![Face::flat(keyhole([0.0, 0.0], 2.0, 1.0, 32, 32))]
}

/// Concave faces side by side (none overlaps another seen from above).
fn concave_faces() -> Vec<Face> {
    // An L whose first corner does not see the far side of the notch.
    let l = vec![
        [2.0, 0.0],
        [2.0, 1.0],
        [1.0, 1.0],
        [1.0, 2.0],
        [0.0, 2.0],
        [0.0, 0.0],
    ];
    let u = vec![
        [3.0, 3.0],
        [2.0, 3.0],
        [2.0, 1.0],
        [1.0, 1.0],
        [1.0, 3.0],
        [0.0, 3.0],
        [0.0, 0.0],
        [3.0, 0.0],
    ];
    let mut comb = vec![[9.0, 3.0]];
    for k in (0..4).rev() {
        let x = 2.0 * k as f64;
        comb.extend([[x + 1.0, 3.0], [x + 1.0, 1.0], [x, 1.0], [x, 3.0]]);
    }
    // The last slot opens to the left side.
    comb.truncate(comb.len() - 1);
    comb.extend([[0.0, 0.0], [9.0, 0.0]]);
    // A rectangle with two square holes, each bridged from the bottom side, with a
    // straight run along it.
    let mut holes = vec![[0.0, 0.0]];
    for x in [1.0, 4.0] {
        let h = [[x, 1.0], [x, 2.0], [x + 1.0, 2.0], [x + 1.0, 1.0]];
        holes.push([x, 0.0]);
        holes.extend_from_slice(&h);
        holes.push(h[0]);
        holes.push([x, 0.0]);
    }
    holes.extend([[6.0, 0.0], [6.0, 3.0], [3.0, 3.0], [0.0, 3.0]]);
    let tilted_u = Face {
        corners: shifted(&u, [0.0, 5.0]),
        plane: [0.3, -0.2, 0.5],
    };
    // The U again, clockwise seen from above: hit from behind.
    let mut clockwise = shifted(&u, [5.0, 5.0]);
    clockwise.reverse();
    vec![
        Face::flat(l),
        Face::flat(shifted(&u, [3.0, 0.0])),
        Face::flat(shifted(&comb, [7.0, 0.0])),
        Face::flat(star([18.5, 1.5], 7, 0.6, 1.5)),
        Face::flat(shifted(&holes, [10.0, 5.0])),
        tilted_u,
        Face::flat(clockwise),
        Face::flat(keyhole([19.0, 6.5], 1.5, 0.5, 24, 12)),
    ]
}

/// The OBJ text of `faces`: one `v x y z r g b` and one `vt` per corner, the `vt`s
/// listed in reverse so their indices differ from the positions', colour and
/// texture coordinates linear in position.
fn obj_text(what: &str, faces: &[Face]) -> String {
    let mut s = format!(
        "# {what}\n# Generated for raypick by tests/tests/triangulation.rs (no third-party\n\
         # content); regenerate with RAYPICK_WRITE_FIXTURES=1 cargo test triangulation.\n"
    );
    let mut uv = Vec::new();
    for f in faces {
        for &p in &f.corners {
            let [r, g, b] = colour(p);
            let z = f.z(p);
            let c = [p[0], p[1], z, r, g, b].map(written);
            writeln!(s, "v {}", c.join(" ")).unwrap();
            uv.push(texcoord(p));
        }
    }
    for t in uv.iter().rev() {
        writeln!(s, "vt {} {}", written(t[0]), written(t[1])).unwrap();
    }
    let total = uv.len();
    let mut next = 1;
    for f in faces {
        s.push('f');
        for _ in &f.corners {
            write!(s, " {}/{}", next, total + 1 - next).unwrap();
            next += 1;
        }
        s.push('\n');
    }
    s
}

fn colour(p: P) -> [f64; 3] {
    [0.5 + p[0] / 64.0, 0.5 + p[1] / 32.0, 0.25]
}

fn texcoord(p: P) -> [f64; 2] {
    [p[0] / 32.0, 1.0 - p[1] / 16.0]
}

/// Even-odd point in polygon, half-open in y.
fn inside(poly: &[P], x: f64, y: f64) -> bool {
    let n = poly.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > y) != (b[1] > y) {
            let xc = a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if x < xc {
                inside = !inside;
            }
        }
    }
    inside
}

fn distance_to_outline(poly: &[P], x: f64, y: f64) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 {
                (((x - a[0]) * dx + (y - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (x - a[0] - t * dx).hypot(y - a[1] - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

fn shoelace(poly: &[P]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        / 2.0
}

fn write_obj(dir: &Path, name: &str, what: &str, faces: &[Face]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, obj_text(what, faces)).unwrap();
    path
}

/// Casts a grid of rays straight down over the faces and checks every one.
fn check_against_point_in_polygon(path: &Path, faces: &[Face], spacing: f64) {
    // The faces as raypick reads them.
    let polys: Vec<Vec<P>> = faces
        .iter()
        .map(|f| {
            f.corners
                .iter()
                .map(|p| [as_read(p[0]), as_read(p[1])])
                .collect()
        })
        .collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in polys.iter().flatten() {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k] - 0.5);
            hi[k] = hi[k].max(p[k] + 0.5);
        }
    }
    // Offsets keep the grid off the fixtures' round coordinates.
    let mut rays = String::new();
    let mut points = Vec::new();
    let mut y = lo[1] + 0.0137;
    while y < hi[1] {
        let mut x = lo[0] + 0.0291;
        while x < hi[0] {
            writeln!(rays, "{x},{y},10,0,0,-1").unwrap();
            points.push([x, y]);
            x += spacing;
        }
        y += spacing * 0.913;
    }
    let out = Command::cargo_bin("raypick")
        .unwrap()
        .args([
            "cast", "-q", "--rays", "-", "--query", "all", "--format", "jsonl",
        ])
        .args([
            "--fields",
            "ray,hit,face,u,v,front_facing,texcoord_0,color_0",
        ])
        .arg(path)
        .write_stdin(rays)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let mut hits: BTreeMap<usize, Vec<serde_json::Value>> = BTreeMap::new();
    for line in String::from_utf8(out).unwrap().lines() {
        let r: serde_json::Value = serde_json::from_str(line).unwrap();
        hits.entry(r["ray"].as_u64().unwrap() as usize)
            .or_default()
            .push(r);
    }
    assert_eq!(hits.len(), points.len(), "one record or more per ray");
    let (mut checked, mut inside_hits, mut outside_misses) = (0, 0, 0);
    let mut wrong = Vec::new();
    for (ray, &[x, y]) in points.iter().enumerate() {
        if polys.iter().any(|p| distance_to_outline(p, x, y) < 1e-3) {
            continue;
        }
        checked += 1;
        let expect = polys.iter().position(|p| inside(p, x, y));
        let records = &hits[&ray];
        let got: Vec<&serde_json::Value> = records.iter().filter(|r| r["hit"] == true).collect();
        let Some(face) = expect else {
            if got.is_empty() {
                outside_misses += 1;
            } else {
                wrong.push(format!(
                    "ray {ray} at ({x}, {y}) hit outside every face: {records:?}"
                ));
            }
            continue;
        };
        let Some(first) = got.first() else {
            wrong.push(format!("ray {ray} at ({x}, {y}) missed face {face}"));
            continue;
        };
        inside_hits += 1;
        // No two triangles both contain the point away from their edges.
        let interior = got
            .iter()
            .filter(|r| {
                let (u, v) = (r["u"].as_f64().unwrap(), r["v"].as_f64().unwrap());
                u.min(v).min(1.0 - u - v) > 1e-4
            })
            .count();
        if interior > 1 {
            wrong.push(format!(
                "ray {ray} at ({x}, {y}): overlapping triangles {got:?}"
            ));
        }
        for r in &got {
            if r["face"] != face {
                wrong.push(format!(
                    "ray {ray} at ({x}, {y}): face {} not {face}",
                    r["face"]
                ));
            }
            let front = shoelace(&polys[face]) > 0.0;
            if r["front_facing"] != front {
                wrong.push(format!("ray {ray}: front_facing should be {front}: {r}"));
            }
        }
        let close = |key: &str, want: &[f64]| {
            let got: Vec<f64> = first[key]
                .as_array()
                .unwrap_or_else(|| panic!("{key} in {first}"))
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-4)
        };
        if !close("texcoord_0", &texcoord([x, y])) || !close("color_0", &colour([x, y])) {
            wrong.push(format!("ray {ray} at ({x}, {y}): attributes {first}"));
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {checked} rays wrong, for example:\n{}",
        wrong.len(),
        wrong[..wrong.len().min(10)].join("\n")
    );
    assert!(
        inside_hits > 200 && outside_misses > 200,
        "{inside_hits} {outside_misses}"
    );
}

fn info(path: &Path) -> serde_json::Value {
    let out = Command::cargo_bin("raypick")
        .unwrap()
        .args(["info", "--json"])
        .arg(path)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    serde_json::from_slice(&out).unwrap()
}

#[test]
fn concave_faces_are_hit_exactly_where_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let faces = concave_faces();
    let path = write_obj(dir.path(), "concave.obj", "Concave faces", &faces);
    let i = info(&path);
    let corners: usize = faces.iter().map(|f| f.corners.len() - 2).sum();
    assert_eq!(i["triangles"], corners, "n - 2 triangles per face");
    check_against_point_in_polygon(&path, &faces, 0.11);
}

#[test]
fn the_keyhole_ring_leaves_its_hole_open() {
    let dir = tempfile::tempdir().unwrap();
    let faces = keyhole_faces();
    assert_eq!(faces[0].corners.len(), 66);
    let path = write_obj(dir.path(), "keyhole.obj", "A keyhole ring", &faces);
    assert_eq!(info(&path)["triangles"], 64);
    check_against_point_in_polygon(&path, &faces, 0.05);
    // Rays through the hole miss (the fan from the first corner covered it).
    let rays: String = (0..50)
        .map(|i| {
            let a = i as f64 * 0.37;
            let r = 0.9 * (i as f64 / 50.0);
            format!("{},{},5,0,0,-1\n", r * a.cos(), r * a.sin())
        })
        .collect();
    let out = Command::cargo_bin("raypick")
        .unwrap()
        .args([
            "cast", "-q", "--rays", "-", "--fields", "ray,hit", "--format", "jsonl",
        ])
        .arg(&path)
        .write_stdin(rays)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    assert_eq!(text.lines().count(), 50);
    assert!(text.lines().all(|l| l.contains("\"hit\":false")), "{text}");
}

#[test]
fn the_polygon_fixtures_are_this_generator_s_output() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/obj/polygons");
    let files = [
        ("keyhole.obj", "A keyhole ring", keyhole_faces()),
        ("concave.obj", "Concave faces", concave_faces()),
    ];
    for (name, what, faces) in files {
        let want = obj_text(what, &faces);
        let path = root.join(name);
        if std::env::var_os("RAYPICK_WRITE_FIXTURES").is_some() {
            std::fs::create_dir_all(&root).unwrap();
            std::fs::write(&path, &want).unwrap();
        }
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            have == want,
            "{} is not what tests/tests/triangulation.rs writes; rerun with RAYPICK_WRITE_FIXTURES=1",
            path.display()
        );
        // The fixture itself casts like the file the other tests write.
        check_against_point_in_polygon(&path, &faces, 0.13);
    }
}
