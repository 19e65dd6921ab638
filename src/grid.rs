//! Regular grids of sample points over an axis-aligned box (`raypick sdf`).
//!
//! A [`Grid`] of dims `(nx, ny, nz)` over the box `min..max` cuts the box into
//! `nx × ny × nz` equal cells and samples each one at its centre: sample `(i, j, k)`
//! is at
//!
//! ```text
//! x = x0 + ((i + 0.5) · (x1 − x0)) / nx      (the same for y with j, z with k)
//! ```
//!
//! so no sample lies on the box's faces, and the samples are half a spacing in from
//! them. This is exactly, bit for bit, what NumPy computes for
//!
//! ```text
//! xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx      # likewise ys, zs
//! X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
//! ```
//!
//! Arrays over a grid are in C order with shape `(nx, ny, nz)`: the x index `i`
//! varies slowest and the z index `k` fastest, so the value of sample `(i, j, k)` is
//! at flat position `(i·ny + j)·nz + k` ([`Grid::flat_index`]), and
//! `np.load(f)[i, j, k]` is the value at [`Grid::point`]`(i, j, k)`.
//!
//! A grid is evaluated in [`Grid::slabs`]: runs of whole x-planes, each small enough
//! to hold in memory, written out in order, so memory stays bounded whatever the
//! grid's size. Grid sizes are limited to [`MAX_DIM`] cells per axis and
//! [`MAX_POINTS`] in all. The user-facing description is `docs/grids.md`.

use crate::error::Num;
use glam::DVec3;
use std::ops::Range;

/// The most cells along one axis (`--grid`).
pub const MAX_DIM: usize = 65_536;

/// The most sample points in a grid (2^40: four tebibytes of float32).
pub const MAX_POINTS: u64 = 1 << 40;

const AXES: [&str; 3] = ["x", "y", "z"];

/// A regular grid of sample points over an axis-aligned box: `dims[a]` cells along
/// axis a, one sample at each cell centre (see the [module documentation](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    dims: [usize; 3],
    min: DVec3,
    max: DVec3,
}

impl Grid {
    /// A grid of `dims` cells over the box `min..max`. Errors name the flag that
    /// gave the value: `--grid: ...` for dims that are zero, over [`MAX_DIM`] or
    /// over [`MAX_POINTS`] in all; `--bounds: ...` for a box that is not finite or
    /// not strictly increasing on every axis.
    pub fn new(dims: [usize; 3], min: DVec3, max: DVec3) -> Result<Grid, String> {
        check_dims(dims).map_err(|e| format!("--grid: {e}"))?;
        check_box(dims, min, max).map_err(|e| format!("--bounds: {e}"))?;
        Ok(Grid { dims, min, max })
    }

