//! Ball cell grid: cells keyed by packed integer coordinates, balls sorted by key, so memory
//! grows with the number of balls and not with the size of the domain. When the balls' box
//! holds few cells per ball (the usual case), the grid also keeps a dense table of where each
//! cell's balls start, built by a counting sort, so that finding a row of cells is one lookup
//! instead of a binary search; the ball order is the same either way.

use rayon::prelude::*;

const BITS: u32 = 21;
const MAXC: i64 = (1 << BITS) - 1;

#[inline]
fn key(c: [i64; 3]) -> u64 {
    ((c[2] as u64) << (2 * BITS)) | ((c[1] as u64) << BITS) | c[0] as u64
}

/// ⌊u⌋ for a cell coordinate u ≥ 0 (a centre less the box's lowest corner, over the cell
/// size), and what `floor` gives for NaN and infinities: truncation is floor there, and
/// needs no call to the maths library (x86-64's baseline has no rounding instruction).
#[inline(always)]
fn cell_index(u: f64) -> i64 {
    debug_assert!(u >= 0.0 || u.is_nan());
    u as i64
}

pub struct BallGrid {
    pub cell: f64,
    origin: [f64; 3],
    dim: usize,
    /// Sorted cell keys, one per ball.
    pub keys: Vec<u64>,
    /// Ball index of each sorted key.
    pub order: Vec<u32>,
    /// Dense cell table, when the box is small enough.
    dense: Option<Dense>,
}

/// Cells x + nx (y + ny z) of the balls' box; the balls of cell c are
/// `order[start[c]..start[c + 1]]`.
struct Dense {
    n: [i64; 3],
    start: Vec<u32>,
}

/// The dense table may have this many cells per ball (plus a constant) at most.
const DENSE_CELLS_PER_BALL: usize = 8;

