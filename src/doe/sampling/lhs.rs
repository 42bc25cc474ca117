//! Plain Latin hypercube sampling (McKay, Beckman, Conover 1979).

use rand::seq::SliceRandom;
use rand::RngExt;

/// n points in (0, 1)^dim: for each dimension an independent random permutation p of 0..n and
/// x_ij = (p_i + U_ij) / n with U_ij uniform on (0, 1), so stratum [k/n, (k+1)/n) holds exactly
/// one point per dimension.
pub fn lhs<R: rand::Rng>(n: usize, dim: usize, rng: &mut R) -> Vec<Vec<f64>> {
    lhs_flat(n, dim, rng).chunks(dim.max(1)).take(n).map(|p| p.to_vec()).collect()
}

/// [`lhs`] with the points laid end to end in one vector (`n * dim` values, row `i` at
/// `i * dim..(i + 1) * dim`): the same draws in the same order, so the same numbers, without
/// one allocation per point (what a study of 10^5 points keeps in memory).
pub fn lhs_flat<R: rand::Rng>(n: usize, dim: usize, rng: &mut R) -> Vec<f64> {
    let mut points = vec![0.0; n * dim];
    lhs_columns(n, dim, rng, |j, column| {
        for (i, v) in column.iter().enumerate() {
            points[i * dim + j] = *v;
        }
    });
    points
}

/// [`lhs`] one dimension at a time: `column(j, values)` receives the n values of dimension j,
/// j = 0, 1, ..., dim - 1 (the same draws in the same order as [`lhs_flat`], which is built on
/// it), so that a design of 10^6 points need not be held whole: what this holds is one
/// permutation (4 bytes per point) and one column (8 bytes per point).
pub fn lhs_columns<R: rand::Rng>(n: usize, dim: usize, rng: &mut R, mut column: impl FnMut(usize, &[f64])) {
    // u32 strata when n fits (half the memory of the permutation; the shuffle draws the same
    // indices whatever the element type).
    assert!(n < u32::MAX as usize, "a Latin hypercube of fewer than 2^32 - 1 points");
    let mut perm: Vec<u32> = (0..n as u32).collect();
    let mut values = vec![0.0; n];
    let inv_n = 1.0 / n as f64;
    for j in 0..dim {
        perm.shuffle(rng);
        for (i, out) in values.iter_mut().enumerate() {
            let u: f64 = rng.sample(rand::distr::Open01);
            let k = perm[i] as usize;
            let mut v = (k as f64 + u) * inv_n;
            // Rounding must not push v into the next stratum (or to 1).
            while v >= 1.0 || (v * n as f64).floor() as usize > k {
                v = v.next_down();
            }
            *out = v;
        }
        column(j, &values);
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};

    use super::*;

    /// The flat layout holds the same numbers as the rows, bit for bit (the stream is the same).
    #[test]
    fn flat_is_the_rows_laid_end_to_end() {
        for (n, dim, seed) in [(1, 3, 1u64), (7, 1, 2), (42, 20, 20190601), (1000, 5, 9)] {
            let mut a = crate::doe::sampling::DoeRng::seed_from_u64(seed);
            let mut b = crate::doe::sampling::DoeRng::seed_from_u64(seed);
            let flat = lhs_flat(n, dim, &mut a);
            // The row version, written out as it was before the flat one existed.
            let mut rows = vec![vec![0.0; dim]; n];
            let mut perm: Vec<usize> = (0..n).collect();
            for j in 0..dim {
                perm.shuffle(&mut b);
                for (i, p) in rows.iter_mut().enumerate() {
                    let u: f64 = b.sample(rand::distr::Open01);
                    let k = perm[i];
                    let mut v = (k as f64 + u) * (1.0 / n as f64);
                    while v >= 1.0 || (v * n as f64).floor() as usize > k {
                        v = v.next_down();
                    }
                    p[j] = v;
                }
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&flat), bits(&rows.concat()), "n={n} dim={dim}");
            assert_eq!(a.next_u64(), b.next_u64(), "the same number of draws");
        }
    }
}
