//! Runtime CPU-feature dispatch. Kernels are written once as `#[inline(always)]` generic code
//! and instantiated inside `#[target_feature]` wrappers, so the compiler vectorises them for the
//! best instruction set the CPU offers while the crate itself targets baseline x86-64.

use std::sync::OnceLock;

/// Instruction set a kernel variant is compiled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// AVX-512 (F + VL) with FMA: 32 vector registers of 16 floats.
    Avx512,
    /// AVX2 with FMA: 16 registers of 8 floats.
    Avx2,
    /// Portable code at the crate's target (SSE2 on x86-64), no fused multiply-add.
    Scalar,
}

impl Isa {
    /// The best variant this CPU runs, detected once.
    pub fn detect() -> Self {
        static ISA: OnceLock<Isa> = OnceLock::new();
        *ISA.get_or_init(|| {
            #[cfg(target_arch = "x86_64")]
            {
                if is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512vl")
                    && is_x86_feature_detected!("fma")
                {
                    return Isa::Avx512;
                }
                if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                    return Isa::Avx2;
                }
            }
            Isa::Scalar
        })
    }

    /// `self` if this CPU runs it, else the detected variant (so no caller can select an
    /// instruction set the CPU lacks).
    pub fn supported(self) -> Self {
        let best = Self::detect();
        let rank = |isa: Isa| match isa {
            Isa::Scalar => 0,
            Isa::Avx2 => 1,
            Isa::Avx512 => 2,
        };
        if rank(self) <= rank(best) { self } else { best }
    }
}

/// Emits a dispatching function `$name` that calls the generic `$generic::<FMA, WIDE>` compiled
/// for AVX-512 (`<true, true>`: 32 vector registers), AVX2 (`<true, false>`) or the baseline
/// (`<false, false>`), chosen by the `isa` argument (clamped to what the CPU supports).
macro_rules! dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) => $generic:ident) => {
        $(#[$m])*
        $vis fn $name(isa: $crate::nn::simd::Isa, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
            fn avx512($($arg: $ty),*) {
                $generic::<true, true>($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            fn avx2($($arg: $ty),*) {
                $generic::<true, false>($($arg),*)
            }
            match isa.supported() {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: `supported()` returns AVX-512 only when `detect` found it at run time.
                $crate::nn::simd::Isa::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: as above, AVX2 and FMA were detected.
                $crate::nn::simd::Isa::Avx2 => unsafe { avx2($($arg),*) },
                _ => $generic::<false, false>($($arg),*),
            }
        }
    };
}
pub(crate) use dispatch;
