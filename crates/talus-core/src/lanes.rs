//! Helpers of the AVX2 loops (x86-64): four f64 rows turned into columns and back, and the
//! permutations that move the kept lanes of a four-lane mask to the front.

use std::arch::x86_64::*;

/// Columns of four rows of four read from memory (row l: four f64 at `r[l]`). The rows'
/// halves are loaded into their lanes (a 16-byte load inserted into the upper lane) and only
/// then unpacked, so no instruction moves numbers across the lanes: the two-lane permutation
/// that a transpose of whole rows in registers needs costs 8 micro-operations on AMD Zen 1,
/// against one on later cores.
///
/// # Safety
/// Each `r[l]` must point to four readable f64.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn transpose_rows(r: [*const f64; 4]) -> [__m256d; 4] {
    let pair = |a: *const f64, b: *const f64| {
        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(a)), _mm_loadu_pd(b))
    };
    // (x0, y0, x2, y2), (x1, y1, x3, y3), and the same of z and the fourth numbers.
    let (a, b) = (pair(r[0], r[2]), pair(r[1], r[3]));
    let (c, d) = (
        pair(r[0].add(2), r[2].add(2)),
        pair(r[1].add(2), r[3].add(2)),
    );
    [
        _mm256_unpacklo_pd(a, b),
        _mm256_unpackhi_pd(a, b),
        _mm256_unpacklo_pd(c, d),
        _mm256_unpackhi_pd(c, d),
    ]
}

/// Four columns written as rows (row l: four f64 at `r[l]`), the inverse of
/// [`transpose_rows`] and, like it, with no move across the lanes: each row is stored as two
/// 16-byte halves.
///
/// # Safety
/// Each `r[l]` must point to four writable f64.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn store_rows(c: [__m256d; 4], r: [*mut f64; 4]) {
    // (c0_0, c1_0, c0_2, c1_2), (c0_1, c1_1, c0_3, c1_3), and the same of columns 2 and 3.
    let a = _mm256_unpacklo_pd(c[0], c[1]);
    let b = _mm256_unpackhi_pd(c[0], c[1]);
    let e = _mm256_unpacklo_pd(c[2], c[3]);
    let f = _mm256_unpackhi_pd(c[2], c[3]);
    let (lo, hi) = (
        |x: __m256d| _mm256_castpd256_pd128(x),
        |x: __m256d| _mm256_extractf128_pd::<1>(x),
    );
    // Every row's first halves, then the second ones: stored row by row, the compiler would
    // join each row's two halves into one 32-byte store, put together by that permutation.
    // (It cannot move a store past another that may write the same bytes.)
    _mm_storeu_pd(r[0], lo(a));
    _mm_storeu_pd(r[1], lo(b));
    _mm_storeu_pd(r[2], hi(a));
    _mm_storeu_pd(r[3], hi(b));
    _mm_storeu_pd(r[0].add(2), lo(e));
    _mm_storeu_pd(r[1].add(2), lo(f));
    _mm_storeu_pd(r[2].add(2), hi(e));
    _mm_storeu_pd(r[3].add(2), hi(f));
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The usual transpose of rows in registers, the reference.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn transpose(r0: __m256d, r1: __m256d, r2: __m256d, r3: __m256d) -> [__m256d; 4] {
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

    #[test]
    fn row_transposes_agree_with_the_register_one() {
        if !is_x86_feature_detected!("avx2") {
            return;
        }
        let m: [[f64; 4]; 4] =
            std::array::from_fn(|i| std::array::from_fn(|j| (4 * i + j) as f64 + 0.25));
        unsafe {
            let ld = |l: usize| _mm256_loadu_pd(m[l].as_ptr());
            let want = transpose(ld(0), ld(1), ld(2), ld(3));
            let got = transpose_rows(std::array::from_fn(|l| m[l].as_ptr()));
            let mut back = [[0.0; 4]; 4];
            let ptrs = back.each_mut().map(|r| r.as_mut_ptr());
            store_rows(got, ptrs);
            for c in 0..4 {
                let (mut w, mut g) = ([0.0; 4], [0.0; 4]);
                _mm256_storeu_pd(w.as_mut_ptr(), want[c]);
                _mm256_storeu_pd(g.as_mut_ptr(), got[c]);
                assert_eq!(w, g, "column {c}");
                assert_eq!(g, std::array::from_fn(|r| m[r][c]), "column {c}");
            }
            assert_eq!(back, m);
        }
    }
}
