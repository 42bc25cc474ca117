//! Best-of timings of the cached-structure `L D L^T` (`paquad::modal::ldl`) on the PaQuad PM's
//! pencil at pose I, for a loaded machine: each kernel is run in 600 batches of 100 calls (the
//! structure: 100 of 10) and
//! the fastest batch's time per call printed (a preempted batch is only slower, so the minimum
//! estimates the idle cost where criterion's mean does not). Kernels: the structure
//! (`LdlSymbolic::new`), one factorization of `K + tau M`, the copy without zeros, one solve,
//! the block solve of 1 to 8 right-hand sides (`block1` .. `block8`) and the evaluator's product
//! with M of 1 to 8 row-interleaved vectors (`mprod1` .. `mprod8`), to choose the block size of
//! the block Lanczos ([`paquad::modal::block`]).
//!
//! Run: `cargo bench --bench ldl_min` (or `-- factor`, `-- solve`, ... for one kernel).

use paquad::mechanism::{build, Mechanism, Pose};
use paquad::modal::evaluator::Evaluator;
use paquad::modal::ldl::{amd, LdlFactor, LdlSymbolic, PermutedPencil};
use paquad::modal::ReducedSystem;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    // PAQUAD_SIMD=baseline: time the kernels' baseline copies (paquad::modal::simd).
    paquad::modal::simd::from_env_value(std::env::var_os("PAQUAD_SIMD").as_deref()).expect("PAQUAD_SIMD");
    let mut all: Vec<String> = ["symbolic", "factor", "compact", "solve"].iter().map(|s| s.to_string()).collect();
    all.extend((1..=8).map(|k| format!("block{k}")));
    all.extend((1..=8).map(|k| format!("mprod{k}")));
    all.push("copy8".to_string());
    let chosen: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let built = build(&Mechanism::default(), Pose::new(1.0, 0.0, 0.0, 0.0)).unwrap();
    let sys = ReducedSystem::new(&built.model).unwrap();
    let perm = amd(sys.k.symbolic());
    let p = PermutedPencil::new(&sys.k, &sys.m, &perm);
    let n = sys.n();
    let sym = LdlSymbolic::new(n, &p.cp, &p.ri);
    let mut f = LdlFactor::default();
    assert!(f.factor(&sym, &p.cp, &p.ri, &p.upper_end, &p.kx, &p.mx, 1.0, 1e-3));
    f.compact(&sym);
    let mut ev = Evaluator::new();
    assert_eq!(ev.reduce_stage(&built.model).unwrap(), n);
    // every solve starts from the same right-hand sides (repeated solves in place would shrink
    // them into subnormal numbers, whose arithmetic is slow): `copy8` times that copy alone
    let x0: Vec<f64> = (0..n * 8).map(|i| (i as f64).sin()).collect();
    let mut x = x0.clone();
    let mut y = vec![0.0; n * 8];
    for what in all.iter().filter(|w| chosen.is_empty() || chosen.iter().any(|c| c == *w)) {
        let (batches, reps) = if what == "symbolic" { (100, 10) } else { (600, 100) };
        let nrhs: usize = what.trim_start_matches(|c: char| c.is_alphabetic()).parse().unwrap_or(1);
        let mut best = f64::MAX;
        for _ in 0..batches {
            let t = Instant::now();
            for _ in 0..reps {
                match what.as_str() {
                    "symbolic" => {
                        black_box(LdlSymbolic::new(n, black_box(&p.cp), &p.ri));
                    }
                    "factor" => assert!(f.factor(&sym, &p.cp, &p.ri, &p.upper_end, black_box(&p.kx), &p.mx, 1.0, 1e-3)),
                    "compact" => f.compact(black_box(&sym)),
                    "solve" => {
                        x[..n].copy_from_slice(&x0[..n]);
                        f.solve_compact(black_box(&mut x[..n]))
                    }
                    "copy8" => {
                        x.copy_from_slice(&x0);
                        black_box(&mut x);
                    }
                    w if w.starts_with("block") => {
                        x[..n * nrhs].copy_from_slice(&x0[..n * nrhs]);
                        f.solve_compact_block(black_box(&mut x[..n * nrhs]), nrhs)
                    }
                    _ => {
                        ev.matvec_block_stage(black_box(&x[..n * nrhs]), &mut y[..n * nrhs], nrhs);
                        black_box(&y);
                    }
                }
            }
            best = best.min(t.elapsed().as_secs_f64() / reps as f64);
        }
        let per =
            if nrhs > 1 { format!(" ({:.2} us per right-hand side)", best * 1e6 / nrhs as f64) } else { String::new() };
        println!("{what}: best {:.2} us{per}", best * 1e6);
    }
}
