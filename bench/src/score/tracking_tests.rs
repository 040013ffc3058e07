//! Hand-built tracking fixtures with expected values as fractions (TrackEval's test style).

use super::hota::hota_counts;
use super::identity::identity_counts;
use super::mot::clear_counts;
use super::report::score_tracking;
use super::*;

fn p(id: u64, x: f64) -> TrackedPoint {
    TrackedPoint::new(id, x, 0.0)
}

fn frame(gt: &[TrackedPoint], hyp: &[TrackedPoint]) -> TrackingFrame {
    TrackingFrame { gt: gt.to_vec(), hyp: hyp.to_vec() }
}

fn seq(name: &str, frames: Vec<TrackingFrame>) -> TrackingSequence {
    TrackingSequence { name: name.into(), frames }
}

fn close(a: Option<f64>, b: f64) -> bool {
    a.is_some_and(|a| (a - b).abs() < 1e-12)
}

const CFG: TrackingConfig = TrackingConfig { match_distance_m: 1.0 };

#[test]
fn perfect_run() {
    let f = frame(&[p(1, 0.0), p(2, 5.0)], &[p(10, 0.0), p(11, 5.0)]);
    let s = seq("perfect", vec![f.clone(), f.clone(), f]);
    let c = clear_counts(&s, &CFG).unwrap();
    assert_eq!((c.tp, c.fp, c.fn_, c.idsw, c.mt, c.pt, c.ml, c.frag), (6, 0, 0, 0, 2, 0, 0, 0));
    let m = c.metrics();
    assert_eq!((m.mota, m.motp_m, m.motp_sim), (Some(1.0), Some(0.0), Some(1.0)));
    assert_eq!(identity_counts(&s, &CFG).unwrap().metrics().idf1, Some(1.0));
    let h = hota_counts(&s, &CFG).unwrap().metrics();
    assert_eq!((h.hota, h.det_a, h.ass_a, h.loc_a), (Some(1.0), Some(1.0), Some(1.0), Some(1.0)));
}

/// One person at 0 for four frames, tracked 0.5 m off as id 7, then as id 8.
fn id_switch() -> TrackingSequence {
    let f = |h| frame(&[p(1, 0.0)], &[p(h, 0.5)]);
    seq("switch", vec![f(7), f(7), f(8), f(8)])
}

#[test]
fn id_switch_clear_and_identity() {
    let c = clear_counts(&id_switch(), &CFG).unwrap();
    assert_eq!((c.tp, c.fp, c.fn_, c.idsw, c.frag, c.mt), (4, 0, 0, 1, 0, 1));
    let m = c.metrics();
    assert_eq!(m.mota, Some(1.0 - 1.0 / 4.0));
    assert_eq!(m.motp_m, Some(0.5));
    assert_eq!(m.motp_sim, Some(1.0 - 0.5 / 2.0));
    let i = identity_counts(&id_switch(), &CFG).unwrap();
    assert_eq!((i.idtp, i.idfn, i.idfp), (2, 2, 2));
    assert_eq!(i.metrics().idf1, Some(2.0 / (2.0 + 0.5 * 2.0 + 0.5 * 2.0)));
}

#[test]
fn id_switch_hota() {
    let h = hota_counts(&id_switch(), &CFG).unwrap().metrics();
    // sim = 0.75: matched for the 15 alphas 0.05..=0.75, unmatched for 0.80..=0.95.
    let a = &h.per_alpha;
    assert_eq!((a[14].det_a, a[15].det_a), (Some(1.0), Some(0.0)));
    // Each id pair covers 2 of the person's 4 frames: A(c) = 2 / (4 + 2 - 2) = 1/2.
    assert_eq!(a[0].ass_a, Some(1.0 / 2.0));
    assert!(close(a[0].hota, (1.0f64 / 2.0).sqrt()));
    assert_eq!((a[15].hota, a[15].ass_a, a[15].loc_a), (Some(0.0), None, None));
    assert!(close(h.hota, 15.0 * (0.5f64).sqrt() / 19.0));
    assert!(close(h.det_a, 15.0 / 19.0));
    assert!(close(h.ass_a, 15.0 * 0.5 / 19.0));
    // TrackEval's α-mean counts LocA = 1 where there is no TP.
    assert!(close(h.loc_a, (15.0 * 0.75 + 4.0) / 19.0));
}

