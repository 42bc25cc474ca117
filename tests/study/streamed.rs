//! A study whose training sets span several chunks of the streamed fit (more than
//! `doe::surrogate::multi::CHUNK_ROWS` points): its outputs are bit-identical for 1 and 3
//! threads, and the order-2 surface recovers the quadratic it samples exactly.

use paquad::doe::surrogate::multi::CHUNK_ROWS;

use crate::common::{csv, fresh, num, ok, output_hashes, paquad};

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
    let dir = fresh("streamed-study");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("streamed.toml");
    std::fs::write(&study, STUDY).unwrap();
    let mut hashes = Vec::new();
    for threads in ["1", "3"] {
        let out = dir.join(format!("t{threads}"));
        ok(&paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", threads]));
        hashes.push(
            output_hashes(&out)
                .into_iter()
                .filter(|(k, _)| k != "manifest.json" && !k.starts_with("records/"))
                .collect::<Vec<_>>(),
        );
    }
    assert!(hashes[0].iter().any(|(k, _)| k == "coefficients.csv"));
    assert_eq!(hashes[0], hashes[1], "outputs differ between 1 and 3 threads");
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
