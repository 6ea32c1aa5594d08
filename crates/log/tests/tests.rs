//! The integration tests of `flexarm-log` in one test binary. Each module is a
//! behaviour-test file at `tests/<module>.rs`; run one with
//! `cargo test -p flexarm-log --test tests <module>::`.

mod mcap_log_roundtrip;
