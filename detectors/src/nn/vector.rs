//! A minimal float-vector abstraction over the x86-64 SIMD registers (and a 1-lane scalar
//! fallback), so each micro-kernel is written once and keeps its accumulators in registers.
//!
//! Every method is `#[inline(always)]` and `unsafe`: callers must only use a type inside code
//! compiled with its target features (the `#[target_feature]` wrappers emitted by
//! [`crate::nn::simd::dispatch`]) and pass pointers valid for `LANES` floats.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// A vector of `LANES` f32.
pub(crate) trait Vf: Copy {
    /// Floats per vector.
    const LANES: usize;
    /// All zeros.
    unsafe fn zero() -> Self;
    /// `x` in every lane.
    unsafe fn splat(x: f32) -> Self;
    /// Unaligned load of `LANES` floats.
    unsafe fn load(p: *const f32) -> Self;
    /// Unaligned store of `LANES` floats.
    unsafe fn store(self, p: *mut f32);
    /// Load of the first `n` floats (`1 <= n <= LANES`), zeros in the other lanes; `p` need
    /// only be valid for `n` floats. (Only `Z16` uses it in a kernel; the default goes through
    /// a buffer.)
    #[inline(always)]
    unsafe fn load_n(p: *const f32, n: usize) -> Self {
        let mut buf = [0.0f32; 16];
        assert!(n <= Self::LANES && Self::LANES <= buf.len());
        // SAFETY: the caller guarantees `p` is valid for `n` floats; `buf` holds LANES.
        unsafe {
            std::ptr::copy_nonoverlapping(p, buf.as_mut_ptr(), n);
            Self::load(buf.as_ptr())
        }
    }
    /// Store of the first `n` lanes (`1 <= n <= LANES`); nothing past `p + n` is written.
    #[inline(always)]
    unsafe fn store_n(self, p: *mut f32, n: usize) {
        let mut buf = [0.0f32; 16];
        assert!(n <= Self::LANES && Self::LANES <= buf.len());
        // SAFETY: the caller guarantees `p` is valid for `n` floats; `buf` holds LANES.
        unsafe {
            self.store(buf.as_mut_ptr());
            std::ptr::copy_nonoverlapping(buf.as_ptr(), p, n);
        }
    }
    /// `a * b + c` (fused where the instruction set has it).
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self;
    /// `a + b`.
    unsafe fn add(a: Self, b: Self) -> Self;
    /// `max(a, 0)`.
    unsafe fn relu(a: Self) -> Self;
}

/// One float (portable fallback; `a * b + c` unfused, as the baseline has no FMA).
#[derive(Clone, Copy)]
pub(crate) struct S1(f32);

