//! Small dense kernels on row-major slices (no allocation).

/// y = A x for a row-major `rows × cols` matrix A, accumulated: `y[i] += Σⱼ A[i,j] x[j]`.
pub(crate) fn gemv_add(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    for i in 0..rows {
        let row = &a[i * cols..(i + 1) * cols];
        y[i] += dot(row, x);
    }
}

/// y += Aᵀ v for a row-major `rows × cols` matrix A.
pub(crate) fn gemv_t_add(a: &[f64], rows: usize, cols: usize, v: &[f64], y: &mut [f64]) {
    for i in 0..rows {
        let vi = v[i];
        if vi == 0.0 {
            continue;
        }
        let row = &a[i * cols..(i + 1) * cols];
        for (yj, aij) in y.iter_mut().zip(row) {
            *yj += aij * vi;
        }
    }
}

/// Inner product.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `out[k] = dot(row k of the row-major matrix with rows of length n, v)` for every k <
/// `out.len()`, each to the bit as [`dot`] gives it (its terms in order, summed from −0.0 as
/// `Iterator::sum` does); four rows at a time, so the four sums are independent chains.
pub(crate) fn row_dots(matrix: &[f64], n: usize, v: &[f64], out: &mut [f64]) {
    let v = &v[..n];
    let rows = out.len();
    let mut blocks = matrix[..rows * n].chunks_exact(4 * n);
    let mut outputs = out.chunks_exact_mut(4);
    for (block, out4) in (&mut blocks).zip(&mut outputs) {
        let (r0, rest) = block.split_at(n);
        let (r1, rest) = rest.split_at(n);
        let (r2, r3) = rest.split_at(n);
        let mut sums = [-0.0; 4];
        for (k, &x) in v.iter().enumerate() {
            sums[0] += r0[k] * x;
            sums[1] += r1[k] * x;
            sums[2] += r2[k] * x;
            sums[3] += r3[k] * x;
        }
        out4.copy_from_slice(&sums);
    }
    for (row, value) in blocks
        .remainder()
        .chunks_exact(n)
        .zip(outputs.into_remainder())
    {
        *value = dot(row, v);
    }
}

/// The non-zero pattern of a row in blocks of [`GRAM_BLOCK`] columns: bit b is set when one of
/// columns GRAM_BLOCK·b .. GRAM_BLOCK·(b + 1) is non-zero. The blocks beyond the 64 a word
/// holds (rows longer than 64·GRAM_BLOCK = 256) count as non-zero: they are never skipped.
pub(crate) type BlockPattern = u64;

/// Width of the blocks of [`weighted_gram_add`] and [`BlockPattern`].
pub(crate) const GRAM_BLOCK: usize = 4;

/// The [`BlockPattern`] of `row`.
pub(crate) fn block_pattern(row: &[f64]) -> BlockPattern {
    let mut pattern = 0;
    for (b, block) in row.chunks(GRAM_BLOCK).take(PATTERN_BLOCKS).enumerate() {
        if block.iter().any(|&v| v != 0.0) {
            pattern |= 1 << b;
        }
    }
    pattern
}

/// Blocks a [`BlockPattern`] records.
const PATTERN_BLOCKS: usize = BlockPattern::BITS as usize;

/// Whether block `b` of a row with `pattern` may hold a non-zero (always beyond the recorded
/// blocks).
fn has_block(pattern: &BlockPattern, b: usize) -> bool {
    b >= PATTERN_BLOCKS || pattern >> b & 1 == 1
}

