//! The one place that calls the GEMM crate: `dst = a * b` with arbitrary strides.
//!
//! Backed by the `gemm` crate (single thread), whose AVX-512 kernels (cargo feature `x86-v4`,
//! on by default, chosen at run time) measured fastest on these shapes; see the crate README.

thread_local! {
    static IN_GEMM: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether this thread is inside a `gemm` crate call. That crate allocates its packing buffers
/// in each call; a test's counting allocator uses this to show nothing else in a step allocates.
pub fn in_gemm() -> bool {
    IN_GEMM.with(|c| c.get())
}

/// A strided, read-only matrix view: element (i, j) is `data[i * rs + j * cs]`.
#[derive(Clone, Copy)]
pub(crate) struct View<'a> {
    pub data: &'a [f32],
    pub rs: usize,
    pub cs: usize,
}

impl<'a> View<'a> {
    /// Row-major `rows x cols` matrix.
    pub fn rows(data: &'a [f32], cols: usize) -> Self {
        View { data, rs: cols, cs: 1 }
    }
    /// The transpose of a row-major matrix with `cols` columns.
    pub fn t(data: &'a [f32], cols: usize) -> Self {
        View { data, rs: 1, cs: cols }
    }
    fn check(&self, r: usize, c: usize, what: &str) {
        if r > 0 && c > 0 {
            let last = (r - 1) * self.rs + (c - 1) * self.cs;
            assert!(last < self.data.len(), "gemm: {what} view too short");
        }
    }
}

/// `dst[m x n] = a[m x k] * b[k x n]`, element (i, j) of dst at `i * rs + j * cs` for
/// `(rs, cs) = dst_strides`.
pub(crate) fn matmul(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_strides: (usize, usize),
    a: View,
    b: View,
) {
    let (dst_rs, dst_cs) = dst_strides;
    a.check(m, k, "lhs");
    b.check(k, n, "rhs");
    if m > 0 && n > 0 {
        assert!((m - 1) * dst_rs + (n - 1) * dst_cs < dst.len(), "gemm: dst too short");
    }
    if k == 0 {
        for i in 0..m {
            for j in 0..n {
                dst[i * dst_rs + j * dst_cs] = 0.0;
            }
        }
        return;
    }
    // SAFETY: every index touched lies inside the slices, as checked above; dst does not alias
    // a or b (it is borrowed mutably).
    IN_GEMM.with(|c| c.set(true));
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            dst_cs as isize,
            dst_rs as isize,
            false,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            0.0f32,
            1.0f32,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
    IN_GEMM.with(|c| c.set(false));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_naive_with_transposes() {
        let (m, n, k) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|i| i as f32 * 0.3 - 1.0).collect();
        let bt: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.7).sin()).collect(); // [n x k]
        let mut c = vec![0.0; m * n];
        matmul(m, n, k, &mut c, (n, 1), View::rows(&a, k), View::t(&bt, k));
        for i in 0..m {
            for j in 0..n {
                let want: f32 = (0..k).map(|p| a[i * k + p] * bt[j * k + p]).sum();
                assert!((c[i * n + j] - want).abs() < 1e-5);
            }
        }
    }
}
