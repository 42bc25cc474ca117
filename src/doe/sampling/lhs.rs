//! Plain Latin hypercube sampling (McKay, Beckman, Conover 1979).

use rand::seq::SliceRandom;
use rand::RngExt;

/// n points in (0, 1)^dim: for each dimension an independent random permutation p of 0..n and
/// x_ij = (p_i + U_ij) / n with U_ij uniform on (0, 1), so stratum [k/n, (k+1)/n) holds exactly
/// one point per dimension.
pub fn lhs<R: rand::Rng>(n: usize, dim: usize, rng: &mut R) -> Vec<Vec<f64>> {
    let mut points = vec![vec![0.0; dim]; n];
    let mut perm: Vec<usize> = (0..n).collect();
    let inv_n = 1.0 / n as f64;
    for j in 0..dim {
        perm.shuffle(rng);
        for (i, p) in points.iter_mut().enumerate() {
            let u: f64 = rng.sample(rand::distr::Open01);
            let k = perm[i];
            let mut v = (k as f64 + u) * inv_n;
            // Rounding must not push v into the next stratum (or to 1).
            while v >= 1.0 || (v * n as f64).floor() as usize > k {
                v = v.next_down();
            }
            p[j] = v;
        }
    }
    points
}
