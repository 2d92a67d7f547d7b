#![no_main]
// The body is hart::fuzzing's, which tests/fuzz_regressions.rs replays on stable Rust.
libfuzzer_sys::fuzz_target!(|data: &[u8]| hart::fuzzing::Target::Ply.run(data));
