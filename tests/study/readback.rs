//! The records read back into the compact table of the analysis (`study::records::RecordTable`)
//! in blocks of lines: a records file longer than several blocks, in any line order, with a
//! second (valid) record of a design point after its first one, gives the same analysis files
//! as the run that wrote it, byte for byte: the first record of a point wins, and nothing
//! depends on the order the samples finished in.

use paquad::study::records::{decode, encode};

use crate::common::{analysis_outputs, ok, paquad, study_in};

const STUDY: &str = r#"
[study]
name = "readback"
seed = 5
description = "Records read back in blocks, in any order."

[model]
kind = "expression"
responses = { y = "1 + a - 2*b + 0.25*a*b + 0.5*b^2", z = "2 + a^3 - b" }

[parameters]
include = ["a", "b"]

[parameters.overrides.a]
lower = -1.0
upper = 1.0

[parameters.overrides.b]
lower = 0.5
upper = 2.0

[design]
sampler = "lhs"
train_size = [3000, 3000]
validation_size = [1500, 1500]

[surrogate]
orders = [1, 2]
"#;

#[test]
fn records_in_any_order_with_duplicates_give_the_same_analysis_files() {
    let (dir, study) = study_in("readback-order", "readback.toml", STUDY);
    let a = dir.join("a");
    ok(&paquad(&["run", study.to_str().unwrap(), "--out", a.to_str().unwrap(), "--quiet", "--threads", "2"]));
    let b = dir.join("b");
    crate::common::copy_dir(&a, &b);
    let part = b.join("records/part-0-of-1.jsonl");
    let text = std::fs::read_to_string(&part).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 9000);
    assert!(lines.len() > 2 * 4096, "more than two blocks of the reader");
    // Reversed, then the odd lines before the even ones: the blocks of the reader cut through
    // the records of every set.
    lines.reverse();
    let (even, odd): (Vec<_>, Vec<_>) = lines.iter().enumerate().partition(|(k, _)| k % 2 == 0);
    let mut reordered: Vec<String> = odd.into_iter().chain(even).map(|(_, l)| format!("{l}\n")).collect();
    // A second, valid record of point 17, some blocks after its first one, with other
    // responses: it must not be used.
    let pos = reordered.iter().position(|l| decode(l.trim_end()).unwrap().index == 17).unwrap();
    let mut later = decode(reordered[pos].trim_end()).unwrap();
    later.y.iter_mut().for_each(|y| *y += 1000.0);
    reordered.insert(pos + 1 + (reordered.len() - pos - 1) / 2, encode(&later));
    std::fs::write(&part, reordered.concat()).unwrap();
    // The analysis again, from the reordered records.
    ok(&paquad(&["analyze", b.to_str().unwrap(), "--quiet"]));
    let (ha, hb) = (analysis_outputs(&a), analysis_outputs(&b));
    assert!(ha.iter().any(|(k, _)| k == "samples.parquet") && ha.iter().any(|(k, _)| k == "coefficients.csv"));
    assert_eq!(ha, hb, "outputs differ after reading the records back in another order");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["n_ok"], 9000);
    assert_eq!(m["n_missing"], 0);
    assert_eq!(m["dropped_records"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}
