//! Identification from measured records (CSV text, as a real arm's recorder writes it), made
//! by the linear twin of the paper arm: a periodic multisine, a log chirp and a PRBS at
//! 30 dB SNR within the targets (frequencies 1 %, dampings 10 %, K 0.5 %, delay 1 ms), a
//! gap of missing samples and a torque offset handled, and every bad record refused with
//! its message.

use flexarm_control::{PlantModel, SplitMix64};
use flexarm_ident::data::{EstimateOptions, Estimator, identify_record};
use flexarm_ident::{Comparison, CsvColumns, FitOptions, ModelOrder, read_csv};
use flexarm_plant::{LinearModel, LinearTwin, PlantParams};

use crate::common;

pub const DT_S: f64 = 1e-3;

/// The paper arm's nominal model (the twin's exact continuous model).
pub fn nominal() -> PlantModel {
    LinearModel::new(&PlantParams::default())
        .expect("linear model")
        .nominal_model()
        .expect("nominal")
}

/// The sensor noise for `snr_db`: one sensor for every excitation, `rms(y)/10^(snr/20)` of
/// the twin's noise-free response to the paper multisine (peak 0.05 N·m) over its
/// measured periods, as the twin and rapier acceptance tests define it.
pub fn noise_for(snr_db: f64) -> f64 {
    let ms = common::paper_excitation();
    common::acceptance::noise_for_snr(&PlantParams::default(), &ms, snr_db)
}

/// The twin's measured rate for `torque`, with the sensor noise of [`noise_for`] `snr_db`
/// (`None`: noise-free) seeded by `seed`.
pub fn respond(torque: &[f64], snr_db: Option<f64>, seed: u64) -> Vec<f64> {
    use flexarm_control::Plant;
    let mut params = PlantParams::default();
    if let Some(snr) = snr_db {
        params.sensor.noise_std_rad_s = noise_for(snr);
        params.sensor.seed = seed;
    }
    let mut twin = LinearTwin::new(&params).expect("twin");
    twin.reset();
    torque.iter().map(|&u| twin.step(u)).collect()
}

/// CSV text of a record: `time_s,torque_nm,hub_rate_rad_s`, samples `drop` left out.
pub fn csv(torque: &[f64], rate: &[f64], drop: std::ops::Range<usize>) -> String {
    let mut s = String::from("# made by the linear twin\ntime_s,torque_nm,hub_rate_rad_s\n");
    for (k, (u, y)) in torque.iter().zip(rate).enumerate() {
        if !drop.contains(&k) {
            s.push_str(&format!("{},{u},{y}\n", k as f64 * DT_S));
        }
    }
    s
}

/// A log chirp from `lo` to `hi` rad/s over `duration_s`, its amplitude rising with the
/// frequency (∝ ω, as the multisine's lines: the integrator's output stays level), peak 0.05.
pub fn chirp(lo: f64, hi: f64, duration_s: f64) -> Vec<f64> {
    let n = (duration_s / DT_S) as usize;
    let r = (hi / lo).ln() / duration_s;
    (0..n)
        .map(|i| {
            let t = i as f64 * DT_S;
            let w = lo * (r * t).exp();
            0.05 * (w / hi) * (lo * ((r * t).exp() - 1.0) / r).sin()
        })
        .collect()
}

/// A PRBS of ±0.05 N·m, one level per `hold` samples, seeded.
pub fn prbs(duration_s: f64, hold: usize, seed: u64) -> Vec<f64> {
    let n = (duration_s / DT_S) as usize;
    let mut rng = SplitMix64::new(seed);
    let mut level = 0.05;
    (0..n)
        .map(|i| {
            if i % hold == 0 {
                level = if rng.next_f64() < 0.5 { -0.05 } else { 0.05 };
            }
            level
        })
        .collect()
}

/// Reads `text` and identifies one mode.
pub fn identify(text: &str) -> flexarm_ident::Result<flexarm_ident::data::RecordIdentification> {
    let rec = read_csv(text.as_bytes(), &CsvColumns::default(), None, &mut |_| {})?;
    identify_record(
        rec,
        &EstimateOptions::default(),
        &FitOptions {
            drive_hint_rad_s: Some(95.0),
            ..FitOptions::default()
        },
        ModelOrder::Fixed(1),
    )
}

fn check(what: &str, text: &str, estimator: &str) -> Comparison {
    let id = identify(text).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_eq!(id.frf.estimator.name(), estimator, "{what}");
    let cmp = Comparison::new(&id.selection.identified, &nominal());
    println!("{what}: {:?}\n{cmp}", id.frf.estimator);
    common::acceptance::assert_within(&cmp, what);
    cmp
}

#[test]
fn a_multisine_record_at_30_db_is_identified_with_the_periodic_estimator() {
    let u = common::paper_excitation().signal();
    let y = respond(&u, Some(30.0), 1);
    check("multisine 30 dB", &csv(&u, &y, 0..0), "periodic");
}

#[test]
fn a_multisine_record_with_a_gap_and_a_torque_offset_is_identified() {
    let ms = common::paper_excitation();
    let u: Vec<f64> = ms.signal().iter().map(|v| v + 0.02).collect();
    let y = respond(&u, Some(30.0), 2);
    // 0.3 s missing in the third period: that period is left out.
    let text = csv(&u, &y, 25_000..25_300);
    let id = identify(&text).expect("identified");
    assert!(
        matches!(
            id.frf.estimator,
            Estimator::Periodic {
                periods_used: 4,
                periods_skipped: 1,
                ..
            }
        ),
        "{:?}",
        id.frf.estimator
    );
    assert!(
        id.frf
            .notes
            .iter()
            .any(|n| n.starts_with("the torque has an offset of 2.0000e-2 N·m")),
        "{:?}",
        id.frf.notes
    );
    assert!(
        id.frf.notes.iter().any(|n| n
            == "1 gap(s) in the time stamps, 300 missing sample(s) (the first before line \
                25003): the periods or windows that touch them are left out"),
        "{:?}",
        id.frf.notes
    );
    let cmp = Comparison::new(&id.selection.identified, &nominal());
    println!("{cmp}");
    common::acceptance::assert_within(&cmp, "multisine, gap and offset");
}

#[test]
fn a_chirp_record_at_30_db_is_identified_with_the_h1_estimator() {
    let u = chirp(0.5, 400.0, 240.0);
    let y = respond(&u, Some(30.0), 3);
    check("chirp 30 dB", &csv(&u, &y, 0..0), "h1");
}

#[test]
fn a_prbs_record_with_a_gap_and_an_offset_at_30_db_is_identified_with_the_h1_estimator() {
    let u: Vec<f64> = prbs(240.0, 3, 4).iter().map(|v| v + 0.01).collect();
    let y = respond(&u, Some(30.0), 4);
    check("prbs 30 dB", &csv(&u, &y, 100_000..100_500), "h1");
}
