//! `raypick render` (being written: issue 4).

use crate::Error;
use crate::cli::{Common, RenderArgs};

pub fn run(_args: &RenderArgs, _common: &Common) -> Result<(), Error> {
    Err(Error::usage("raypick render is not available yet"))
}
