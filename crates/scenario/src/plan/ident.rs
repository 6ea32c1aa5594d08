//! `[identification]`, checked: the multisine (band, distinct lines with the dense bands
//! around the nominal drive pair and first mode inside the band, periods, amplitude) and the
//! model order (fixed, or `"auto"` up to what the excited lines determine).

use flexarm_control::PlantModel;
use flexarm_ident::{DenseBand, FitOptions, ModelOrder, MultisineSpec};

use super::checks::{positive, required};
use super::{SimPlan, budget};
use crate::scene::{FieldPath, FitModes, IdentMode, Issue, Scene};

/// Shortest excitation period (s).
pub const MIN_PERIOD_S: f64 = 10.0;

/// Fewest `[identification] periods`: the first is dropped as transient and the noise
/// estimate needs two measured periods.
pub const MIN_PERIODS: u32 = 3;

/// The highest order `[identification] modes = "auto"` tries (the search stops one order
/// after the first that reaches the noise floor, so it is only reached when none does).
pub const AUTO_MAX_MODES: usize = 4;

/// `[identification] mode = "experiment"`, checked and converted.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentPlan {
    /// The multisine (band, lines with the dense bands around the nominal motor pair and
    /// first mode, periods, peak torque, seed).
    pub excitation: MultisineSpec,
    /// Fit options (`n_modes` is the fixed order, 1 for `"auto"`; the order is [`Self::order`]).
    pub fit: FitOptions,
    /// The model order: fixed by the scene or chosen from the data.
    pub order: ModelOrder,
    /// Seed of the experiment's sensor noise.
    pub seed: u64,
}

pub(super) fn ident_plan(
    scene: &Scene,
    sim: &SimPlan,
    nominal: &PlantModel,
) -> Result<Option<IdentPlan>, Issue> {
    let id = &scene.identification;
    let p = |f: &str| FieldPath::key("identification").then(f);
    if id.mode != IdentMode::Experiment {
        return Ok(None);
    }
    let band = required(id.band_rad_s, p("band_rad_s"))?;
    if !(band[0].is_finite() && band[1].is_finite() && 0.0 < band[0] && band[0] < band[1]) {
        return Err(Issue::new(
            p("band_rad_s"),
            format!(
                "is [{}, {}]; must be [lo, hi] with 0 < lo < hi",
                band[0], band[1]
            ),
        ));
    }
    let nyquist = std::f64::consts::PI / sim.dt_s;
    if band[1] >= nyquist {
        return Err(Issue::new(
            p("band_rad_s"),
            format!(
                "upper edge {} must be below the Nyquist frequency π/dt_s = {nyquist:.1} rad/s",
                band[1]
            ),
        ));
    }
    let lines = required(id.lines, p("lines"))?;
    if lines < 1 {
        return Err(Issue::new(p("lines"), "is 0; must be ≥ 1"));
    }
    budget::at_most(
        f64::from(lines),
        f64::from(budget::MAX_LINES),
        p("lines"),
        "the number of excited lines",
    )?;
    let periods = required(id.periods, p("periods"))?;
    if periods < MIN_PERIODS {
        return Err(Issue::new(
            p("periods"),
            format!(
                "is {periods}; must be ≥ {MIN_PERIODS}: the first period is dropped as \
                 transient and the noise estimate needs two measured periods"
            ),
        ));
    }
    // The record: `periods − 1` measured periods of max(MIN_PERIOD_S, 2π/lo) each after the
    // transient ones (at least one, more for a slow pole: flexarm_ident::transient_periods).
    let period_s = (1.001 * 2.0 * std::f64::consts::PI / band[0]).max(MIN_PERIOD_S);
    let transient = flexarm_ident::transient_periods(nominal, period_s) as f64;
    let record = (f64::from(periods) - 1.0 + transient) * period_s / sim.dt_s;
    if record > budget::MAX_IDENT_SAMPLES as f64 {
        let field =
            if f64::from(periods) * MIN_PERIOD_S / sim.dt_s > budget::MAX_IDENT_SAMPLES as f64 {
                p("periods")
            } else {
                p("band_rad_s")
            };
        return Err(Issue::new(
            field,
            format!(
                "the experiment would record {record:.3e} samples ({} measured and {transient} \
                 transient periods of {period_s:.4e} s at dt_s = {}); the limit is {:.0e} \
                 (raise the band's lower edge or use fewer periods)",
                periods - 1,
                sim.dt_s,
                budget::MAX_IDENT_SAMPLES as f64
            ),
        ));
    }
    let amplitude_nm = required(id.amplitude_nm, p("amplitude_nm"))?;
    positive(amplitude_nm, p("amplitude_nm"))?;
    budget::at_most(
        amplitude_nm,
        budget::MAX_EXCITATION_NM,
        p("amplitude_nm"),
        "the excitation's peak torque (N·m)",
    )?;
    if let FitModes::Count(n_modes) = id.modes {
        budget::at_most(
            f64::from(n_modes),
            budget::MAX_FIT_MODES as f64,
            p("modes"),
            "the number of flexible modes to fit",
        )?;
    }
    let seed = id.seed.unwrap_or(sim.seed);
    let excitation = excitation_spec(
        band,
        lines as usize,
        periods,
        amplitude_nm,
        seed,
        sim,
        nominal,
    );
    // The excitation refuses what it cannot build (e.g. a band too narrow for one line):
    // found here, named with the section. Built through the process-wide cache, so the
    // run's identification reuses this very design.
    let multisine = flexarm_ident::Multisine::shared(excitation.clone()).map_err(|e| {
        Issue::new(
            FieldPath::key("identification"),
            format!("the excitation cannot be built: {e}"),
        )
    })?;
    // What the fit gets: the distinct excited harmonics of the period (log-spaced lines that
    // round to the same harmonic are one line, and so are dense lines that meet them).
    let distinct = multisine.harmonics().len();
    let order = fit_order(id.modes, lines, distinct)?;
    let n_modes = match order {
        ModelOrder::Fixed(n) => n,
        ModelOrder::Auto { .. } => 1,
    };
    Ok(Some(IdentPlan {
        excitation,
        fit: FitOptions {
            n_modes,
            // Which pole pair is the drive when the data cannot tell: the one nearest the
            // nominal drive (prior knowledge, as the dense lines; only the labels depend on it).
            drive_hint_rad_s: Some(nominal.motor.freq_rad_s),
            ..FitOptions::default()
        },
        order,
        seed,
    }))
}

