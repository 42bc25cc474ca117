//! The fast route's element blocks (`fe::beam::global_upper`, `fe::assemble::assemble_upper`)
//! against the dense eq. (12) `T^T k T` of `fe::beam::beam_matrices` and against the blocks of
//! `fe::assemble::assemble_blocks` (node frames, lumped masses and springs included).

use paquad::fe::assemble::{assemble_blocks, assemble_upper, upper_positions, Target};
use paquad::fe::beam::{beam_matrices, global_upper, local_axes, UPPER12};
use paquad::fe::{DofMap, Section};
use paquad::mechanism::{build, Mechanism, Pose};

/// A small deterministic generator (xorshift), values in [-1, 1).
struct Gen(u64);
impl Gen {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    fn v3(&mut self, s: f64) -> [f64; 3] {
        [s * self.next(), s * self.next(), s * self.next()]
    }
}

#[test]
fn upper_blocks_equal_the_dense_transformation_of_eq_12() {
    let mut g = Gen(0x9e37_79b9_7f4a_7c15);
    let (mut worst, mut differing) = (0.0f64, 0usize);
    for case in 0..200 {
        let (xi, xj) = (g.v3(1.0), g.v3(1.0));
        // axis-aligned elements too (the exact zeros of R)
        let xj = if case % 4 == 0 { [xi[0] + 0.4, xi[1], xi[2]] } else { xj };
        let v = if case % 4 == 0 { [0.0, 0.0, 1.0] } else { g.v3(1.0) };
        let sec = Section {
            name: "s".into(),
            a: 1e-3 * (1.5 + g.next()),
            iy: 1e-7 * (1.5 + g.next()),
            iz: 1e-7 * (1.5 + g.next()),
            j: 1e-7 * (1.5 + g.next()),
            ip: 2e-7 * (1.5 + g.next()),
        };
        let (e, gm, rho) = (2.1e11 * (1.0 + 0.1 * g.next()), 8e10, 7800.0 * (1.0 + 0.1 * g.next()));
        let Ok(dense) = beam_matrices(xi, xj, v, e, gm, rho, &sec) else { continue };
        let (r, len) = local_axes(xi, xj, v).unwrap();
        let (mut ku, mut mu) = ([0.0; UPPER12], [0.0; UPPER12]);
        global_upper(&r, len, e, gm, rho, &sec, &mut ku, &mut mu);
        for (full, upper) in [(&dense.k, &ku), (&dense.m, &mu)] {
            let scale = full.abs().max();
            let mut q = 0;
            for row in 0..12 {
                for col in row..12 {
                    let d = (upper[q] - full[(row, col)]).abs();
                    worst = worst.max(d / scale);
                    differing += (upper[q] != full[(row, col)]) as usize;
                    assert!(d <= 1e-15 * scale, "case {case} ({row}, {col}): {} vs {}", upper[q], full[(row, col)]);
                    q += 1;
                }
            }
        }
    }
    eprintln!(
        "global_upper vs dense T^T k T: worst {worst:.1e} of the largest entry, {differing} entries not bit-equal"
    );
}

/// The PaQuad model at a pose (node frames, springs and lumped masses) and the same model
/// rotated with frames on every node.
fn models() -> Vec<paquad::fe::FrameModel> {
    let m = build(&Mechanism::default(), Pose::new(0.9, 0.2, -0.1, 1.5)).unwrap().model;
    let (c, s) = (0.6f64, 0.8f64);
    let rotated = m.rotated([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], true);
    vec![m, rotated]
}

#[test]
fn assemble_upper_is_the_upper_triangle_of_the_assembled_blocks() {
    for model in models() {
        let map = DofMap::new(&model).unwrap();
        let (mut fa, mut fb) = (vec![0.0; map.n_dofs()], vec![0.0; map.n_dofs()]);
        let (mut k, mut m) = (Vec::new(), Vec::new());
        assemble_upper(&model, &map, &mut fa, &mut k, &mut m).unwrap();
        let (pk, pm) = upper_positions(&model, &map).unwrap();
        assert_eq!((k.len(), m.len()), (pk.len(), pm.len()));
        // the reference: the upper triangles of assemble_blocks, with their DoFs
        let (mut rk, mut rm) = (Vec::new(), Vec::new());
        assemble_blocks(&model, &map, &mut fb, &mut |t, nodes, a| {
            let nn = 6 * nodes.len();
            let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            for r in 0..nn {
                for c in r..nn {
                    let dofs = (6 * nodes[r / 6] + r % 6, 6 * nodes[c / 6] + c % 6, r == c);
                    let out = if t == Target::K { &mut rk } else { &mut rm };
                    out.push((dofs, a[c * nn + r], scale));
                }
            }
        })
        .unwrap();
        assert_eq!(fa, fb);
        for (vals, pos, reference) in [(&k, &pk, &rk), (&m, &pm, &rm)] {
            assert_eq!(vals.len(), reference.len());
            for ((v, p), (dofs, want, scale)) in vals.iter().zip(pos.iter()).zip(reference.iter()) {
                assert_eq!(p, dofs);
                assert!((v - want).abs() <= 1e-15 * scale, "{dofs:?}: {v} vs {want}");
            }
        }
    }
}
