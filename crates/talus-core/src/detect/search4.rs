//! The candidate test of [`super::half_stencil_pairs`] four neighbours at a time (AVX2): the
//! four centre rows turned into columns, |d|² < (r_a + r_b + skin)² with the scalar test's
//! operations in its order ([`super::within_reach`]), and the pairs of the lanes within reach
//! moved to the front of one 32-byte store, so that no branch depends on the outcome. The
//! same pairs, in the same order, as the scalar loop.

use super::grid::BallGrid;
use crate::lanes::{transpose_rows, SQUEEZE};
use std::arch::x86_64::*;

/// Whether this processor runs the four-lane test.
pub(super) fn available() -> bool {
    is_x86_feature_detected!("avx2")
}

// A found pair is two u32 side by side, as one 64-bit lane of the store.
const _: () = assert!(
    std::mem::size_of::<(u32, u32)>() == 8
        && std::mem::offset_of!((u32, u32), 0) == 0
        && std::mem::offset_of!((u32, u32), 1) == 4
);

/// [`SQUEEZE`] for lanes of two 32-bit words (a found pair each).
const SQUEEZE8: [[u32; 8]; 16] = {
    let mut t = [[0u32; 8]; 16];
    let mut m = 0;
    while m < 16 {
        let mut k = 0;
        while k < 4 {
            t[m][2 * k] = 2 * SQUEEZE[m][k];
            t[m][2 * k + 1] = 2 * SQUEEZE[m][k] + 1;
            k += 1;
        }
        m += 1;
    }
    t
};

/// Ball `a` (its row `[x, y, z, r]`) against the balls of sorted positions t0..t1: every
/// pair within reach written to `dst` from index 0 as `(min, max)` of the two ball indices,
/// in position order; returns how many. `rows` and `order` are in table order and hold at
/// least three entries past t1 (padding, or later balls: lanes past t1 are masked off), and
/// `dst` has room for t1 − t0 + 4 pairs (the last store writes four).
///
/// # Safety
/// AVX2 must be present.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn test_run<const DIM: usize>(
    a: u32,
    row: [f64; 4],
    rows: &[[f64; 4]],
    order: &[u32],
    (t0, t1): (usize, usize),
    skin: f64,
    dst: &mut [(u32, u32)],
) -> usize {
    let groups = (t1 - t0).div_ceil(4);
    assert!(t0 + 4 * groups <= rows.len() && t0 + 4 * groups <= order.len());
    assert!(dst.len() >= 4 * groups);
    let [xs, ys, zs, rs] = row.map(|x| _mm256_set1_pd(x));
    let skin = _mm256_set1_pd(skin);
    let av = _mm_set1_epi32(a as i32);
    let mut m = 0;
    for g in 0..groups {
        let t = t0 + 4 * g;
        // Rows (x, y, z, r) of four balls turned into columns.
        let [xt, yt, zt, rt] = transpose_rows(std::array::from_fn(|l| {
            rows.as_ptr().add(t + l) as *const f64
        }));
        // As `within_reach`: r = (r_a + r_b) + skin, d² summed x, y (, z) left to right.
        let (dx, dy) = (_mm256_sub_pd(xt, xs), _mm256_sub_pd(yt, ys));
        let mut d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
        if DIM == 3 {
            let dz = _mm256_sub_pd(zt, zs);
            d2 = _mm256_add_pd(d2, _mm256_mul_pd(dz, dz));
        }
        let reach = _mm256_add_pd(_mm256_add_pd(rs, rt), skin);
        let within = _mm256_cmp_pd::<_CMP_LT_OQ>(d2, _mm256_mul_pd(reach, reach));
        let live = if 4 * g + 4 <= t1 - t0 {
            0xF
        } else {
            (1 << (t1 - t)) - 1
        };
        let keep = _mm256_movemask_pd(within) & live;
        // The pairs (min, max) of the four lanes, then the kept ones to the front.
        let b = _mm_loadu_si128(order.as_ptr().add(t) as *const __m128i);
        let (lo, hi) = (_mm_min_epu32(av, b), _mm_max_epu32(av, b));
        let pairs = _mm256_set_m128i(_mm_unpackhi_epi32(lo, hi), _mm_unpacklo_epi32(lo, hi));
        let perm = _mm256_loadu_si256(SQUEEZE8[keep as usize].as_ptr() as *const __m256i);
        let packed = _mm256_permutevar8x32_epi32(pairs, perm);
        _mm256_storeu_si256(dst.as_mut_ptr().add(m) as *mut __m256i, packed);
        m += keep.count_ones() as usize;
    }
    m
}

/// [`super::chunk_pairs`] with the four-lane test, the whole loop compiled for AVX2: `rows`
/// and `order` in table order, with three entries of padding.
///
/// # Safety
/// AVX2 must be present.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn found<const DIM: usize>(
    grid: &BallGrid,
    rows: &[[f64; 4]],
    order: &[u32],
    balls: std::ops::Range<usize>,
    skin: f64,
    out: super::ChunkOut<'_>,
) -> (usize, bool) {
    super::chunk_pairs(grid, rows, balls, out, |s, run, dst| {
        test_run::<DIM>(order[s], rows[s], rows, order, run, skin, dst)
    })
}
