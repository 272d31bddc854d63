//! Fuzz stage, the property checked on every input: shared by the libFuzzer target
//! (fuzz/fuzz_targets/parse_check.rs) and the stable replay test (dsl/tests/fuzz_corpus.rs),
//! so that both check the same thing. Parse + check any bytes, then derive and linearise
//! what checks clean; it must never panic, and a refused input must have located errors.

/// Panics (the fuzzer's "crash") when the front end misbehaves on `data`.
pub fn check_one(data: &[u8]) {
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
            assert!(e.diagnostics.has_errors(), "refused without an error");
            let text = e.render();
            // Rendered with a location in the file (a long list may be summarised, so at
            // least one, not one per diagnostic).
            assert!(
                text.contains("--> fuzz.flex:"),
                "no location rendered:\n{text}"
            );
        }
    }
}