/// `M += Σₖ (wₖ aₖ) aₖᵀ` on the lower triangle of the row-major n×n `m`, where aₖ is row k of
/// the row-major `rows × n` matrix `a`, `scaled` holds the rows wₖ aₖ (same layout) and
/// `patterns` the rows' [`BlockPattern`]s.
///
/// Each entry adds its terms in the order of k, one product (wₖ aₖᵢ)·aₖⱼ at a time, so the
/// result is the same to the bit as the row-by-row rank-one updates `M[i][j] += (wₖ aₖᵢ)·aₖⱼ`
/// (for finite A and weights, up to the sign of a zero entry: products with a zero factor
/// may be added or skipped).
/// The entries are computed in blocks of GRAM_BLOCK × GRAM_BLOCK held in registers while k
/// runs, which reads M once instead of once per row, and a row whose block of aᵢ or of aⱼ
/// is zero is skipped; with AVX2 (detected at run time) the same operations run four lanes
/// wide (no fused multiply-add, so the bits do not change).
pub(crate) fn weighted_gram_add(
    m: &mut [f64],
    n: usize,
    a: &[f64],
    scaled: &[f64],
    patterns: &[BlockPattern],
) {
    debug_assert!(m.len() >= n * n);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { weighted_gram_add_avx2(m, n, a, scaled, patterns) };
        return;
    }
    weighted_gram_add_body(m, n, a, scaled, patterns);
}

/// [`weighted_gram_add_body`] with the blocks' row updates in AVX2 registers (a product, then
/// a sum: the same two roundings per term as the portable code).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn weighted_gram_add_avx2(
    m: &mut [f64],
    n: usize,
    a: &[f64],
    scaled: &[f64],
    patterns: &[BlockPattern],
) {
    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd,
    };
    const W: usize = GRAM_BLOCK;
    let rows = patterns.len();
    let a = &a[..rows * n];
    let scaled = &scaled[..rows * n];
    let full = n / W * W;
    let mut lanes = [0.0; W];
    for i0 in (0..full).step_by(W) {
        for j0 in (0..=i0).step_by(W) {
            // SAFETY (every load and store below): each pointer comes from a slice of the
            // four entries it reads or writes, cut (bounds-checked) just there.
            let mut acc: [__m256d; W] = std::array::from_fn(|r| unsafe {
                _mm256_loadu_pd(m[(i0 + r) * n + j0..(i0 + r) * n + j0 + W].as_ptr())
            });
            let rows = a.chunks_exact(n).zip(scaled.chunks_exact(n)).zip(patterns);
            for ((a_row, s_row), pattern) in rows {
                if !(has_block(pattern, i0 / W) && has_block(pattern, j0 / W)) {
                    continue;
                }
                let aj = unsafe { _mm256_loadu_pd(a_row[j0..j0 + W].as_ptr()) };
                let si = &s_row[i0..i0 + W];
                for r in 0..W {
                    acc[r] = _mm256_add_pd(acc[r], _mm256_mul_pd(_mm256_set1_pd(si[r]), aj));
                }
            }
            for (r, acc_row) in acc.iter().enumerate() {
                unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), *acc_row) };
                // Only the lower triangle: in a diagonal block, columns j ≤ i.
                let width = if j0 == i0 { r + 1 } else { W };
                m[(i0 + r) * n + j0..(i0 + r) * n + j0 + width].copy_from_slice(&lanes[..width]);
            }
        }
    }
    remainder_rows(m, n, a, scaled, full);
}

/// [`weighted_gram_add`] in portable code (the blocks' sums in arrays the compiler keeps in
/// registers or on the stack).
#[inline(always)]
fn weighted_gram_add_body(
    m: &mut [f64],
    n: usize,
    a: &[f64],
    scaled: &[f64],
    patterns: &[BlockPattern],
) {
    const W: usize = GRAM_BLOCK;
    let rows = patterns.len();
    let a = &a[..rows * n];
    let scaled = &scaled[..rows * n];
    let full = n / W * W;
    for i0 in (0..full).step_by(W) {
        for j0 in (0..=i0).step_by(W) {
            let mut acc = [[0.0; W]; W];
            for (r, acc_row) in acc.iter_mut().enumerate() {
                acc_row.copy_from_slice(&m[(i0 + r) * n + j0..(i0 + r) * n + j0 + W]);
            }
            let rows = a.chunks_exact(n).zip(scaled.chunks_exact(n)).zip(patterns);
            for ((a_row, s_row), pattern) in rows {
                if !(has_block(pattern, i0 / W) && has_block(pattern, j0 / W)) {
                    continue;
                }
                let aj = &a_row[j0..j0 + W];
                let si = &s_row[i0..i0 + W];
                for r in 0..W {
                    for c in 0..W {
                        acc[r][c] += si[r] * aj[c];
                    }
                }
            }
            for (r, acc_row) in acc.iter().enumerate() {
                // Only the lower triangle: in a diagonal block, columns j ≤ i.
                let width = if j0 == i0 { r + 1 } else { W };
                m[(i0 + r) * n + j0..(i0 + r) * n + j0 + width].copy_from_slice(&acc_row[..width]);
            }
        }
    }
    remainder_rows(m, n, a, scaled, full);
}

