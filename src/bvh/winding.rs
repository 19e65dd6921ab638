//! The generalized winding number (Jacobson, Kavan and Sorkine-Hornung 2013),
//! evaluated hierarchically (Barill, Dickson, Schmidt, Levin and Jacobson, "Fast
//! Winding Numbers for Soups and Clouds", 2018).
//!
//! The winding number `w(q)` is the sum over triangles of the signed solid angle
//! each subtends at `q`, over 4π: 1 inside a closed mesh, 0 outside, and a smooth,
//! meaningful in-between for meshes with holes, self-intersections or flipped
//! parts. [`Moments`] stores, for every child slot of every node, the moments of
//! its triangles about their area-weighted centroid `c`: the sum of vector areas
//! `N = Σ A_t`, the first moments `M_ij = Σ A_t,i (x̄_t - c)_j` and the second
//! moments `T_ijk = Σ A_t,i ∫(x - c)_j (x - c)_k dA / a_t`, plus the radius `r`
//! of a ball about `c` that holds the slot's box. A slot seen from farther than
//! `β·r` contributes the Taylor expansion of the solid-angle integrand about `c`
//! to second order (the dipole term, its gradient and its Hessian); a nearer slot
//! is opened, and at the leaves every triangle's solid angle is summed exactly.
//! With `β = ∞` every triangle is summed exactly. Triangles of mirrored glTF
//! instances count with their front side (the orientation `surface` reports).

use super::tree::Bvh;
use crate::proximity::solid_angle;
use glam::DVec3;

/// The moments of one child slot's triangles (see the module doc), in f32.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Slot {
    center: [f32; 3],
    radius: f32,
    n: [f32; 3],
    m: [[f32; 3]; 3],
    /// `t[i]` is the symmetric `T_i·` as xx, xy, xz, yy, yz, zz.
    t: [[f32; 6]; 3],
}

/// The same moments in f64 while they are built, with the slot's area.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    area: f64,
    center: DVec3,
    n: DVec3,
    m: [DVec3; 3],
    t: [[f64; 6]; 3],
}

/// Index into the six stored components of a symmetric 3×3 matrix.
const SYM: [[usize; 3]; 3] = [[0, 1, 2], [1, 3, 4], [2, 4, 5]];

impl Sums {
    /// The moments of the triangles `tris` (front side first: `flip` swaps B, C).
    fn of_triangles(tris: &[([DVec3; 3], bool)]) -> Sums {
        let mut s = Sums::default();
        let mut weighted = DVec3::ZERO;
        for (t, _) in tris {
            let a = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
            s.area += a;
            weighted += a * (t[0] + t[1] + t[2]) / 3.0;
        }
        s.center = if s.area > 0.0 {
            weighted / s.area
        } else {
            tris.iter().map(|(t, _)| t[0]).sum::<DVec3>() / tris.len().max(1) as f64
        };
        for (t, flip) in tris {
            let (b, c) = if *flip { (t[2], t[1]) } else { (t[1], t[2]) };
            let area = 0.5 * (b - t[0]).cross(c - t[0]);
            let v = [t[0] - s.center, b - s.center, c - s.center];
            let mean = (v[0] + v[1] + v[2]) / 3.0;
            s.n += area;
            for i in 0..3 {
                s.m[i] += area[i] * mean;
            }
            // ∫ y_j y_k dA / a = (Σ_v v_j v_k + 9 mean_j mean_k) / 12.
            for j in 0..3 {
                for k in j..3 {
                    let second = (v.iter().map(|p| p[j] * p[k]).sum::<f64>()
                        + 9.0 * mean[j] * mean[k])
                        / 12.0;
                    for i in 0..3 {
                        s.t[i][SYM[j][k]] += area[i] * second;
                    }
                }
            }
        }
        s
    }

    /// The moments of the union of `parts`, each about its own centre, moved to the
    /// union's area-weighted centre.
    fn combine(parts: &[Sums]) -> Sums {
        let area: f64 = parts.iter().map(|p| p.area).sum();
        let center = if area > 0.0 {
            parts.iter().map(|p| p.area * p.center).sum::<DVec3>() / area
        } else {
            parts.iter().map(|p| p.center).sum::<DVec3>() / parts.len().max(1) as f64
        };
        let mut s = Sums {
            area,
            center,
            ..Sums::default()
        };
        for p in parts {
            let d = p.center - center;
            s.n += p.n;
            for i in 0..3 {
                // M about the new centre: M_ij + N_i d_j.
                s.m[i] += p.m[i] + p.n[i] * d;
                for j in 0..3 {
                    for k in j..3 {
                        // T_ijk + M_ij d_k + d_j M_ik + N_i d_j d_k.
                        s.t[i][SYM[j][k]] += p.t[i][SYM[j][k]]
                            + p.m[i][j] * d[k]
                            + d[j] * p.m[i][k]
                            + p.n[i] * d[j] * d[k];
                    }
                }
            }
        }
        s
    }