    /// A grid over a scene's bounds grown by `margin` × the largest side of the box
    /// on every side: with a margin of 0.1, a box of 2 × 1 × 1 grows by 0.2 on each of
    /// its six faces, to 2.4 × 1.4 × 1.4.
    ///
    /// A flat box (a side of length 0) grows on that side by the same margin ×
    /// the largest side. If that leaves the side at length 0 (a margin of 0, or a
    /// margin too small to move the coordinate), the side is given the cell size of
    /// the largest side instead: `dims[a]` cells of that width centred on the flat
    /// coordinate, so the cells are as wide along it as along the largest side.
    ///
    /// Errors: a box that is a single point (it has no size to take a margin of),
    /// or that is empty, inverted or not finite, and a `margin` that is negative or
    /// not finite; they suggest `--bounds`. The `dims` are checked as in
    /// [`Grid::new`].
    pub fn around(
        bounds_min: impl Into<DVec3>,
        bounds_max: impl Into<DVec3>,
        dims: [usize; 3],
        margin: f64,
    ) -> Result<Grid, String> {
        let (min, max) = (bounds_min.into(), bounds_max.into());
        check_dims(dims).map_err(|e| format!("--grid: {e}"))?;
        check_margin(margin).map_err(|e| format!("--margin: {e}"))?;
        let finite = min.is_finite() && max.is_finite();
        if !finite || min.cmpgt(max).any() {
            return Err(format!(
                "the scene's bounds {} to {} are not a box; give the box with --bounds",
                show(min),
                show(max)
            ));
        }
        let largest = (max - min).max_element();
        if largest == 0.0 {
            return Err(format!(
                "--margin: the scene is the single point {}, which has no size to take a \
                 margin of; give the box with --bounds",
                show(min)
            ));
        }
        let pad = margin * largest;
        let (mut lo, mut hi) = (min - pad, max + pad);
        let wide = (hi - lo).max_position();
        let cell = (hi[wide] - lo[wide]) / dims[wide] as f64;
        for a in 0..3 {
            if lo[a] >= hi[a] {
                let half = dims[a] as f64 * cell / 2.0;
                let centre = (min[a] + max[a]) / 2.0;
                (lo[a], hi[a]) = (centre - half, centre + half);
            }
        }
        check_box(dims, lo, hi).map_err(|e| {
            format!(
                "--margin: the scene's bounds grown by {} are {} to {}: {e}; give the box \
                 with --bounds",
                Num(margin),
                show(lo),
                show(hi)
            )
        })?;
        Ok(Grid {
            dims,
            min: lo,
            max: hi,
        })
    }

    /// Cells (and samples) along x, y and z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The box's lower corner (a corner of cell `(0, 0, 0)`, not a sample).
    pub fn min(&self) -> DVec3 {
        self.min
    }

    /// The box's upper corner (not a sample).
    pub fn max(&self) -> DVec3 {
        self.max
    }

    /// The size of a cell: `(max − min) / dims`, the distance between neighbouring
    /// samples along each axis.
    pub fn spacing(&self) -> DVec3 {
        (self.max - self.min) / DVec3::from_array(self.dims.map(|n| n as f64))
    }

    /// The number of samples, `nx · ny · nz` (at most [`MAX_POINTS`]).
    pub fn len(&self) -> u64 {
        self.dims.iter().map(|&n| n as u64).product()
    }

    /// Always false: a grid has at least one sample.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The samples of one x-plane, `ny · nz`: a slab of `r` planes holds
    /// `r.len() · plane_len()` values.
    pub fn plane_len(&self) -> usize {
        self.dims[1] * self.dims[2]
    }

    /// The coordinate of sample `index` along `axis` (0 = x, 1 = y, 2 = z):
    /// `min + ((index + 0.5) · (max − min)) / dims`, evaluated in that order, so it
    /// depends on nothing but the axis and the index.
    pub fn coordinate(&self, axis: usize, index: usize) -> f64 {
        let (lo, hi) = (self.min[axis], self.max[axis]);
        lo + ((index as f64 + 0.5) * (hi - lo)) / self.dims[axis] as f64
    }

    /// The sample at the centre of cell `(i, j, k)`.
    pub fn point(&self, i: usize, j: usize, k: usize) -> DVec3 {
        debug_assert!(i < self.dims[0] && j < self.dims[1] && k < self.dims[2]);
        DVec3::new(
            self.coordinate(0, i),
            self.coordinate(1, j),
            self.coordinate(2, k),
        )
    }

    /// The position of sample `(i, j, k)` in an array over the grid (C order):
    /// `(i·ny + j)·nz + k`.
    pub fn flat_index(&self, i: usize, j: usize, k: usize) -> u64 {
        let [_, ny, nz] = self.dims.map(|n| n as u64);
        (i as u64 * ny + j as u64) * nz + k as u64
    }

    /// Slabs for bounded-memory evaluation: consecutive ranges of the x index `i`
    /// covering `0..nx` in order, each of whole x-planes and holding at most
    /// `max_points` samples, except that a slab always holds at least one plane
    /// (`plane_len()` samples), however small `max_points` is. Evaluating the slabs
    /// in order and writing each one's values in C order writes the whole array.
    pub fn slabs(&self, max_points: usize) -> impl Iterator<Item = Range<usize>> + use<> {
        let nx = self.dims[0];
        let planes = (max_points / self.plane_len()).max(1);
        (0..nx)
            .step_by(planes)
            .map(move |start| start..(start + planes).min(nx))
    }
}

