//! A uniform grid over facet bounding boxes, stored as sorted (cell key, facet) pairs so that
//! sparse terrain in a large domain costs memory in proportion to the facets, not the volume.

const BITS: u32 = 21;
const MAXC: i64 = (1 << BITS) - 1;

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct FacetGrid {
    pub cell: f64,
    origin: [f64; 3],
    dims: [i64; 3],
    keys: Vec<u64>,
    ids: Vec<u32>,
}

#[inline]
fn key(c: [i64; 3]) -> u64 {
    ((c[2] as u64) << (2 * BITS)) | ((c[1] as u64) << BITS) | c[0] as u64
}

impl FacetGrid {
    /// Grid with cells no smaller than `min_cell` (the largest ball query range) and no
    /// smaller than the median facet size.
    pub fn build(boxes: &[([f64; 3], [f64; 3])], min_cell: f64, dim: usize) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut sizes: Vec<f64> = Vec::with_capacity(boxes.len());
        for (a, b) in boxes {
            let mut s: f64 = 0.0;
            for i in 0..dim {
                lo[i] = lo[i].min(a[i]);
                hi[i] = hi[i].max(b[i]);
                s = s.max(b[i] - a[i]);
            }
            sizes.push(s);
        }
        sizes.sort_by(f64::total_cmp);
        let median = sizes.get(sizes.len() / 2).copied().unwrap_or(0.0);
        let mut cell = min_cell.max(median).max(1e-12);
        // Keep the grid within the key range.
        loop {
            let ok = (0..dim).all(|i| ((hi[i] - lo[i]) / cell) < MAXC as f64 - 2.0);
            if ok {
                break;
            }
            cell *= 2.0;
        }
        let mut dims = [1i64; 3];
        for i in 0..dim {
            dims[i] = ((hi[i] - lo[i]) / cell).floor() as i64 + 1;
        }
        let mut origin = [0.0; 3];
        origin[..dim].copy_from_slice(&lo[..dim]);
        let mut pairs: Vec<(u64, u32)> = Vec::new();
        for (k, (a, b)) in boxes.iter().enumerate() {
            let mut c0 = [0i64; 3];
            let mut c1 = [0i64; 3];
            for i in 0..dim {
                c0[i] = (((a[i] - origin[i]) / cell).floor() as i64).clamp(0, dims[i] - 1);
                c1[i] = (((b[i] - origin[i]) / cell).floor() as i64).clamp(0, dims[i] - 1);
            }
            for z in c0[2]..=c1[2] {
                for y in c0[1]..=c1[1] {
                    for x in c0[0]..=c1[0] {
                        pairs.push((key([x, y, z]), k as u32));
                    }
                }
            }
        }
        pairs.sort_unstable();
        let (keys, ids) = pairs.into_iter().unzip();
        FacetGrid {
            cell,
            origin,
            dims,
            keys,
            ids,
        }
    }

    /// Append the ids of facets in cells overlapping the box p ± range (may repeat ids).
    pub fn query(&self, p: [f64; 3], range: f64, dim: usize, out: &mut Vec<u32>) {
        let mut c0 = [0i64; 3];
        let mut c1 = [0i64; 3];
        for i in 0..dim {
            let a = ((p[i] - range - self.origin[i]) / self.cell).floor() as i64;
            let b = ((p[i] + range - self.origin[i]) / self.cell).floor() as i64;
            if b < 0 || a >= self.dims[i] {
                return;
            }
            c0[i] = a.max(0);
            c1[i] = b.min(self.dims[i] - 1);
        }
        for z in c0[2]..=c1[2] {
            for y in c0[1]..=c1[1] {
                let k0 = key([c0[0], y, z]);
                let k1 = key([c1[0], y, z]);
                let s = self.keys.partition_point(|&k| k < k0);
                let e = self.keys.partition_point(|&k| k <= k1);
                out.extend_from_slice(&self.ids[s..e]);
            }
        }
    }
}
