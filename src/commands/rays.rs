//! `raypick rays` (being written: issue 4).

use crate::Error;
use crate::cli::{Common, RaysArgs};

pub fn run(_args: &RaysArgs, _common: &Common) -> Result<(), Error> {
    Err(Error::usage("raypick rays is not available yet"))
}
