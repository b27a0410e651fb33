//! Helpers of the AVX2 loops (x86-64): four f64 rows turned into columns, and the
//! permutations that move the kept lanes of a four-lane mask to the front.

use std::arch::x86_64::*;

/// Columns of four rows of four.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn transpose(r0: __m256d, r1: __m256d, r2: __m256d, r3: __m256d) -> [__m256d; 4] {
    let t0 = _mm256_unpacklo_pd(r0, r1);
    let t1 = _mm256_unpackhi_pd(r0, r1);
    let t2 = _mm256_unpacklo_pd(r2, r3);
    let t3 = _mm256_unpackhi_pd(r2, r3);
    [
        _mm256_permute2f128_pd(t0, t2, 0x20),
        _mm256_permute2f128_pd(t1, t3, 0x20),
        _mm256_permute2f128_pd(t0, t2, 0x31),
        _mm256_permute2f128_pd(t1, t3, 0x31),
    ]
}

/// For each 4-bit mask of kept lanes, the lanes to move to the front, in order (the rest
/// are don't-cares).
pub(crate) const SQUEEZE: [[u32; 4]; 16] = {
    let mut t = [[0u32; 4]; 16];
    let mut m = 0;
    while m < 16 {
        let mut out = 0;
        let mut l = 0;
        while l < 4 {
            if m & (1 << l) != 0 {
                t[m][out] = l as u32;
                out += 1;
            }
            l += 1;
        }
        m += 1;
    }
    t
};
