//! Best-of timings of the cached-structure `L D L^T` (`paquad::modal::ldl`) on the PaQuad PM's
//! pencil at pose I, for a loaded machine: each kernel is run in 600 batches of 100 calls (the
//! structure: 100 of 10) and
//! the fastest batch's time per call printed (a preempted batch is only slower, so the minimum
//! estimates the idle cost where criterion's mean does not). Kernels: the structure
//! (`LdlSymbolic::new`), one factorization of `K + tau M`, the copy without zeros, one solve,
//! and the block solve of 8 right-hand sides.
//!
//! Run: `cargo bench --bench ldl_min` (or `-- factor`, `-- solve`, ... for one kernel).

use paquad::mechanism::{build, Mechanism, Pose};
use paquad::modal::ldl::{amd, LdlFactor, LdlSymbolic, PermutedPencil};
use paquad::modal::ReducedSystem;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let all = ["symbolic", "factor", "compact", "solve", "block8"];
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
    let mut x: Vec<f64> = (0..n * 8).map(|i| (i as f64).sin()).collect();
    for what in all.iter().filter(|w| chosen.is_empty() || chosen.iter().any(|c| c == *w)) {
        let (batches, reps) = if *what == "symbolic" { (100, 10) } else { (600, 100) };
        let mut best = f64::MAX;
        for _ in 0..batches {
            let t = Instant::now();
            for _ in 0..reps {
                match *what {
                    "symbolic" => {
                        black_box(LdlSymbolic::new(n, black_box(&p.cp), &p.ri));
                    }
                    "factor" => assert!(f.factor(&sym, &p.cp, &p.ri, &p.upper_end, black_box(&p.kx), &p.mx, 1.0, 1e-3)),
                    "compact" => f.compact(black_box(&sym)),
                    "solve" => f.solve_compact(black_box(&mut x[..n])),
                    _ => f.solve_compact_block(black_box(&mut x), 8),
                }
            }
            best = best.min(t.elapsed().as_secs_f64() / reps as f64);
        }
        println!("{what}: best {:.2} us", best * 1e6);
    }
}
