//! What one pixel's ray found: the record a render hands to its image sinks.
//!
//! A render traces one ray per pixel and turns each closest hit into a
//! [`PixelSample`]; the EXR channels and the PNG preview are both views of it, so
//! they always agree.

use crate::scene::NONE;

/// Everything about one pixel that a channel or a preview can show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelSample {
    pub hit: bool,
    /// Planar depth along the optical axis (range for panoramas).
    pub z: f32,
    pub range: f32,
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub geometric_normal: [f32; 3],
    pub uv: [f32; 2],
    pub bary: [f32; 2],
    pub triangle: u32,
    pub mesh: u32,
    pub instance: u32,
    /// 1 front, -1 back, 0 miss.
    pub facing: f32,
}

impl PixelSample {
    /// What a ray that hits nothing leaves in every channel.
    pub const MISS: PixelSample = PixelSample {
        hit: false,
        z: f32::INFINITY,
        range: f32::INFINITY,
        position: [0.0; 3],
        normal: [0.0; 3],
        geometric_normal: [0.0; 3],
        uv: [0.0; 2],
        bary: [0.0; 2],
        triangle: NONE,
        mesh: NONE,
        instance: NONE,
        facing: 0.0,
    };
}
