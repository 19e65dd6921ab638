//! The one ray type every layer shares: the BVH walks it, the query layer answers
//! it, the sources (files, cameras) produce it.
//!
//! A [`Ray`] is valid when its origin is finite, its direction has unit length and
//! `tmin <= tmax`; sources build rays through [`crate::rays::make_ray`], which
//! checks all three and names what is wrong. The interval `[tmin, tmax]` is
//! inclusive at both ends, and `t` is a distance along the unit direction.

use glam::Vec3;

/// A ray: origin, unit direction, inclusive interval `[tmin, tmax]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub direction: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

impl Ray {
    /// A ray over `[0, +inf)`. `direction` must already have unit length.
    pub fn new(origin: Vec3, direction: Vec3) -> Ray {
        Ray {
            origin,
            direction,
            tmin: 0.0,
            tmax: f32::INFINITY,
        }
    }
}
