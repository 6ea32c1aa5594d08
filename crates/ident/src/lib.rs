//! # flexarm-ident
//!
//! Identification of the flexible arm `P0(s) = K/s · R0(s) · e^{-Td s}` from simulated
//! responses: excitation, experiment, non-parametric estimate, parametric fit, comparison.
//!
//! ```text
//! excitation::Multisine ──▶ experiment::run(&mut plant) ──▶ Record (u, y)
//!   ──▶ frf::estimate  (lines averaged over periods, σ per line)       ──▶ Frf
//!   ──▶ fit::fit       (delay profile + linear SK start + LM on the weighted complex
//!                       residual, exact ZOH-sampled model)              ──▶ Identified
//!   ──▶ order::fit_order (fixed or "auto" order; every mode tested: removing it must raise
//!                         χ² significantly, fit::mode_significance, else it is refused)
//!   ──▶ compare::Comparison (identified vs nominal, per parameter)
//! ```
//! The identified model is a [`flexarm_control::PlantModel`], ready for the design.
//!
//! ```
//! use flexarm_control::PlantModel;
//! use flexarm_ident::{Frf, FitOptions, Multisine, MultisineSpec, fit, Comparison};
//!
//! // The lines of a multisine, and the paper plant's sampled response at them.
//! let ms = Multisine::new(MultisineSpec { n_lines: 80, crest_iterations: 0, ..Default::default() })?;
//! let truth = PlantModel::paper();
//! let frf = Frf::from_model(&truth, &ms.freq_rad_s(), Some(ms.dt_s()))?;
//! let id = fit(&frf, &FitOptions::default())?;
//! assert!((id.model.gain - 20.0).abs() < 1e-3);
//! assert!((id.model.delay_s - 0.2).abs() < 1e-5);
//! println!("{}", Comparison::new(&id, &truth));
//! # Ok::<(), flexarm_ident::Error>(())
//! ```

pub mod compare;
pub mod data;
pub mod error;
pub mod excitation;
pub mod experiment;
pub mod fit;
pub mod frf;
pub mod lm;
pub mod model;
pub mod order;

pub use compare::{Comparison, Estimate, ParamRow, RelativeErrors, estimates};
pub use data::{
    CsvColumns, DataFrf, EstimateOptions, Estimator, MeasuredRecord, RecordIdentification,
    estimate_record, identify_record, read_csv,
};
pub use error::{Error, Result};
pub use excitation::{DenseBand, Multisine, MultisineSpec, log_chirp};
pub use experiment::{
    MAX_TRANSIENT_PERIODS, Record, TRANSIENT_DECAY, run, run_until, slowest_decay_rate_per_s,
    transient_periods,
};
pub use fit::{
    FitOptions, FitQuality, Identified, ModeSignificance, StdErrors, at_bound, canonical, fit,
    fit_continuing, mode_significance,
};
pub use frf::{Frf, FrfOptions, Snr, estimate};
pub use order::{ModelOrder, OrderRule, OrderSelection, OrderTrial, fit_order};