/// Parses `--grid`: `N` (a cube of N cells per axis) or `NX,NY,NZ`, positive whole
/// numbers of at most [`MAX_DIM`], at most [`MAX_POINTS`] in all.
pub fn parse_dims(text: &str) -> Result<[usize; 3], String> {
    let fail = |e: String| format!("--grid: {e}");
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if !matches!(parts.len(), 1 | 3) {
        return Err(fail(format!(
            "expected N or NX,NY,NZ (e.g. 64 or 128,64,32), got {text:?}"
        )));
    }
    let mut dims = [0usize; 3];
    for (a, part) in parts.iter().enumerate() {
        let digits = part.strip_prefix('+').unwrap_or(part);
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(fail(format!(
                "{part:?} is not a whole number of cells (expected N or NX,NY,NZ, \
                 e.g. 64 or 128,64,32)"
            )));
        }
        dims[a] = match digits.parse::<usize>() {
            Ok(n) if n <= MAX_DIM => n,
            _ => {
                return Err(fail(format!(
                    "{digits} cells along {} is more than the limit of {MAX_DIM}",
                    AXES[a]
                )));
            }
        };
    }
    if parts.len() == 1 {
        dims = [dims[0]; 3];
    }
    check_dims(dims).map_err(fail)?;
    Ok(dims)
}

/// Parses `--bounds x0,y0,z0,x1,y1,z1` (commas or spaces): the lower and the upper
/// corner, finite, `x0 < x1`, `y0 < y1` and `z0 < z1`.
pub fn parse_bounds(text: &str) -> Result<(DVec3, DVec3), String> {
    let fail = |e: String| format!("--bounds: {e}");
    let parts: Vec<&str> = text
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|p| !p.is_empty())
        .collect();
    if parts.len() != 6 {
        return Err(fail(format!(
            "expected six numbers x0,y0,z0,x1,y1,z1 (the lower corner, then the upper), \
             got {} in {text:?}",
            parts.len()
        )));
    }
    let mut v = [0.0f64; 6];
    for (x, part) in v.iter_mut().zip(&parts) {
        *x = part
            .parse()
            .map_err(|_| fail(format!("{part:?} is not a number")))?;
    }
    let (min, max) = (DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5]));
    check_box([1; 3], min, max).map_err(fail)?;
    Ok((min, max))
}

/// Parses `--margin F`: a finite number, at least 0 (a fraction of the largest side
/// of the scene's bounds, see [`Grid::around`]).
pub fn parse_margin(text: &str) -> Result<f64, String> {
    let margin: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("--margin: {text:?} is not a number"))?;
    check_margin(margin).map_err(|e| format!("--margin: {e}"))?;
    Ok(margin)
}

fn check_dims(dims: [usize; 3]) -> Result<(), String> {
    for (a, &n) in dims.iter().enumerate() {
        if n == 0 {
            return Err(format!(
                "0 cells along {}: every axis needs at least 1",
                AXES[a]
            ));
        }
        if n > MAX_DIM {
            return Err(format!(
                "{n} cells along {} is more than the limit of {MAX_DIM}",
                AXES[a]
            ));
        }
    }
    let total: u64 = dims.iter().map(|&n| n as u64).product();
    if total > MAX_POINTS {
        let [x, y, z] = dims;
        return Err(format!(
            "{x}×{y}×{z} is {total} points, more than the limit of 2^40 ({MAX_POINTS})"
        ));
    }
    // One x-plane is the least a slab holds in memory.
    if dims[1].checked_mul(dims[2]).is_none() {
        return Err(format!(
            "{}×{} points in one x-plane is more than this machine can address",
            dims[1], dims[2]
        ));
    }
    Ok(())
}

