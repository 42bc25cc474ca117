//! Fuzz the study-file parser and validator: `StudyConfig::parse` must return Ok or a
//! `ConfigError`, never panic, for any text; a valid study must also build its design space
//! and, for small designs, its design sets without panicking.
#![no_main]

use libfuzzer_sys::fuzz_target;
use paquad::study::config::StudyConfig;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = std::path::Path::new("fuzz.toml");
    if let Ok(cfg) = StudyConfig::parse(path, text) {
        let _ = paquad::study::design::design_space(&cfg);
        if cfg.n_points() <= 2000 {
            let _ = paquad::study::design::StudyDesign::build(&cfg);
            let _ = paquad::study::results::build_model(&cfg, &Default::default());
        }
    }
});
