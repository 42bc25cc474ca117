//! Run-time selection of the hot kernels' AVX2 and AVX-512 copies (multiversioning). The
//! default build targets baseline x86-64 (SSE2), so it runs on any x86-64 CPU; a few kernels of
//! one evaluation also have a copy compiled with `#[target_feature(enable = "avx2")]` (the same
//! `#[inline(always)]` body behind thin wrappers), taken when the CPU has AVX2, and three of
//! them an AVX-512 one ([`avx512`]).
//!
//! The copies give the same bits: the compiler vectorizes floating-point code only where that
//! keeps every operation and its order (no reassociation, and no contraction to FMA: `fma` is
//! not enabled and Rust does not fuse on its own), so a wider vector does the same IEEE
//! operations in the same order. Each multiversioned kernel has a unit test that calls both
//! copies on a random problem and compares the bits; [`use_baseline`] makes a whole process take
//! the baseline copies (the binary and the benchmarks call it for `PAQUAD_SIMD=baseline` in the
//! environment, to compare a study's outputs or a kernel's time on one machine; the library
//! reads no environment).
//!
//! The kernels, where AVX2 pays (found by `perf record` of `paquad bench`, the whole crate
//! built with `-C target-cpu=x86-64-v3` against the default build, which ran 4.5 % faster with
//! the same result bits): the Lanczos loop ([`super::lanczos`]; half of its own time was the
//! `divpd` of the basis normalization `q = w / beta`, four divisions per instruction with AVX
//! instead of two), the supernodal factorization and the block solve ([`super::ldl`]), and
//! the grouped products with M and the finiteness check of the assembled values
//! ([`super::evaluator`]). With the first four (the finiteness check came later) one
//! evaluation took 0.1605 ms against 0.1693 ms (`paquad bench --evaluations 2000 --threads
//! 1`, medians of 9 runs alternating with the binary before; `PAQUAD_SIMD=baseline` ran as
//! fast as that binary, median pair ratio 0.999). `cargo bench --bench ldl_min`, AVX2 against
//! `PAQUAD_SIMD=baseline`: factor 9.6-9.9 against 10.8 us, M product 1.00-1.04 against
//! 1.08-1.16 us, block solve of 8 right-hand sides 4.26 against 6.2-6.4 us. The single
//! compact solve gained nothing (2.36 against 2.37 us) and has no copy.
//!
//! AVX-512 (a third copy of the Lanczos loop, the factorization and the M product, taken on
//! CPUs with the Ice Lake set, [`avx512`]): the helper that built the AVX2 copies measured
//! AVX-512 copies of all of them 1.7 % faster still on this project's AMD host (median pair
//! ratio 0.983, 7 pairs) with the same bits on the paper study, mostly the Lanczos divisions;
//! the Lanczos copy alone then measured 0.980 and the factorization and M product copies 0.989
//! more (`paquad bench --evaluations 2000`, 7 alternating pairs each). It is not taken on
//! Skylake-SP and Cascade Lake (no VBMI2), whose cores lower their clock for milliseconds
//! after 512-bit floating-point work, which could make a whole evaluation slower there.
//! `PAQUAD_SIMD=avx2` stops at the AVX2 copies.

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
use std::sync::atomic::{AtomicU8, Ordering};

/// The selection: 0 not yet made, 1 baseline, 2 AVX2, 3 AVX-512 (the Ice Lake set).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
static LEVEL: AtomicU8 = AtomicU8::new(0);

/// The selected level (detected once per process, then one relaxed load).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[inline]
fn level() -> u8 {
    match LEVEL.load(Ordering::Relaxed) {
        0 => detect(),
        l => l,
    }
}

/// Whether the AVX2 (or AVX-512) copies run: the CPU has AVX2 and [`use_baseline`] was not
/// called. Always false off x86.
#[inline]
pub fn avx2() -> bool {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        level() >= 2
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    {
        false
    }
}

