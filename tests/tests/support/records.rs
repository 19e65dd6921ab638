//! The JSON hit record of `cast`, deserialised into a type that refuses unknown
//! fields, so a renamed or extra field fails the tests that read records.

use serde::Deserialize;

#[derive(Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HitRecord {
    pub ray: u64,
    pub id: Option<serde_json::Value>,
    pub hit: bool,
    pub hit_index: Option<u32>,
    pub t: Option<f32>,
    pub position: Option<[f32; 3]>,
    pub u: Option<f32>,
    pub v: Option<f32>,
    pub triangle: Option<u32>,
    pub face: Option<u32>,
    pub mesh: Option<u32>,
    pub mesh_name: Option<String>,
    pub primitive: Option<u32>,
    pub node: Option<u32>,
    pub node_name: Option<String>,
    pub instance: Option<u32>,
    pub material: Option<String>,
    pub front_facing: Option<bool>,
    pub geometric_normal: Option<[f32; 3]>,
    pub normal: Option<[f32; 3]>,
    pub texcoord_0: Option<[f32; 2]>,
    pub color_0: Option<[f32; 3]>,
}

/// The records of JSON Lines output, one per line.
pub fn records(stdout: &[u8]) -> Vec<HitRecord> {
    String::from_utf8_lossy(stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}
