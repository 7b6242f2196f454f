//! docs/parameters.md is generated from the parameter registry; this keeps them in step.
//! To regenerate: `ALSCAL_BLESS=1 cargo test -p alscal-model --test docs_in_step`.

#[test]
fn parameter_table_matches_the_registry() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/parameters.md");
    let expected = format!(
        "# The systematic error parameters\n\n\
         Generated from `alscal_model::params::SPECS` ([model.md](model.md) section 4, seed Tables 3 and 4).\n\
         Values in system files and outputs use these units; components of vector keys are\n\
         `key.x|y|z` (lever arms), `key.n|e|d` (GNSS bias, INS attitude), `key.roll|pitch|yaw` (boresight).\n\n{}",
        alscal_model::params::markdown_table()
    );
    if std::env::var_os("ALSCAL_BLESS").is_some() {
        std::fs::write(&path, &expected).unwrap();
    }
    let actual = std::fs::read_to_string(&path).unwrap_or_default();
    assert_eq!(
        actual, expected,
        "docs/parameters.md is stale: rerun with ALSCAL_BLESS=1"
    );
}
