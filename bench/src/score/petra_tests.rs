use super::*;

const KIO: ConfusionMatrix = ConfusionMatrix { tn: 4, fp: 16, fn_: 21, tp: 21 }; // Table 1
const BOOT: ConfusionMatrix = ConfusionMatrix { tn: 8, fp: 3, fn_: 21, tp: 21 }; // Table 2

/// Table 3 as printed: Sen, Spe, Pre, Acc, MCC.
const TABLE3_KIO: [f64; 5] = [0.5676, 0.1600, 0.5000, 0.4032, -0.2859];
const TABLE3_BOOT: [f64; 5] = [0.8750, 0.2759, 0.5000, 0.5472, 0.1852];

/// Equal to a 4-decimal printed value.
fn close4(x: Option<f64>, printed: f64) -> bool {
    x.is_some_and(|x| (x - printed).abs() <= 0.5e-4 + 1e-12)
}

#[test]
fn tables_1_2_give_acc_and_mcc_exactly() {
    let (k, b) = (KIO.kpis(), BOOT.kpis());
    assert_eq!(k.acc, Some(25.0 / 62.0));
    assert_eq!(b.acc, Some(29.0 / 53.0));
    assert!(close4(k.acc, 0.4032) && close4(b.acc, 0.5472));
    // MCC = (TP TN - FN FP) / sqrt((TP+FN)(TP+FP)(TN+FN)(TN+FP)).
    assert_eq!(k.mcc, Some((21.0 * 4.0 - 21.0 * 16.0) / (42.0f64 * 37.0 * 25.0 * 20.0).sqrt()));
    assert_eq!(b.mcc, Some((21.0 * 8.0 - 21.0 * 3.0) / (42.0f64 * 24.0 * 29.0 * 11.0).sqrt()));
    assert!(close4(k.mcc, -0.2859) && close4(b.mcc, 0.1852));
    assert_eq!(KIO.table(), [[4, 16], [21, 21]]);
}

#[test]
fn table_3_errata_sen_pre_swapped_and_spe_is_npv() {
    for (m, t) in [(KIO, TABLE3_KIO), (BOOT, TABLE3_BOOT)] {
        let k = m.kpis();
        // Table 3's "Sen" column is Pre = TP / (TP + FP) and its "Pre" column is Sen.
        assert!(close4(k.pre, t[0]), "{:?} vs {}", k.pre, t[0]);
        assert!(close4(k.sen, t[2]), "{:?} vs {}", k.sen, t[2]);
        // Its "Spe" column is NPV = TN / (TN + FN), not Spe = TN / (TN + FP).
        assert!(close4(k.npv, t[1]), "{:?} vs {}", k.npv, t[1]);
        assert!(!close4(k.spe, t[1]));
        // Acc and MCC are right.
        assert!(close4(k.acc, t[3]) && close4(k.mcc, t[4]));
        // Taken at face value the columns would not match.
        assert!(!close4(k.sen, t[0]) && !close4(k.pre, t[2]));
    }
    assert_eq!(KIO.kpis().sen, Some(1.0 / 2.0));
    assert_eq!(KIO.kpis().pre, Some(21.0 / 37.0));
    assert_eq!(BOOT.kpis().npv, Some(8.0 / 29.0));
}

#[test]
fn the_65_97_percent_compares_normalised_mcc() {
    let (k, b) = (KIO.kpis(), BOOT.kpis());
    let (nk, nb) = (k.mcc_normalised.unwrap(), b.mcc_normalised.unwrap());
    assert!(close4(Some(nk), 0.3571) && close4(Some(nb), 0.5926));
    // The paper's 4-digit values: (0.5926 - 0.3570) / 0.3570 = 65.99 %; exact values 65.96 %:
    // both within 0.05 percentage points of the printed +65.97 %.
    let printed: f64 = 0.6597;
    assert!(((0.5926 - 0.3570) / 0.3570 - printed).abs() < 5e-4);
    assert!(((nb - nk) / nk - printed).abs() < 5e-4);
    // Plain MCC gives +164.8 % (relative) or +0.4711 (absolute): not what the paper means.
    let (mk, mb) = (k.mcc.unwrap(), b.mcc.unwrap());
    assert!(((mb - mk) / mk.abs() - printed).abs() > 0.5);
    assert!(((mb - mk) - printed).abs() > 0.1);
    // The other quoted gains follow the same swapped columns: "Sen" +54.16 % is Pre,
    // "Spe" +72.43 % is NPV, Acc +35.71 %.
    let gain = |a: Option<f64>, b: Option<f64>| (b.unwrap() - a.unwrap()) / a.unwrap();
    assert!((gain(k.pre, b.pre) - 0.5416).abs() < 5e-4);
    assert!((gain(k.npv, b.npv) - 0.7243).abs() < 5e-4);
    assert!((gain(k.acc, b.acc) - 0.3571).abs() < 5e-4);
}

