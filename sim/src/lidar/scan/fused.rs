//! The first array passes with dropouts on and integer grazing exponents (the presets' case),
//! in AVX2: one scalar pass over the hits (exact range, truth), then one vector pass for each
//! beam's dropout probability, dark-range coefficient and σ, four beams at a time, with each
//! material's terms loaded from the response table and transposed in registers rather than
//! copied per beam; then the depth edges. Every operation is the generic passes'
//! ([`Lidar::surfaces`]), in the same order and precision (no FMA; clamps with the same NaN and
//! signed-zero results), so the values are the same bits (a test compares the two).

use super::{Lidar, NoiseScratch, TWO_53};
use crate::cast::CastHit;
use scanbench_types::BeamTruth;
use std::arch::x86_64::*;

impl Lidar {
    /// [`Lidar::surfaces`] for dropouts on and integer exponents (`self.integer_exponents`), in
    /// an AVX2 function.
    #[target_feature(enable = "avx2")]
    pub(super) fn surfaces_fused<const TRUTH: bool>(
        &self,
        hits: &[CastHit],
        s: &mut NoiseScratch,
        truth: &mut [BeamTruth],
    ) {
        debug_assert!(self.cfg.noise.dropout.is_some() && self.integer_exponents);
        let n = hits.len();
        let truth: &mut [BeamTruth] = if TRUTH { &mut truth[..n] } else { &mut [] };
        for (i, (r, h)) in s.range[..n].iter_mut().zip(hits).enumerate() {
            let exact = super::exact_range(h);
            if TRUTH {
                truth[i] = BeamTruth { range_m: exact as f32, hit: h.label };
            }
            *r = exact;
        }
        match self.exponent_steps {
            0 => self.dropout_terms::<0>(hits, s),
            1 => self.dropout_terms::<1>(hits, s),
            2 => self.dropout_terms::<2>(hits, s),
            3 => self.dropout_terms::<3>(hits, s),
            4 => self.dropout_terms::<4>(hits, s),
            _ => self.dropout_terms::<5>(hits, s),
        }
        self.depth_edges(s, n);
    }

