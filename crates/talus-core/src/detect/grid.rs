//! Ball cell grid: cells keyed by packed integer coordinates, balls sorted by key, so memory
//! grows with the number of balls and not with the size of the domain.

const BITS: u32 = 21;
const MAXC: i64 = (1 << BITS) - 1;

#[inline]
fn key(c: [i64; 3]) -> u64 {
    ((c[2] as u64) << (2 * BITS)) | ((c[1] as u64) << BITS) | c[0] as u64
}

pub struct BallGrid {
    pub cell: f64,
    origin: [f64; 3],
    dim: usize,
    /// Sorted cell keys, one per ball.
    pub keys: Vec<u64>,
    /// Ball index of each sorted key.
    pub order: Vec<u32>,
}

impl BallGrid {
    /// Grid of cell size `cell` over the given ball centres (padded to three components).
    pub fn build(pos: &[[f64; 3]], cell: f64, dim: usize) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in pos {
            for i in 0..dim {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        let mut cell = cell.max(1e-12);
        while (0..dim).any(|i| (hi[i] - lo[i]) / cell >= (MAXC - 2) as f64) {
            cell *= 2.0;
        }
        let mut origin = [0.0; 3];
        if !pos.is_empty() {
            origin[..dim].copy_from_slice(&lo[..dim]);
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
        }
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
