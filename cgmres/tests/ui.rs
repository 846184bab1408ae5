//! Compile errors of `#[derive(Ocp)]`: one case per file in `tests/ui/errors`, each with the
//! expected compiler output beside it. Refresh with `TRYBUILD=overwrite`.

#[test]
fn derive_errors() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/errors/*.rs");
}
