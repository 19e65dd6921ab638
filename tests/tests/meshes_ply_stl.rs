//! PLY and STL in, and the files raypick refuses, end to end: one generated mesh
//! written as OBJ, PLY (ASCII, binary little- and big-endian) and STL (ASCII,
//! binary) gives the same hits; PLY attributes interpolate; the trimesh edge-case
//! fixtures load or fail as `fixtures/ply/README.md` and `fixtures/stl/README.md`
//! say; formats raypick does not read are refused by name; hostile headers and
//! counts fail fast without allocating what they claim.

use assert_cmd::Command;
use glam::Vec3;
use raypick::generate::{self, Mesh};
use raypick::scene::format::{self, Format};
use raypick::scene::{LoadOptions, Scene};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn raypick() -> Command {
    Command::cargo_bin("raypick").unwrap()
}

fn fixture(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(p)
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// JSON lines of `raypick cast MESH --format jsonl` with `args`, rays on stdin.
fn cast(mesh: &Path, args: &[&str], rays: &str) -> Vec<Value> {
    let out = raypick()
        .arg("cast")
        .arg(mesh)
        .args(["--format", "jsonl"])
        .args(args)
        .write_stdin(rays)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    String::from_utf8(out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// `raypick info --json MESH`: the report, or the exit code and stderr.
fn info(mesh: &Path) -> Result<Value, (Option<i32>, String)> {
    let out = raypick()
        .args(["info", "--json"])
        .arg(mesh)
        .timeout(Duration::from_secs(60))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "{}: {err}",
        mesh.display()
    );
    if out.status.success() {
        Ok(serde_json::from_slice(&out.stdout).unwrap())
    } else {
        Err((out.status.code(), err))
    }
}

// ---------------------------------------------------------------------------
// Writers: one mesh in every format

fn ply_header(mesh: &Mesh, format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment written by the raypick tests\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    )
}

fn ply_ascii(mesh: &Mesh) -> Vec<u8> {
    let mut s = ply_header(mesh, "ascii");
    for p in &mesh.positions {
        s.push_str(&format!("{} {} {}\n", p.x, p.y, p.z));
    }
    for t in &mesh.triangles {
        s.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
    }
    s.into_bytes()
}

fn ply_binary(mesh: &Mesh, big: bool) -> Vec<u8> {
    let name = if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let mut b = ply_header(mesh, name).into_bytes();
    let f = |b: &mut Vec<u8>, x: f32| {
        b.extend_from_slice(&if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        })
    };
    for p in &mesh.positions {
        for x in p.to_array() {
            f(&mut b, x);
        }
    }
    for t in &mesh.triangles {
        b.push(3);
        for i in t {
            let i = *i as i32;
            b.extend_from_slice(&if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
    }
    b
}

fn corners(mesh: &Mesh, t: &[u32; 3]) -> [Vec3; 3] {
    t.map(|i| mesh.positions[i as usize])
}

fn stl_ascii(mesh: &Mesh) -> Vec<u8> {
    let mut s = String::from("solid icosphere\n");
    for t in &mesh.triangles {
        let [a, b, c] = corners(mesh, t);
        let n = (b - a).cross(c - a).normalize();
        s.push_str(&format!(
            "  facet normal {} {} {}\n    outer loop\n",
            n.x, n.y, n.z
        ));
        for v in [a, b, c] {
            s.push_str(&format!("      vertex {} {} {}\n", v.x, v.y, v.z));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid icosphere\n");
    s.into_bytes()
}

fn stl_binary(mesh: &Mesh, header: &[u8]) -> Vec<u8> {
    let mut b = header.to_vec();
    b.resize(80, b' ');
    b.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        let [a, bb, c] = corners(mesh, t);
        let n = (bb - a).cross(c - a).normalize();
        for v in [n, a, bb, c] {
            for x in v.to_array() {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

/// Rays from outside at random points of the bounds, and rays from the centre
/// (which see back sides), as headerless CSV.
fn rays(scene: &Scene) -> String {
    let bounds = scene.bounds().unwrap();
    let mut rays = generate::random_rays(&bounds, 300, 7);
    rays.extend(
        generate::random_rays(&bounds, 100, 8)
            .into_iter()
            .map(|r| raypick::Ray::new(bounds.center(), r.direction)),
    );
    rays.iter()
        .map(|r| {
            let (o, d) = (r.origin, r.direction);
            format!("{},{},{},{},{},{}\n", o.x, o.y, o.z, d.x, d.y, d.z)
        })
        .collect()
}

/// The fields every format must agree on.
fn essentials(records: &[Value]) -> Vec<Value> {
    records
        .iter()
        .map(|r| {
            let mut e = serde_json::Map::new();
            for k in [
                "ray",
                "hit",
                "hit_index",
                "t",
                "u",
                "v",
                "triangle",
                "face",
                "front_facing",
                "position",
                "geometric_normal",
            ] {
                if let Some(v) = r.get(k) {
                    e.insert(k.into(), v.clone());
                }
            }
            Value::Object(e)
        })
        .collect()
}

#[test]
fn one_mesh_in_every_format_gives_the_same_hits() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = generate::icosphere(3, 1.0);
    let files = [
        write(dir.path(), "sphere.obj", mesh.to_obj().as_bytes()),
        write(dir.path(), "sphere_ascii.ply", &ply_ascii(&mesh)),
        write(dir.path(), "sphere_le.ply", &ply_binary(&mesh, false)),
        write(dir.path(), "sphere_be.ply", &ply_binary(&mesh, true)),
        write(dir.path(), "sphere_ascii.stl", &stl_ascii(&mesh)),
        // A binary STL whose header starts with "solid", as many exporters write.
        write(
            dir.path(),
            "sphere_binary.stl",
            &stl_binary(&mesh, b"solid icosphere"),
        ),
        // Without extensions: the content alone decides.
        write(dir.path(), "sphere_ply_noext", &ply_binary(&mesh, false)),
        write(dir.path(), "sphere_stl_noext", &stl_ascii(&mesh)),
    ];
    let scene = Scene::load(&files[0], &LoadOptions::default()).unwrap();
    let rays = rays(&scene);
    for query in ["closest", "all"] {
        let want = essentials(&cast(&files[0], &["--query", query], &rays));
        assert!(want.iter().filter(|r| r["hit"] == true).count() > 250);
        assert!(want.iter().any(|r| r["front_facing"] == false));
        for f in &files[1..] {
            let got = essentials(&cast(f, &["--query", query], &rays));
            assert_eq!(got, want, "{} --query {query}", f.display());
        }
    }
    for f in &files {
        let s = Scene::load(f, &LoadOptions::default()).unwrap();
        assert_eq!(s.triangles(), scene.triangles(), "{}", f.display());
        let faces: Vec<u32> = s.sources().iter().map(|t| t.face).collect();
        assert_eq!(faces, (0..1280).collect::<Vec<_>>(), "{}", f.display());
    }
    let names = |f: &Path| info(f).unwrap()["mesh_names"].clone();
    assert_eq!(names(&files[1]), serde_json::json!([null]));
    assert_eq!(names(&files[4]), serde_json::json!(["icosphere"]));
    assert_eq!(names(&files[5]), serde_json::json!([null]));
}

#[test]
fn stl_vertices_are_welded_only_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = generate::icosphere(2, 1.0);
    let p = write(dir.path(), "s.stl", &stl_binary(&mesh, b""));
    let plain = Scene::load(&p, &LoadOptions::default()).unwrap();
    assert_eq!(plain.tables().vertices, 3 * mesh.triangles.len());
    let welded = Scene::load(
        &p,
        &LoadOptions {
            weld: true,
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(welded.tables().vertices, mesh.positions.len());
    assert_eq!(welded.triangles(), plain.triangles());
    assert_eq!(welded.sources(), plain.sources());
    assert_eq!(info(&p).unwrap()["vertices"], 3 * mesh.triangles.len());
}

// ---------------------------------------------------------------------------
// PLY attributes

/// A unit quad in z = 0 with normals, texture coordinates, colours and a custom
/// property, as ASCII PLY; `quality` is 10·x + 100·y.
const QUAD: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
    property float z\nproperty float nx\nproperty float ny\nproperty float nz\n\
    property float texture_u\nproperty float texture_v\nproperty uchar red\nproperty uchar green\n\
    property uchar blue\nproperty uchar alpha\nproperty double quality\nelement face 1\n\
    property list uchar uint vertex_indices\nend_header\n\
    0 0 0 0 0 1 0 0 255 0 0 255 0\n\
    1 0 0 0 0 1 1 0 0 255 0 255 10\n\
    1 1 0 0 0 1 1 1 0 0 255 255 110\n\
    0 1 0 0 0 1 0 1 0 0 0 0 100\n\
    4 0 1 2 3\n";

fn close(v: &Value, want: &[f32]) {
    let got: Vec<f32> = v
        .as_array()
        .unwrap_or_else(|| panic!("{v}"))
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(got.len(), want.len(), "{v}");
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-5, "{got:?} vs {want:?}");
    }
}

#[test]
fn ply_attributes_are_interpolated() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "quad.ply", QUAD.as_bytes());
    let report = info(&p).unwrap();
    assert_eq!(
        report["attributes"],
        serde_json::json!(["normal", "texcoord_0", "color_0", "quality"])
    );
    assert_eq!(report["triangles"], 2);
    assert_eq!(report["vertices"], 4);
    // (0.75, 0.25) lies in the first triangle (0, 1, 2); (0.25, 0.75) in (0, 2, 3).
    let r = cast(&p, &[], "0.75,0.25,1,0,0,-1\n0.25,0.75,1,0,0,-1\n");
    close(&r[0]["normal"], &[0.0, 0.0, 1.0]);
    close(&r[0]["texcoord_0"], &[0.75, 0.25]);
    close(&r[0]["quality"], &[32.5]);
    // weights of vertices 0, 1, 2: 0.25, 0.5, 0.25
    close(&r[0]["color_0"], &[0.25, 0.5, 0.25, 1.0]);
    close(&r[1]["texcoord_0"], &[0.25, 0.75]);
    close(&r[1]["quality"], &[77.5]);
    // weights of vertices 0, 2, 3: 0.25, 0.25, 0.5
    close(&r[1]["color_0"], &[0.25, 0.0, 0.25, 0.5]);
    assert_eq!(
        (r[0]["face"].clone(), r[1]["face"].clone()),
        (0.into(), 0.into())
    );
    assert_eq!(r[0]["mesh"], 0);
    assert_eq!(r[0]["mesh_name"], Value::Null);
    assert_eq!(r[0]["node"], Value::Null);
}

#[test]
fn fuze_binary_and_ascii_twins_load_the_same() {
    let opts = LoadOptions::default();
    let bin = Scene::load(&fixture("ply/trimesh/fuze.ply"), &opts).unwrap();
    let ascii = Scene::load(&fixture("ply/trimesh/fuze_ascii.ply"), &opts).unwrap();
    assert_eq!(bin.triangles().len(), 1000);
    assert_eq!(bin.triangles(), ascii.triangles());
    for name in ["texcoord_0", "color_0"] {
        let (a, b) = (bin.attribute(name).unwrap(), ascii.attribute(name).unwrap());
        assert_eq!(a.corners, b.corners, "{name}");
        assert_eq!(a.components, b.components, "{name}");
        for (x, y) in a.values.iter().zip(&b.values) {
            assert!((x - y).abs() <= 1e-6, "{name}: {x} {y}");
        }
    }
    assert_eq!(bin.attribute("color_0").unwrap().components, 4);
}

// ---------------------------------------------------------------------------
// The edge-case fixtures

/// What `info` reports: triangles, vertices, meshes, skipped points, and a warning
/// that must be there (empty: none needed).
struct Loads {
    triangles: u64,
    vertices: u64,
    meshes: u64,
    points: u64,
    warning: &'static str,
}

const fn loads(
    triangles: u64,
    vertices: u64,
    meshes: u64,
    points: u64,
    warning: &'static str,
) -> Loads {
    Loads {
        triangles,
        vertices,
        meshes,
        points,
        warning,
    }
}

#[test]
fn trimesh_edge_cases_load_as_documented() {
    let cases: &[(&str, Loads)] = &[
        ("ply/trimesh/BoxTextured.ply", loads(12, 24, 1, 0, "")),
        ("ply/trimesh/cube_blender_uv.ply", loads(12, 24, 1, 0, "")),
        (
            "ply/trimesh/cube_blender_uv_meshlab.ply",
            loads(12, 24, 1, 0, ""),
        ),
        ("ply/trimesh/empty.ply", loads(0, 0, 1, 0, "no triangles")),
        (
            "ply/trimesh/emptyIO_ply_empty_ascii.ply",
            loads(0, 0, 1, 0, "no triangles"),
        ),
        (
            "ply/trimesh/emptyIO_ply_empty_bin.ply",
            loads(0, 0, 1, 0, "no triangles"),
        ),
        (
            "ply/trimesh/emptyIO_ply_empty_header.ply",
            loads(0, 0, 1, 0, "no triangles"),
        ),
        (
            "ply/trimesh/emptyIO_ply_points_ascii.ply",
            loads(0, 8, 1, 8, "point cloud"),
        ),
        (
            "ply/trimesh/emptyIO_ply_points_bin.ply",
            loads(0, 8, 1, 8, "point cloud"),
        ),
        (
            "ply/trimesh/fuze.ply",
            loads(1000, 502, 1, 0, "face properties ignored"),
        ),
        (
            "ply/trimesh/fuze_ascii.ply",
            loads(1000, 502, 1, 0, "more values than the header"),
        ),
        ("ply/trimesh/metadata.ply", loads(2, 4, 1, 0, "face_type")),
        ("ply/trimesh/mirror.ply", loads(286, 143, 1, 0, "")),
        ("ply/trimesh/multi.ply", loads(2, 4, 1, 0, "")),
        ("ply/trimesh/plane.ply", loads(2, 4, 1, 0, "")),
        ("ply/trimesh/plane_tri.ply", loads(2, 4, 1, 0, "")),
        (
            "ply/trimesh/points_ascii.ply",
            loads(0, 5, 1, 5, "point cloud"),
        ),
        (
            "ply/trimesh/points_ascii_with_lists.ply",
            loads(0, 5, 1, 5, "element point_list"),
        ),
        (
            "ply/trimesh/points_bin.ply",
            loads(0, 5, 1, 5, "point cloud"),
        ),
        (
            "ply/trimesh/points_emptyascii.ply",
            loads(0, 12, 1, 12, "text after the last element"),
        ),
        ("ply/trimesh/tet.ply", loads(4, 4, 1, 0, "")),
        ("stl/trimesh/20mm-xyz-cube.stl", loads(260, 780, 1, 0, "")),
        ("stl/trimesh/7_8ths_cube.stl", loads(24, 72, 1, 0, "")),
        ("stl/trimesh/empty.stl", loads(0, 0, 1, 0, "no triangles")),
        (
            "stl/trimesh/emptyIO_stl_empty_ascii.stl",
            loads(0, 0, 1, 0, "no triangles"),
        ),
        (
            "stl/trimesh/emptyIO_stl_empty_bin.stl",
            loads(0, 0, 1, 0, "no triangles"),
        ),
        ("stl/trimesh/multibody.stl", loads(32, 96, 2, 0, "")),
        ("stl/trimesh/origin_inside.STL", loads(28, 84, 1, 0, "")),
        ("stl/trimesh/shared.STL", loads(24, 72, 1, 0, "")),
        ("stl/trimesh/soup.stl", loads(100, 300, 1, 0, "")),
        (
            "stl/trimesh/two_objects_mixed_case_names.stl",
            loads(24, 72, 2, 0, ""),
        ),
        ("stl/trimesh/unit_cube.STL", loads(12, 36, 1, 0, "")),
    ];
    for (file, want) in cases {
        let r = info(&fixture(file)).unwrap_or_else(|e| panic!("{file}: {e:?}"));
        assert_eq!(r["triangles"], want.triangles, "{file}");
        assert_eq!(r["vertices"], want.vertices, "{file}");
        assert_eq!(r["meshes"], want.meshes, "{file}");
        assert_eq!(r["skipped"]["points"], want.points, "{file}");
        assert_eq!(r["skipped"]["degenerate"], 0, "{file}");
        let warnings = r["warnings"].to_string();
        assert!(warnings.contains(want.warning), "{file}: {warnings}");
        if want.warning.is_empty() {
            assert_eq!(r["warnings"], serde_json::json!([]), "{file}");
        }
        // The content alone tells the format.
        let bytes = std::fs::read(fixture(file)).unwrap();
        let want_format = if file.starts_with("ply") {
            Format::Ply
        } else {
            Format::Stl
        };
        assert_eq!(
            format::classify(&bytes, bytes.len() as u64, None),
            Ok(want_format),
            "{file}"
        );
    }
    let names = |f: &str| info(&fixture(f)).unwrap()["mesh_names"].clone();
    assert_eq!(
        names("stl/trimesh/multibody.stl"),
        serde_json::json!(["bodyB", "bodyA"])
    );
    assert_eq!(
        names("stl/trimesh/two_objects_mixed_case_names.stl"),
        serde_json::json!(["CubeExportedFromCAD", "TranslatedCubeExportedFromCAD"])
    );
    assert_eq!(names("stl/trimesh/empty.stl"), serde_json::json!(["Empty"]));
    let attrs = |f: &str| info(&fixture(f)).unwrap()["attributes"].clone();
    assert_eq!(
        attrs("ply/trimesh/cube_blender_uv_meshlab.ply"),
        serde_json::json!(["normal", "texcoord_0"])
    );
    assert_eq!(
        attrs("ply/trimesh/multi.ply"),
        serde_json::json!(["normal", "texcoord_0", "color_0"])
    );
    // The second solid of multibody.stl is mesh 1, its facets counted from 0.
    let s = Scene::load(
        &fixture("stl/trimesh/multibody.stl"),
        &LoadOptions::default(),
    )
    .unwrap();
    let second: Vec<_> = s
        .sources()
        .iter()
        .filter(|t| s.parts()[t.part as usize].mesh == 1)
        .collect();
    assert_eq!(second.first().map(|t| t.face), Some(0));
    let welded = Scene::load(
        &fixture("stl/trimesh/unit_cube.STL"),
        &LoadOptions {
            weld: true,
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(welded.tables().vertices, 8);
    let welded = Scene::load(
        &fixture("stl/trimesh/7_8ths_cube.stl"),
        &LoadOptions {
            weld: true,
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(welded.tables().vertices, 14);
}

#[test]
fn every_obj_and_gltf_fixture_is_told_by_its_content() {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(&fixture("obj"), &mut files);
    walk(&fixture("gltf"), &mut files);
    let mut seen = 0;
    for f in files {
        let ext = f
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let want = match ext.as_deref() {
            Some("obj") => Format::Obj,
            Some("gltf") => Format::Gltf,
            Some("glb") => Format::Glb,
            _ => continue,
        };
        let bytes = std::fs::read(&f).unwrap();
        let head = &bytes[..bytes.len().min(64 * 1024)];
        assert_eq!(
            format::classify(head, bytes.len() as u64, None),
            Ok(want),
            "{}",
            f.display()
        );
        seen += 1;
    }
    assert!(seen > 40, "{seen}");
}

// ---------------------------------------------------------------------------
// Refusals

#[test]
fn formats_raypick_does_not_read_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let mut random = vec![0u8; 4096];
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    for b in &mut random {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *b = (x >> 24) as u8;
    }
    let mut fbx = b"Kaydara FBX Binary  \x00\x1a\x00\xe8\x1c\x00\x00".to_vec();
    fbx.extend_from_slice(&random[..200]);
    let mut usdc = b"PXR-USDC\x00\x08\x00\x00".to_vec();
    usdc.extend_from_slice(&random[..200]);
    let mut zip = b"PK\x03\x04\x14\x00\x00\x00\x08\x00".to_vec();
    zip.extend_from_slice(&random[..200]);
    let mut png = b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR".to_vec();
    png.extend_from_slice(&random[..100]);
    let mut jpeg = b"\xFF\xD8\xFF\xE0\x00\x10JFIF\x00".to_vec();
    jpeg.extend_from_slice(&random[..100]);
    let mut gzip = b"\x1F\x8B\x08\x00\x00\x00\x00\x00".to_vec();
    gzip.extend_from_slice(&random[..100]);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("model.fbx", fbx, "FBX (binary)"),
        (
            "model_ascii.fbx",
            b"; FBX 7.4.0 project file\n; ----\nFBXHeaderExtension:  {\n}\n".to_vec(),
            "FBX (ASCII)",
        ),
        (
            "scene.usda",
            b"#usda 1.0\n(\n    defaultPrim = \"World\"\n)\n".to_vec(),
            "USDA",
        ),
        ("scene.usdc", usdc, "USDC"),
        ("scene.usdz", zip.clone(), "USDZ"),
        ("scene.usd", b"PXR-USDC\x00\x08".to_vec(), "USDC"),
        ("texture.png", png, "PNG"),
        ("photo.jpg", jpeg, "JPEG"),
        ("models.zip", zip, "ZIP"),
        ("mesh.obj.gz", gzip, "gzip"),
        (
            "model.dae",
            b"<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">\n</COLLADA>\n".to_vec(),
            "COLLADA",
        ),
        ("noise.bin", random.clone(), "not a mesh file"),
        ("noise", random.clone(), "not a mesh file"),
        ("noise.fbx", random.clone(), "FBX (by its extension)"),
        ("empty", Vec::new(), "empty"),
        ("readme.txt", b"This is not a mesh.\n".to_vec(), "not an OBJ statement"),
        ("binary.obj", random, "binary data"),
    ];
    for (name, bytes, what) in cases {
        let p = write(dir.path(), name, &bytes);
        let t = Instant::now();
        let out = raypick()
            .arg("info")
            .arg(&p)
            .timeout(Duration::from_secs(60))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(p.to_str().unwrap())
                && err.contains("OBJ, glTF/GLB, PLY, STL")
                && err.contains(what),
            "{name}: {err}"
        );
        assert!(t.elapsed() < Duration::from_secs(20), "{name}");
        // cast refuses it the same way, before reading any ray.
        raypick()
            .arg("cast")
            .arg(&p)
            .write_stdin("0,0,0,0,0,1\n")
            .assert()
            .code(2)
            .stderr(predicates::str::contains("OBJ, glTF/GLB, PLY, STL"));
    }
    // Empty files whose extension names a format raypick reads load as empty
    // scenes, like an empty OBJ (glTF's reader calls an empty file an error).
    for name in ["empty.obj", "empty.ply", "empty.stl"] {
        let p = write(dir.path(), name, b"");
        let r = info(&p).unwrap_or_else(|e| panic!("{name}: {e:?}"));
        assert_eq!(r["triangles"], 0, "{name}");
    }
    let p = write(dir.path(), "empty.glb", b"");
    assert!(info(&p).unwrap_err().1.contains("empty"));
}

// ---------------------------------------------------------------------------
// Hostile input

/// Runs `info` on a file that must fail fast; returns stderr.
fn fails_fast(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let p = write(dir, name, bytes);
    let t = Instant::now();
    let e = info(&p).expect_err(name);
    assert!(
        t.elapsed() < Duration::from_secs(20),
        "{name}: {:?}",
        t.elapsed()
    );
    assert_eq!(e.0, Some(2), "{name}: {}", e.1);
    assert!(e.1.contains(name), "{name}: {}", e.1);
    e.1
}

const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

#[test]
fn hostile_ply_headers_fail_fast_naming_the_element() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 4e9 vertices of 12 bytes claimed by a file of ~200 bytes.
    let mut b = format!("ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n{XYZ}element face 1\nproperty list uchar int vertex_indices\nend_header\n").into_bytes();
    b.extend_from_slice(&[0; 64]);
    let e = fails_fast(d, "huge_vertices.ply", &b);
    assert!(
        e.contains("element vertex") && e.contains("4000000000"),
        "{e}"
    );
    let e = fails_fast(
        d,
        "huge_ascii.ply",
        format!("ply\nformat ascii 1.0\nelement vertex 3\n{XYZ}element face 18446744073709551615\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").as_bytes(),
    );
    assert!(e.contains("element face"), "{e}");
    let e = fails_fast(
        d,
        "count_overflow.ply",
        format!("ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\n{XYZ}end_header\n")
            .as_bytes(),
    );
    assert!(
        e.contains("element vertex") && e.contains("not a count"),
        "{e}"
    );
    // A face list of 2^32 - 1 indices.
    let mut b = format!("ply\nformat binary_big_endian 1.0\nelement vertex 3\n{XYZ}element face 1\nproperty list uint int vertex_indices\nend_header\n").into_bytes();
    b.extend_from_slice(&[0; 36]);
    b.extend_from_slice(&u32::MAX.to_be_bytes());
    b.extend_from_slice(&[0; 12]);
    let e = fails_fast(d, "huge_list.ply", &b);
    assert!(e.contains("face 0") && e.contains("4294967295"), "{e}");
    let e = fails_fast(
        d,
        "huge_list_ascii.ply",
        format!("ply\nformat ascii 1.0\nelement vertex 3\n{XYZ}element face 1\nproperty list uint int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n4294967295 0 1 2\n").as_bytes(),
    );
    assert!(
        e.contains("face 0 (line 13)") && e.contains("4294967295"),
        "{e}"
    );
    // A binary body cut short inside the faces.
    let mesh = generate::icosphere(1, 1.0);
    let mut b = ply_binary(&mesh, false);
    b.truncate(b.len() - 30);
    let e = fails_fast(d, "truncated.ply", &b);
    assert!(e.contains("face 77") && e.contains("the file ends"), "{e}");
    let mut b = ply_binary(&mesh, false);
    b.truncate(b.len() - 13 * 60);
    let e = fails_fast(d, "truncated_more.ply", &b);
    assert!(
        e.contains("face 20: the file ends after 20 of the 80"),
        "{e}"
    );
    let e = fails_fast(
        d,
        "bad_type.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n0\n",
    );
    assert!(
        e.contains("header line 4: unknown property type \"flaot\""),
        "{e}"
    );
    let e = fails_fast(
        d,
        "bad_index.ply",
        format!("ply\nformat ascii 1.0\nelement vertex 3\n{XYZ}element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 9999\n").as_bytes(),
    );
    assert!(
        e.contains("face 1 (line 14)") && e.contains("vertex index 9999 out of range (3 vertices)"),
        "{e}"
    );
    let mut b = ply_binary(&mesh, true);
    let last = b.len() - 4;
    b[last..].copy_from_slice(&1_000_000i32.to_be_bytes());
    let e = fails_fast(d, "bad_index_be.ply", &b);
    assert!(
        e.contains("face 79 (byte")
            && e.contains("vertex index 1000000 out of range (42 vertices)"),
        "{e}"
    );
    let e = fails_fast(d, "not_ply.ply", b"plywood\n");
    assert!(e.contains("not a PLY file"), "{e}");
}

#[test]
fn non_finite_ply_coordinates_make_degenerate_triangles() {
    // Non-finite positions are data, not a broken file: as for OBJ and glTF,
    // the triangles that use them are degenerate (never hit), with a warning.
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "nan.ply",
        format!("ply\nformat ascii 1.0\nelement vertex 4\n{XYZ}element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\nnan 1 0\n3 0 1 2\n3 1 3 2\n").as_bytes(),
    )
    ;
    let r = info(&p).unwrap();
    assert_eq!(r["skipped"]["degenerate"], 1);
    assert!(
        r["warnings"]
            .to_string()
            .contains("vertex 3 has a non-finite coordinate"),
        "{r}"
    );
    let hits = cast(&p, &[], "0.2,0.2,1,0,0,-1\n0.9,0.9,1,0,0,-1\n");
    assert_eq!(
        (hits[0]["hit"].clone(), hits[1]["hit"].clone()),
        (true.into(), false.into())
    );
}

#[test]
fn a_binary_stl_claiming_four_billion_facets_fails_fast() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = b"binary STL with a lying count".to_vec();
    b.resize(80, 0);
    b.extend_from_slice(&u32::MAX.to_le_bytes());
    assert_eq!(b.len(), 84);
    let e = fails_fast(dir.path(), "liar.stl", &b);
    assert!(
        e.contains("4294967295 facets") && e.contains("room for 0 facets"),
        "{e}"
    );
    // Without the extension the size check cannot call it STL: it is refused.
    let p = write(dir.path(), "liar", &b);
    let e = info(&p).unwrap_err().1;
    assert!(e.contains("not a mesh file"), "{e}");
    // A count one more than the file holds, and a truncated ASCII facet.
    let mesh = generate::icosphere(0, 1.0);
    let mut b = stl_binary(&mesh, b"");
    b[80..84].copy_from_slice(&21u32.to_le_bytes());
    let e = fails_fast(dir.path(), "short.stl", &b);
    assert!(e.contains("21 facets") && e.contains("room for 20"), "{e}");
    let mut t = stl_ascii(&mesh);
    let fifth_endloop = String::from_utf8_lossy(&t)
        .match_indices("endloop")
        .nth(4)
        .unwrap()
        .0;
    t.truncate(fifth_endloop);
    let e = fails_fast(dir.path(), "cut.stl", &t);
    assert!(e.contains("the file ends inside a facet"), "{e}");
}
