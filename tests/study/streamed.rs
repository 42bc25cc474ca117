//! A study whose training sets span several chunks of the streamed fit (more than
//! `doe::surrogate::multi::CHUNK_ROWS` points): its outputs are bit-identical for 1 and 3
//! threads and with every array in scratch files, and the order-2 surface recovers the
//! quadratic it samples exactly.

use paquad::doe::surrogate::multi::CHUNK_ROWS;

use crate::common::{analysis_outputs, csv, num, ok, paquad, study_in};

const STUDY: &str = r#"
[study]
name = "streamed"
seed = 11
description = "Training sets of several chunks."

[model]
kind = "expression"
responses = { y = "1.5 + 2*a - 3*b + 0.5*c + 0.8*a^2 - 0.4*b^2 + 1.2*a*b - 0.7*b*c + 0.3*a*c", z = "4 - a + 2*c + a^3" }

[parameters]
include = ["a", "b", "c"]

[parameters.overrides.a]
lower = -1.0
upper = 2.0

[parameters.overrides.b]
lower = 0.5
upper = 1.5

[parameters.overrides.c]
nominal = 3.0
relative_range = 0.2

[design]
sampler = "lhs"
train_size = [9000, 9000]
validation_size = [500, 500]

[surrogate]
orders = [1, 2]
"#;

#[test]
fn a_study_of_several_chunks_is_identical_for_any_thread_count_and_exact_for_its_quadratic() {
    assert!(9000 >= 2 * CHUNK_ROWS, "the training sets must span several chunks");
    let (dir, study) = study_in("streamed-study", "streamed.toml", STUDY);
    let mut hashes = Vec::new();
    for threads in ["1", "3"] {
        let out = dir.join(format!("t{threads}"));
        ok(&paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", threads]));
        hashes.push(analysis_outputs(&out));
    }
    // Every array in scratch files (`--spill-above 0`: the design's sets, the responses):
    // the same outputs, bit for bit.
    let out = dir.join("spilled");
    ok(&paquad(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--threads",
        "2",
        "--spill-above",
        "0",
    ]));
    hashes.push(analysis_outputs(&out));
    assert!(hashes[0].iter().any(|(k, _)| k == "coefficients.csv"));
    assert_eq!(hashes[0], hashes[1], "outputs differ between 1 and 3 threads");
    assert_eq!(hashes[0], hashes[2], "outputs differ when the arrays are spilled");
    // `analyze` of the in-memory run's records with every array spilled, into another
    // directory: the same analysis files.
    let again = dir.join("reanalyzed");
    let t1 = dir.join("t1");
    ok(&paquad(&["analyze", t1.to_str().unwrap(), "--out", again.to_str().unwrap(), "--quiet", "--spill-above", "0"]));
    let (a, b) = (analysis_outputs(&t1), analysis_outputs(&again));
    for k in ["coefficients.csv", "accuracy.csv", "samples.csv", "samples.parquet", "analysis.json"] {
        assert!(a.contains_key(k) && b.contains_key(k), "{k} written by run and by analyze");
        assert_eq!(a.get(k), b.get(k), "analyze --spill-above 0: {k}");
    }
    // Coded variables: the order-2 surface of y reproduces it (the training RMSE vanishes and
    // every validation point is predicted), the linear one cannot.
    let (_, acc) = csv(&dir.join("t1/accuracy.csv"));
    let row = |resp: &str, order: &str| acc.iter().find(|r| r["response"] == resp && r["order"] == order).unwrap();
    assert_eq!(num(row("y", "2"), "n_train") as usize, 9000);
    assert!(num(row("y", "2"), "train_RMSE") < 1e-10, "{:?}", row("y", "2"));
    assert!((num(row("y", "2"), "RS") - 1.0).abs() < 1e-12);
    assert!(num(row("y", "1"), "train_RMSE") > 1e-3);
    // z has a cube: no order here is exact for it.
    assert!(num(row("z", "2"), "train_RMSE") > 1e-6);
}

/// The samples tables of a study longer than one batch of the samples writer
/// (`study::results::SAMPLES_BATCH` rows): both hold every design point once, in design order,
/// the Parquet file as many row groups as batches, the two files agree value for value, and
/// each row's y is the expression evaluated at that row's a, b, c (rows stay aligned across
/// batches).
#[test]
fn samples_tables_written_in_batches_hold_every_row_in_order() {
    use paquad::study::results::SAMPLES_BATCH;
    use polars::prelude::*;
    let n = 19000;
    assert!(n > SAMPLES_BATCH, "the study must span several batches");
    let (dir, study) = study_in("streamed-samples", "streamed.toml", STUDY);
    let out = dir.join("out");
    ok(&paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"]));
    let (_, rows) = csv(&out.join("samples.csv"));
    let file = std::fs::File::open(out.join("samples.parquet")).unwrap();
    let mut reader = ParquetReader::new(file);
    let groups = reader.get_metadata().unwrap().row_groups.len();
    assert_eq!(groups, n.div_ceil(SAMPLES_BATCH));
    let df = reader.finish().unwrap();
    assert_eq!(df.height(), n);
    assert_eq!(rows.len(), n);
    let col = |name: &str| df.column(name).unwrap().f64().unwrap().into_no_null_iter().collect::<Vec<f64>>();
    let index: Vec<u64> = df.column("index").unwrap().u64().unwrap().into_no_null_iter().collect();
    let (a, b, c, y) = (col("a"), col("b"), col("c"), col("y"));
    for i in 0..n {
        assert_eq!(index[i], i as u64);
        assert_eq!(rows[i]["index"], i.to_string());
        for (name, v) in [("a", a[i]), ("b", b[i]), ("c", c[i]), ("y", y[i])] {
            assert_eq!(num(&rows[i], name), v, "row {i}, {name}: csv vs parquet");
        }
        let (a, b, c) = (a[i], b[i], c[i]);
        let want =
            1.5 + 2.0 * a - 3.0 * b + 0.5 * c + 0.8 * a * a - 0.4 * b * b + 1.2 * a * b - 0.7 * b * c + 0.3 * a * c;
        assert!((y[i] - want).abs() <= 1e-12 * want.abs().max(1.0), "row {i}: y {} vs {want}", y[i]);
    }
}
