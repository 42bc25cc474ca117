//! Fault tests through the real binary: the bad-input corpus of `tests/data/bad/`, failed
//! samples, kill and resume, and determinism of every output file.

#[path = "../common/mod.rs"]
mod common;

mod bad_inputs;
mod determinism;
mod failed;
mod kill;
mod lock;
