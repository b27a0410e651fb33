//! The order in which a reorder lays the balls out in memory ([`reorder`]): below
//! [`MORTON_BELOW`] balls, grid cells along a Morton (Z-order) curve, balls of one cell in
//! their index order; from there on, the search grid's own order (x fastest, then y, then z).
//!
//! Along the curve, cells near each other in space are near each other in memory in every
//! direction, where the grid's order puts a ball's neighbours in the next layer a whole layer
//! of cells away; so fewer pairs reach into a later force block (the peers' 100k box: 34
//! thousand against 52 thousand) and a simulated cache without prefetching misses less. But
//! the curve breaks the rows of cells into pieces and jumps at the edges of its octants,
//! where the grid's order reads each row whole, as a stream a layer behind the first balls
//! (most likely what the prefetchers reward). Timed on Zen 5 (BENCHMARKS.md, twenty-second
//! session), the grid's order took 0.70–0.82 of the curve's time per ball-step in the
//! 100k-ball cases at one thread (slabs of a few layers with the curve inside each were no
//! better), and the curve 0.85–0.95 of the grid's in the 20k flowing column (the other 20k
//! cases alike within the noise): hence the cut between them.

use rayon::prelude::*;

/// Bits per axis of a cell coordinate in a key (3 × 21 = 63).
const BITS: u32 = 21;

/// The bits of x spread to every third place (bit k to bit 3k).
fn spread3(x: u64) -> u64 {
    let mut x = x & ((1 << BITS) - 1);
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// The bits of x spread to every second place (bit k to bit 2k).
fn spread2(x: u64) -> u64 {
    let mut x = x & 0xffff_ffff;
    x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
    x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333_3333_3333;
    x = (x | (x << 1)) & 0x5555_5555_5555_5555;
    x
}

/// The Morton key of cell coordinates c (each below 2^21; only the first `dim` count).
pub fn morton(c: [u64; 3], dim: usize) -> u64 {
    if dim == 2 {
        spread2(c[0]) | (spread2(c[1]) << 1)
    } else {
        spread3(c[0]) | (spread3(c[1]) << 1) | (spread3(c[2]) << 2)
    }
}

/// Balls from which a reorder lays them out in the grid's order rather than along the curve
/// (see the module's note: the curve gains at 20 628 balls, the grid's order at 96 225, and
/// neither at 35 000 and 50 000 balls of the same column).
pub const MORTON_BELOW: usize = 48 * 1024;

/// The order of a reorder of the balls at `pos` into cells of size `cell`: along the Morton
/// curve below [`MORTON_BELOW`] balls, else the grid's order (both a function of the
/// positions alone).
pub fn reorder(pos: &[[f64; 3]], cell: f64, dim: usize) -> Vec<u32> {
    if pos.len() < MORTON_BELOW {
        morton_order(pos, cell, dim)
    } else {
        super::grid::BallGrid::build(pos, cell, dim).order
    }
}

/// The balls' indices in Morton order of their cells of size `cell` (centres padded to
/// three components; only the first `dim` count). Ties (one cell) keep index order, so the
/// order is a function of the positions alone. Non-finite centres go last.
pub fn morton_order(pos: &[[f64; 3]], cell: f64, dim: usize) -> Vec<u32> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in pos
        .iter()
        .filter(|p| p[..dim].iter().all(|x| x.is_finite()))
    {
        for i in 0..dim {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    // Coarser cells where the box would need more than 2^21 of them along an axis.
    let mut cell = cell.max(1e-12);
    while (0..dim).any(|i| (hi[i] - lo[i]) / cell >= ((1u64 << BITS) - 2) as f64) {
        cell *= 2.0;
    }
    let mut keyed: Vec<(u64, u32)> = pos
        .par_iter()
        .enumerate()
        .with_min_len(4096)
        .map(|(k, p)| {
            if !p[..dim].iter().all(|x| x.is_finite()) {
                return (u64::MAX, k as u32);
            }
            let mut c = [0u64; 3];
            for i in 0..dim {
                c[i] = ((p[i] - lo[i]) / cell) as u64;
            }
            (morton(c, dim), k as u32)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, k)| k).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The key interleaves the coordinates' bits: x in bits 0, 3, 6…, y in 1, 4…, z in 2, 5….
    #[test]
    fn keys_interleave_the_coordinates() {
        assert_eq!(morton([1, 0, 0], 3), 0b001);
        assert_eq!(morton([0, 1, 0], 3), 0b010);
        assert_eq!(morton([0, 0, 1], 3), 0b100);
        assert_eq!(morton([3, 0, 0], 3), 0b1001);
        assert_eq!(morton([(1 << 21) - 1, 0, 0], 3), 0x1249_2492_4924_9249);
        assert_eq!(morton([0, 0, (1 << 21) - 1], 3), 0x1249_2492_4924_9249 << 2);
        assert_eq!(morton([1, 1, 0], 2), 0b11);
        assert_eq!(morton([2, 1, 0], 2), 0b110);
        assert_eq!(morton([u32::MAX as u64, 0, 0], 2), 0x5555_5555_5555_5555);
    }

    /// A reorder follows the curve below `MORTON_BELOW` balls and the grid's order from there.
    #[test]
    fn large_assemblies_are_laid_out_in_the_grids_order() {
        let mut s = 1u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in [MORTON_BELOW - 1, MORTON_BELOW] {
            let pos: Vec<[f64; 3]> = (0..n).map(|_| [next(), next(), 2.0 * next()]).collect();
            let (o, m) = (reorder(&pos, 0.05, 3), morton_order(&pos, 0.05, 3));
            let g = super::super::grid::BallGrid::build(&pos, 0.05, 3).order;
            assert_ne!(m, g, "the two orders must differ to tell them apart");
            assert_eq!(o, if n < MORTON_BELOW { m } else { g }, "{n} balls");
        }
    }

    /// Every ball once; the eight cells of a 2 × 2 × 2 block come before any other, and one
    /// cell's balls keep their index order.
    #[test]
    fn order_is_a_permutation_along_the_curve() {
        let mut pos = Vec::new();
        for k in 0..64 {
            let (x, y, z) = (k % 4, (k / 4) % 4, k / 16);
            pos.push([x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5]);
        }
        pos.push([0.6, 0.6, 0.6]);
        pos.push([f64::NAN, 0.0, 0.0]);
        let o = morton_order(&pos, 1.0, 3);
        let mut seen = o.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..pos.len() as u32).collect::<Vec<_>>());
        let first: Vec<u32> = o[..9].to_vec();
        for &b in &first {
            let p = pos[b as usize];
            assert!(p[0] < 2.0 && p[1] < 2.0 && p[2] < 2.0, "{b} {p:?}");
        }
        assert_eq!(&o[..2], &[0, 64], "one cell's balls in index order");
        assert_eq!(*o.last().unwrap(), 65, "a non-finite centre goes last");
    }
}