impl BallGrid {
    /// Grid of cell size `cell` over the given ball centres (padded to three components).
    pub fn build(pos: &[[f64; 3]], cell: f64, dim: usize) -> Self {
        // The box of the centres (the minimum and maximum are exact, in any order).
        let boxed = |(mut lo, mut hi): ([f64; 3], [f64; 3]), p: &[f64; 3]| {
            for i in 0..dim {
                lo[i] = f64::min(lo[i], p[i]);
                hi[i] = f64::max(hi[i], p[i]);
            }
            (lo, hi)
        };
        let empty = || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let (lo, hi) = pos.par_iter().with_min_len(4096).fold(empty, boxed).reduce(
            empty,
            |(mut lo, mut hi), (l, h)| {
                for i in 0..dim {
                    lo[i] = f64::min(lo[i], l[i]);
                    hi[i] = f64::max(hi[i], h[i]);
                }
                (lo, hi)
            },
        );
        let mut cell = cell.max(1e-12);
        while (0..dim).any(|i| (hi[i] - lo[i]) / cell >= (MAXC - 2) as f64) {
            cell *= 2.0;
        }
        let mut origin = [0.0; 3];
        if !pos.is_empty() {
            origin[..dim].copy_from_slice(&lo[..dim]);
        }
        let mut n = [1i64; 3];
        for i in 0..dim {
            if !pos.is_empty() {
                n[i] = ((hi[i] - lo[i]) / cell).floor() as i64 + 1;
            }
        }
        let ncells = n.iter().map(|&x| x as u128).product::<u128>();
        if !pos.is_empty() && ncells <= (DENSE_CELLS_PER_BALL * pos.len() + 4096) as u128 {
            return Self::build_dense(pos, cell, dim, origin, n);
        }
        let mut pairs: Vec<(u64, u32)> = pos
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let mut c = [0i64; 3];
                for i in 0..dim {
                    c[i] = ((p[i] - origin[i]) / cell).floor() as i64;
                }
                (key(c), k as u32)
            })
            .collect();
        pairs.sort_unstable();
        let (keys, order) = pairs.into_iter().unzip();
        BallGrid {
            cell,
            origin,
            dim,
            keys,
            order,
            dense: None,
        }
    }

    /// Counting sort into the dense table. Balls of one cell keep their index order, as the
    /// sort of (key, index) pairs above gives them.
    fn build_dense(pos: &[[f64; 3]], cell: f64, dim: usize, origin: [f64; 3], n: [i64; 3]) -> Self {
        let ncells = (n[0] * n[1] * n[2]) as usize;
        let id = |p: &[f64; 3]| {
            let mut c = [0i64; 3];
            for i in 0..dim {
                c[i] = cell_index((p[i] - origin[i]) / cell).clamp(0, n[i] - 1);
            }
            (c[0] + n[0] * (c[1] + n[1] * c[2])) as usize
        };
        let ids: Vec<u32> = pos
            .par_iter()
            .with_min_len(4096)
            .map(|p| id(p) as u32)
            .collect();
        let mut start = vec![0u32; ncells + 1];
        for &c in &ids {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; pos.len()];
        for (k, &c) in ids.iter().enumerate() {
            order[fill[c as usize] as usize] = k as u32;
            fill[c as usize] += 1;
        }
        BallGrid {
            cell,
            origin,
            dim,
            keys: Vec::new(),
            order,
            dense: Some(Dense { n, start }),
        }
    }

    /// Whether the grid has its dense cell table (see [`BallGrid::forward_ranges`]).
    pub fn is_dense(&self) -> bool {
        self.dense.is_some()
    }

    /// With the dense table: the runs of sorted positions (indices into `order`) that hold
    /// the balls after the one at sorted position `s` (centre `p`) in the half stencil. Its
    /// own cell's later balls and the next cell's, the next row's three cells and, in 3D,
    /// the three rows above: every pair of balls in neighbouring cells is offered once, from
    /// the earlier of the two in the table. Returns the number of runs written (at most 5).
    #[inline]
    pub fn forward_ranges(&self, s: usize, p: [f64; 3], runs: &mut [(u32, u32); 5]) -> usize {
        let d = self.dense.as_ref().expect("the dense cell table");
        let [nx, ny, nz] = d.n;
        // The ball's cell as the counting sort binned it.
        let mut c = [0i64; 3];
        for i in 0..self.dim {
            c[i] = cell_index((p[i] - self.origin[i]) / self.cell).clamp(0, d.n[i] - 1);
        }
        let (x0, x1) = ((c[0] - 1).max(0), (c[0] + 1).min(nx - 1));
        let at = |y: i64, z: i64, x: i64| d.start[(x + nx * (y + ny * z)) as usize];
        let mut k = 0;
        runs[k] = (s as u32 + 1, at(c[1], c[2], x1 + 1));
        k += 1;
        let mut row = |y: i64, z: i64, k: &mut usize| {
            if (0..ny).contains(&y) && z < nz {
                runs[*k] = (at(y, z, x0), at(y, z, x1 + 1));
                *k += 1;
            }
        };
        row(c[1] + 1, c[2], &mut k);
        if self.dim == 3 {
            for y in c[1] - 1..=c[1] + 1 {
                row(y, c[2] + 1, &mut k);
            }
        }
        k
    }

    #[inline]
    fn coords(&self, p: [f64; 3]) -> [i64; 3] {
        let mut c = [0i64; 3];
        for i in 0..self.dim {
            c[i] = ((p[i] - self.origin[i]) / self.cell).floor() as i64;
        }
        c
    }

    /// Call `f` for every ball in the 3^dim cells around the cell of `p`.
    #[inline]
    pub fn for_each_near(&self, p: [f64; 3], mut f: impl FnMut(u32)) {
        let c = self.coords(p);
        if let Some(d) = &self.dense {
            let [nx, ny, nz] = d.n;
            let zs = if self.dim == 3 {
                c[2] - 1..=c[2] + 1
            } else {
                0..=0
            };
            for z in zs {
                if z < 0 || z >= nz {
                    continue;
                }
                for y in c[1] - 1..=c[1] + 1 {
                    if y < 0 || y >= ny {
                        continue;
                    }
                    // The row's cells x0..=x1 are consecutive in the table.
                    let (x0, x1) = ((c[0] - 1).max(0), (c[0] + 1).min(nx - 1));
                    if x0 > x1 {
                        continue;
                    }
                    let row = nx * (y + ny * z);
                    let (a, b) = (
                        d.start[(row + x0) as usize],
                        d.start[(row + x1 + 1) as usize],
                    );
                    for &j in &self.order[a as usize..b as usize] {
                        f(j);
                    }
                }
            }
            return;
        }
        let (zr, yr) = if self.dim == 3 {
            (-1..=1, -1..=1)
        } else {
            (0..=0, -1..=1)
        };
        for dz in zr {
            let z = c[2] + dz;
            if !(0..=MAXC).contains(&z) {
                continue;
            }
            for dy in yr.clone() {
                let y = c[1] + dy;
                if !(0..=MAXC).contains(&y) {
                    continue;
                }
                let x0 = (c[0] - 1).max(0);
                let x1 = (c[0] + 1).min(MAXC);
                let k0 = key([x0, y, z]);
                let k1 = key([x1, y, z]);
                let s = self.keys.partition_point(|&k| k < k0);
                let mut e = s;
                while e < self.keys.len() && self.keys[e] <= k1 {
                    f(self.order[e]);
                    e += 1;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dense table and the sorted keys give the same ball order and the same neighbours,
    /// in the same order, for every ball (3D and 2D), and a sparse box falls back to keys.
    #[test]
    fn dense_and_keyed_grids_agree() {
        let mut g = crate::forces::testkit::Rng(12345);
        let mut r = || g.next();
        for dim in [3, 2] {
            let pos: Vec<[f64; 3]> = (0..3000)
                .map(|_| {
                    let z = if dim == 3 { r() } else { 0.0 };
                    [r() * 0.7 - 0.2, r() * 0.4, z * 0.3]
                })
                .collect();
            let dense = BallGrid::build(&pos, 0.03, dim);
            assert!(dense.dense.is_some());
            let mut keyed = BallGrid::build(&pos, 0.03, dim);
            // The keyed form of the same grid, built as a sparse box would be.
            let mut pairs: Vec<(u64, u32)> = pos
                .iter()
                .enumerate()
                .map(|(k, p)| (key(keyed.coords(*p)), k as u32))
                .collect();
            pairs.sort_unstable();
            (keyed.keys, keyed.order) = pairs.into_iter().unzip();
            keyed.dense = None;
            assert_eq!(dense.order, keyed.order);
            for p in pos.iter().step_by(7) {
                let (mut a, mut b) = (Vec::new(), Vec::new());
                dense.for_each_near(*p, |j| a.push(j));
                keyed.for_each_near(*p, |j| b.push(j));
                assert!(!a.is_empty());
                assert_eq!(a, b);
            }
        }
        // Two far clusters: a box of many cells per ball takes the keyed form.
        let far = vec![[0.0, 0.0, 0.0], [1000.0, 1000.0, 1000.0]];
        let g = BallGrid::build(&far, 0.01, 3);
        assert!(g.dense.is_none());
        let mut near = Vec::new();
        g.for_each_near(far[1], |j| near.push(j));
        assert_eq!(near, vec![1]);
    }
}
