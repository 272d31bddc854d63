//! Fuzz target: parse + check any bytes; must never panic, and errors must be located.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match flexdyn_dsl::load_bytes("fuzz.flex", data) {
        Ok(l) => {
            let _ = l.source.render_all(&l.warnings);
        }
        Err(e) => {
            assert!(e.diagnostics.has_errors());
            let _ = e.render();
        }
    }
});