    /// `p_surface`, `p_drop`, `dark` and (with range noise) `sigma` from `range` and the hits'
    /// incidences and materials, with `STEPS` squarings for the exponents.
    #[target_feature(enable = "avx2")]
    fn dropout_terms<const STEPS: u32>(&self, hits: &[CastHit], s: &mut NoiseScratch) {
        let noise = &self.cfg.noise;
        let d = noise.dropout.expect("dropouts on");
        let n = s.range.len();
        let (range, hits) = (&s.range[..n], &hits[..n]);
        let (p_surface, p_drop, sigmas) =
            (&mut s.p_surface[..n], &mut s.p_drop[..n], &mut s.sigma[..n]);
        let darks = &mut s.dark[..n];
        let inv_rmax2 = self.inv_rmax2();
        let responses = &self.responses;
        let (zero, one) = (_mm256_setzero_pd(), _mm256_set1_pd(1.0));
        let (scale, inv, two53) =
            (_mm256_set1_pd(d.scale), _mm256_set1_pd(inv_rmax2), _mm256_set1_pd(TWO_53));
        let sigma = noise.range_sigma;
        let four = n / 4 * 4;
        // The neutral response is last: ids beyond the table read it (`Lidar::response`).
        let last = responses.len() - 1;
        let ins = range[..four].chunks_exact(4).zip(hits[..four].chunks_exact(4));
        let outs = p_surface[..four].chunks_exact_mut(4).zip(p_drop[..four].chunks_exact_mut(4));
        let outs =
            outs.zip(darks[..four].chunks_exact_mut(4)).zip(sigmas[..four].chunks_exact_mut(4));
        for ((r, h), (((ps_out, pd_out), dark_out), sg_out)) in ins.zip(outs) {
            let c = _mm_set_ps(
                h[3].incidence_cos,
                h[2].incidence_cos,
                h[1].incidence_cos,
                h[0].incidence_cos,
            );
            let c = _mm256_cvtps_pd(c);
            // SAFETY (all loads and stores here): chunks of 4 f64s, unaligned.
            let r = unsafe { _mm256_loadu_pd(r.as_ptr()) };
            let surface = |j: usize| {
                let id = usize::from(h[j].material).min(last);
                // SAFETY: `id` is at most the last index of `responses`, which is never empty
                // (`Lidar::with_materials` appends the neutral response). A `Surface` is four
                // 8-byte fields, `repr(C)`: read as four f64 lanes, the exponent's bits as they
                // are.
                unsafe {
                    let sf = &responses.get_unchecked(id).surface;
                    _mm256_loadu_pd((sf as *const super::Surface).cast())
                }
            };
            let (s0, s1, s2, s3) = (surface(0), surface(1), surface(2), surface(3));
            // Transposed: base, grazing, exponent bits, dark coefficient of the four.
            let (t0, t1) = (_mm256_unpacklo_pd(s0, s1), _mm256_unpackhi_pd(s0, s1));
            let (t2, t3) = (_mm256_unpacklo_pd(s2, s3), _mm256_unpackhi_pd(s2, s3));
            let base = _mm256_permute2f128_pd::<0x20>(t0, t2);
            let grazing = _mm256_permute2f128_pd::<0x20>(t1, t3);
            let bits = _mm256_castpd_si256(_mm256_permute2f128_pd::<0x31>(t0, t2));
            let dark = _mm256_permute2f128_pd::<0x31>(t1, t3);
            // `1.0 - c.clamp(0.0, 1.0)`: max(0, c) then min(1, ·) keep a NaN and a -0.
            let x = _mm256_sub_pd(one, clamp01(zero, one, c));
            // `powi_unrolled`: the same products, 1.0 where the exponent's bit is clear.
            let (mut pw, mut sq) = (one, x);
            for bit in 0..STEPS {
                let take = _mm256_sll_epi64(bits, _mm_cvtsi32_si128(63 - bit as i32));
                pw = _mm256_mul_pd(pw, _mm256_blendv_pd(one, sq, _mm256_castsi256_pd(take)));
                sq = _mm256_mul_pd(sq, sq);
            }
            let g = _mm256_mul_pd(grazing, pw);
            let ps = _mm256_mul_pd(scale, clamp01(zero, one, _mm256_add_pd(base, g)));
            let dark_part = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(dark, r), r), inv);
            let pd = _mm256_mul_pd(_mm256_add_pd(ps, dark_part), two53);
            unsafe {
                _mm256_storeu_pd(ps_out.as_mut_ptr(), ps);
                _mm256_storeu_pd(pd_out.as_mut_ptr(), pd);
                _mm256_storeu_pd(dark_out.as_mut_ptr(), dark);
            }
            if let Some(sg) = &sigma {
                // `RangeSigma::sigma_m`: near up to the limit (a NaN range is beyond it).
                let near = _mm256_cmp_pd::<_CMP_LE_OQ>(r, _mm256_set1_pd(sg.near_limit_m));
                let far = _mm256_add_pd(
                    _mm256_set1_pd(sg.far_sigma_m),
                    _mm256_mul_pd(_mm256_set1_pd(sg.far_sigma_fraction), r),
                );
                let v = _mm256_blendv_pd(far, _mm256_set1_pd(sg.near_sigma_m), near);
                unsafe { _mm256_storeu_pd(sg_out.as_mut_ptr(), v) };
            }
        }
        // The last beams one at a time, as the generic passes do them.
        for i in four..n {
            let sf = &self.response(hits[i].material).surface;
            p_surface[i] = sf.probability::<STEPS>(d.scale, hits[i].incidence_cos as f64);
            let r = range[i];
            p_drop[i] = super::drop_threshold(p_surface[i], sf.dark, r, inv_rmax2);
            darks[i] = sf.dark;
            if let Some(sg) = &sigma {
                sigmas[i] = sg.sigma_m(r);
            }
        }
    }
}

/// `v.clamp(0.0, 1.0)` for four: `maxpd` returns its second operand when either is NaN or
/// both are zeros, as `clamp` leaves a NaN and a -0.0 as they are.
#[inline]
#[target_feature(enable = "avx2")]
fn clamp01(zero: __m256d, one: __m256d, v: __m256d) -> __m256d {
    _mm256_min_pd(one, _mm256_max_pd(zero, v))
}
