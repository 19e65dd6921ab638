//! Queries over many rays at once: [`Bvh::closest_many`] and [`Bvh::any_many`].
//!
//! A batch is cut into groups of [`PACKET`] rays in order; a coherent group is
//! traced as a packet ([`super::packet`]), and the runs of rays between packets
//! are streamed through the lockstep walkers ([`super::stream`]). Both give every
//! ray exactly the answer [`Bvh::closest`] or [`Bvh::any`] gives it alone, so the
//! split only changes speed.

use super::packet::PACKET;
use super::stream::Lanes;
use super::tree::{Bvh, Hit};
use crate::intersect::Kernel;
use crate::ray::Ray;

impl Bvh {
    /// [`Bvh::closest`] for each of `rays` into `out` (same length): the same
    /// answers, computed [`LANES`](super::LANES) rays at a time in lockstep, or eight coherent rays
    /// as a packet.
    pub fn closest_many<K: Kernel>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        self.many::<K, false>(kernel, rays, &accept, out)
    }

    /// [`Bvh::any`] for each of `rays` into `out` (same length): the same answers,
    /// computed [`LANES`](super::LANES) rays at a time in lockstep, or eight coherent rays as a
    /// packet.
    pub fn any_many<K: Kernel>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        self.many::<K, true>(kernel, rays, &accept, out)
    }

    /// `any` (`ANY`) or closest hits of `rays` into `out`: coherent groups of eight
    /// as packets, the runs of other rays streamed through [`LANES`](super::LANES) walkers.
    fn many<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        assert_eq!(rays.len(), out.len());
        // Set up on first use and reused by every run.
        let mut lanes: Option<Lanes<K, ANY>> = None;
        // `run..at`: rays since the last packet, not yet traced.
        let (mut run, mut at) = (0, 0);
        for rs in rays.chunks(PACKET) {
            let end = at + rs.len();
            if let Ok(rs) = <&[Ray; PACKET]>::try_from(rs)
                && self.coherent(rs)
            {
                let (before, os) = (&rays[run..at], &mut out[run..at]);
                self.stream::<K, ANY>(kernel, before, accept, os, &mut lanes);
                self.packet::<K, ANY>(kernel, rs, accept, &mut out[at..end]);
                run = end;
            }
            at = end;
        }
        self.stream::<K, ANY>(kernel, &rays[run..], accept, &mut out[run..], &mut lanes);
    }
}
