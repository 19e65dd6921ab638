//! glTF 2.0 loading (being written: issue 3).

use super::{LoadOptions, Scene};
use crate::Error;
use std::path::Path;

pub fn load(path: &Path, _options: &LoadOptions) -> Result<Scene, Error> {
    Err(Error::mesh(path, "glTF loading is not available yet"))
}
