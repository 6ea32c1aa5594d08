//! The integration tests of `flexarm-plant` in one test binary (one link, one set of shared
//! helpers). Each module is a behaviour-test file that stays at `tests/<module>.rs`; run one
//! with `cargo test -p flexarm-plant --test tests <module>::`.

mod common;

mod bad_parameters_are_named;
mod beam_converges;
mod constant_torque_gives_gain;
mod determinism;
mod discrete_advance_is_bit_identical;
mod frequency_response_matches_analytic;
mod true_output_is_the_noise_free_measurement;
mod twin_agrees_with_rapier;
mod undamped_oscillation_keeps_amplitude;