/// The rows `full..n` of [`weighted_gram_add`], entry by entry.
#[inline(always)]
fn remainder_rows(m: &mut [f64], n: usize, a: &[f64], scaled: &[f64], full: usize) {
    for i in full..n {
        for j in 0..=i {
            let mut sum = m[i * n + j];
            for (a_row, s_row) in a.chunks_exact(n).zip(scaled.chunks_exact(n)) {
                if s_row[i] != 0.0 {
                    sum += s_row[i] * a_row[j];
                }
            }
            m[i * n + j] = sum;
        }
    }
}

/// dᵀ H d for a row-major n×n matrix H.
pub(crate) fn quadratic_form(h: &[f64], n: usize, d: &[f64]) -> f64 {
    (0..n).map(|i| d[i] * dot(&h[i * n..(i + 1) * n], d)).sum()
}

/// In-place Cholesky factorisation of the symmetric positive definite row-major n×n matrix
/// in `a` (lower triangle used and overwritten by L). Returns false when a pivot is not
/// positive (the matrix is not positive definite to working precision).
pub(crate) fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut diag = a[j * n + j];
        for k in 0..j {
            diag -= a[j * n + k] * a[j * n + k];
        }
        if diag <= 0.0 || !diag.is_finite() {
            return false;
        }
        let ljj = diag.sqrt();
        a[j * n + j] = ljj;
        // Column j below the diagonal, four rows at a time: each entry subtracts its terms in
        // the order of k, as a row-by-row loop does (the same bits), but the four sums are
        // independent chains that the processor overlaps.
        let (top, below) = a.split_at_mut((j + 1) * n);
        let pivot_row = &top[j * n..j * n + j];
        let mut blocks = below[..(n - j - 1) * n].chunks_exact_mut(4 * n);
        for block in &mut blocks {
            let (r0, rest) = block.split_at_mut(n);
            let (r1, rest) = rest.split_at_mut(n);
            let (r2, r3) = rest.split_at_mut(n);
            let mut sums = [r0[j], r1[j], r2[j], r3[j]];
            for (k, &p) in pivot_row.iter().enumerate() {
                sums[0] -= r0[k] * p;
                sums[1] -= r1[k] * p;
                sums[2] -= r2[k] * p;
                sums[3] -= r3[k] * p;
            }
            for (row, sum) in [r0, r1, r2, r3].into_iter().zip(sums) {
                row[j] = sum / ljj;
            }
        }
        for row in blocks.into_remainder().chunks_exact_mut(n) {
            let mut sum = row[j];
            for (&value, &p) in row.iter().zip(pivot_row) {
                sum -= value * p;
            }
            row[j] = sum / ljj;
        }
    }
    true
}

/// How [`convexify`] made the Hessian positive definite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Convexified {
    /// H + δI was positive definite with the minimal shift δ; the QP uses H + δI.
    Shift(f64),
    /// H was indefinite: `work` holds V·diag(max(|λᵢ|, floor))·Vᵀ (eigenvalues of the
    /// symmetrised H flipped in sign where negative and floored), and the value is the
    /// largest change of an eigenvalue.
    Modified(f64),
}

