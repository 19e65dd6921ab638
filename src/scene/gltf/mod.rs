//! glTF 2.0 loading: .gltf with external or data: buffers, and .glb.
//!
//! The gltf crate (1.4.1) panics or gives wrong answers on malformed files and on
//! KHR_mesh_quantization, so raypick uses it only for what it
//! does safely: deserialising the JSON into `gltf::json::Root`. Everything else is
//! done here, checked before it is used:
//!
//! - `container` reads the file and splits a GLB into its JSON and BIN chunks,
//!   checking every length against the real file size;
//! - `buffers` loads buffer data (GLB BIN, data: URIs, percent-encoded relative
//!   files), never images;
//! - `validate` checks extensions, buffer views and accessors, used or not, like
//!   glTF-Validator does;
//! - `accessors` decodes accessor data (strides, normalized integers, sparse);
//! - `mesh` decodes and checks every primitive of every mesh;
//! - `nodes` walks the scene graph (cycle-safe), computes world transforms,
//!   expands EXT_mesh_gpu_instancing and places cameras;
//! - `build` turns the placed primitives into the flat [`SceneBuilder`].
//!
//! Problems are collected rather than returned at the first one, so a broken file
//! gets one message listing what is wrong. Only defects confined to unused buffer
//! views or unused nodes load, with a warning.

mod accessors;
mod buffers;
mod build;
mod container;
mod mesh;
mod nodes;
mod validate;

use super::{LoadOptions, SceneBuilder};
use crate::Error;
use std::path::Path;

/// At most this many problems are listed in one error message.
const MAX_LISTED: usize = 6;

/// Errors and warnings found while loading, in the order found.
#[derive(Debug, Default)]
pub(crate) struct Report {
    pub errors: Vec<String>,
    pub warnings: Vec<String>,
}

impl Report {
    pub fn error(&mut self, message: impl Into<String>) {
        self.errors.push(message.into());
    }

    pub fn warn(&mut self, message: impl Into<String>) {
        self.warnings.push(message.into());
    }

    /// Turns collected errors into one message naming them all (up to a few).
    fn check(&self, path: &Path) -> Result<(), Error> {
        if self.errors.is_empty() {
            return Ok(());
        }
        let mut listed: Vec<String> = self.errors.iter().take(MAX_LISTED).cloned().collect();
        if self.errors.len() > MAX_LISTED {
            listed.push(format!(
                "and {} more problems",
                self.errors.len() - MAX_LISTED
            ));
        }
        Err(Error::mesh(path, listed.join("; ")))
    }
}

/// Loads a .gltf or .glb file into a scene.
pub fn load(path: &Path, options: &LoadOptions) -> Result<SceneBuilder, Error> {
    let container = container::read(path)?;
    let root = container::parse_json(path, &container.json)?;
    let guarded =
        crate::error::catch_panic(|| load_root(path, options, &root, container.bin.as_deref()));
    match guarded {
        Some(result) => result,
        None => Err(Error::mesh(
            path,
            "the file could not be read: an internal check failed (please report this file)",
        )),
    }
}

fn load_root(
    path: &Path,
    options: &LoadOptions,
    root: &gltf::json::Root,
    bin: Option<&[u8]>,
) -> Result<SceneBuilder, Error> {
    let mut report = Report::default();
    let quantized = validate::extensions(root, &mut report);
    report.check(path)?;
    let buffers = buffers::load(path, root, bin, &mut report);
    let doc = accessors::Doc {
        root,
        buffers,
        quantized,
    };
    validate::structure(&doc, &mut report);
    report.check(path)?;
    let meshes = mesh::decode_all(&doc, &mut report);
    report.check(path)?;
    let placed = nodes::place(path, &doc, options, &mut report)?;
    report.check(path)?;
    let mut scene = build::build(&doc, &meshes, &placed, &mut report);
    report.check(path)?;
    scene.warnings.splice(0..0, report.warnings);
    Ok(scene)
}
