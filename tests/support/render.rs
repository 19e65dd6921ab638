//! Helpers shared by the render, camera and pick tests: a small OBJ scene written to
//! a temporary directory, running the binary, and reading EXRs back.
#![allow(dead_code, clippy::new_without_default)]

use assert_cmd::Command;
use exr::prelude::FlatSamples;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A unit box [-1,1]³ (object `box`, with texcoords and normals per face) and a
/// ground quad at y = -1.5 (object `ground`, texcoords 0..3, facing up).
pub const SCENE_OBJ: &str = "\
o box
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
vn 0 0 -1
vn 1 0 0
vn -1 0 0
vn 0 1 0
vn 0 -1 0
f 5/1/1 6/2/1 7/3/1 8/4/1
f 2/1/2 1/2/2 4/3/2 3/4/2
f 6/1/3 2/2/3 3/3/3 7/4/3
f 1/1/4 5/2/4 8/3/4 4/4/4
f 8/1/5 7/2/5 3/3/5 4/4/5
f 1/1/6 2/2/6 6/3/6 5/4/6
o ground
v -3 -1.5 3
v 3 -1.5 3
v 3 -1.5 -3
v -3 -1.5 -3
vt 0 0
vt 3 0
vt 3 3
vt 0 3
vn 0 1 0
f 9/5/7 10/6/7 11/7/7 12/8/7
";

/// The same box without the ground.
pub fn box_only() -> String {
    SCENE_OBJ.split("o ground").next().unwrap().to_string()
}

pub struct Fixture {
    pub dir: tempfile::TempDir,
}

impl Fixture {
    pub fn new() -> Fixture {
        Fixture {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    /// Writes `name` with `text` and returns its path.
    pub fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    pub fn scene(&self) -> PathBuf {
        self.file("scene.obj", SCENE_OBJ)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
}

pub fn raypick() -> Command {
    Command::cargo_bin("raypick").unwrap()
}

/// Runs raypick with `args`, expecting success; returns stdout.
pub fn ok(args: &[&str]) -> Vec<u8> {
    let out = raypick().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "raypick {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// Runs raypick with `args`, expecting exit code 2; returns stderr.
pub fn fails(args: &[&str]) -> String {
    let out = raypick().args(args).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "raypick {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// An EXR read back: size and channels by name.
pub struct Exr {
    pub width: usize,
    pub height: usize,
    pub channels: BTreeMap<String, FlatSamples>,
    pub layers: usize,
    pub attributes: exr::prelude::LayerAttributes,
}

impl Exr {
    pub fn read(path: &Path) -> Exr {
        let image = exr::prelude::read_all_flat_layers_from_file(path).unwrap();
        let layer = &image.layer_data[0];
        let channels = layer
            .channel_data
            .list
            .iter()
            .map(|c| (c.name.to_string(), c.sample_data.clone()))
            .collect();
        Exr {
            width: layer.size.0,
            height: layer.size.1,
            channels,
            layers: image.layer_data.len(),
            attributes: layer.attributes.clone(),
        }
    }

    pub fn names(&self) -> Vec<String> {
        self.channels.keys().cloned().collect()
    }

    /// A float channel's value at (x, y) (f16 widened).
    pub fn f(&self, name: &str, x: usize, y: usize) -> f32 {
        let i = y * self.width + x;
        match &self.channels[name] {
            FlatSamples::F32(v) => v[i],
            FlatSamples::F16(v) => v[i].to_f32(),
            FlatSamples::U32(_) => panic!("{name} is not a float channel"),
        }
    }

    /// An id channel's value at (x, y).
    pub fn u(&self, name: &str, x: usize, y: usize) -> u32 {
        match &self.channels[name] {
            FlatSamples::U32(v) => v[y * self.width + x],
            _ => panic!("{name} is not a uint channel"),
        }
    }
}

/// Parses JSON Lines output.
pub fn jsonl(bytes: &[u8]) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(bytes)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