/// The model order of `modes`, given the `lines` asked for and the `distinct` excited lines
/// the excitation has: each mode has four parameters, K, Td and the drive pair four more, and
/// every one needs an excited line (the fit refuses fewer), so a fixed order `n` needs
/// `4·n + 4` distinct lines and `"auto"` (whose smallest trial is 0 modes) at least 4.
fn fit_order(modes: FitModes, lines: u32, distinct: usize) -> Result<ModelOrder, Issue> {
    let p = |f: &str| FieldPath::key("identification").then(f);
    let merged = if distinct < lines as usize {
        format!(
            " ({} of them fall on a harmonic of the period another line already excites)",
            lines as usize - distinct
        )
    } else {
        String::new()
    };
    match modes {
        FitModes::Count(n_modes) => {
            let need = 4 * n_modes as usize + 4;
            if distinct < need {
                return Err(Issue::new(
                    p("modes"),
                    format!(
                        "{n_modes} mode(s) need at least {need} excited lines to be identified; \
                         lines = {lines} excite {distinct} distinct lines{merged}"
                    ),
                ));
            }
            Ok(ModelOrder::Fixed(n_modes as usize))
        }
        FitModes::Auto => {
            if distinct < 4 {
                return Err(Issue::new(
                    p("lines"),
                    format!(
                        "is {lines} with modes = \"auto\": excites {distinct} distinct line(s){merged}; \
                         at least 4 are needed (the smallest order tried, 0 modes, has 4 \
                         parameters: K, Td and the drive pair)"
                    ),
                ));
            }
            Ok(ModelOrder::Auto {
                max_modes: auto_max_modes(distinct),
            })
        }
    }
}

/// The highest order `modes = "auto"` tries: [`budget::MAX_FIT_MODES`], [`AUTO_MAX_MODES`]
/// and what `lines` distinct excited lines can identify (four parameters per mode, four more
/// for K, Td and the drive).
fn auto_max_modes(lines: usize) -> usize {
    budget::MAX_FIT_MODES
        .min(AUTO_MAX_MODES)
        .min(lines.saturating_sub(4) / 4)
}

/// The multisine of an experiment: the band, lines and periods (the leading ones dropped:
/// [`flexarm_ident::transient_periods`]), peak
/// torque and seed; the period is at least [`MIN_PERIOD_S`] and long enough for the lower
/// band edge; half of the lines are placed densely (±25 % and ±15 %) around the nominal
/// motor pair and first mode that lie inside the band, the prior knowledge an experimenter
/// has (a quarter each; a centre outside the band gets none).
fn excitation_spec(
    band: [f64; 2],
    lines: usize,
    periods: u32,
    amplitude_nm: f64,
    seed: u64,
    sim: &SimPlan,
    nominal: &PlantModel,
) -> MultisineSpec {
    let mut dense = vec![DenseBand {
        center_rad_s: nominal.motor.freq_rad_s,
        half_width_rel: 0.25,
        n_lines: lines / 4,
    }];
    if let Some(m) = nominal.modes.first() {
        dense.push(DenseBand {
            center_rad_s: 0.5 * (m.antiresonance_rad_s + m.resonance_rad_s),
            half_width_rel: 0.15,
            n_lines: lines / 4,
        });
    }
    // Only around what the band holds: a centre outside it (the drive pair below a band
    // that starts above it, a mode beyond the upper edge) gets no dense lines; its share
    // goes to the log-spaced ones.
    dense.retain(|d| d.n_lines > 0 && (band[0]..=band[1]).contains(&d.center_rad_s));
    // Slightly longer than 2π/lo so that rounding to whole samples keeps lo excited.
    let period_s = (1.001 * 2.0 * std::f64::consts::PI / band[0]).max(MIN_PERIOD_S);
    MultisineSpec {
        dt_s: sim.dt_s,
        period_s,
        band_lo_rad_s: band[0],
        band_hi_rad_s: band[1],
        n_lines: lines - dense.iter().map(|d| d.n_lines).sum::<usize>(),
        dense,
        peak_torque_nm: amplitude_nm,
        periods: periods.saturating_sub(1) as usize,
        // The slowest pole's free response decays before the measured periods start.
        transient_periods: flexarm_ident::transient_periods(nominal, period_s),
        seed,
        ..MultisineSpec::default()
    }
}
