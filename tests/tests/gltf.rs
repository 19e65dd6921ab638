//! glTF loading: triangle counts of the fixture samples, scene-graph placement and
//! hits checked against an independent reading of the file, skinning at the rest
//! pose, identical hits across container variants (.gltf, .glb, embedded),
//! quantization, instancing, mirroring, strip and fan order, morph targets,
//! attributes, scene selection, cameras and name tables; and, opt-in, every sample
//! of the shared assets folder.
//!
//! Fixtures are copies of samples from the shared assets (see fixtures/gltf/README.md
//! for sources and licences), so everything but the opt-in sweep runs without them.

use glam::{DMat4, DQuat, DVec3, Vec3};
use raypick::bvh::{BuildQuality, Bvh, Hit};
use raypick::query::Tracer;
use raypick::ray::Ray;
use raypick::scene::{LoadOptions, Projection, Scene};
use raypick::surface::{AttributeSet, evaluate};
use std::path::{Path, PathBuf};

use crate::support::fixture;
use crate::support::oracle::moller_trumbore_f64;
use crate::support::rays::probe_rays;

fn load(rel: &str) -> Scene {
    Scene::load(&fixture(rel), &LoadOptions::default()).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn trace_all(scene: &Scene, rays: &[Ray]) -> Vec<Option<Hit>> {
    let bvh = Bvh::build(scene, BuildQuality::Fast);
    let tracer = Tracer::new(scene, &bvh);
    rays.iter().map(|r| tracer.closest(r)).collect()
}

// ---------------------------------------------------------------------------
// Counts
// ---------------------------------------------------------------------------

#[test]
fn fixture_samples_load_with_the_triangle_counts_of_their_files() {
    // (file, triangles, instances). Each count is read off the file's JSON:
    // indices count / 3 for TRIANGLES (n - 2 for strips and fans), times the
    // number of nodes (and EXT_mesh_gpu_instancing instances) using the mesh.
    let table: &[(&str, usize, usize)] = &[
        ("gltf/Box/glTF/Box.gltf", 12, 1), // accessor 0: 36 u16 indices
        ("gltf/Box/glTF-Binary/Box.glb", 12, 1),
        ("gltf/Box/glTF-Embedded/Box.gltf", 12, 1),
        ("gltf/BoxTextured/glTF/BoxTextured.gltf", 12, 1), // 36 indices
        ("gltf/BoxTextured/glTF-Binary/BoxTextured.glb", 12, 1),
        ("gltf/BoxTextured/glTF-Embedded/BoxTextured.gltf", 12, 1),
        ("gltf/BoxVertexColors/glTF/BoxVertexColors.gltf", 12, 1),
        ("gltf/BoxWithSpaces/glTF/Box With Spaces.gltf", 12, 1), // textures absent here
        ("gltf/UnicodeTest/glTF/Unicode❤♻Test.gltf", 2, 1),      // 6 indices
        ("gltf/Duck/glTF/Duck.gltf", 4212, 1),                   // 12636 indices
        ("gltf/Duck/glTF-Binary/Duck.glb", 4212, 1),
        ("gltf/Duck/glTF-Embedded/Duck.gltf", 4212, 1),
        ("gltf/Duck/glTF-Quantized/Duck.gltf", 4212, 1),
        ("gltf/Triangle/glTF/Triangle.gltf", 1, 1), // 3 indices
        (
            "gltf/TriangleWithoutIndices/glTF/TriangleWithoutIndices.gltf",
            1,
            1,
        ), // 3 vertices
        ("gltf/SimpleMeshes/glTF/SimpleMeshes.gltf", 2, 2), // 1 triangle, 2 nodes
        (
            "gltf/SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf",
            12,
            1,
        ), // 36 indices
        // TRIANGLES 18 indices (6) + STRIP 6 (4) + FAN 8 (6); POINTS, LINES* skipped
        (
            "gltf/MeshPrimitiveModes/glTF/MeshPrimitiveModes.gltf",
            16,
            7,
        ),
        ("gltf/Cameras/glTF/Cameras.gltf", 2, 1), // 6 indices
        (
            "gltf/SimpleInstancing/glTF/SimpleInstancing.gltf",
            1500,
            125,
        ), // 12 x 125
        (
            "gltf/SimpleInstancing/glTF-Binary/SimpleInstancing.glb",
            1500,
            125,
        ),
        ("gltf/SimpleMorph/glTF/SimpleMorph.gltf", 1, 1),
        (
            "gltf/MorphPrimitivesTest/glTF-Binary/MorphPrimitivesTest.glb",
            32,
            1,
        ), // 72/3 + 24/3
        ("gltf/SimpleSkin/glTF/SimpleSkin.gltf", 8, 1), // 24 indices
        ("gltf/RiggedSimple/glTF/RiggedSimple.gltf", 188, 1), // 564 indices
        ("gltf/MultipleScenes/glTF/MultipleScenes.gltf", 2, 1), // "scene": 1, the square
        (
            "gltf/OrientationTest/glTF-Binary/OrientationTest.glb",
            524,
            13,
        ),
        // 6 + 4 + 20 + 10 + 4 + 1280 x 6 (meshes 5, 6, 7 each used by two nodes)
        (
            "gltf/NegativeScaleTest/glTF-Binary/NegativeScaleTest.glb",
            7724,
            11,
        ),
        ("gltf/atteneder/NoScene/NoScene.gltf", 12, 1),
        ("gltf/atteneder/Empty/Empty.gltf", 0, 0),
        ("gltf/box_sparse/box_sparse.gltf", 12, 1), // 36 u32 indices
        ("gltf/box_sparse/box_sparse.glb", 12, 1),
    ];
    for (file, triangles, instances) in table {
        let s = load(file);
        assert_eq!(s.triangles().len(), *triangles, "{file}: triangles");
        assert_eq!(s.tables().instances, *instances, "{file}: instances");
        assert_eq!(s.sources().len(), s.triangles().len(), "{file}");
        for a in s.attributes() {
            assert_eq!(a.corners.len(), s.triangles().len(), "{file}: {}", a.name);
        }
    }
}

#[test]
fn asset_generator_primitive_modes() {
    // Mesh_PrimitiveMode_NN: 00/07 POINTS (1024), 01/08 LINES (8 -> 4 segments),
    // 02/09 LINE_LOOP (4 -> 4), 03/10 LINE_STRIP (5 -> 4), 04/11 TRIANGLE_STRIP (4 -> 2),
    // 05/12 TRIANGLE_FAN (4 -> 2), 06/13/14/15 TRIANGLES (6 -> 2).
    let expect = [
        (0, 0, 1024, 0),
        (1, 0, 0, 4),
        (2, 0, 0, 4),
        (3, 0, 0, 4),
        (4, 2, 0, 0),
        (5, 2, 0, 0),
        (6, 2, 0, 0),
        (7, 0, 1024, 0),
        (8, 0, 0, 4),
        (9, 0, 0, 4),
        (10, 0, 0, 4),
        (11, 2, 0, 0),
        (12, 2, 0, 0),
        (13, 2, 0, 0),
        (14, 2, 0, 0),
        (15, 2, 0, 0),
    ];
    for (n, tris, points, lines) in expect {
        let f = format!(
            "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_{n:02}.gltf"
        );
        let s = load(&f);
        assert_eq!(s.triangles().len(), tris, "{f}");
        assert_eq!(s.skipped().points, points, "{f}");
        assert_eq!(s.skipped().lines, lines, "{f}");
        if tris == 0 {
            assert!(!s.warnings().is_empty(), "{f}: skipping must be reported");
        }
    }
}

// ---------------------------------------------------------------------------
// An independent reading of simple .gltf files (JSON + external .bin), to check
// the loader's world-space triangles and hits against.
// ---------------------------------------------------------------------------

struct Raw {
    json: serde_json::Value,
    bins: Vec<Vec<u8>>,
}

impl Raw {
    fn open(rel: &str) -> Raw {
        let path = fixture(rel);
        let bytes = std::fs::read(&path).unwrap();
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
        let (json, bin) = if bytes.starts_with(b"glTF") {
            let n = u32_at(12);
            let json = &bytes[20..20 + n];
            let bin = bytes
                .get(28 + n..28 + n + u32_at(20 + n).min(bytes.len()))
                .map(<[u8]>::to_vec);
            (json.to_vec(), bin)
        } else {
            (bytes.clone(), None)
        };
        let json: serde_json::Value = serde_json::from_slice(&json).unwrap();
        let bins = json["buffers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| match b["uri"].as_str() {
                Some(uri) => {
                    std::fs::read(path.parent().unwrap().join(uri.replace("%20", " "))).unwrap()
                }
                None => bin.clone().unwrap(),
            })
            .collect();
        Raw { json, bins }
    }

    /// Element `k` of accessor `a` as f64 components.
    fn element(&self, a: usize, k: usize) -> Vec<f64> {
        let acc = &self.json["accessors"][a];
        let view = &self.json["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
        let comps = match acc["type"].as_str().unwrap() {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            _ => 16, // MAT4 (the only matrix read here)
        };
        let ct = acc["componentType"].as_u64().unwrap();
        let size = match ct {
            5121 => 1,
            5123 => 2,
            _ => 4,
        };
        let stride = view["byteStride"].as_u64().unwrap_or(comps * size) as usize;
        let start = view["byteOffset"].as_u64().unwrap_or(0) as usize
            + acc["byteOffset"].as_u64().unwrap_or(0) as usize
            + k * stride;
        let bin = &self.bins[view["buffer"].as_u64().unwrap() as usize];
        (0..comps as usize)
            .map(|c| {
                let o = start + c * size as usize;
                match ct {
                    5121 => bin[o] as f64,
                    5123 => u16::from_le_bytes([bin[o], bin[o + 1]]) as f64,
                    5125 => u32::from_le_bytes(bin[o..o + 4].try_into().unwrap()) as f64,
                    _ => f32::from_le_bytes(bin[o..o + 4].try_into().unwrap()) as f64,
                }
            })
            .collect()
    }

    fn count(&self, a: usize) -> usize {
        self.json["accessors"][a]["count"].as_u64().unwrap() as usize
    }

    fn local(&self, n: usize) -> DMat4 {
        let node = &self.json["nodes"][n];
        let v = |k: &str| -> Option<Vec<f64>> {
            node[k]
                .as_array()
                .map(|a| a.iter().map(|x| x.as_f64().unwrap()).collect())
        };
        if let Some(m) = v("matrix") {
            return DMat4::from_cols_slice(&m);
        }
        let t = v("translation").map_or(DVec3::ZERO, |t| DVec3::from_slice(&t));
        let s = v("scale").map_or(DVec3::ONE, |s| DVec3::from_slice(&s));
        let r = v("rotation").map_or(DQuat::IDENTITY, |q| DQuat::from_slice(&q).normalize());
        DMat4::from_translation(t) * DMat4::from_quat(r) * DMat4::from_scale(s)
    }

    /// (node, world matrix) of every node of scene 0 that has a mesh, in
    /// depth-first order.
    fn mesh_nodes(&self) -> Vec<(usize, DMat4)> {
        let mut out = Vec::new();
        let roots = self.json["scenes"][0]["nodes"].as_array().unwrap();
        let mut stack: Vec<(usize, DMat4)> = roots
            .iter()
            .rev()
            .map(|n| (n.as_u64().unwrap() as usize, DMat4::IDENTITY))
            .collect();
        while let Some((n, parent)) = stack.pop() {
            let world = parent * self.local(n);
            if self.json["nodes"][n]["mesh"].is_u64() {
                out.push((n, world));
            }
            if let Some(c) = self.json["nodes"][n]["children"].as_array() {
                for c in c.iter().rev() {
                    stack.push((c.as_u64().unwrap() as usize, world));
                }
            }
        }
        out
    }

    /// Local-space triangles of mesh `m`, expanded by the spec's rules.
    fn mesh_triangles(&self, m: usize) -> Vec<[DVec3; 3]> {
        let mut out = Vec::new();
        for p in self.json["meshes"][m]["primitives"].as_array().unwrap() {
            let pos = p["attributes"]["POSITION"].as_u64().unwrap() as usize;
            let refs: Vec<usize> = match p["indices"].as_u64() {
                Some(i) => (0..self.count(i as usize))
                    .map(|k| self.element(i as usize, k)[0] as usize)
                    .collect(),
                None => (0..self.count(pos)).collect(),
            };
            let v = |i: usize| DVec3::from_slice(&self.element(pos, refs[i]));
            let n = refs.len();
            match p["mode"].as_u64().unwrap_or(4) {
                4 => (0..n / 3).for_each(|t| out.push([v(3 * t), v(3 * t + 1), v(3 * t + 2)])),
                5 => (0..n - 2).for_each(|i| {
                    out.push(if i % 2 == 0 {
                        [v(i), v(i + 1), v(i + 2)]
                    } else {
                        [v(i), v(i + 2), v(i + 1)]
                    })
                }),
                6 => (0..n - 2).for_each(|i| out.push([v(i + 1), v(i + 2), v(0)])),
                _ => {}
            }
        }
        out
    }
}

fn close(a: Vec3, b: DVec3, tol: f64) -> bool {
    (a.as_dvec3() - b).length() <= tol * (1.0 + b.length())
}

#[test]
fn world_triangles_match_an_independent_reading_of_the_file() {
    for file in [
        "gltf/Box/glTF/Box.gltf",
        "gltf/Duck/glTF/Duck.gltf",
        "gltf/SimpleMeshes/glTF/SimpleMeshes.gltf",
        "gltf/MeshPrimitiveModes/glTF/MeshPrimitiveModes.gltf",
        "gltf/Cameras/glTF/Cameras.gltf",
        "gltf/OrientationTest/glTF-Binary/OrientationTest.glb",
        "gltf/NegativeScaleTest/glTF-Binary/NegativeScaleTest.glb",
        "gltf/Triangle/glTF/Triangle.gltf",
        "gltf/TriangleWithoutIndices/glTF/TriangleWithoutIndices.gltf",
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_04.gltf",
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_05.gltf",
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_11.gltf",
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_12.gltf",
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_14.gltf",
    ] {
        let raw = Raw::open(file);
        let scene = load(file);
        let mut expected = Vec::new();
        for (n, world) in raw.mesh_nodes() {
            let m = raw.json["nodes"][n]["mesh"].as_u64().unwrap() as usize;
            for t in raw.mesh_triangles(m) {
                expected.push((n, t.map(|p| world.transform_point3(p))));
            }
        }
        assert_eq!(scene.triangles().len(), expected.len(), "{file}");
        for (i, (tri, (node, want))) in scene.triangles().iter().zip(&expected).enumerate() {
            assert_eq!(
                scene.part_of(i as u32).node,
                *node as u32,
                "{file} triangle {i}"
            );
            for k in 0..3 {
                assert!(
                    close(tri[k], want[k], 1e-6),
                    "{file} triangle {i} corner {k}: {tri:?} vs {want:?}"
                );
            }
        }
    }
}

/// The nearest hit in front of `o` among `tris` (the reference, in f64):
/// (t, triangle index).
fn nearest_f64(tris: &[[DVec3; 3]], o: DVec3, d: DVec3) -> Option<(f64, usize)> {
    let mut best: Option<(f64, usize)> = None;
    for (i, tri) in tris.iter().enumerate() {
        if let Some((t, _, _)) = moller_trumbore_f64(tri, o, d)
            && t > 0.0
            && best.is_none_or(|(bt, _)| t < bt)
        {
            best = Some((t, i));
        }
    }
    best
}

#[test]
fn hits_land_where_the_node_transforms_put_the_mesh() {
    // The ray is taken into each mesh node's frame and intersected with the raw
    // mesh there; the nearest such hit, taken back to world space, must be where
    // raypick's closest hit is.
    for file in [
        "gltf/Box/glTF/Box.gltf",
        "gltf/Duck/glTF/Duck.gltf",
        "gltf/SimpleMeshes/glTF/SimpleMeshes.gltf",
    ] {
        let raw = Raw::open(file);
        let scene = load(file);
        let rays = probe_rays(&scene, 12);
        let hits = trace_all(&scene, &rays);
        let (mut agree, mut both) = (0, 0);
        for (r, hit) in rays.iter().zip(&hits) {
            let mut best: Option<(DVec3, usize)> = None;
            for (n, world) in raw.mesh_nodes() {
                let inv = world.inverse();
                let o = inv.transform_point3(r.origin.as_dvec3());
                let d = inv.transform_vector3(r.direction.as_dvec3());
                let m = raw.json["nodes"][n]["mesh"].as_u64().unwrap() as usize;
                if let Some((t, _)) = nearest_f64(&raw.mesh_triangles(m), o, d) {
                    let p = world.transform_point3(o + d * t);
                    let dist = (p - r.origin.as_dvec3()).length();
                    if best.is_none_or(|(bp, _)| dist < (bp - r.origin.as_dvec3()).length()) {
                        best = Some((p, n));
                    }
                }
            }
            match (hit, best) {
                (Some(h), Some((p, n))) => {
                    both += 1;
                    let at = r.origin + r.direction * h.t;
                    if close(at, p, 1e-4) && scene.part_of(h.triangle).node == n as u32 {
                        agree += 1;
                    }
                }
                (None, None) => {}
                (h, b) => panic!("{file}: raypick {h:?} vs reference {b:?}"),
            }
        }
        assert!(both > 20, "{file}: only {both} hits");
        assert_eq!(agree, both, "{file}");
    }
}

#[test]
fn skinned_meshes_are_skinned_at_the_rest_pose() {
    // Reference: linear blend skinning computed here from the file: for each vertex
    // sum_k w_k * world(joint_k) * inverseBind_k applied to the stored position
    // (the skinned mesh node's own transform is ignored, per the glTF spec).
    for file in [
        "gltf/RiggedSimple/glTF/RiggedSimple.gltf",
        "gltf/SimpleSkin/glTF/SimpleSkin.gltf",
    ] {
        let raw = Raw::open(file);
        let scene = load(file);
        let nodes = raw.json["nodes"].as_array().unwrap();
        let mut parent = vec![None; nodes.len()];
        for (i, n) in nodes.iter().enumerate() {
            for c in n["children"].as_array().into_iter().flatten() {
                parent[c.as_u64().unwrap() as usize] = Some(i);
            }
        }
        let world = |mut n: usize| {
            let mut m = raw.local(n);
            while let Some(p) = parent[n] {
                m = raw.local(p) * m;
                n = p;
            }
            m
        };
        let skin = &raw.json["skins"][0];
        let ibm = skin["inverseBindMatrices"].as_u64().unwrap() as usize;
        let joints: Vec<DMat4> = skin["joints"]
            .as_array()
            .unwrap()
            .iter()
            .enumerate()
            .map(|(k, j)| {
                world(j.as_u64().unwrap() as usize) * DMat4::from_cols_slice(&raw.element(ibm, k))
            })
            .collect();
        let prim = &raw.json["meshes"][0]["primitives"][0];
        let at = |k: &str| prim["attributes"][k].as_u64().unwrap() as usize;
        let idx = prim["indices"].as_u64().unwrap() as usize;
        for (t, tri) in scene.triangles().iter().enumerate() {
            for c in 0..3 {
                let v = raw.element(idx, 3 * t + c)[0] as usize;
                let js = raw.element(at("JOINTS_0"), v);
                let ws = raw.element(at("WEIGHTS_0"), v);
                let sum: f64 = ws.iter().sum();
                let m = (0..4).fold(DMat4::ZERO, |m, k| {
                    m + joints[js[k] as usize] * (ws[k] / sum)
                });
                let want = m.transform_point3(DVec3::from_slice(&raw.element(at("POSITION"), v)));
                assert!(
                    close(tri[c], want, 1e-5),
                    "{file} triangle {t}: {tri:?} vs {want}"
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Variants, quantization, instancing, mirroring, morphs
// ---------------------------------------------------------------------------

#[test]
fn gltf_glb_and_embedded_variants_hit_identically() {
    for model in ["Box", "BoxTextured", "Duck"] {
        let files = [
            format!("gltf/{model}/glTF/{model}.gltf"),
            format!("gltf/{model}/glTF-Binary/{model}.glb"),
            format!("gltf/{model}/glTF-Embedded/{model}.gltf"),
        ];
        let scenes: Vec<Scene> = files.iter().map(|f| load(f)).collect();
        let rays = probe_rays(&scenes[0], 16);
        let reference = trace_all(&scenes[0], &rays);
        assert!(
            reference.iter().filter(|h| h.is_some()).count() > 100,
            "{model}"
        );
        let attrs = AttributeSet::all(&scenes[0]);
        for (f, s) in files.iter().zip(&scenes).skip(1) {
            assert_eq!(s.triangles(), scenes[0].triangles(), "{f}");
            let hits = trace_all(s, &rays);
            assert_eq!(hits, reference, "{f}");
            for (r, h) in rays.iter().zip(&hits) {
                if let Some(h) = h {
                    let a = evaluate(s, h, r.direction, &AttributeSet::all(s));
                    let b = evaluate(&scenes[0], h, r.direction, &attrs);
                    assert_eq!(a, b, "{f}");
                }
            }
        }
    }
}

#[test]
fn quantized_duck_hits_where_duck_does() {
    let duck = load("gltf/Duck/glTF/Duck.gltf");
    let quant = load("gltf/Duck/glTF-Quantized/Duck.gltf");
    let diag = duck.bounds().unwrap().diagonal();
    let qb = quant.bounds().unwrap();
    let db = duck.bounds().unwrap();
    assert!((qb.min - db.min).length() < diag * 1e-3 && (qb.max - db.max).length() < diag * 1e-3);
    let rays = probe_rays(&duck, 20);
    let a = trace_all(&duck, &rays);
    let b = trace_all(&quant, &rays);
    let (mut same, mut both) = (0, 0);
    for (x, y) in a.iter().zip(&b) {
        match (x, y) {
            (Some(x), Some(y)) => {
                both += 1;
                if (x.t - y.t).abs() < diag * 2e-3 {
                    same += 1;
                }
            }
            (None, None) => {}
            _ => {} // a ray grazing the silhouette may differ
        }
    }
    let agree_status = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| x.is_some() == y.is_some())
        .count();
    assert!(
        agree_status as f64 > 0.98 * rays.len() as f64,
        "{agree_status}/{}",
        rays.len()
    );
    assert!(same as f64 > 0.97 * both as f64, "{same}/{both}");
    // normals (i8 normalized) agree with the float ones to quantization error, and
    // texture coordinates (u16, mapped by KHR_texture_transform) too
    let uv_a = attrs_index(&duck, "texcoord_0");
    let uv_b = attrs_index(&quant, "texcoord_0");
    let attrs_a = AttributeSet::all(&duck);
    let attrs_b = AttributeSet::all(&quant);
    for (r, (x, y)) in rays.iter().zip(a.iter().zip(&b)) {
        if let (Some(x), Some(y)) = (x, y)
            && x.triangle == y.triangle
        {
            let na = evaluate(&duck, x, r.direction, &attrs_a).attributes[0].unwrap();
            let nb = evaluate(&quant, y, r.direction, &attrs_b).attributes[0].unwrap();
            let d: f32 = (0..3).map(|k| na[k] * nb[k]).sum();
            assert!(d > 0.99, "normals {na:?} vs {nb:?}");
            let ta = evaluate(&duck, x, r.direction, &attrs_a).attributes[uv_a].unwrap();
            let tb = evaluate(&quant, y, r.direction, &attrs_b).attributes[uv_b].unwrap();
            assert!(
                (ta[0] - tb[0]).abs() < 2e-3 && (ta[1] - tb[1]).abs() < 2e-3,
                "uv {ta:?} vs {tb:?}"
            );
        }
    }
}

fn attrs_index(scene: &Scene, name: &str) -> usize {
    AttributeSet::all(scene)
        .entries
        .iter()
        .position(|e| e.0 == name)
        .unwrap_or_else(|| panic!("no {name}"))
}

#[test]
fn simple_instancing_places_125_boxes() {
    let s = load("gltf/SimpleInstancing/glTF/SimpleInstancing.gltf");
    let mut instances: Vec<u32> = s.parts().iter().map(|p| p.instance).collect();
    instances.sort();
    instances.dedup();
    assert_eq!(instances, (0..125).collect::<Vec<u32>>());
    // the boxes are distinct: 125 different centroids
    let mut centres: Vec<[i64; 3]> = s
        .triangles()
        .chunks(12)
        .map(|box_tris| {
            let c = box_tris.iter().flatten().fold(Vec3::ZERO, |a, p| a + *p) / 36.0;
            (c * 1000.0).round().as_i64vec3().to_array()
        })
        .collect();
    centres.sort();
    centres.dedup();
    assert_eq!(centres.len(), 125);
}

#[test]
fn negative_scale_mirrors_facing() {
    // World determinants from the file's node TRS: nodes 4, 6, 8 and 11 are
    // mirrored; 9 and 12 have two negative scales (parent and own), so are not.
    let s = load("gltf/NegativeScaleTest/glTF-Binary/NegativeScaleTest.glb");
    let mut mirrored: Vec<u32> = s
        .parts()
        .iter()
        .filter(|p| p.mirrored)
        .map(|p| p.node)
        .collect();
    mirrored.sort();
    assert_eq!(mirrored, vec![4, 6, 8, 11]);
    // The shading normals of the file point to the front side: with the mirror
    // rule applied, the geometric normal (front side) agrees with them everywhere.
    let rays = probe_rays(&s, 40);
    let hits = trace_all(&s, &rays);
    let attrs = AttributeSet::all(&s);
    let (mut on_mirrored, mut agree, mut total) = (0, 0, 0);
    for (r, h) in rays.iter().zip(&hits) {
        let Some(h) = h else { continue };
        let e = evaluate(&s, h, r.direction, &attrs);
        let n = e.attributes[0].unwrap();
        let d = e.geometric_normal.dot(Vec3::new(n[0], n[1], n[2]));
        total += 1;
        if s.part_of(h.triangle).mirrored {
            on_mirrored += 1;
        }
        if d > 0.0 {
            agree += 1;
        }
    }
    assert!(on_mirrored > 10, "{on_mirrored}");
    assert!(agree as f64 > 0.99 * total as f64, "{agree}/{total}");
}

#[test]
fn strip_and_fan_follow_the_spec_order() {
    // Mesh_PrimitiveMode_04: TRIANGLE_STRIP of 4 vertices -> (0,1,2), (1,3,2);
    // _05: TRIANGLE_FAN of 4 -> (1,2,0), (2,3,0). Faces are numbered in that order.
    let raw = Raw::open(
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_04.gltf",
    );
    let p: Vec<DVec3> = (0..4)
        .map(|k| DVec3::from_slice(&raw.element(0, k)))
        .collect();
    let s = load(
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_04.gltf",
    );
    assert!(
        close(s.triangles()[1][0], p[1], 1e-6)
            && close(s.triangles()[1][1], p[3], 1e-6)
            && close(s.triangles()[1][2], p[2], 1e-6)
    );
    assert_eq!((s.sources()[0].face, s.sources()[1].face), (0, 1));
    let f = load(
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_05.gltf",
    );
    let raw = Raw::open(
        "gltf/AssetGenerator-Mesh_PrimitiveMode/Mesh_PrimitiveMode/Mesh_PrimitiveMode_05.gltf",
    );
    let q: Vec<DVec3> = (0..4)
        .map(|k| DVec3::from_slice(&raw.element(0, k)))
        .collect();
    assert!(close(f.triangles()[0][0], q[1], 1e-6) && close(f.triangles()[0][2], q[0], 1e-6));
    assert!(close(f.triangles()[1][0], q[2], 1e-6) && close(f.triangles()[1][1], q[3], 1e-6));
    // both face the +z viewer (the generator's quads are front-facing)
    for s in [&s, &f] {
        for t in s.triangles() {
            assert!((t[1] - t[0]).cross(t[2] - t[0]).z > 0.0);
        }
    }
}

#[test]
fn morph_targets_apply_default_weights() {
    // SimpleMorph: base (0.5, 0.5, 0) for vertex 2, targets (-1, 1, 0) and (1, 1, 0),
    // mesh.weights [0.5, 0.5] -> (0.5, 1.5, 0).
    let s = load("gltf/SimpleMorph/glTF/SimpleMorph.gltf");
    assert_eq!(s.triangles()[0][0], Vec3::ZERO);
    assert_eq!(s.triangles()[0][1], Vec3::X);
    assert!((s.triangles()[0][2] - Vec3::new(0.5, 1.5, 0.0)).length() < 1e-6);
    // MorphPrimitivesTest: two primitives of one mesh, each with its own targets,
    // both moved by mesh.weights; checked against an independent computation.
    let file = "gltf/MorphPrimitivesTest/glTF-Binary/MorphPrimitivesTest.glb";
    let m = load(file);
    let raw = Raw::open(file);
    let weights: Vec<f64> = raw.json["meshes"][0]["weights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_f64().unwrap())
        .collect();
    assert!(weights.iter().any(|w| *w != 0.0), "{weights:?}");
    let (node, world) = raw.mesh_nodes()[0];
    assert_eq!(raw.json["nodes"][node]["mesh"], 0);
    let mut t = 0;
    for prim in raw.json["meshes"][0]["primitives"].as_array().unwrap() {
        let pos = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
        let idx = prim["indices"].as_u64().unwrap() as usize;
        let targets: Vec<usize> = prim["targets"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x["POSITION"].as_u64().unwrap() as usize)
            .collect();
        let vertex = |v: usize| {
            let mut p = DVec3::from_slice(&raw.element(pos, v));
            for (w, a) in weights.iter().zip(&targets) {
                p += DVec3::from_slice(&raw.element(*a, v)) * *w;
            }
            world.transform_point3(p)
        };
        for k in 0..raw.count(idx) / 3 {
            for c in 0..3 {
                let v = raw.element(idx, 3 * k + c)[0] as usize;
                assert!(close(m.triangles()[t][c], vertex(v), 1e-5), "triangle {t}");
            }
            t += 1;
        }
    }
    assert_eq!(t, m.triangles().len());
}

#[test]
fn attributes_are_named_and_sized() {
    let s = load("gltf/BoxVertexColors/glTF/BoxVertexColors.gltf");
    let c = s.attribute("color_0").expect("color_0");
    assert_eq!(c.components, 3);
    let s = load("gltf/BoxTextured/glTF/BoxTextured.gltf");
    assert_eq!(s.attribute("texcoord_0").unwrap().components, 2);
    assert_eq!(s.attribute("normal").unwrap().components, 3);
    assert_eq!(s.tables().materials.len(), 1);
    assert_eq!(s.parts()[0].material, 0);
}

#[test]
fn scene_selection() {
    let f = fixture("gltf/MultipleScenes/glTF/MultipleScenes.gltf");
    // "scene": 1 (mesh 1, a square of 6 indices) is the default; scene 0 is the
    // triangle of mesh 0.
    let zero = Scene::load(
        &f,
        &LoadOptions {
            scene: Some(0),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(zero.triangles().len(), 1);
    let one = Scene::load(&f, &LoadOptions::default()).unwrap();
    assert_eq!(one.triangles().len(), 2);
    let e = Scene::load(
        &f,
        &LoadOptions {
            scene: Some(2),
            ..LoadOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--scene 2"), "{e}");
}

#[test]
fn cameras_are_listed() {
    let s = load("gltf/Cameras/glTF/Cameras.gltf");
    assert_eq!(s.cameras().len(), 2);
    assert!(matches!(
        s.cameras()[0].projection,
        Projection::Perspective { .. }
    ));
    assert!(matches!(
        s.cameras()[1].projection,
        Projection::Orthographic { .. }
    ));
    assert!(s.cameras().iter().all(|c| c.node.is_some()));
    let d = load("gltf/Duck/glTF/Duck.gltf");
    assert_eq!(d.cameras().len(), 1);
}

#[test]
fn names_tables_and_provenance() {
    let s = load("gltf/SimpleMeshes/glTF/SimpleMeshes.gltf");
    assert_eq!(s.tables().nodes, 2);
    assert_eq!(
        s.parts().iter().map(|p| p.node).collect::<Vec<_>>(),
        vec![0, 1]
    );
    let d = load("gltf/Duck/glTF/Duck.gltf");
    assert_eq!(d.mesh_name(0), Some("LOD3spShape"));
    assert_eq!(d.tables().vertices, 2399);
}

// ---------------------------------------------------------------------------
// The shared assets folder (opt-in)
// ---------------------------------------------------------------------------

/// The variable naming the shared assets folder (the one with MANIFEST.md, gltf/,
/// obj/ and invalid/), which is not part of the repository.
const SHARED_ASSETS: &str = "RAYPICK_SHARED_ASSETS";

/// `$RAYPICK_SHARED_ASSETS/gltf`; panics when the variable is unset or empty, or
/// when the folder is not there: a sweep that was asked for must not pass by
/// finding nothing.
fn shared_gltf_folder() -> PathBuf {
    let root = std::env::var_os(SHARED_ASSETS)
        .filter(|v| !v.is_empty())
        .unwrap_or_else(|| {
            panic!("{SHARED_ASSETS} is not set: set it to the shared assets folder (with MANIFEST.md and gltf/) to run this test")
        });
    let root = PathBuf::from(root);
    assert!(
        root.is_dir(),
        "{SHARED_ASSETS}={}: no such folder",
        root.display()
    );
    let gltf = root.join("gltf");
    assert!(
        gltf.is_dir(),
        "{SHARED_ASSETS}={}: the folder has no gltf/ in it",
        root.display()
    );
    gltf
}

/// Every .gltf and .glb under `dir`, sorted.
fn gltf_files_under(dir: PathBuf) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "gltf" || x == "glb") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// Every sample under `$RAYPICK_SHARED_ASSETS/gltf` loads without panicking, with a
/// sensible triangle count (none only where the file has no triangles) and no
/// degenerate triangle.
#[test]
#[ignore = "set RAYPICK_SHARED_ASSETS to the assets folder to run"]
fn every_shared_sample_loads() {
    let files = gltf_files_under(shared_gltf_folder());
    // Files whose primitives are all points or lines, or that have no meshes.
    let empty_ok = |p: &Path| {
        let n = p.to_string_lossy();
        [
            "_00.",
            "_01.",
            "_02.",
            "_03.",
            "_07.",
            "_08.",
            "_09.",
            "_10.",
            "Empty.gltf",
            "OnlyAccessors.gltf",
        ]
        .iter()
        .any(|k| n.contains(k))
    };
    assert!(files.len() > 50, "{}", files.len());
    for f in &files {
        let s = std::panic::catch_unwind(|| Scene::load(f, &LoadOptions::default()))
            .unwrap_or_else(|_| panic!("{}: panicked", f.display()))
            .unwrap_or_else(|e| panic!("{e}"));
        let n = s.triangles().len();
        assert!(n < 10_000_000, "{}: {n}", f.display());
        assert!(n > 0 || empty_ok(f), "{}: no triangles", f.display());
        assert_eq!(s.skipped().degenerate, 0, "{}", f.display());
    }
}
