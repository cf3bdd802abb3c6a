//! Run-time dispatch of the hot covariance kernels to AVX2 + FMA code.
//!
//! The default x86-64 target only assumes SSE2 (two doubles per instruction, separate
//! multiply and add). Most CPUs the filter runs on also have AVX2 and FMA (four doubles,
//! fused multiply-add), but the workspace is not built for them (its binaries must run on
//! any x86-64). So a [`Kernel`] is compiled twice: the portable instance
//! (`run::<false>`), and `run::<true>` inlined into a function compiled with
//! `#[target_feature(enable = "avx2,fma")]`, whose multiply-adds
//! ([`crate::sparse::mul_add`]) are fused. [`run`] takes the second only when the CPU
//! reports both features at run time (`is_x86_feature_detected!`, which caches the CPUID
//! query in an atomic). Fused multiply-adds round once instead of twice, so the two
//! instances agree to round-off (about 1e-15 relative per entry; tested), not bit for bit.
//! Other architectures always take the portable instance.
//!
//! This is the crate's only `unsafe` code: calling a `target_feature` function, which is
//! sound exactly when the CPU has the features, as checked right before the call.

/// A computation with a portable and a fused (AVX2 + FMA) instance.
pub(crate) trait Kernel {
    /// The result.
    type Output;

    /// Runs with plain (`FUSED = false`) or fused multiply-adds. Implementations are
    /// `#[inline(always)]` (and so are the loops they call), so that the fused instance is
    /// compiled inside the `target_feature` function: out of line, its `f64::mul_add`
    /// would still be correct but a library call.
    fn run<const FUSED: bool>(self) -> Self::Output;
}

/// Runs `kernel` fused, compiled for AVX2 + FMA, when the CPU has both, otherwise the
/// portable instance.
#[inline(always)]
pub(crate) fn run<K: Kernel>(kernel: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    if fused_available() {
        #[allow(unsafe_code)]
        // SAFETY: the CPU has AVX2 and FMA (checked just above), the only requirement of
        // the `target_feature` function.
        return unsafe { x86::run_fused(kernel) };
    }
    kernel.run::<false>()
}

/// True when this CPU runs AVX2 and FMA instructions (the answer is cached by the
/// standard library).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn fused_available() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// Never on other architectures (only the tests ask there: [`run`] does not).
#[cfg(all(test, not(target_arch = "x86_64")))]
#[inline(always)]
pub(crate) fn fused_available() -> bool {
    false
}

/// The instances compiled for AVX2 + FMA.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Kernel;

    /// `kernel.run::<true>()`, with the AVX2 and FMA instructions enabled.
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn run_fused<K: Kernel>(kernel: K) -> K::Output {
        kernel.run::<true>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sparse::{congruence_lower_into, congruence_lower_with, mirror_lower, Square};

    /// A symmetric positive definite matrix and a dense map, deterministic.
    fn inputs<const N: usize>() -> (Square<N>, Square<N>) {
        let a = Square::<N>::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.13 - 0.6);
        let f = Square::<N>::identity()
            + Square::<N>::from_fn(|i, j| ((i * 5 + j * 9) % 7) as f64 * 1e-3 - 3e-3);
        (a * a.transpose() + Square::<N>::identity() * 1e-4, f)
    }

    /// The dispatched congruence (fused on CPUs with AVX2 + FMA, as on the machines this
    /// was written on) and the portable loops called directly agree to round-off, and both
    /// equal the dense `F P F^T`.
    #[test]
    fn fused_and_portable_congruences_agree() {
        println!("AVX2 + FMA available: {}", fused_available());
        fn check<const N: usize>() {
            let (p, f) = inputs::<N>();
            let f_rows: [[f64; N]; N] = std::array::from_fn(|i| std::array::from_fn(|j| f[(i, j)]));
            let (mut fast, mut portable) = (Square::<N>::zeros(), Square::<N>::zeros());
            congruence_lower_into(&f_rows, &f, &p, &mut fast);
            congruence_lower_with::<N, false>(&f_rows, &f, &p, &mut portable);
            mirror_lower(&mut fast);
            mirror_lower(&mut portable);
            let dense = f * p * f.transpose();
            let scale = dense.abs().max();
            assert!((fast - portable).abs().max() <= 1e-14 * scale);
            assert!((portable - dense).abs().max() <= 1e-13 * scale);
            assert!((fast - dense).abs().max() <= 1e-13 * scale);
        }
        check::<10>();
        check::<12>();
        check::<13>();
    }

    /// The fused instance of a kernel computes fused multiply-adds (one rounding) and the
    /// portable one plain ones, whichever path [`run`] takes.
    #[test]
    fn kernel_instances_round_as_documented() {
        struct Residual(f64);
        impl Kernel for Residual {
            type Output = f64;
            #[inline(always)]
            fn run<const FUSED: bool>(self) -> f64 {
                // a * a - a * a rounded: zero when plain, the rounding error when fused.
                let square = self.0 * self.0;
                crate::sparse::mul_add::<FUSED>(-square, self.0, self.0)
            }
        }
        let a = 1.0 + f64::EPSILON * 3.0;
        assert_eq!(Residual(a).run::<false>(), 0.0);
        let fused = Residual(a).run::<true>();
        assert_ne!(fused, 0.0);
        assert!(fused.abs() < 1e-30);
        let dispatched = run(Residual(a));
        assert_eq!(dispatched, if fused_available() { fused } else { 0.0 });
    }
}