#[test]
fn fragmentation_and_false_positive() {
    let on = frame(&[p(1, 0.0)], &[p(7, 0.0)]);
    let gap = frame(&[p(1, 0.0)], &[p(9, 10.0)]); // a far false positive, the person missed
    let s = seq("frag", vec![on.clone(), on.clone(), gap, on.clone(), on.clone()]);
    let c = clear_counts(&s, &CFG).unwrap();
    assert_eq!((c.tp, c.fp, c.fn_, c.idsw, c.frag), (4, 1, 1, 0, 1));
    assert_eq!((c.mt, c.pt, c.ml), (0, 1, 0)); // 4/5 = 0.8 is not > 0.8
    assert_eq!(c.metrics().mota, Some((4.0 - 1.0 - 0.0) / 5.0));
    assert_eq!(identity_counts(&s, &CFG).unwrap().metrics().idf1, Some(4.0 / 5.0));
    let h = hota_counts(&s, &CFG).unwrap().metrics();
    // DetA = 4 / (4 + 1 + 1), AssA = 4 / (5 + 4 - 4) for every alpha.
    assert_eq!(h.per_alpha[18].det_a, Some(4.0 / 6.0));
    assert_eq!(h.per_alpha[18].ass_a, Some(4.0 / 5.0));
    assert!(close(h.hota, (4.0f64 / 6.0 * 4.0 / 5.0).sqrt()));
}

#[test]
fn empty_hypothesis_frame_is_not_a_fragmentation_as_in_trackeval() {
    let on = frame(&[p(1, 0.0)], &[p(7, 0.0)]);
    let none = frame(&[p(1, 0.0)], &[]);
    let c = clear_counts(&seq("q", vec![on.clone(), none, on]), &CFG).unwrap();
    assert_eq!((c.tp, c.fn_, c.frag), (2, 1, 0));
}

#[test]
fn false_positive_in_a_frame_without_ground_truth() {
    let s = seq("fp", vec![frame(&[p(1, 0.0)], &[p(7, 0.0)]), frame(&[], &[p(7, 0.0)])]);
    let c = clear_counts(&s, &CFG).unwrap();
    assert_eq!((c.tp, c.fp, c.fn_), (1, 1, 0));
    assert_eq!(c.metrics().mota, Some(0.0));
    assert_eq!(c.metrics().precision, Some(1.0 / 2.0));
}

#[test]
fn empty_and_one_sided_sequences_are_undefined_not_nan() {
    let r = score_tracking(&[seq("empty", vec![])], &CFG).unwrap();
    let s = &r.combined;
    assert_eq!(
        (s.clear.mota, s.clear.motp_m, s.identity.idf1, s.hota.hota),
        (None, None, None, None)
    );
    // Only hypotheses: no ground truth, so MOTA is undefined (TrackEval would print -FP).
    let only_hyp = seq("h", vec![frame(&[], &[p(1, 0.0), p(2, 3.0)])]);
    let m = clear_counts(&only_hyp, &CFG).unwrap().metrics();
    assert_eq!((m.mota, m.recall, m.precision), (None, None, Some(0.0)));
    // Only ground truth: everything is missed, scores are 0, not undefined.
    let only_gt = seq("g", vec![frame(&[p(1, 0.0)], &[]), frame(&[p(1, 0.0)], &[])]);
    let r = score_tracking(&[only_gt], &CFG).unwrap();
    let c = &r.combined;
    assert_eq!((c.clear.mota, c.identity.idf1, c.hota.hota), (Some(0.0), Some(0.0), Some(0.0)));
    assert_eq!((c.counts.clear.ml, c.clear.motp_m), (1, None));
    assert!(r.to_json().unwrap().contains("\"motp_m\": null"));
}

