//! The integration tests of `flexarm` in one test binary (one link, one set of shared
//! helpers). Each module is a behaviour-test file that stays at `tests/<module>.rs`; run one
//! with `cargo test -p flexarm --test tests <module>::`.
//!
//! Kept as separate binaries (see `Cargo.toml`): `cli_live`.

mod common;

mod check_corpus;
mod cli_analyze_uncertainty;
mod cli_analyze_vm_map;
mod cli_check;
mod cli_data;
mod cli_design;
mod cli_diff;
mod cli_export;
mod cli_files;
mod cli_fine_chains;
mod cli_identify;
mod cli_interrupt;
mod cli_no_hang;
mod cli_report;
mod cli_run;
mod cli_sampled_verdict;
mod cli_surface;
mod cli_sweep;
mod cli_sweep_cluster;
mod cli_tune;
mod cli_unstable_margins;
mod reliability_corpus;