    fn stored(&self, lo: DVec3, hi: DVec3) -> Slot {
        let c = self.center;
        // The farthest corner of the box from the centre.
        let far = DVec3::new(
            (c.x - lo.x).abs().max((hi.x - c.x).abs()),
            (c.y - lo.y).abs().max((hi.y - c.y).abs()),
            (c.z - lo.z).abs().max((hi.z - c.z).abs()),
        );
        let f = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
        Slot {
            center: f(c),
            // Rounded up so the ball still holds the box.
            radius: (far.length() * (1.0 + 1e-6)) as f32,
            n: f(self.n),
            m: self.m.map(f),
            t: self.t.map(|row| row.map(|x| x as f32)),
        }
    }
}

/// The winding-number moments of a tree: one [`Slot`] per child slot per node,
/// and per leaf block which lanes are mirrored.
pub struct Moments {
    slots: Vec<[Slot; 8]>,
    /// Bit i of block b: lane i's triangle counts with B and C swapped.
    flips: Vec<u8>,
}

impl Moments {
    /// Computes the moments of `bvh`'s triangles; `mirrored(triangle)` says which
    /// triangles face the other way (mirrored instances). It is asked only of the
    /// tree's triangles.
    pub fn new(bvh: &Bvh, mirrored: impl Fn(u32) -> bool) -> Moments {
        let mut moments = Moments {
            slots: vec![[Slot::default(); 8]; bvh.nodes.len()],
            flips: vec![0; bvh.blocks.len()],
        };
        for node in &bvh.nodes {
            for slot in 0..8 {
                if node.valid >> slot & 1 == 1 && node.inner >> slot & 1 == 0 {
                    for k in 0..node.count[slot] as usize {
                        let b = node.child[slot] as usize + k / 4;
                        let flip = mirrored(bvh.blocks[b].id[k % 4]) as u8;
                        moments.flips[b] |= flip << (k % 4);
                    }
                }
            }
        }
        if !bvh.nodes.is_empty() {
            moments.node(bvh, 0, 0);
        }
        moments
    }

    /// Fills node `index`'s slots and returns the sums of its whole subtree.
    /// `depth` guards against a malformed tree (a valid one is far shallower).
    fn node(&mut self, bvh: &Bvh, index: usize, depth: usize) -> Sums {
        let node = bvh.nodes[index];
        let mut parts = Vec::with_capacity(8);
        for slot in 0..8 {
            if node.valid >> slot & 1 == 0 {
                continue;
            }
            let sums = if node.inner >> slot & 1 == 1 && depth < 256 {
                self.node(bvh, node.child[slot] as usize, depth + 1)
            } else {
                let tris = self.leaf_triangles(bvh, node.child[slot], node.count[slot] as u32);
                Sums::of_triangles(&tris)
            };
            let lo = DVec3::new(
                node.planes[0][slot] as f64,
                node.planes[2][slot] as f64,
                node.planes[4][slot] as f64,
            );
            let hi = DVec3::new(
                node.planes[1][slot] as f64,
                node.planes[3][slot] as f64,
                node.planes[5][slot] as f64,
            );
            self.slots[index][slot] = sums.stored(lo, hi);
            parts.push(sums);
        }
        Sums::combine(&parts)
    }

    fn leaf_triangles(&self, bvh: &Bvh, first: u32, count: u32) -> Vec<([DVec3; 3], bool)> {
        (0..count)
            .map(|k| {
                let b = (first + k / 4) as usize;
                let lane = (k % 4) as usize;
                let t = bvh.blocks[b].triangle(lane).map(|p| p.as_dvec3());
                (t, self.flips[b] >> lane & 1 == 1)
            })
            .collect()
    }

    /// The winding number of the tree's triangles at `q`: slots farther than
    /// `beta` times their radius by their expansion, the others exactly (`beta`
    /// = +∞: all exactly). `stack` is scratch space.
    pub fn winding(&self, bvh: &Bvh, q: DVec3, beta: f64, stack: &mut Vec<u32>) -> f64 {
        if bvh.nodes.is_empty() {
            return 0.0;
        }
        let beta2 = beta * beta;
        let mut far = 0.0f64;
        let mut near = 0.0f64;
        stack.clear();
        stack.push(0);
        while let Some(index) = stack.pop() {
            let node = &bvh.nodes[index as usize];
            let slots = &self.slots[index as usize];
            for (slot, s) in slots.iter().enumerate() {
                if node.valid >> slot & 1 == 0 {
                    continue;
                }
                let c = DVec3::new(s.center[0] as f64, s.center[1] as f64, s.center[2] as f64);
                let r = c - q;
                let d2 = r.length_squared();
                let radius = s.radius as f64;
                if d2 > beta2 * radius * radius {
                    far += expansion(s, r, d2);
                } else if node.inner >> slot & 1 == 1 {
                    stack.push(node.child[slot]);
                } else {
                    near += self.leaf(bvh, q, node.child[slot], node.count[slot] as u32);
                }
            }
        }
        far / (4.0 * std::f64::consts::PI) + near
    }