/// The corridor's 15 ground-truth points and who stood where in recordings 1-17 (REFERENCE.md).
fn corridor() -> Vec<Vec<Point2>> {
    let pts = [
        (1.30, 0.76),
        (2.10, 1.56),
        (2.90, 1.16),
        (3.70, 0.55),
        (6.53, 1.75),
        (7.73, 1.16),
        (8.93, 1.75),
        (9.73, 0.75),
        (12.15, 1.55),
        (14.16, 1.14),
        (15.36, 0.14),
        (16.56, 1.76),
        (16.96, 0.14),
        (17.76, 0.54),
        (18.16, 1.54),
    ];
    let occupied: [&[usize]; 17] = [
        &[1],
        &[1, 2],
        &[1, 2, 3],
        &[2, 3, 4],
        &[1, 2, 4],
        &[5, 6, 7],
        &[6, 7],
        &[6, 7, 8],
        &[11, 12, 13, 14],
        &[11, 12, 13, 14, 15],
        &[11, 12, 13],
        &[13, 15],
        &[14, 15],
        &[10, 11],
        &[11],
        &[6],
        &[6, 7],
    ];
    let mut recs: Vec<Vec<Point2>> = occupied
        .iter()
        .map(|ids| ids.iter().map(|&i| Point2::new(pts[i - 1].0, pts[i - 1].1)).collect())
        .collect();
    recs.extend(std::iter::repeat_n(vec![], 8)); // recordings 18-25 are empty
    recs
}

/// Detects the first `hits` people (in recording order) 0.2 m off, adds `wrong[i]` far-away
/// detections to recording i.
fn simulate(hits: usize, wrong: &[(usize, usize)]) -> Vec<PetraRecording> {
    let mut left = hits;
    corridor()
        .into_iter()
        .enumerate()
        .map(|(i, people)| {
            let mut detections = Vec::new();
            for p in &people {
                if left > 0 {
                    detections.push(Point2::new(p.x + 0.2, p.y));
                    left -= 1;
                }
            }
            let n_wrong = wrong.iter().find(|w| w.0 == i + 1).map_or(0, |w| w.1);
            detections.extend((0..n_wrong).map(|k| Point2::new(k as f64, -3.0)));
            PetraRecording { name: format!("{}", i + 1), people, detections }
        })
        .collect()
}

#[test]
fn corridor_recordings_reproduce_tables_1_and_2() {
    assert_eq!(corridor().iter().map(Vec::len).sum::<usize>(), 42);
    // Bootstrapping: 3 wrong detections in recordings with people, empty recordings clean.
    let boot = score_petra(&simulate(21, &[(1, 1), (6, 2)]), &PetraConfig::default()).unwrap();
    assert_eq!(boot.confusion, BOOT);
    // KIO: 16 wrong detections, 4 of the empty recordings (19, 20, 24, 25) not clean.
    let kio_wrong = [(19, 3), (20, 3), (24, 3), (25, 3), (2, 2), (9, 2)];
    let kio = score_petra(&simulate(21, &kio_wrong), &PetraConfig::default()).unwrap();
    assert_eq!(kio.confusion, KIO);
    let r2 = &kio.recordings[1];
    assert_eq!((r2.present, r2.detected, r2.correct, r2.not_detected, r2.wrong), (2, 4, 2, 0, 2));
    let csv = kio.recordings_csv().unwrap();
    assert!(csv.starts_with("name,present,detected,correct,not_detected,wrong\n1,1,1,1,0,0\n"));
    assert!(kio.to_markdown().contains("| no people | 4 | 16 |"));
}

#[test]
fn first_in_list_order_versus_optimal() {
    // A at 0, B at 0.25: the first detection is within 0.3 m of both, the second only of A.
    let rec = PetraRecording {
        name: "x".into(),
        people: vec![Point2::new(0.0, 0.0), Point2::new(0.25, 0.0)],
        detections: vec![Point2::new(0.1, 0.0), Point2::new(-0.1, 0.0)],
    };
    let first = PetraConfig { matching: PetraMatching::FirstInListOrder, ..Default::default() };
    let r = score_petra(std::slice::from_ref(&rec), &first).unwrap();
    assert_eq!((r.confusion.tp, r.confusion.fp, r.confusion.fn_), (1, 1, 1));
    let r = score_petra(&[rec], &PetraConfig::default()).unwrap();
    assert_eq!((r.confusion.tp, r.confusion.fp, r.confusion.fn_), (2, 0, 0));
}

#[test]
fn degenerate_inputs_are_undefined_not_nan() {
    let r = score_petra(&[], &PetraConfig::default()).unwrap();
    assert_eq!(r.confusion, ConfusionMatrix::default());
    let k = r.kpis;
    assert_eq!([k.sen, k.spe, k.pre, k.acc, k.mcc, k.npv, k.mcc_normalised], [None; 7]);
    // Only empty, clean recordings: Spe = 1, Sen undefined, MCC undefined (zero factor).
    let empty = PetraRecording { name: "e".into(), ..Default::default() };
    let k = score_petra(&[empty], &PetraConfig::default()).unwrap().kpis;
    assert_eq!((k.spe, k.sen, k.mcc, k.acc), (Some(1.0), None, None, Some(1.0)));
    assert!(r.to_markdown().contains("undefined"));
    let bad = PetraRecording {
        name: "n".into(),
        people: vec![Point2::new(f64::NAN, 0.0)],
        detections: vec![],
    };
    assert!(score_petra(&[bad], &PetraConfig::default()).is_err());
}
