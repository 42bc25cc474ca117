//! Records files: every record survives the round trip exactly (floats bit for bit), and a
//! damaged file loses only its damaged lines.

use paquad::study::records::{decode, encode, read, Record, RecordsWriter, Status};
use proptest::prelude::*;

fn record() -> impl Strategy<Value = Record> {
    (
        0usize..1_000_000,
        "[a-z_0-9]{1,10}",
        prop::collection::vec(prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO, 0..6),
        any::<bool>(),
        prop::collection::vec(prop::num::f64::NORMAL, 0..4),
        ".{0,40}",
    )
        .prop_map(|(index, set, x, ok, y, msg)| Record {
            index,
            set,
            x,
            status: if ok { Status::Ok } else { Status::Failed },
            y: if ok { y } else { vec![] },
            error: if ok { None } else { Some(msg) },
            tracking: None,
        })
}

proptest! {
    #[test]
    fn round_trip_is_exact(r in record()) {
        let line = encode(&r);
        prop_assert!(line.ends_with('\n'));
        prop_assert_eq!(line.matches('\n').count(), 1);
        let back = decode(line.trim_end_matches('\n')).expect("valid line");
        prop_assert_eq!(back.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), r.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        prop_assert_eq!(back.y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), r.y.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        prop_assert_eq!(back, r);
    }

    #[test]
    fn any_cut_of_the_file_keeps_exactly_the_complete_lines(rs in prop::collection::vec(record(), 1..8), cut in 0.0f64..1.0) {
        let dir = crate::common::fresh(&format!("study-records-{}", rs.len()));
        let path = dir.join("records/part-0-of-1.jsonl");
        {
            let w = RecordsWriter::open(&path).unwrap();
            for r in &rs {
                w.append(r).unwrap();
            }
        }
        let bytes = std::fs::read(&path).unwrap();
        let n = (cut * bytes.len() as f64) as usize;
        std::fs::write(&path, &bytes[..n]).unwrap();
        let complete = bytes[..n].iter().filter(|&&b| b == b'\n').count();
        let rep = read(&path).unwrap();
        prop_assert_eq!(&rep.records[..], &rs[..complete]);
        prop_assert_eq!(rep.torn_tail, n > 0 && bytes[n - 1] != b'\n');
        prop_assert_eq!(rep.corrupt_lines, 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_tracked_record_round_trips_and_an_untracked_one_has_no_tracking_key() {
    use paquad::models::tracking::{PoseRecord, TrackRecord};
    let mut r = Record {
        index: 3,
        set: "train_1".into(),
        x: vec![0.5, -0.25],
        status: Status::Ok,
        y: vec![47.1, 47.9],
        error: None,
        tracking: None,
    };
    // Records of studies that track nothing are what they were before tracking existed.
    assert!(!encode(&r).contains("tracking"));
    r.tracking = Some(TrackRecord {
        poses: vec![PoseRecord { f: vec![47.1, 47.9, 88.6], order: vec![1, 0, 2], mac: vec![0.99, 0.99, 0.87] }],
    });
    let line = encode(&r);
    assert_eq!(decode(line.trim_end()).unwrap(), r);
    assert_eq!(r.tracking.unwrap().poses[0].paired(), vec![1, 0, 2]);
}

/// A records file whose lines are valid (their checks match) but do not fit the study is
/// refused by `analyze`, naming the record: a point moved off the design, an index outside
/// it, a wrong number of responses; the untouched file analyzes.
#[test]
fn records_that_do_not_fit_the_design_are_refused_naming_the_record() {
    use crate::common::{fresh, ok, paquad};
    let dir = fresh("records-misfit");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("s.toml");
    std::fs::write(
        &study,
        r#"
[study]
name = "misfit"
seed = 5
[model]
kind = "expression"
responses = { y = "1 + a + 2*b" }
[parameters]
include = ["a", "b"]
[parameters.overrides.a]
lower = 0.0
upper = 1.0
[parameters.overrides.b]
lower = 1.0
upper = 2.0
[design]
sampler = "lhs"
train_size = [12]
validation_size = [6]
[surrogate]
orders = [1]
"#,
    )
    .unwrap();
    let out = dir.join("out");
    ok(&paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let part = out.join("records/part-0-of-1.jsonl");
    let good = std::fs::read_to_string(&part).unwrap();
    let tamper = |f: &dyn Fn(&mut Record)| {
        let text: String = good
            .lines()
            .map(|l| {
                let mut r = decode(l).unwrap();
                if r.index == 3 {
                    f(&mut r);
                }
                encode(&r)
            })
            .collect();
        std::fs::write(&part, text).unwrap();
        paquad(&["analyze", out.to_str().unwrap(), "--quiet"])
    };
    let cases: [(&dyn Fn(&mut Record), &str); 3] = [
        (&|r| r.x[0] += 1e-6, "record 3 does not match the design"),
        (&|r| r.index = 1000, "record 1000 is outside the design"),
        (&|r| r.y.push(1.0), "record 3 has 2 responses, the study has 1"),
    ];
    for (f, want) in cases {
        let o = tamper(f);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{want}: {err}");
        assert!(err.contains(want) && err.contains("part-0-of-1.jsonl"), "{want}: {err}");
    }
    std::fs::write(&part, &good).unwrap();
    ok(&paquad(&["analyze", out.to_str().unwrap(), "--quiet"]));
}