    /// The exact winding number of a leaf's triangles at `q`.
    fn leaf(&self, bvh: &Bvh, q: DVec3, first: u32, count: u32) -> f64 {
        let mut w = 0.0;
        for k in 0..count {
            let b = (first + k / 4) as usize;
            let lane = (k % 4) as usize;
            let [a, bb, c] = bvh.blocks[b].triangle(lane).map(|p| p.as_dvec3());
            w += if self.flips[b] >> lane & 1 == 1 {
                solid_angle::winding(q, a, c, bb)
            } else {
                solid_angle::winding(q, a, bb, c)
            };
        }
        w
    }
}

/// `4π` times the slot's winding number at `q`, from its expansion about its
/// centre; `r = c - q`, `d2 = |r|²`.
#[inline]
fn expansion(s: &Slot, r: DVec3, d2: f64) -> f64 {
    let d = d2.sqrt();
    let inv3 = 1.0 / (d2 * d);
    let inv5 = inv3 / d2;
    let inv7 = inv5 / d2;
    let n = DVec3::new(s.n[0] as f64, s.n[1] as f64, s.n[2] as f64);
    // Order 0: the dipole N·r/|r|³.
    let mut w = n.dot(r) * inv3;
    // Order 1: Σ M_ij (δ_ij/|r|³ - 3 r_i r_j/|r|⁵).
    let mut trace = 0.0;
    let mut rmr = 0.0;
    for i in 0..3 {
        trace += s.m[i][i] as f64;
        for j in 0..3 {
            rmr += r[i] * s.m[i][j] as f64 * r[j];
        }
    }
    w += trace * inv3 - 3.0 * inv5 * rmr;
    // Order 2: ½ Σ T_ijk (-3 (δ_ij r_k + δ_ik r_j + δ_jk r_i)/|r|⁵ + 15 r_i r_j r_k/|r|⁷).
    let mut diag = 0.0; // Σ_i Σ_k T_iik r_k (= Σ_i Σ_j T_iji r_j)
    let mut traces = 0.0; // Σ_i r_i Σ_j T_ijj
    let mut cubic = 0.0; // Σ_i r_i rᵀ T_i r
    for i in 0..3 {
        let t = |j: usize, k: usize| s.t[i][SYM[j][k]] as f64;
        for k in 0..3 {
            diag += t(i, k) * r[k];
        }
        traces += r[i] * (t(0, 0) + t(1, 1) + t(2, 2));
        let mut rtr = 0.0;
        for j in 0..3 {
            for k in 0..3 {
                rtr += r[j] * t(j, k) * r[k];
            }
        }
        cubic += r[i] * rtr;
    }
    w + 0.5 * (-3.0 * inv5 * (2.0 * diag + traces) + 15.0 * inv7 * cubic)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A curved patch: part of a sphere of radius 1 around +z.
    fn patch() -> Vec<([DVec3; 3], bool)> {
        let m = crate::generate::icosphere(3, 1.0);
        m.triangles
            .iter()
            .map(|t| t.map(|i| m.positions[i as usize].as_dvec3()))
            .filter(|t| t.iter().all(|p| p.z > 0.8))
            .map(|t| (t, false))
            .collect()
    }

    #[test]
    fn expansion_error_falls_fast_with_distance() {
        let tris = patch();
        let s = Sums::of_triangles(&tris);
        let slot = s.stored(DVec3::splat(-1.0), DVec3::splat(1.0));
        let mut last = f64::INFINITY;
        for dist in [2.0, 4.0, 8.0] {
            let q = s.center + DVec3::new(0.3, -0.5, 0.8).normalize() * dist;
            let exact: f64 = tris
                .iter()
                .map(|(t, _)| solid_angle::winding(q, t[0], t[1], t[2]))
                .sum();
            let approx = expansion(&slot, s.center - q, (s.center - q).length_squared())
                / (4.0 * std::f64::consts::PI);
            let err = (exact - approx).abs();
            // Second order: the error falls with the fifth power of the distance
            // (a factor of 32 per doubling; at least 20 here).
            assert!(
                err < 3e-3 * exact.abs() * (2.0 / dist).powi(3),
                "{dist}: {err:e}"
            );
            assert!(err * 20.0 < last, "{dist}: {err:e} after {last:e}");
            last = err;
        }
    }
}
