//! The integration tests of `flexarm-ident` in one test binary (one link, one set of shared
//! helpers). Each module is a behaviour-test file that stays at `tests/<module>.rs`; run one
//! with `cargo test -p flexarm-ident --test tests <module>::`.

mod common;

mod bad_input_is_a_typed_error;
mod fits_continuous_responses_of_any_order;
mod identifies_any_arm;
mod identifies_arms_and_beams;
mod identifies_linear_twin;
mod identifies_measured_records;
mod identifies_noise_free_plant_exactly;
mod identifies_rapier_arm;
mod noisy_fit_reports_honest_uncertainty;
mod rapier_noise_acceptance;