impl Vf for S1 {
    const LANES: usize = 1;
    #[inline(always)]
    unsafe fn zero() -> Self {
        S1(0.0)
    }
    #[inline(always)]
    unsafe fn splat(x: f32) -> Self {
        S1(x)
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> Self {
        // SAFETY: the caller guarantees `p` is valid for one float.
        S1(unsafe { *p })
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32) {
        // SAFETY: as `load`.
        unsafe { *p = self.0 }
    }
    #[inline(always)]
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self {
        S1(a.0 * b.0 + c.0)
    }
    #[inline(always)]
    unsafe fn add(a: Self, b: Self) -> Self {
        S1(a.0 + b.0)
    }
    #[inline(always)]
    unsafe fn relu(a: Self) -> Self {
        S1(a.0.max(0.0))
    }
}

/// One float with fused multiply-add (used inside the FMA variants).
#[derive(Clone, Copy)]
pub(crate) struct F1(f32);

impl Vf for F1 {
    const LANES: usize = 1;
    #[inline(always)]
    unsafe fn zero() -> Self {
        F1(0.0)
    }
    #[inline(always)]
    unsafe fn splat(x: f32) -> Self {
        F1(x)
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> Self {
        // SAFETY: the caller guarantees `p` is valid for one float.
        F1(unsafe { *p })
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32) {
        // SAFETY: as `load`.
        unsafe { *p = self.0 }
    }
    #[inline(always)]
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self {
        F1(a.0.mul_add(b.0, c.0))
    }
    #[inline(always)]
    unsafe fn add(a: Self, b: Self) -> Self {
        F1(a.0 + b.0)
    }
    #[inline(always)]
    unsafe fn relu(a: Self) -> Self {
        F1(a.0.max(0.0))
    }
}

macro_rules! x86_vector {
    ($name:ident, $t:ty, $lanes:expr, $zero:ident, $set1:ident, $loadu:ident, $storeu:ident,
     $fmadd:ident, $add:ident, $max:ident $(, { $($masked:tt)* })?) => {
        #[cfg(target_arch = "x86_64")]
        #[derive(Clone, Copy)]
        pub(crate) struct $name($t);

        #[cfg(target_arch = "x86_64")]
        impl Vf for $name {
            const LANES: usize = $lanes;
            #[inline(always)]
            unsafe fn zero() -> Self {
                // SAFETY: the caller runs this inside code compiled with the needed features.
                $name(unsafe { $zero() })
            }
            #[inline(always)]
            unsafe fn splat(x: f32) -> Self {
                // SAFETY: as `zero`.
                $name(unsafe { $set1(x) })
            }
            #[inline(always)]
            unsafe fn load(p: *const f32) -> Self {
                // SAFETY: as `zero`; the caller guarantees `p` is valid for LANES floats.
                $name(unsafe { $loadu(p) })
            }
            #[inline(always)]
            unsafe fn store(self, p: *mut f32) {
                // SAFETY: as `load`.
                unsafe { $storeu(p, self.0) }
            }
            #[inline(always)]
            unsafe fn fma(a: Self, b: Self, c: Self) -> Self {
                // SAFETY: as `zero`.
                $name(unsafe { $fmadd(a.0, b.0, c.0) })
            }
            #[inline(always)]
            unsafe fn add(a: Self, b: Self) -> Self {
                // SAFETY: as `zero`.
                $name(unsafe { $add(a.0, b.0) })
            }
            #[inline(always)]
            unsafe fn relu(a: Self) -> Self {
                // SAFETY: as `zero`.
                $name(unsafe { $max(a.0, $zero()) })
            }
            $($($masked)*)?
        }
    };
}

#[cfg(target_arch = "x86_64")]
impl Z16 {
    /// Wraps a register computed with intrinsics.
    #[inline(always)]
    pub(crate) fn from_raw(x: __m512) -> Self {
        Z16(x)
    }
}

x86_vector!(
    Z16,
    __m512,
    16,
    _mm512_setzero_ps,
    _mm512_set1_ps,
    _mm512_loadu_ps,
    _mm512_storeu_ps,
    _mm512_fmadd_ps,
    _mm512_add_ps,
    _mm512_max_ps,
    {
        #[inline(always)]
        unsafe fn load_n(p: *const f32, n: usize) -> Self {
            debug_assert!((1..=16).contains(&n));
            // SAFETY: as `load`; masked-off lanes are neither read nor faulted on.
            Z16(unsafe { _mm512_maskz_loadu_ps(lane_mask(n), p) })
        }
        #[inline(always)]
        unsafe fn store_n(self, p: *mut f32, n: usize) {
            debug_assert!((1..=16).contains(&n));
            // SAFETY: as `store`; masked-off lanes are not written.
            unsafe { _mm512_mask_storeu_ps(p, lane_mask(n), self.0) }
        }
    }
);

/// The mask of the first `n` of 16 lanes.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn lane_mask(n: usize) -> __mmask16 {
    ((1u32 << n.min(16)) - 1) as __mmask16
}

x86_vector!(
    Y8,
    __m256,
    8,
    _mm256_setzero_ps,
    _mm256_set1_ps,
    _mm256_loadu_ps,
    _mm256_storeu_ps,
    _mm256_fmadd_ps,
    _mm256_add_ps,
    _mm256_max_ps
);
x86_vector!(
    X4,
    __m128,
    4,
    _mm_setzero_ps,
    _mm_set1_ps,
    _mm_loadu_ps,
    _mm_storeu_ps,
    _mm_fmadd_ps,
    _mm_add_ps,
    _mm_max_ps
);
