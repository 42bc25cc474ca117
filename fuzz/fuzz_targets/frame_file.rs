//! Fuzz the frame-file (JSON) reader: `parse_frame` (parsing, validation, DoF map, constraint
//! reduction) must return Ok or a `FrameJsonError`, never panic, for any text.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = paquad::io::frame_json::parse_frame(text, "fuzz.json");
});