/// Whether the AVX-512 copies run: the CPU has the Ice Lake set of AVX-512 (F, VL, BW, DQ and
/// VBMI2) and neither [`use_baseline`] nor [`use_avx2`] was called. VBMI2 is asked for to leave
/// out Skylake-SP and Cascade Lake (AVX-512 F/VL/BW/DQ without it), whose cores lower their
/// clock for milliseconds after 512-bit floating-point work, which could make a whole
/// evaluation slower there; Ice Lake and later and AMD Zen 4 and later have VBMI2.
#[inline]
pub fn avx512() -> bool {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        level() == 3
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    {
        false
    }
}

/// Whether the CPU has the AVX-512 set of [`avx512`], whatever was chosen (for the tests that
/// compare the copies).
#[inline]
pub fn cpu_has_avx512() -> bool {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        use std::arch::is_x86_feature_detected as has;
        cpu_has_avx2()
            && has!("avx512f")
            && has!("avx512vl")
            && has!("avx512bw")
            && has!("avx512dq")
            && has!("avx512vbmi2")
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    {
        false
    }
}

/// Whether the CPU has AVX2, whatever [`use_baseline`] chose (for the tests that compare the
/// two copies).
#[inline]
pub fn cpu_has_avx2() -> bool {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    {
        false
    }
}

/// The first [`avx2`]: detect and store.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[cold]
fn detect() -> u8 {
    let l = if cpu_has_avx512() {
        3
    } else if cpu_has_avx2() {
        2
    } else {
        1
    };
    LEVEL.store(l, Ordering::Relaxed);
    l
}

/// From now on, the AVX2 copies at most (the AVX-512 ones not taken), when the CPU has AVX2.
pub fn use_avx2() {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    LEVEL.store(if cpu_has_avx2() { 2 } else { 1 }, Ordering::Relaxed);
}

/// From now on, every kernel of this process takes its baseline copy (as on a CPU without
/// AVX2): call it before the work whose bits or time are compared (the copies give the same
/// bits, so switching midway changes no result, only the speed).
pub fn use_baseline() {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    LEVEL.store(1, Ordering::Relaxed);
}

/// [`use_baseline`] when the environment variable `PAQUAD_SIMD` is `baseline`, [`use_avx2`]
/// when it is `avx2`; `auto` or unset keeps the run-time choice. Any other value is an error
/// naming it (for the binary and the benchmarks, which read their environment; the library
/// reads none).
pub fn from_env_value(value: Option<&std::ffi::OsStr>) -> Result<(), String> {
    match value.map(|v| v.to_string_lossy().to_string()) {
        None => Ok(()),
        Some(v) if v == "auto" => Ok(()),
        Some(v) if v == "baseline" => {
            use_baseline();
            Ok(())
        }
        Some(v) if v == "avx2" => {
            use_avx2();
            Ok(())
        }
        Some(v) => Err(format!("PAQUAD_SIMD={v:?}: expected `baseline`, `avx2` or `auto`")),
    }
}

/// Call `$body` (an expression, typically a call of an `#[inline(always)]` generic body) on
/// the AVX2 copy `$fast` when [`avx2`] holds, else on the baseline path: `dispatch!(fast_call,
/// base_call)`. `fast_call` must be a call of a `#[target_feature(enable = "avx2")]` function.
macro_rules! dispatch {
    (avx512: $wide:expr, avx2: $fast:expr, base: $base:expr) => {{
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        {
            if $crate::modal::simd::avx512() {
                // SAFETY: the CPU has the AVX-512 set (`avx512` checked it at run time).
                #[allow(unused_unsafe)]
                unsafe {
                    $wide
                }
            } else {
                $crate::modal::simd::dispatch!($fast, $base)
            }
        }
        #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
        {
            $base
        }
    }};
    ($fast:expr, $base:expr) => {{
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        {
            if $crate::modal::simd::avx2() {
                // SAFETY: the CPU has AVX2 (`avx2` checked it at run time).
                #[allow(unused_unsafe)]
                unsafe {
                    $fast
                }
            } else {
                $base
            }
        }
        #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
        {
            $base
        }
    }};
}
pub(crate) use dispatch;

#[cfg(test)]
mod tests {
    #[test]
    fn the_selection_is_stable() {
        let a = super::avx2();
        assert_eq!(a, super::avx2());
        if a {
            assert!(super::cpu_has_avx2());
        }
    }
}
