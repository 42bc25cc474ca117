//! Correlation-reduced Latin hypercube: lower the pairwise correlation of the columns.
//!
//! Objective: the sum over column pairs of the squared Pearson correlation, minimized by
//! greedy-with-annealing swaps of two entries in one column (which keep the LHS property and
//! leave every column's mean and variance unchanged). A swap of rows a, b in column k changes the
//! cross products C_kl = sum_i x_ik x_il by (x_bk - x_ak)(x_al - x_bl), so a proposal costs O(d).
//! The design with the smallest maximum |correlation| seen is returned, so the reported criterion
//! never exceeds the initial one. (Iman & Conover 1982 reach the same goal by a rank
//! transformation; swaps are used here because they keep the given stratum positions.)

use rand::RngExt;

use super::{Criterion, Design};

/// Largest absolute Pearson correlation between two distinct columns (0 for one column).
pub fn max_abs_correlation(points: &[Vec<f64>]) -> f64 {
    let c = correlation_matrix(points);
    let d = c.len();
    let mut m = 0.0_f64;
    for k in 0..d {
        for l in k + 1..d {
            m = m.max(c[k][l].abs());
        }
    }
    m
}

/// Pearson correlation matrix of the columns of `points`.
pub(crate) fn correlation_matrix(points: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = points.len();
    let d = if n == 0 { 0 } else { points[0].len() };
    let mean: Vec<f64> = (0..d).map(|k| points.iter().map(|p| p[k]).sum::<f64>() / n as f64).collect();
    let mut cov = vec![vec![0.0; d]; d];
    for p in points {
        for k in 0..d {
            let a = p[k] - mean[k];
            for l in k..d {
                cov[k][l] += a * (p[l] - mean[l]);
            }
        }
    }
    let mut c = vec![vec![0.0; d]; d];
    for k in 0..d {
        for l in k..d {
            let v = cov[k][l] / (cov[k][k] * cov[l][l]).sqrt();
            c[k][l] = v;
            c[l][k] = v;
        }
    }
    c
}

/// Swap optimization of the sum of squared correlations from an LHS `points`.
pub fn optimize<R: rand::Rng>(mut points: Vec<Vec<f64>>, iterations: usize, rng: &mut R) -> Design {
    let n = points.len();
    let initial = max_abs_correlation(&points);
    let d = if n == 0 { 0 } else { points[0].len() };
    if n < 3 || d < 2 || iterations == 0 {
        return Design {
            points,
            criterion: Some(Criterion { name: "max_abs_correlation".into(), value: initial, initial }),
        };
    }
    // Center the columns (swaps keep the means) and keep the centered copy in `z`.
    let mean: Vec<f64> = (0..d).map(|k| points.iter().map(|p| p[k]).sum::<f64>() / n as f64).collect();
    let mut z: Vec<Vec<f64>> = points.iter().map(|p| p.iter().zip(&mean).map(|(x, m)| x - m).collect()).collect();
    let norm: Vec<f64> = (0..d).map(|k| z.iter().map(|r| r[k] * r[k]).sum::<f64>()).collect();
    let mut cross = vec![vec![0.0; d]; d];
    for r in &z {
        for k in 0..d {
            for l in k + 1..d {
                cross[k][l] += r[k] * r[l];
            }
        }
    }
    for k in 0..d {
        for l in k + 1..d {
            cross[l][k] = cross[k][l];
        }
    }
    let rho2 = |c: f64, k: usize, l: usize| c * c / (norm[k] * norm[l]);
    let mut obj: f64 = (0..d).flat_map(|k| (k + 1..d).map(move |l| (k, l))).map(|(k, l)| rho2(cross[k][l], k, l)).sum();
    let mut best = points.clone();
    let mut best_max = initial;
    let t0 = 0.02_f64;
    let cool = (1e-5_f64 / t0).powf(1.0 / iterations as f64);
    let mut t = t0;
    let mut dc = vec![0.0; d];
    for _ in 0..iterations {
        let (k, a, b) = super::random_swap(rng, n, d);
        let diff = z[b][k] - z[a][k];
        let mut delta = 0.0;
        for l in 0..d {
            if l == k {
                continue;
            }
            dc[l] = diff * (z[a][l] - z[b][l]);
            delta += rho2(cross[k][l] + dc[l], k, l) - rho2(cross[k][l], k, l);
        }
        let accept = delta <= 0.0 || {
            let r: f64 = rng.random();
            r < (-delta / (t * obj.max(1e-300))).exp()
        };
        if accept {
            let tmp = z[a][k];
            z[a][k] = z[b][k];
            z[b][k] = tmp;
            let tmp = points[a][k];
            points[a][k] = points[b][k];
            points[b][k] = tmp;
            for l in 0..d {
                if l != k {
                    cross[k][l] += dc[l];
                    cross[l][k] = cross[k][l];
                }
            }
            obj += delta;
            if delta < 0.0 {
                let mut mx = 0.0_f64;
                for p in 0..d {
                    for q in p + 1..d {
                        mx = mx.max(rho2(cross[p][q], p, q).sqrt());
                    }
                }
                if mx < best_max {
                    best_max = mx;
                    best.clone_from(&points);
                }
            }
        }
        t *= cool;
    }
    let points = best;
    Design {
        criterion: Some(Criterion { name: "max_abs_correlation".into(), value: max_abs_correlation(&points), initial }),
        points,
    }
}