/// A usable box for `dims`: finite corners, `min < max` on every axis, a finite
/// size, and cells wide enough to be told apart from zero.
fn check_box(dims: [usize; 3], min: DVec3, max: DVec3) -> Result<(), String> {
    for a in 0..3 {
        let (lo, hi, name) = (min[a], max[a], AXES[a]);
        if !lo.is_finite() || !hi.is_finite() {
            return Err(format!(
                "{name}0 = {} and {name}1 = {} must be finite numbers",
                Num(lo),
                Num(hi)
            ));
        }
        if lo >= hi {
            return Err(format!(
                "{name}0 = {} must be less than {name}1 = {}",
                Num(lo),
                Num(hi)
            ));
        }
        let size = hi - lo;
        if !size.is_finite() {
            return Err(format!(
                "{name}1 − {name}0 = {} − {} is too large to be finite",
                Num(hi),
                Num(lo)
            ));
        }
        if size / dims[a] as f64 == 0.0 {
            return Err(format!(
                "{name}1 − {name}0 = {} is too small for {} cells",
                Num(size),
                dims[a]
            ));
        }
    }
    Ok(())
}

fn check_margin(margin: f64) -> Result<(), String> {
    if !margin.is_finite() || margin < 0.0 {
        return Err(format!(
            "{} must be a finite number of at least 0",
            Num(margin)
        ));
    }
    Ok(())
}

