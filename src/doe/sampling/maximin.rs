//! Maximin Latin hypercube: maximize the smallest pairwise distance.
//!
//! Objective: the Morris-Mitchell criterion phi_p = (sum_{i<j} d_ij^-p)^(1/p) with p = 15,
//! a smooth surrogate of 1 / min d_ij (Morris & Mitchell 1995). It is minimized by simulated
//! annealing over swaps of two entries in one column (which keep the LHS property); one swap
//! changes the distances of two rows only, so a proposal costs O(n) (nearest-neighbour
//! bookkeeping keeps the minimum distance current at O(n) per accepted swap). The design with the largest
//! minimum distance seen (ties: smallest phi_p) is returned, so the reported minimum distance
//! never falls below the initial one.

use rand::RngExt;

use super::{Criterion, Design};

/// Exponent p of phi_p.
pub(crate) const PHI_P: i32 = 15;

/// Minimum pairwise Euclidean distance of a point set (infinite for fewer than 2 points).
pub fn min_distance(points: &[Vec<f64>]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            best = best.min(dist2(&points[i], &points[j]));
        }
    }
    best.sqrt()
}

/// Morris-Mitchell phi_p (p = [`PHI_P`]) of a point set.
pub fn phi_p(points: &[Vec<f64>]) -> f64 {
    let mut s = 0.0;
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            s += term(dist2(&points[i], &points[j]));
        }
    }
    s.powf(1.0 / PHI_P as f64)
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// d^-p from d^2 (p = 15: d^-15 = 1 / (d2^7 sqrt(d2)), cheaper than `powf`).
fn term(d2: f64) -> f64 {
    let d2 = d2.max(1e-300);
    1.0 / (d2.powi(PHI_P / 2) * d2.sqrt())
}

/// Smallest squared distance from row i to another row, and that row.
fn row_nearest(d2: &[f64], n: usize, i: usize) -> (f64, usize) {
    let mut best = (f64::INFINITY, usize::MAX);
    for m in 0..n {
        if m != i && d2[i * n + m] < best.0 {
            best = (d2[i * n + m], m);
        }
    }
    best
}

/// Simulated annealing on phi_p starting from an LHS `points`; `iterations` swap proposals.
pub fn optimize<R: rand::Rng>(mut points: Vec<Vec<f64>>, iterations: usize, rng: &mut R) -> Design {
    let n = points.len();
    let initial = min_distance(&points);
    if n < 3 || points[0].is_empty() || iterations == 0 {
        return Design { points, criterion: Some(Criterion { name: "min_distance".into(), value: initial, initial }) };
    }
    let d = points[0].len();
    // Squared distance matrix (full, symmetric).
    let mut d2 = vec![0.0; n * n];
    let mut sum = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            let v = dist2(&points[i], &points[j]);
            d2[i * n + j] = v;
            d2[j * n + i] = v;
            sum += term(v);
        }
    }
    let mut nn: Vec<(f64, usize)> = (0..n).map(|i| row_nearest(&d2, n, i)).collect();
    let mut best_points = points.clone();
    let mut best_min = initial;
    let mut best_sum = sum;
    // Temperature relative to the current objective, decreasing geometrically.
    let t0 = 0.05_f64;
    let t1 = 1e-4_f64;
    let cool = (t1 / t0).powf(1.0 / iterations as f64);
    let mut t = t0;
    let mut new_a = vec![0.0; n];
    let mut new_b = vec![0.0; n];
    for _ in 0..iterations {
        let (k, a, b) = super::random_swap(rng, n, d);
        let (xa, xb) = (points[a][k], points[b][k]);
        let mut delta = 0.0;
        for m in 0..n {
            if m == a || m == b {
                continue;
            }
            let xm = points[m][k];
            let da = d2[a * n + m] - (xa - xm).powi(2) + (xb - xm).powi(2);
            let db = d2[b * n + m] - (xb - xm).powi(2) + (xa - xm).powi(2);
            new_a[m] = da;
            new_b[m] = db;
            delta += term(da) + term(db) - term(d2[a * n + m]) - term(d2[b * n + m]);
        }
        // The distance between a and b is unchanged by the swap.
        let accept = delta <= 0.0 || {
            let r: f64 = rng.random();
            r < (-delta / (t * sum)).exp()
        };
        if accept {
            points[a][k] = xb;
            points[b][k] = xa;
            for m in 0..n {
                if m == a || m == b {
                    continue;
                }
                d2[a * n + m] = new_a[m];
                d2[m * n + a] = new_a[m];
                d2[b * n + m] = new_b[m];
                d2[m * n + b] = new_b[m];
            }
            sum += delta;
            // Nearest-neighbour bookkeeping: rows a and b changed entirely; another row m
            // only needs a rescan when its nearest neighbour was a or b.
            nn[a] = row_nearest(&d2, n, a);
            nn[b] = row_nearest(&d2, n, b);
            for m in 0..n {
                if m == a || m == b {
                    continue;
                }
                if nn[m].1 == a || nn[m].1 == b {
                    nn[m] = row_nearest(&d2, n, m);
                } else {
                    if d2[m * n + a] < nn[m].0 {
                        nn[m] = (d2[m * n + a], a);
                    }
                    if d2[m * n + b] < nn[m].0 {
                        nn[m] = (d2[m * n + b], b);
                    }
                }
            }
            if delta < 0.0 {
                let mn = nn.iter().map(|v| v.0).fold(f64::INFINITY, f64::min).sqrt();
                if mn > best_min || (mn == best_min && sum < best_sum) {
                    best_min = mn;
                    best_sum = sum;
                    best_points.clone_from(&points);
                }
            }
        }
        t *= cool;
    }
    Design {
        criterion: Some(Criterion { name: "min_distance".into(), value: min_distance(&best_points), initial }),
        points: best_points,
    }
}
