//! The workspace's regression suite (settling time, disturbance rejection, robustness) in one
//! test binary. Each module is a file that stays at `tests/<module>.rs`; run one with
//! `cargo test -p flexarm-regression --test tests <module>::`.

mod import_circles;
mod paper_plant_model;
mod proposed_beats_baseline;
mod scenes_meet_expectations;
