//! The one place that calls the GEMM crate: `dst = a * b` with arbitrary strides.
//!
//! Backed by the `gemm` crate (single thread), whose AVX-512 kernels (cargo feature `x86-v4`,
//! on by default, chosen at run time) measured fastest on these shapes; see the crate README.

thread_local! {
    static IN_GEMM: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static RECORD: std::cell::RefCell<Option<Vec<GemmCall>>> = const { std::cell::RefCell::new(None) };
}

/// One GEMM call: `dst[m x n] = a[m x k] * b[k x n]` with the strides of each operand.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GemmCall {
    /// Rows of `dst` and `a`.
    pub m: usize,
    /// Columns of `dst` and `b`.
    pub n: usize,
    /// The inner dimension.
    pub k: usize,
    /// Row and column strides of `dst`.
    pub dst: (usize, usize),
    /// Row and column strides of `a`.
    pub a: (usize, usize),
    /// Row and column strides of `b`.
    pub b: (usize, usize),
}

impl GemmCall {
    /// Multiply-adds of the call.
    pub fn flops(&self) -> f64 {
        2.0 * (self.m * self.n * self.k) as f64
    }
}

/// Runs `f` and returns what it returned with every GEMM call it made on this thread, in order
/// (the roofline bench replays them).
pub fn record<R>(f: impl FnOnce() -> R) -> (R, Vec<GemmCall>) {
    RECORD.with(|r| *r.borrow_mut() = Some(Vec::new()));
    let out = f();
    let calls = RECORD.with(|r| r.borrow_mut().take()).unwrap_or_default();
    (out, calls)
}

/// Seconds per pass of `calls`, replayed with the same kernel on operands of their shapes and
/// strides (random values), timed over at least `min_secs`: the time the GEMMs alone take, the
/// roofline of the code that made them.
pub fn replay_seconds(calls: &[GemmCall], min_secs: f64) -> f64 {
    let len = |rows: usize, cols: usize, (rs, cs): (usize, usize)| {
        if rows == 0 || cols == 0 {
            1
        } else {
            (rows - 1) * rs + (cols - 1) * cs + 1
        }
    };
    let fill = |n: usize| -> Vec<f32> {
        (0..n).map(|i| ((i * 7919 % 1000) as f32) * 1e-3 - 0.5).collect()
    };
    let mut bufs: Vec<(Vec<f32>, Vec<f32>, Vec<f32>)> = calls
        .iter()
        .map(|c| {
            (fill(len(c.m, c.k, c.a)), fill(len(c.k, c.n, c.b)), vec![0.0; len(c.m, c.n, c.dst)])
        })
        .collect();
    let pass = |bufs: &mut [(Vec<f32>, Vec<f32>, Vec<f32>)]| {
        for (c, (a, b, d)) in calls.iter().zip(bufs.iter_mut()) {
            let va = View { data: a, rs: c.a.0, cs: c.a.1 };
            let vb = View { data: b, rs: c.b.0, cs: c.b.1 };
            matmul(c.m, c.n, c.k, d, c.dst, va, vb);
        }
    };
    for _ in 0..3 {
        pass(&mut bufs);
    }
    let t = std::time::Instant::now();
    let mut n = 0u64;
    while n == 0 || t.elapsed().as_secs_f64() < min_secs {
        pass(&mut bufs);
        n += 1;
    }
    std::hint::black_box(&bufs);
    t.elapsed().as_secs_f64() / n as f64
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
    RECORD.with(|r| {
        if let Some(v) = r.borrow_mut().as_mut() {
            v.push(GemmCall { m, n, k, dst: dst_strides, a: (a.rs, a.cs), b: (b.rs, b.cs) });
        }
    });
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
