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
    let rec = read_csv(
        text.as_bytes(),
        &CsvColumns::default(),
        None,
        None,
        &mut |_| {},
    )?;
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

/// `(value − truth)/σ` of every parameter of one fit.
fn normalised_errors(id: &flexarm_ident::Identified) -> Vec<(String, f64)> {
    let truth = flexarm_ident::compare::parameters(&nominal());
    flexarm_ident::estimates(id)
        .into_iter()
        .zip(truth)
        .map(|(e, (_, t))| (e.name, (e.value - t) / e.std_err))
        .collect()
}

/// At 20 dB, at least 90 % of the estimates of seeded records lie within 3σ.
fn sigma_is_honest(seeds: std::ops::Range<u64>, excitation: &str) {
    let (mut inside, mut total) = (0usize, 0usize);
    for seed in seeds {
        let u = match excitation {
            "chirp" => chirp(0.5, 400.0, 240.0),
            "prbs" => prbs(240.0, 3, seed),
            _ => common::paper_excitation().signal(),
        };
        let y = respond(&u, Some(20.0), 100 + seed);
        let id = identify(&csv(&u, &y, 0..0)).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        for (name, z) in normalised_errors(&id.selection.identified) {
            println!("{excitation} seed {seed}: {name} err/σ {z:+.2}");
            total += 1;
            inside += usize::from(z.abs() <= 3.0);
        }
    }
    println!("{excitation}: {inside}/{total} within 3σ");
    assert!(
        inside as f64 >= 0.9 * total as f64,
        "{excitation}: {inside}/{total} within 3σ"
    );
}

#[test]
fn sigma_is_honest_at_20_db_on_a_fixed_sample_of_chirps() {
    sigma_is_honest(0..3, "chirp");
}

/// The long tier: 20 seeds of each excitation.
#[test]
#[ignore = "long tier: 60 records of up to 240 s"]
fn sigma_is_honest_at_20_db_over_a_seeded_batch() {
    for e in ["multisine", "chirp", "prbs"] {
        sigma_is_honest(0..20, e);
    }
}

/// A record's text of `u` (and a rate) through the reader, estimated.
fn estimated(u: &[f64], y: &[f64]) -> flexarm_ident::Result<flexarm_ident::DataFrf> {
    let rec = read_csv(
        csv(u, y, 0..0).as_bytes(),
        &CsvColumns::default(),
        None,
        None,
        &mut |_| {},
    )?;
    flexarm_ident::estimate_record(rec, &EstimateOptions::default())
}

#[test]
fn a_clipped_torque_is_refused_with_its_lines() {
    let u: Vec<f64> = (0..4000)
        .map(|k| (0.05 * k as f64).sin().clamp(-0.9, 0.9))
        .collect();
    let y = respond(&u, None, 0);
    let e = estimated(&u, &y).expect_err("clipped");
    assert_eq!(
        e.to_string(),
        "line 26: the torque is clipped at 0.9 N·m for 18 samples (lines 26–43): the drive \
         saturated, and a clipped record is not the linear plant; lower the excitation's \
         amplitude, or cut the record before this line"
    );
}

#[test]
fn a_clipped_rate_is_refused_with_its_lines() {
    let u = chirp(0.5, 400.0, 20.0);
    let y: Vec<f64> = respond(&u, None, 0);
    let top = y.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
    let limit = 0.5 * top;
    let y: Vec<f64> = y.iter().map(|v| v.min(limit)).collect();
    let first = y.iter().position(|v| *v == limit).expect("clipped");
    let run = y[first..].iter().take_while(|v| **v == limit).count();
    let e = estimated(&u, &y).expect_err("clipped");
    assert_eq!(
        e.to_string(),
        format!(
            "line {}: the rate is clipped at {limit} rad/s for {run} samples (lines {}–{}): \
             the sensor saturated, and a clipped record is not the linear plant; lower the \
             excitation's amplitude, or cut the record before this line",
            first + 3,
            first + 3,
            first + run + 2
        )
    );
}

#[test]
fn a_prbs_is_two_levels_by_design_not_clipped() {
    let u = prbs(20.0, 3, 1);
    let y = respond(&u, Some(30.0), 1);
    let frf = estimated(&u, &y).expect("a PRBS is not clipped");
    assert_eq!(frf.estimator.name(), "h1");
}

#[test]
fn records_too_short_are_refused_with_what_they_need() {
    // One period after the transient one.
    let ms = common::paper_excitation();
    let u: Vec<f64> = ms.signal()[..2 * ms.period_samples()].to_vec();
    let y = respond(&u, None, 0);
    assert_eq!(
        estimated(&u, &y).expect_err("one period").to_string(),
        "the torque repeats every 10000 samples (10.000 s), but the record holds 1 whole \
         period(s) after the first (transient) one, 1 of them free of missing samples; at \
         least 2 are needed for the noise estimate: record at least 30.0 s"
    );
    // One second of PRBS: six windows of 256 samples (from sample 1: sample 0 has no Δy).
    let u = prbs(1.0, 3, 1);
    let y = respond(&u, None, 0);
    assert_eq!(
        estimated(&u, &y).expect_err("1 s").to_string(),
        "the record is too short for the H1 estimate: 6 clean window(s) of 256 samples \
         (0.256 s, 50 % overlap); at least 8 are needed: record at least 1.2 s without \
         missing samples"
    );
    // 12 s of chirp: windows of 1024 samples, lines 12.3 rad/s apart, too coarse for the
    // mode's half-power bands (about 13 and 15 rad/s wide).
    let u = chirp(0.5, 400.0, 12.0);
    let y = respond(&u, None, 0);
    let frf = estimated(&u, &y).expect("estimate");
    assert_eq!(
        frf.check_resolution(&nominal())
            .expect_err("too coarse")
            .to_string(),
        "the record is too short for mode 1 (zeros) at 115.000 rad/s, ζ 0.0552: its \
         half-power band 108.652–121.348 rad/s holds 1 line(s) of the estimate, 12.272 \
         rad/s apart; at least 2 are needed: windows of at least 2.0 s, so a record of at \
         least 9 s"
    );
}

/// The rapier arm playing the paper multisine, at 30 dB, through the CSV reader.
#[test]
fn a_rapier_record_at_30_db_is_identified_within_the_targets() {
    use flexarm_control::Plant;
    let u = common::paper_excitation().signal();
    let mut params = PlantParams::default();
    params.sensor.noise_std_rad_s = noise_for(30.0);
    params.sensor.seed = 5;
    let mut arm = flexarm_plant::RapierPlant::new(&params).expect("rapier arm");
    arm.reset();
    let y: Vec<f64> = u.iter().map(|&v| arm.step(v)).collect();
    check("rapier multisine 30 dB", &csv(&u, &y, 0..0), "periodic");
}
