//! `raypick pick` (being written: issue 4).

use crate::Error;
use crate::cli::{Common, PickArgs};

pub fn run(_args: &PickArgs, _common: &Common) -> Result<(), Error> {
    Err(Error::usage("raypick pick is not available yet"))
}
