//! The integration tests of `flexarm-external` in one test binary. Each module is a
//! behaviour-test file at `tests/<module>.rs`; run one with
//! `cargo test -p flexarm-external --test tests <module>::`.

#[cfg(unix)]
mod pipe;
