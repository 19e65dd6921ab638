//! Cameras: the rays a view casts, one per pixel, row-major from the top-left.
//! (Being written: issue 4.)

use crate::Error;
use crate::cli::CameraArgs;
use crate::rays::Ray;
use crate::scene::Scene;

pub struct Camera {
    rays: Vec<Ray>,
}

impl Camera {
    pub fn from_args(_args: &CameraArgs, _scene: Option<&Scene>) -> Result<Camera, Error> {
        Err(Error::usage("cameras are not available yet"))
    }

    pub fn rays(&self) -> impl Iterator<Item = Ray> + '_ {
        self.rays.iter().copied()
    }
}
