//! Makes a measured record on the simulated paper arm, as a real arm's recorder would write
//! it: `time_s,torque_nm,hub_rate_rad_s`, one row per sample.
//!
//! ```text
//! cargo run -p flexarm-ident --example make_record -- \
//!     [--excitation chirp|prbs|csv:FILE] [--duration-s 60] [--dt-s 0.002] \
//!     [--noise-std 2e-4] [--seed 1] [--backend linear|rapier] --out FILE.csv
//! ```
//! `chirp`: a log chirp 0.5 → 400 rad/s over the duration, its amplitude rising with the
//! frequency (peak 0.05 N·m); `prbs`: ±0.05 N·m, a new level every 3 samples;
//! `csv:FILE`: the torque column of a `flexarm excitation` CSV (its `dt`). The sensor's
//! noise (rad/s, white, seeded) is on the hub rate. `examples/hardware/chirp_record.csv`
//! was made with `--excitation chirp --duration-s 60 --dt-s 0.002 --noise-std 2e-4
//! --seed 1`.

use std::io::Write as _;

use flexarm_control::{Plant, SplitMix64};
use flexarm_plant::{AnyPlant, LinearTwin, PlantParams, RapierPlant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut excitation = "chirp".to_owned();
    let (mut duration_s, mut dt_s, mut noise, mut seed) = (60.0f64, 0.002f64, 2e-4f64, 1u64);
    let mut backend = "linear".to_owned();
    let mut out: Option<String> = None;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--excitation" => excitation = value()?,
            "--duration-s" => duration_s = value()?.parse()?,
            "--dt-s" => dt_s = value()?.parse()?,
            "--noise-std" => noise = value()?.parse()?,
            "--seed" => seed = value()?.parse()?,
            "--backend" => backend = value()?,
            "--out" => out = Some(value()?),
            other => return Err(format!("unknown flag {other}").into()),
        }
    }
    let out = out.ok_or("--out FILE is required")?;
    let torque: Vec<f64> = if let Some(path) = excitation.strip_prefix("csv:") {
        let text = std::fs::read_to_string(path)?;
        let mut lines = text.lines().filter(|l| !l.starts_with('#'));
        lines.next();
        let rows: Vec<(f64, f64)> = lines
            .map(|l| {
                let mut c = l.split(',').map(|v| v.trim().parse::<f64>());
                match (c.next(), c.next()) {
                    (Some(Ok(t)), Some(Ok(u))) => Ok((t, u)),
                    _ => Err(format!("{path}: bad row `{l}`")),
                }
            })
            .collect::<Result<_, _>>()?;
        if rows.len() > 1 {
            dt_s = rows[1].0 - rows[0].0;
        }
        rows.into_iter().map(|(_, u)| u).collect()
    } else {
        let n = (duration_s / dt_s).round() as usize;
        match excitation.as_str() {
            "chirp" => {
                let (lo, hi) = (0.5f64, 400.0f64);
                let r = (hi / lo).ln() / duration_s;
                (0..n)
                    .map(|i| {
                        let t = i as f64 * dt_s;
                        0.05 * (lo * (r * t).exp() / hi) * (lo * ((r * t).exp() - 1.0) / r).sin()
                    })
                    .collect()
            }
            "prbs" => {
                let mut rng = SplitMix64::new(seed ^ 0x5eed);
                let mut level = 0.05;
                (0..n)
                    .map(|i| {
                        if i % 3 == 0 {
                            level = if rng.next_f64() < 0.5 { -0.05 } else { 0.05 };
                        }
                        level
                    })
                    .collect()
            }
            other => return Err(format!("unknown excitation {other}").into()),
        }
    };
    let mut params = PlantParams::default();
    params.sim.dt_s = dt_s;
    params.sensor.noise_std_rad_s = noise;
    params.sensor.seed = seed;
    let mut plant = match backend.as_str() {
        "linear" => AnyPlant::Twin(Box::new(LinearTwin::new(&params)?)),
        "rapier" => AnyPlant::Rapier(Box::new(RapierPlant::new(&params)?)),
        other => return Err(format!("unknown backend {other}").into()),
    };
    plant.reset();
    let mut w = std::io::BufWriter::new(std::fs::File::create(&out)?);
    writeln!(
        w,
        "# the simulated paper arm ({backend}), excitation {excitation}, dt {dt_s} s, sensor \
         noise {noise} rad/s, seed {seed}\ntime_s,torque_nm,hub_rate_rad_s"
    )?;
    for (k, &u) in torque.iter().enumerate() {
        let y = plant.step(u);
        writeln!(w, "{:.3},{u:.6e},{y:.6e}", k as f64 * dt_s)?;
    }
    w.flush()?;
    eprintln!("wrote {out}: {} rows", torque.len());
    Ok(())
}
