//! Fuzz target: parse + check any bytes, then derive and linearise what checks clean; must
//! never panic, and errors must be located.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match flexdyn_dsl::load_bytes("fuzz.flex", data) {
        Ok(l) => {
            let _ = l.source.render_all(&l.warnings);
            // Keep each run short: the derivation is O(n²) in the coordinates.
            if l.model.dof() <= 40
                && let Ok(d) = flexdyn_dsl::derive::derive(&l.model)
            {
                let _ = d.linearize();
            }
        }
        Err(e) => {
            assert!(e.diagnostics.has_errors());
            let _ = e.render();
        }
    }
});
