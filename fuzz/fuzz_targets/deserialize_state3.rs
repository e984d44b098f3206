#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| reflex_stance_fuzz::checks::deserialize_state3(data));
