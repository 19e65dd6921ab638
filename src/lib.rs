//! raypick: mesh picking and ray casting, OBJ and glTF in, hits out.
//!
//! The library under the `raypick` command. A [`scene::Scene`] is a flat list of
//! world-space triangles with provenance and attributes, loaded from OBJ or glTF;
//! [`bvh::Bvh`] accelerates the four queries (closest, any, all, count) with a
//! kernel from [`intersect`]; [`surface`] turns a hit into everything a record
//! holds; [`rays`] reads rays or makes them from cameras; [`output`] writes them.

pub mod bvh;
pub mod cli;
pub mod commands;
pub mod crossing;
pub mod error;
pub mod generate;
pub mod intersect;
pub mod output;
pub mod random;
pub mod rays;
pub mod scene;
pub mod surface;
pub mod trace;

pub use error::{Error, Result};
