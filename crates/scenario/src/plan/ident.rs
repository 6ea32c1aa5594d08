//! `[identification]`, checked: the multisine and the model order, planned from the modes
//! the fit will ask for (the nominal model's first `modes`, or up to [`AUTO_MAX_MODES`]).
//!
//! ```text
//! nominal modes asked ─▶ excitable? ω·(1 + ζ) ≤ 0.8·π/dt_s and ζ < 0.95 for both factors
//!   ├─ no  ─▶ left out of the order, with a note (never fitted, never designed on)
//!   └─ yes ─▶ the band's upper edge raised to cover it (1.3 × its highest factor, at most
//!             0.8·π/dt_s; only a band that reaches the first fitted mode), a note
//!             dense lines (±2ζ, 1–30 %) around its anti-resonance and resonance and the drive
//!             period ≥ 2π/(ζω) of its sharpest factor: ≥ 2 lines in every half-power band
//!             (2ζω), within the record budget (a note when the budget caps it)
//! order: fixed (the excitable ones of the first `modes`), or "auto" up to what the
//!        excitable modes and the distinct excited lines determine
//! ```

use flexarm_control::{PlantModel, PolePair};
use flexarm_ident::{DenseBand, FitOptions, ModelOrder, MultisineSpec};

use super::checks::{positive, required};
use super::{SimPlan, budget};
use crate::scene::{FieldPath, FitModes, IdentMode, Issue, Scene};

/// A factor as text: `ω …, ζ …` or `real −a, −b rad/s`.
#[must_use]
pub fn describe_pair(p: PolePair) -> String {
    match p.real_roots() {
        Some((a, b)) => format!("real {a:.1}, {b:.1} rad/s"),
        None => format!("ω {:.3} rad/s, ζ {:.4}", p.freq_rad_s, p.damping),
    }
}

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
    /// What the plan changed or left out, in words (modes above the band the sample rate
    /// allows, a raised band edge, a period capped by the record budget).
    pub notes: Vec<String>,
    /// Indices (0-based) of the nominal modes the order leaves out because they cannot be
    /// excited.
    pub left_out: Vec<usize>,
}

/// Highest frequency the planned band may reach, relative to the Nyquist frequency.
pub const MAX_BAND_NYQUIST_FRACTION: f64 = 0.8;

/// Lines the planned period puts inside each fitted factor's half-power band `2ζω`.
pub const MIN_LINES_PER_HALF_POWER_BAND: f64 = 2.0;

/// The modes the fit may ask for, split by whether a multisine at `dt_s` can excite them.
struct Asked {
    /// Nominal modes the fit asks for and the experiment can excite (a prefix of the model).
    fitted: Vec<flexarm_control::FlexMode>,
    /// Nominal indices of the asked modes it cannot excite.
    left_out: Vec<usize>,
    notes: Vec<String>,
}

/// Whether `(ω, ζ)` can be excited and fitted below `cap` rad/s: its half-power band lies
/// below the cap and it is resonant enough for the fit's damping range.
fn excitable(p: flexarm_control::PolePair, cap: f64) -> bool {
    p.damping < flexarm_ident::fit::DAMPING_AT_UPPER_BOUND
        && p.freq_rad_s * (1.0 + p.damping) <= cap
}