/// `(x, y, z)` as messages show a point.
fn show(p: DVec3) -> String {
    format!("({}, {}, {})", Num(p.x), Num(p.y), Num(p.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn grid(dims: [usize; 3], min: [f64; 3], max: [f64; 3]) -> Grid {
        Grid::new(dims, DVec3::from_array(min), DVec3::from_array(max)).unwrap()
    }

    #[test]
    fn dims_parse_as_one_number_or_three() {
        assert_eq!(parse_dims("64"), Ok([64; 3]));
        assert_eq!(parse_dims(" 128, 64 ,32 "), Ok([128, 64, 32]));
        assert_eq!(parse_dims("1,1,1"), Ok([1; 3]));
        assert_eq!(parse_dims("65536,1,1"), Ok([65536, 1, 1]));
        assert_eq!(parse_dims("65536,65536,256"), Ok([65536, 65536, 256]));
    }

    #[test]
    fn bad_dims_say_why() {
        let e = |t: &str| parse_dims(t).unwrap_err();
        assert_eq!(
            e("64,64"),
            "--grid: expected N or NX,NY,NZ (e.g. 64 or 128,64,32), got \"64,64\""
        );
        assert!(
            e("").starts_with("--grid: \"\" is not a whole number"),
            "{}",
            e("")
        );
        for bad in ["1.5", "-3", "abc", "64,,64", "+-1", "1e3"] {
            assert!(
                e(bad).contains("is not a whole number of cells"),
                "{}",
                e(bad)
            );
        }
        assert_eq!(
            e("64,0,64"),
            "--grid: 0 cells along y: every axis needs at least 1"
        );
        assert_eq!(
            e("1,1,65537"),
            "--grid: 65537 cells along z is more than the limit of 65536"
        );
        assert_eq!(
            e("8,99999999999999999999999,8"),
            "--grid: 99999999999999999999999 cells along y is more than the limit of 65536"
        );
        assert_eq!(
            e("65536,65536,257"),
            "--grid: 65536×65536×257 is 1103806595072 points, more than the limit of \
             2^40 (1099511627776)"
        );
        assert!(e("10400").contains("more than the limit of 2^40"));
    }

    #[test]
    fn bounds_parse_as_two_corners() {
        let (min, max) = parse_bounds("-1,-2,-3,1,2,3").unwrap();
        assert_eq!(
            (min, max),
            (DVec3::new(-1.0, -2.0, -3.0), DVec3::new(1.0, 2.0, 3.0))
        );
        let (min, max) = parse_bounds(" 0 0 0  1e-3, 2.5, 1e3 ").unwrap();
        assert_eq!((min, max), (DVec3::ZERO, DVec3::new(1e-3, 2.5, 1e3)));
    }

    #[test]
    fn bad_bounds_say_why() {
        let e = |t: &str| parse_bounds(t).unwrap_err();
        assert_eq!(
            e("0,0,0,1,1"),
            "--bounds: expected six numbers x0,y0,z0,x1,y1,z1 (the lower corner, then \
             the upper), got 5 in \"0,0,0,1,1\""
        );
        assert_eq!(e("0,0,zero,1,1,1"), "--bounds: \"zero\" is not a number");
        assert_eq!(
            e("0,0,0,1,0,1"),
            "--bounds: y0 = 0 must be less than y1 = 0"
        );
        assert_eq!(
            e("0,0,2,1,1,1"),
            "--bounds: z0 = 2 must be less than z1 = 1"
        );
        assert_eq!(
            e("nan,0,0,1,1,1"),
            "--bounds: x0 = NaN and x1 = 1 must be finite numbers"
        );
        assert!(e("0,0,0,1,inf,1").contains("must be finite numbers"));
        assert_eq!(
            e("-1e308,0,0,1e308,1,1"),
            "--bounds: x1 − x0 = 1e308 − -1e308 is too large to be finite"
        );
    }

    #[test]
    fn margins_are_finite_and_not_negative() {
        assert_eq!(parse_margin("0"), Ok(0.0));
        assert_eq!(parse_margin(" 0.25 "), Ok(0.25));
        assert_eq!(
            parse_margin("x").unwrap_err(),
            "--margin: \"x\" is not a number"
        );
        assert_eq!(
            parse_margin("-0.1").unwrap_err(),
            "--margin: -0.1 must be a finite number of at least 0"
        );
        assert!(parse_margin("inf").unwrap_err().contains("finite"));
        assert!(parse_margin("NaN").unwrap_err().contains("finite"));
    }

    #[test]
    fn new_checks_dims_and_box() {
        let e = Grid::new([0, 1, 1], DVec3::ZERO, DVec3::ONE).unwrap_err();
        assert!(e.starts_with("--grid: 0 cells along x"), "{e}");
        let e = Grid::new([1; 3], DVec3::ONE, DVec3::ZERO).unwrap_err();
        assert_eq!(e, "--bounds: x0 = 1 must be less than x1 = 0");
        let e = Grid::new([65536; 3], DVec3::ZERO, DVec3::splat(5e-324)).unwrap_err();
        assert!(e.starts_with("--grid: 65536×65536×65536 is"), "{e}");
        let e = Grid::new([65536, 1, 1], DVec3::ZERO, DVec3::splat(5e-324)).unwrap_err();
        assert!(e.contains("is too small for 65536 cells"), "{e}");
    }

    #[test]
    fn accessors_describe_the_grid() {
        let g = grid([4, 2, 1], [0.0, -1.0, 10.0], [2.0, 1.0, 13.0]);
        assert_eq!(g.dims(), [4, 2, 1]);
        assert_eq!(g.min(), DVec3::new(0.0, -1.0, 10.0));
        assert_eq!(g.max(), DVec3::new(2.0, 1.0, 13.0));
        assert_eq!(g.spacing(), DVec3::new(0.5, 1.0, 3.0));
        assert_eq!((g.len(), g.plane_len()), (8, 2));
        let big = grid([65536, 65536, 256], [0.0; 3], [1.0; 3]);
        assert_eq!(big.len(), MAX_POINTS);
    }

    #[test]
    fn points_are_cell_centres() {
        let g = grid([4, 2, 1], [0.0, -1.0, 10.0], [2.0, 1.0, 13.0]);
        assert_eq!(g.point(0, 0, 0), DVec3::new(0.25, -0.5, 11.5));
        assert_eq!(g.point(3, 1, 0), DVec3::new(1.75, 0.5, 11.5));
        assert_eq!(g.point(1, 0, 0), DVec3::new(0.75, -0.5, 11.5));
        // The first and last samples sit half a spacing in from the box's corners.
        let g = grid([7, 3, 5], [-1.0, 0.0, 2.0], [1.0, 3e-3, 2.5]);
        let s = g.spacing();
        let first = g.point(0, 0, 0);
        let last = g.point(6, 2, 4);
        assert!((first - (g.min() + 0.5 * s)).abs().max_element() < 1e-15);
        assert!((last - (g.max() - 0.5 * s)).abs().max_element() < 1e-15);
        // The middle sample of an odd axis is the box's centre.
        assert_eq!(g.point(3, 1, 2).x, 0.0);
        // A point depends only on its own index: the same bits whatever the order
        // of evaluation, and the same as numpy's `x0 + (i + 0.5) * (x1 - x0) / n`.
        let g = grid([10, 10, 3], [0.1, -7.3, 1e5], [0.7, 1.9, 1e5 + 1.0]);
        for i in 0..10 {
            let x = 0.1 + (i as f64 + 0.5) * (0.7 - 0.1) / 10.0;
            assert_eq!(g.point(i, 9 - i, 1).x.to_bits(), x.to_bits());
            assert_eq!(g.point(i, 0, 0), g.point(i, 0, 0));
            assert_eq!(g.point(i, 3, 2).y, g.point(0, 3, 0).y);
        }
    }

    #[test]
    fn flat_indices_are_c_order() {
        let g = grid([2, 3, 4], [0.0; 3], [1.0; 3]);
        let mut next = 0;
        for i in 0..2 {
            for j in 0..3 {
                for k in 0..4 {
                    assert_eq!(g.flat_index(i, j, k), next);
                    next += 1;
                }
            }
        }
        assert_eq!(next, g.len());
    }

    #[test]
    fn slabs_cover_every_plane_once_within_the_limit() {
        for dims in [[1, 1, 1], [10, 3, 4], [7, 1, 1], [5, 100, 100]] {
            let g = grid(dims, [0.0; 3], [1.0; 3]);
            for max_points in [0, 1, 11, 12, 13, 24, 25, 1000, 10_000, 1 << 40] {
                let slabs: Vec<_> = g.slabs(max_points).collect();
                let mut next = 0;
                for s in &slabs {
                    assert_eq!(s.start, next, "{dims:?} {max_points}: {slabs:?}");
                    assert!(!s.is_empty());
                    let points = s.len() * g.plane_len();
                    assert!(points <= max_points.max(g.plane_len()), "{slabs:?}");
                    next = s.end;
                }
                assert_eq!(next, dims[0], "{dims:?} {max_points}: {slabs:?}");
                // As few slabs as the limit allows.
                let planes = (max_points / g.plane_len()).clamp(1, dims[0]);
                assert_eq!(slabs.len(), dims[0].div_ceil(planes));
            }
        }
        let g = grid([10, 3, 4], [0.0; 3], [1.0; 3]);
        let slabs: Vec<_> = g.slabs(30).collect();
        assert_eq!(slabs, [0..2, 2..4, 4..6, 6..8, 8..10]);
        let slabs: Vec<_> = g.slabs(5).collect();
        assert_eq!(slabs.len(), 10);
        let whole: Vec<_> = g.slabs(usize::MAX).collect();
        assert_eq!((whole.len(), whole[0].clone()), (1, 0..10));
    }

    #[test]
    fn around_grows_by_the_margin_of_the_largest_side() {
        let g = Grid::around(Vec3::ZERO, Vec3::new(2.0, 1.0, 1.0), [24, 14, 14], 0.1).unwrap();
        assert!((g.min() - DVec3::splat(-0.2)).abs().max_element() < 1e-12);
        assert!((g.max() - DVec3::new(2.2, 1.2, 1.2)).abs().max_element() < 1e-12);
        assert!((g.spacing() - DVec3::splat(0.1)).abs().max_element() < 1e-12);
        // Without a margin the grid is the box itself; f64 bounds are taken as they are.
        let g = Grid::around(DVec3::splat(-1.0), DVec3::ONE, [2; 3], 0.0).unwrap();
        assert_eq!((g.min(), g.max()), (DVec3::splat(-1.0), DVec3::ONE));
        assert_eq!(g.point(1, 1, 1), DVec3::splat(0.5));
    }

    #[test]
    fn around_a_flat_box_still_has_volume() {
        // A unit square in z = 3: the margin grows the flat side like the others.
        let (lo, hi) = (Vec3::new(0.0, 0.0, 3.0), Vec3::new(1.0, 1.0, 3.0));
        let g = Grid::around(lo, hi, [10, 10, 5], 0.5).unwrap();
        assert_eq!(g.min(), DVec3::new(-0.5, -0.5, 2.5));
        assert_eq!(g.max(), DVec3::new(1.5, 1.5, 3.5));
        // With no margin the flat side takes the largest side's cell size: 4 cells of
        // 0.1 centred on z = 3; an odd count puts the middle sample on the plane.
        let g = Grid::around(lo, hi, [10, 10, 4], 0.0).unwrap();
        assert_eq!((g.min().x, g.max().x), (0.0, 1.0));
        assert!((g.min().z - 2.8).abs() < 1e-12 && (g.max().z - 3.2).abs() < 1e-12);
        assert!((g.spacing().z - 0.1).abs() < 1e-12);
        let g = Grid::around(lo, hi, [10, 10, 1], 0.0).unwrap();
        assert!((g.point(0, 0, 0).z - 3.0).abs() < 1e-12);
        // A segment along y, flat in x and z.
        let g = Grid::around(Vec3::ZERO, Vec3::new(0.0, 8.0, 0.0), [3, 16, 2], 0.0).unwrap();
        assert_eq!(g.spacing(), DVec3::splat(0.5));
        assert_eq!(g.min(), DVec3::new(-0.75, 0.0, -0.5));
        // A margin too small to move a large coordinate is no margin.
        let (lo, hi) = (Vec3::new(0.0, 0.0, 1e6), Vec3::new(1e-3, 1e-3, 1e6));
        let g = Grid::around(lo, hi, [4; 3], 1e-15).unwrap();
        assert!(g.max().z > g.min().z);
    }

    #[test]
    fn around_refuses_points_and_empty_boxes() {
        let e = Grid::around(Vec3::ONE, Vec3::ONE, [8; 3], 0.1).unwrap_err();
        assert_eq!(
            e,
            "--margin: the scene is the single point (1, 1, 1), which has no size to take \
             a margin of; give the box with --bounds"
        );
        let e = Grid::around(Vec3::ONE, Vec3::ZERO, [8; 3], 0.1).unwrap_err();
        assert!(
            e.starts_with("the scene's bounds (1, 1, 1) to (0, 0, 0) are not a box"),
            "{e}"
        );
        let e = Grid::around(Vec3::INFINITY, Vec3::NEG_INFINITY, [8; 3], 0.1).unwrap_err();
        assert!(
            e.contains("are not a box; give the box with --bounds"),
            "{e}"
        );
        let e = Grid::around(Vec3::ZERO, Vec3::ONE, [8; 3], -1.0).unwrap_err();
        assert_eq!(e, "--margin: -1 must be a finite number of at least 0");
        let e = Grid::around(Vec3::ZERO, Vec3::ONE, [8, 0, 8], 0.1).unwrap_err();
        assert!(e.starts_with("--grid: 0 cells along y"), "{e}");
        let e = Grid::around(Vec3::ZERO, Vec3::ONE, [8; 3], 1e308).unwrap_err();
        assert!(
            e.starts_with("--margin: the scene's bounds grown by 1e308 are"),
            "{e}"
        );
        assert!(e.contains("too large to be finite"), "{e}");
    }
}
