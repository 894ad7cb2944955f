//! Run-time dispatch of element-wise kernels to AVX-512 or AVX2 versions of the same code.
//!
//! The kernels are plain loops over contiguous slices that the compiler vectorises; compiling
//! them again with wider target features only changes the vector width. Rust never contracts
//! `a * b + c` into an FMA, and `+ - * / sqrt` are exactly rounded at any width, so every
//! version gives bitwise the same results.

/// Which instruction set the kernels use on this CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// AVX-512F.
    Avx512,
    /// AVX2 (with FMA available, unused by these kernels).
    Avx2,
    /// The compile-time baseline.
    Baseline,
}

/// The best level this CPU supports (detected once).
pub fn level() -> Level {
    use std::sync::OnceLock;
    static LEVEL: OnceLock<Level> = OnceLock::new();
    *LEVEL.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Level::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Level::Avx2;
            }
        }
        Level::Baseline
    })
}

/// `multiversion!(fn name(args) body)` defines `name` dispatching to copies of `body`
/// compiled for AVX-512F, AVX2 and the baseline.
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $body:block) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn kernel($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            unsafe fn avx512($($arg: $ty),*) { kernel($($arg),*) }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            unsafe fn avx2($($arg: $ty),*) { kernel($($arg),*) }
            match $crate::nn::simd::level() {
                // SAFETY: the CPU supports the features these copies were compiled for.
                #[cfg(target_arch = "x86_64")]
                $crate::nn::simd::Level::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                $crate::nn::simd::Level::Avx2 => unsafe { avx2($($arg),*) },
                _ => kernel($($arg),*),
            }
        }
    };
}
pub(crate) use multiversion;
