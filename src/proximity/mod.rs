//! Point-to-triangle geometry: the two questions a point query asks of one
//! triangle, answered the same way by every walk and every caller.
//!
//! - [`triangle`]: the closest point of a triangle to a query point, four
//!   triangles (one leaf block) at a time, in f64;
//! - [`solid_angle`]: the signed solid angle a triangle subtends at a point, the
//!   term of the generalized winding number.
//!
//! Vertices are the f32 world-space vertices of the scene, widened to f64: the
//! answers are exact to f64 rounding, so a distance never depends on where in f32
//! space the mesh sits, and ties between triangles are real ties.

pub mod solid_angle;
pub mod triangle;
