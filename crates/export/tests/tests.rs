//! The integration tests of `flexarm-export` in one test binary. Each module is a
//! behaviour-test file at `tests/<module>.rs`; run one with
//! `cargo test -p flexarm-export --test tests <module>::`. (The documents of the scenario's
//! designs, from a scene, are tested in `flexarm-scenario`'s `tests/export.rs`.)

mod plain_inputs;
