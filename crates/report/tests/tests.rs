//! The integration tests of `flexarm-report` in one test binary (one link, one set of shared
//! helpers). Each module is a behaviour-test file that stays at `tests/<module>.rs`; run one
//! with `cargo test -p flexarm-report --test tests <module>::`.

mod plot_svg;
mod report_figures;
