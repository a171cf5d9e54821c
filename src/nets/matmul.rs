//! The one strided `gemm` product behind the convolutions' f32 kernels (`conv_ops`) and
//! the ridge's f64 Gram matrices and blocked Cholesky (`ridge`), with its bounds checked.

use gemm::Parallelism;

/// A matrix view: its data and its row and column strides.
#[derive(Clone, Copy)]
pub(super) struct View<'a, T> {
    pub data: &'a [T],
    pub rs: usize,
    pub cs: usize,
}

/// A matrix view that a product writes.
pub(super) struct ViewMut<'a, T> {
    pub data: &'a mut [T],
    pub rs: usize,
    pub cs: usize,
}

impl<'a, T> View<'a, T> {
    /// `data` as an `_ × cols` row-major matrix.
    pub fn rows(data: &'a [T], cols: usize) -> Self {
        Self {
            data,
            rs: cols,
            cs: 1,
        }
    }

    /// `data`, an `_ × cols` row-major matrix, transposed.
    pub fn transposed(data: &'a [T], cols: usize) -> Self {
        Self {
            data,
            rs: 1,
            cs: cols,
        }
    }

    /// `data` as a column-major matrix of `rows` rows (nalgebra's layout).
    pub fn columns(data: &'a [T], rows: usize) -> Self {
        Self::transposed(data, rows)
    }
}

impl<'a, T> ViewMut<'a, T> {
    /// `data` as an `_ × cols` row-major matrix.
    pub fn rows(data: &'a mut [T], cols: usize) -> Self {
        Self {
            data,
            rs: cols,
            cs: 1,
        }
    }

    /// `data` as a column-major matrix of `rows` rows (nalgebra's layout).
    pub fn columns(data: &'a mut [T], rows: usize) -> Self {
        Self {
            data,
            rs: 1,
            cs: rows,
        }
    }
}

/// Whether an `r × c` matrix with strides `rs`, `cs` lies inside `len` elements.
fn fits(len: usize, (rs, cs): (usize, usize), r: usize, c: usize) -> bool {
    if r == 0 || c == 0 {
        return true;
    }
    let last = (r - 1)
        .checked_mul(rs)
        .zip((c - 1).checked_mul(cs))
        .and_then(|(a, b)| a.checked_add(b));
    last.is_some_and(|last| last < len) && rs.max(cs) <= isize::MAX as usize
}

/// Whether the `r × c` elements with strides `rs`, `cs` are all distinct: one stride steps
/// over a whole row or column of the other.
fn distinct((rs, cs): (usize, usize), r: usize, c: usize) -> bool {
    let (r1, c1) = (r.saturating_sub(1), c.saturating_sub(1));
    match (r1, c1) {
        (0, 0) => true,
        (_, 0) => rs >= 1,
        (0, _) => cs >= 1,
        _ => (cs >= 1 && rs > c1 * cs) || (rs >= 1 && cs > r1 * rs),
    }
}

/// `dst ← keep·dst + scale·lhs·rhs` for an `m × k` `lhs` and a `k × n` `rhs`; `keep`
/// `None` overwrites `dst`. `threads`: `gemm`'s own split of the product.
///
/// # Panics
/// When a view is smaller than its matrix or `dst`'s elements overlap (a caller's bug,
/// never the data's), or for a `T` that `gemm` has no kernel for.
pub(super) fn product<T: Copy + 'static>(
    (m, n, k): (usize, usize, usize),
    dst: ViewMut<'_, T>,
    keep: Option<T>,
    scale: T,
    lhs: View<'_, T>,
    rhs: View<'_, T>,
    threads: Parallelism,
) {
    assert!(
        fits(dst.data.len(), (dst.rs, dst.cs), m, n)
            && fits(lhs.data.len(), (lhs.rs, lhs.cs), m, k)
            && fits(rhs.data.len(), (rhs.rs, rhs.cs), k, n),
        "matmul: operands smaller than {m}×{k} · {k}×{n}"
    );
    assert!(
        distinct((dst.rs, dst.cs), m, n),
        "matmul: the {m}×{n} result's elements overlap (strides {}, {})",
        dst.rs,
        dst.cs
    );
    // SAFETY: the asserts keep every strided access in bounds (strides fit an isize) and
    // every result element distinct, so gemm's threads never write one element twice;
    // `dst` is a unique borrow, so it aliases neither operand.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.data.as_mut_ptr(),
            dst.cs as isize,
            dst.rs as isize,
            keep.is_some(),
            lhs.data.as_ptr(),
            lhs.cs as isize,
            lhs.rs as isize,
            rhs.data.as_ptr(),
            rhs.cs as isize,
            rhs.rs as isize,
            keep.unwrap_or(scale),
            scale,
            false,
            false,
            false,
            threads,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strided_products_match_the_definition() {
        // 2×3 · 3×2 with lhs row-major, rhs transposed storage, dst column-major.
        let a = [1.0f64, 2.0, 3.0, 4.0, 5.0, 6.0];
        let bt = [1.0f64, 0.0, -1.0, 2.0, 1.0, 0.0]; // rhsᵀ, 2×3 row-major
        let mut c = [10.0f64; 4];
        product(
            (2, 2, 3),
            ViewMut::columns(&mut c, 2),
            Some(1.0),
            2.0,
            View::rows(&a, 3),
            View::transposed(&bt, 3),
            Parallelism::None,
        );
        // a·b = [[-2, 4], [-2, 13]]; column-major 10 + 2·(a·b).
        assert_eq!(c, [6.0, 6.0, 18.0, 36.0]);
        let mut d = [7.0f32; 4];
        let (a, bt): (Vec<f32>, Vec<f32>) = (
            a.iter().map(|&v| v as f32).collect(),
            bt.iter().map(|&v| v as f32).collect(),
        );
        product(
            (2, 2, 3),
            ViewMut::rows(&mut d, 2),
            None,
            1.0,
            View::rows(&a, 3),
            View::transposed(&bt, 3),
            Parallelism::None,
        );
        assert_eq!(d, [-2.0, 4.0, -2.0, 13.0]);
    }

    #[test]
    #[should_panic(expected = "elements overlap")]
    fn overlapping_results_are_refused() {
        let mut c = [0.0f32; 8];
        product(
            (2, 4, 1),
            ViewMut::rows(&mut c, 1),
            None,
            1.0,
            View::rows(&[1.0; 2], 1),
            View::rows(&[1.0; 4], 4),
            Parallelism::None,
        );
    }

    #[test]
    #[should_panic(expected = "operands smaller")]
    fn short_operands_are_refused() {
        let mut c = [0.0f32; 3];
        product(
            (2, 2, 1),
            ViewMut::rows(&mut c, 2),
            None,
            1.0,
            View::rows(&[1.0; 2], 1),
            View::rows(&[1.0; 2], 2),
            Parallelism::None,
        );
    }
}
