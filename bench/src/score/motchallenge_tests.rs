use super::*;

fn parse(text: &str, ids: IdRule) -> Result<Vec<MotRow>> {
    read_rows(text.as_bytes(), "in.txt", ids)
}

fn parse_err(text: &str, ids: IdRule) -> (u64, usize, String) {
    match parse(text, ids) {
        Err(ScoreError::Parse { line, column, message, .. }) => (line, column, message),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn export_import_is_lossless() {
    let rows = vec![
        MotRow { frame: 1, id: None, x_m: 1e-7, y_m: -123456.789, score: 0.1 },
        MotRow { frame: 2, id: Some(0), x_m: 0.1 + 0.2, y_m: 1e20, score: 1.0 },
        MotRow { frame: 2, id: Some(u64::MAX >> 2), x_m: -0.0, y_m: 5.0, score: 0.333_333_34 },
    ];
    let mut buf = Vec::new();
    write_rows(&mut buf, &rows).unwrap();
    let back = parse(std::str::from_utf8(&buf).unwrap(), IdRule::Optional).unwrap();
    assert_eq!(back.len(), rows.len());
    for (a, b) in back.iter().zip(&rows) {
        assert_eq!((a.frame, a.id, a.score.to_bits()), (b.frame, b.id, b.score.to_bits()));
        assert_eq!((a.x_m.to_bits(), a.y_m.to_bits()), (b.x_m.to_bits(), b.y_m.to_bits()));
    }
}

#[test]
fn comments_blank_lines_and_spaces() {
    let rows = parse("# frame,id,x,y,score\n\n 3 , 7 , 1.5 , 2 , 1 \n", IdRule::Required).unwrap();
    assert_eq!(rows, vec![MotRow { frame: 3, id: Some(7), x_m: 1.5, y_m: 2.0, score: 1.0 }]);
}

#[test]
fn errors_name_line_and_column() {
    let ok = "1,1,0,0,1\n";
    assert_eq!(parse_err(&format!("{ok}1,1,0,0\n"), IdRule::Required).0, 2);
    assert_eq!(parse_err("1,1,0,0\n", IdRule::Required).1, 0);
    let (line, col, msg) = parse_err(&format!("{ok}{ok}1.5,1,0,0,1\n"), IdRule::Required);
    assert_eq!((line, col), (3, 1), "{msg}");
    assert_eq!(parse_err("1,-1,0,0,1\n", IdRule::Required).1, 2);
    assert_eq!(parse_err("1,-2,0,0,1\n", IdRule::Optional).1, 2);
    assert_eq!(parse_err("1,x,0,0,1\n", IdRule::Optional).1, 2);
    assert_eq!(parse_err("1,1,0,NaN,1\n", IdRule::Required).1, 4);
    assert_eq!(parse_err("1,1,0,0,inf\n", IdRule::Required).1, 5);
    assert_eq!(parse_err("1,1,,0,1\n", IdRule::Required).1, 3);
    let (line, col, _) = parse_err("# c\n\n1,1,0,0,1\n1,1,0,y,1\n", IdRule::Required);
    assert_eq!((line, col), (4, 4));
}

#[test]
fn rows_to_sequence_groups_frames_and_drops_flag_zero() {
    let gt = vec![
        MotRow { frame: 5, id: Some(1), x_m: 0.0, y_m: 0.0, score: 1.0 },
        MotRow { frame: 2, id: Some(1), x_m: 1.0, y_m: 0.0, score: 1.0 },
        MotRow { frame: 2, id: Some(2), x_m: 9.0, y_m: 0.0, score: 0.0 }, // ignored
    ];
    let hyp = vec![MotRow { frame: 9, id: Some(4), x_m: 0.0, y_m: 0.0, score: 0.3 }];
    let seq = rows_to_sequence("s", &gt, &hyp).unwrap();
    assert_eq!(seq.frames.len(), 3); // frames 2, 5, 9
    assert_eq!(seq.frames[0].gt, vec![TrackedPoint::new(1, 1.0, 0.0)]);
    assert_eq!(seq.frames[2].hyp, vec![TrackedPoint::new(4, 0.0, 0.0)]);
    let dup = vec![gt[0], gt[0]];
    assert!(matches!(
        rows_to_sequence("s", &dup, &[]),
        Err(ScoreError::DuplicateId { frame: 5, .. })
    ));
    let anonymous = vec![MotRow { id: None, ..gt[0] }];
    assert!(rows_to_sequence("s", &[], &anonymous).is_err());
    // Round trip of a sequence through rows.
    let (g, h) = sequence_rows(&seq);
    let again = rows_to_sequence("s", &g, &h).unwrap();
    assert_eq!(again.frames, seq.frames);
}

#[test]
fn detections_and_tracks_to_rows() {
    let d = detection_rows(4, &[Detection { x_m: 1.0, y_m: 2.0, score: 0.5 }]);
    assert_eq!(d[0], MotRow { frame: 4, id: None, x_m: 1.0, y_m: 2.0, score: 0.5 });
    let t = Track { id: 9, x_m: 1.0, y_m: 2.0, vx_mps: 0.0, vy_mps: 0.0, score: 0.75 };
    assert_eq!(track_rows(4, &[t])[0].id, Some(9));
}