/// Make the symmetrised H positive definite for the convex QP: if a Cholesky factorisation
/// of H + `floor`·I succeeds (the usual case for Gauss-Newton and other PSD Hessians), the
/// shift `floor` is all that is added. Otherwise each eigenvalue λ of H is replaced by
/// max(|λ|, floor) (eigenvalue modification, Nocedal & Wright §3.4), which keeps the
/// directions of positive curvature untouched; the modified matrix is written to `work`
/// (row-major n×n). `None` when H is not finite.
pub(crate) fn convexify(h: &[f64], n: usize, floor: f64, work: &mut [f64]) -> Option<Convexified> {
    if !h.iter().all(|v| v.is_finite()) {
        return None;
    }
    for i in 0..n {
        for j in 0..=i {
            work[i * n + j] = 0.5 * (h[i * n + j] + h[j * n + i]);
        }
        work[i * n + i] += floor;
    }
    if cholesky_in_place(work, n) {
        return Some(Convexified::Shift(floor));
    }
    let sym = nalgebra::DMatrix::from_fn(n, n, |i, j| 0.5 * (h[i * n + j] + h[j * n + i]));
    let eigen = sym.symmetric_eigen();
    let mut change = 0.0_f64;
    let modified: Vec<f64> = eigen
        .eigenvalues
        .iter()
        .map(|&l| {
            let m = l.abs().max(floor);
            change = change.max(m - l);
            m
        })
        .collect();
    let v = &eigen.eigenvectors;
    for i in 0..n {
        for j in 0..n {
            work[i * n + j] = (0..n).map(|k| v[(i, k)] * modified[k] * v[(j, k)]).sum();
        }
    }
    Some(Convexified::Modified(change))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_accepts_spd_rejects_indefinite() {
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        assert!(cholesky_in_place(&mut a, 2));
        assert!((a[0] - 2.0).abs() < 1e-15);
        assert!((a[2] - 1.0).abs() < 1e-15);
        assert!((a[3] - 2f64.sqrt()).abs() < 1e-15);
        let mut b = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut b, 2));
    }

    /// A seeded pseudo-random sequence in [−0.5, 0.5) (a linear congruential generator).
    fn seeded_uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// `row_dots` gives `dot` of each row to the bit, for every remainder and with zero rows.
    #[test]
    fn row_dots_match_dot_to_the_bit() {
        let mut uniform = seeded_uniform(5);
        let n = 7;
        let v: Vec<f64> = (0..n).map(|_| uniform()).collect();
        for rows in 0..=9 {
            let mut matrix: Vec<f64> = (0..rows * n).map(|_| uniform()).collect();
            if rows > 1 {
                // A row of −0.0 · v: its sum's sign of zero must match too.
                matrix[n..2 * n].fill(-0.0);
            }
            let mut out = vec![f64::NAN; rows];
            row_dots(&matrix, n, &v, &mut out);
            for (k, value) in out.iter().enumerate() {
                let want = dot(&matrix[k * n..(k + 1) * n], &v);
                assert_eq!(value.to_bits(), want.to_bits(), "row {k} of {rows}");
            }
        }
    }

    /// The blocked weighted Gram update gives the row-by-row rank-one updates to the bit, on
    /// both code paths (AVX2 where the CPU has it, and the portable one), for every size
    /// around the block width and with zero blocks, zero rows and zero weights.
    #[test]
    fn weighted_gram_blocks_match_the_rank_one_updates() {
        let mut uniform = seeded_uniform(17);
        // Rows beyond a pattern's 64 blocks too (n > 256: those blocks are never skipped).
        for (n, row_counts) in (1..=13)
            .map(|n| (n, &[0, 1, 5, 12][..]))
            .chain([(257, &[3][..]), (262, &[5][..])])
        {
            for &rows in row_counts {
                let mut a: Vec<f64> = (0..rows * n).map(|_| uniform()).collect();
                let weights: Vec<f64> = (0..rows)
                    .map(|k| if k == 3 { 0.0 } else { uniform() + 0.5 })
                    .collect();
                if rows > 1 {
                    a[n..2 * n].fill(0.0);
                }
                for k in (0..rows).step_by(2) {
                    // A zero block of columns (the row's pattern skips it).
                    let start = (k % n / GRAM_BLOCK) * GRAM_BLOCK;
                    a[k * n + start..k * n + (start + GRAM_BLOCK).min(n)].fill(0.0);
                    if n > 256 && k == 0 {
                        // A zero block the pattern does not record (the other rows keep
                        // theirs non-zero, so a skipped block 64 would show).
                        a[k * n + 256..k * n + 260.min(n)].fill(0.0);
                    }
                }
                let scaled: Vec<f64> = (0..rows * n).map(|e| weights[e / n] * a[e]).collect();
                let patterns: Vec<BlockPattern> = a.chunks_exact(n).map(block_pattern).collect();
                let start: Vec<f64> = (0..n * n).map(|_| uniform()).collect();
                let mut reference = start.clone();
                for k in 0..rows {
                    for i in 0..n {
                        let wi = scaled[k * n + i];
                        if wi == 0.0 {
                            continue;
                        }
                        for j in 0..=i {
                            reference[i * n + j] += wi * a[k * n + j];
                        }
                    }
                }
                let mut portable = start.clone();
                weighted_gram_add_body(&mut portable, n, &a, &scaled, &patterns);
                let mut dispatched = start.clone();
                weighted_gram_add(&mut dispatched, n, &a, &scaled, &patterns);
                for i in 0..n {
                    for j in 0..n {
                        let e = i * n + j;
                        for (path, got) in [("portable", &portable), ("dispatched", &dispatched)] {
                            assert_eq!(
                                got[e].to_bits(),
                                reference[e].to_bits(),
                                "{path}: n {n}, rows {rows}, entry ({i}, {j})"
                            );
                        }
                    }
                }
            }
        }
    }

    /// The four-row blocks give the row-by-row factor to the bit, for every remainder.
    #[test]
    fn cholesky_blocks_match_the_row_by_row_factor() {
        let mut uniform = seeded_uniform(11);
        for n in 1..=13 {
            let b: Vec<f64> = (0..n * n).map(|_| uniform()).collect();
            // A = B Bᵀ + n I, symmetric positive definite.
            let mut a = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] = (0..n).map(|k| b[i * n + k] * b[j * n + k]).sum::<f64>()
                        + if i == j { n as f64 } else { 0.0 };
                }
            }
            let mut reference = a.clone();
            for j in 0..n {
                let mut diag = reference[j * n + j];
                for k in 0..j {
                    diag -= reference[j * n + k] * reference[j * n + k];
                }
                let ljj = diag.sqrt();
                reference[j * n + j] = ljj;
                for i in j + 1..n {
                    let mut sum = reference[i * n + j];
                    for k in 0..j {
                        sum -= reference[i * n + k] * reference[j * n + k];
                    }
                    reference[i * n + j] = sum / ljj;
                }
            }
            assert!(cholesky_in_place(&mut a, n));
            for (got, want) in a.iter().zip(&reference) {
                assert_eq!(got.to_bits(), want.to_bits(), "n = {n}");
            }
        }
    }

    #[test]
    fn convexify_flips_negative_eigenvalues_only() {
        // Eigenvalues 3 (along (1,1)) and -1 (along (1,-1)): the result has eigenvalues 3, 1,
        // i.e. [[2, 1], [1, 2]].
        let h = [1.0, 2.0, 2.0, 1.0];
        let mut w = [0.0; 4];
        let c = convexify(&h, 2, 1e-8, &mut w).unwrap();
        assert!(matches!(c, Convexified::Modified(x) if (x - 2.0).abs() < 1e-12));
        for (a, b) in w.iter().zip([2.0, 1.0, 1.0, 2.0]) {
            assert!((a - b).abs() < 1e-12, "{w:?}");
        }
        // Positive semidefinite (eigenvalues 0, 2): the floor shift suffices.
        let g = [1.0, 1.0, 1.0, 1.0];
        assert_eq!(
            convexify(&g, 2, 1e-8, &mut w),
            Some(Convexified::Shift(1e-8))
        );
        assert_eq!(convexify(&[f64::NAN], 1, 1e-8, &mut w), None);
    }

    #[test]
    fn kernels() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2×3
        let mut y = [0.0; 2];
        gemv_add(&a, 2, 3, &[1.0, 0.0, -1.0], &mut y);
        assert_eq!(y, [-2.0, -2.0]);
        let mut z = [0.0; 3];
        gemv_t_add(&a, 2, 3, &[1.0, 1.0], &mut z);
        assert_eq!(z, [5.0, 7.0, 9.0]);
        assert_eq!(quadratic_form(&[2.0, 0.0, 0.0, 4.0], 2, &[1.0, 1.0]), 6.0);
    }
}