#[test]
fn sequences_combine_by_summing_counts() {
    let a = seq("a", vec![frame(&[p(1, 0.0)], &[p(1, 0.0)])]); // MOTA 1
    let b = seq("b", vec![frame(&[p(1, 0.0)], &[]); 3]); // MOTA 0
    let r = score_tracking(&[a, b], &CFG).unwrap();
    assert_eq!(r.sequences[0].clear.mota, Some(1.0));
    assert_eq!(r.sequences[1].clear.mota, Some(0.0));
    // (1 - 0 - 0) / (1 + 3), not the mean 1/2 of the per-sequence values.
    assert_eq!(r.combined.clear.mota, Some(1.0 / 4.0));
    assert_eq!(r.combined.num_gt_ids, 2);
    assert_eq!(r.combined.counts.hota.tp[0], 1);
    let csv = r.to_csv().unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4);
    assert!(lines[0].starts_with("sequence,match_distance_m,hota,"));
    assert!(lines[3].starts_with("COMBINED,1,"), "{}", lines[3]);
    assert!(lines[3].ends_with(",1,0,3,0,1,0,1,0"), "{}", lines[3]);
}

#[test]
fn match_distance_is_a_parameter() {
    let s = |d| seq("d", vec![frame(&[p(1, 0.0)], &[p(2, d)])]);
    assert_eq!(clear_counts(&s(1.0), &CFG).unwrap().tp, 1); // sim exactly 0.5
    assert_eq!(clear_counts(&s(1.2), &CFG).unwrap().tp, 0);
    let wide = TrackingConfig::with_match_distance_m(1.5);
    assert_eq!(clear_counts(&s(1.2), &wide).unwrap().tp, 1);
    assert_eq!(wide.zero_distance_m(), 3.0);
    assert!(clear_counts(&s(1.0), &TrackingConfig::with_match_distance_m(0.0)).is_err());
    assert!(wide.describe().contains("d <= 1.5 m"));
}

#[test]
fn continuity_beats_proximity_and_input_order_does_not_matter() {
    // Frame 0: hyp 7 on the person. Frame 1: hyp 8 nearer (0.1 m), hyp 7 still within (0.9 m):
    // the existing pair is kept (TrackEval's 1000 bonus), so no IDSW.
    let f0 = frame(&[p(1, 0.0)], &[p(7, 0.0)]);
    let f1 = frame(&[p(1, 0.0)], &[p(8, 0.1), p(7, 0.9)]);
    let c = clear_counts(&seq("c", vec![f0.clone(), f1.clone()]), &CFG).unwrap();
    assert_eq!((c.tp, c.fp, c.idsw), (2, 1, 0));
    assert!((c.motp_dist_sum_m - 0.9).abs() < 1e-12);
    let mut f1r = f1;
    f1r.hyp.reverse();
    assert_eq!(clear_counts(&seq("c", vec![f0, f1r]), &CFG).unwrap(), c);
}

#[test]
fn identity_is_a_maximum_weight_assignment() {
    // (A, 10) together 10 frames; then A with 11 and B with 10 once. IDTP = 10, not 1 + 1.
    let mut frames = vec![frame(&[p(1, 0.0)], &[p(10, 0.0)]); 10];
    frames.push(frame(&[p(1, 0.0), p(2, 50.0)], &[p(11, 0.0), p(10, 50.0)]));
    let i = identity_counts(&seq("w", frames), &CFG).unwrap();
    assert_eq!((i.idtp, i.idfn, i.idfp), (10, 2, 2));
}

#[test]
fn bad_input_is_an_error() {
    let dup = seq("dup", vec![frame(&[p(1, 0.0), p(1, 1.0)], &[])]);
    assert!(matches!(clear_counts(&dup, &CFG), Err(ScoreError::DuplicateId { id: 1, .. })));
    let nan = seq("nan", vec![frame(&[], &[p(1, f64::NAN)])]);
    assert!(matches!(score_tracking(&[nan], &CFG), Err(ScoreError::NonFinite { .. })));
}