fn asked_modes(nominal: &PlantModel, count: usize, fixed: bool, cap: f64, dt_s: f64) -> Asked {
    let mut fitted = Vec::new();
    let mut left_out = Vec::new();
    let mut notes = Vec::new();
    for (k, m) in nominal.modes.iter().enumerate().take(count) {
        // Once one mode is left out, the ones above it are too (the fit's modes are the
        // lowest ones of the arm).
        if left_out.is_empty() && excitable(m.antiresonance(), cap) && excitable(m.resonance(), cap)
        {
            fitted.push(*m);
        } else {
            left_out.push(k);
            notes.push(format!(
                "mode {} (zeros {}, poles {}) cannot be excited at dt_s = {dt_s}: its \
                 half-power band is above {:.1} rad/s ({MAX_BAND_NYQUIST_FRACTION} of the \
                 Nyquist frequency) or it is too damped (ζ ≥ {}) to be fitted; it is left \
                 out of the order, never fitted, and the design does not model it",
                k + 1,
                describe_pair(m.antiresonance()),
                describe_pair(m.resonance()),
                cap,
                flexarm_ident::fit::DAMPING_AT_UPPER_BOUND
            ));
        }
    }
    if fixed && count > nominal.modes.len() {
        notes.push(format!(
            "modes = {count} asks for more modes than the arm's model has ({}): the order is \
             at most {}",
            nominal.modes.len(),
            nominal.modes.len()
        ));
    }
    Asked {
        fitted,
        left_out,
        notes,
    }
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
    let cap = MAX_BAND_NYQUIST_FRACTION * nyquist;
    let count = match id.modes {
        FitModes::Count(n) => n as usize,
        FitModes::Auto => AUTO_MAX_MODES.min(budget::MAX_FIT_MODES),
    };
    let fixed = matches!(id.modes, FitModes::Count(_));
    let asked = asked_modes(nominal, count, fixed, cap, sim.dt_s);
    let (excitation, mut notes) = excitation_spec(
        band,
        lines as usize,
        periods,
        amplitude_nm,
        seed,
        sim,
        nominal,
        &asked.fitted,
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
    let modes = match id.modes {
        FitModes::Count(n) => FitModes::Count(n.min(asked.fitted.len() as u32)),
        FitModes::Auto => FitModes::Auto,
    };
    let order = match fit_order(modes, lines, distinct)? {
        ModelOrder::Auto { max_modes } => ModelOrder::Auto {
            max_modes: max_modes.min(asked.fitted.len()),
        },
        fixed => fixed,
    };
    let n_modes = match order {
        ModelOrder::Fixed(n) => n,
        ModelOrder::Auto { .. } => 1,
    };
    let mut all_notes = asked.notes;
    all_notes.append(&mut notes);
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
        notes: all_notes,
        left_out: asked.left_out,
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

/// The multisine of an experiment, and notes on what the plan changed: the band (its upper
/// edge raised to 1.3 × the highest fitted factor, at most [`MAX_BAND_NYQUIST_FRACTION`] of
/// the Nyquist frequency), lines and periods (the leading ones dropped:
/// [`flexarm_ident::transient_periods`]), peak torque and seed. The period is at least
/// [`MIN_PERIOD_S`], long enough for the lower band edge, and long enough for
/// [`MIN_LINES_PER_HALF_POWER_BAND`] lines inside the half-power band `2ζω` of every fitted
/// factor (capped by the record budget, with a note). Half of the lines are placed densely
/// (±2ζ, clamped to 1–30 %; an equal share each) around the nominal drive pair and each
/// fitted mode's anti-resonance and resonance inside the band: the prior knowledge an
/// experimenter has.
#[allow(clippy::too_many_arguments)]
fn excitation_spec(
    band: [f64; 2],
    lines: usize,
    periods: u32,
    amplitude_nm: f64,
    seed: u64,
    sim: &SimPlan,
    nominal: &PlantModel,
    fitted: &[flexarm_control::FlexMode],
) -> (MultisineSpec, Vec<String>) {
    let mut notes = Vec::new();
    let nyquist = std::f64::consts::PI / sim.dt_s;
    let cap = MAX_BAND_NYQUIST_FRACTION * nyquist;
    let top = fitted
        .iter()
        .map(|m| m.antiresonance_rad_s.max(m.resonance_rad_s))
        .fold(0.0, f64::max);
    let mut hi = band[1];
    // Raised only for a band that reaches the modes (a band the user stops below every
    // fitted mode is kept: the fit then cannot place them and says so).
    let lowest = fitted
        .iter()
        .map(|m| m.antiresonance_rad_s)
        .fold(f64::INFINITY, f64::min);
    if 1.3 * top > hi && hi < cap && hi >= lowest {
        hi = (1.3 * top).min(cap);
        notes.push(format!(
            "band_rad_s's upper edge is raised from {} to {hi:.1} rad/s to cover mode {} \
             (resonance {:.1} rad/s)",
            band[1],
            fitted.len(),
            top
        ));
    }
    let mut factors = vec![nominal.motor];
    for m in fitted {
        factors.push(m.antiresonance());
        factors.push(m.resonance());
    }
    factors.retain(|f| (band[0]..=hi).contains(&f.freq_rad_s));
    let per = lines / 2 / factors.len().max(1);
    let dense: Vec<DenseBand> = factors
        .iter()
        .filter(|_| per > 0)
        .map(|f| DenseBand {
            center_rad_s: f.freq_rad_s,
            half_width_rel: (2.0 * f.damping).clamp(0.01, 0.3),
            n_lines: per,
        })
        .collect();
    // Slightly longer than 2π/lo so that rounding to whole samples keeps lo excited; long
    // enough for the lines inside the sharpest fitted factor's half-power band.
    let sharpest = factors
        .iter()
        .skip(1)
        .map(|f| f.damping * f.freq_rad_s)
        .fold(f64::INFINITY, f64::min);
    let resolve_s = MIN_LINES_PER_HALF_POWER_BAND * std::f64::consts::PI / sharpest;
    let base_s = (1.001 * 2.0 * std::f64::consts::PI / band[0]).max(MIN_PERIOD_S);
    let mut period_s = base_s;
    if resolve_s.is_finite() && resolve_s > base_s {
        // The longest period whose record fits the budget.
        let fits = |t: f64| {
            let transient = flexarm_ident::transient_periods(nominal, t) as f64;
            (f64::from(periods) - 1.0 + transient) * t / sim.dt_s
                <= budget::MAX_IDENT_SAMPLES as f64
        };
        let mut t = resolve_s;
        while t > base_s && !fits(t) {
            t = (0.9 * t).max(base_s);
        }
        if t < resolve_s {
            notes.push(format!(
                "the period would need {resolve_s:.1} s for {MIN_LINES_PER_HALF_POWER_BAND} \
                 lines inside the sharpest fitted half-power band (ζω = {sharpest:.4}/s); the \
                 record budget allows {t:.1} s"
            ));
        }
        period_s = t;
    }
    let spec = MultisineSpec {
        dt_s: sim.dt_s,
        period_s,
        band_lo_rad_s: band[0],
        band_hi_rad_s: hi,
        // Every line log-spaced when no factor lies in the band.
        n_lines: if dense.is_empty() {
            lines
        } else {
            (lines - lines / 2).max(1)
        },
        dense,
        peak_torque_nm: amplitude_nm,
        periods: periods.saturating_sub(1) as usize,
        // The slowest pole's free response decays before the measured periods start.
        transient_periods: flexarm_ident::transient_periods(nominal, period_s),
        seed,
        ..MultisineSpec::default()
    };
    (spec, notes)
}
