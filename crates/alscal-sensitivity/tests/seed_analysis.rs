//! Keeps `docs/seed-analysis.md` in step with the code: the document is regenerated and compared
//! with the committed file. To update it after a deliberate change, run
//! `ALSCAL_REGENERATE=1 cargo test -p alscal-sensitivity --test seed_analysis`.

use std::path::PathBuf;

#[test]
fn committed_seed_analysis_matches_the_code() {
    let text = alscal_sensitivity::seed::seed_analysis_markdown().unwrap();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/seed-analysis.md");
    if std::env::var_os("ALSCAL_REGENERATE").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &text).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == text,
        "docs/seed-analysis.md is out of date: run ALSCAL_REGENERATE=1 cargo test -p alscal-sensitivity --test seed_analysis"
    );
    // The document says what the seed says: the 0.3° boresight dominates at 1000 m.
    assert!(text.contains("1. `boresight."), "{text}");
}
