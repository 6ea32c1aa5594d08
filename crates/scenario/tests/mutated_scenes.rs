//! Seeded mutations of the shipped scenes (byte flips, token swaps, extreme numbers, deleted
//! lines): planning never panics and always answers with a plan inside its work budget or a
//! located error; every mutated scene the plan accepts runs on the linear backend to a
//! result or a clean error, with no non-finite number in its JSON.
//!
//! The time bound is asserted through the budget (no wall clock): an accepted plan simulates
//! at most `sim.max_samples` closed-loop samples and bounded identification records.
//!
//! Tiers: the whole campaign ([`PER_SCENE`] mutations of every shipped scene) is the long
//! tier (`#[ignore]`d; `.ci/run` runs it with `-- --ignored`); the normal tier checks a fixed
//! sample of the same seeded cases, every [`SAMPLE_STRIDE`]-th mutation of each scene.
//!
//! A fresh campaign of your own: `FLEXARM_MUTATION_SEED=N` replaces the seed
//! ([`DEFAULT_SEED`]) of either tier; the counts are printed (`-- --nocapture`):
//!
//! ```text
//! FLEXARM_MUTATION_SEED=7 cargo test -p flexarm-scenario --test tests mutated_scenes:: \
//!     -- --ignored --nocapture
//! ```

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use crate::common::shipped_scenes as shipped;
use flexarm_control::SplitMix64;
use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{RunOptions, design_json, run_json, run_scene};
use flexarm_scenario::plan::budget;
use flexarm_scenario::scene::SceneError;

/// Mutations per shipped scene (15 scenes: 4,500 cases).
const PER_SCENE: usize = 300;

/// The normal tier checks mutation `n` of each scene when `n % SAMPLE_STRIDE == 0` (the
/// mutations are drawn for every `n`, so the sample is a subset of the long tier's cases).
const SAMPLE_STRIDE: usize = 20;

const EXTREMES: [&str; 14] = [
    "0",
    "-0.0",
    "-1",
    "1e-300",
    "1e300",
    "4294967295",
    "4294967296",
    "1e9",
    "nan",
    "inf",
    "-inf",
    "2.5e-7",
    "18446744073709551615",
    "0.5",
];

/// One mutation of `text`, chosen and placed by `rng`.
fn mutate(text: &str, rng: &mut SplitMix64) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let pick = |rng: &mut SplitMix64, n: usize| (rng.next_u64() % n.max(1) as u64) as usize;
    match pick(rng, 4) {
        // A byte flip (kept as text: flipped to another printable ASCII byte).
        0 => {
            let mut bytes = text.as_bytes().to_vec();
            let i = pick(rng, bytes.len());
            bytes[i] = b' ' + (rng.next_u64() % 95) as u8;
            String::from_utf8_lossy(&bytes).into_owned()
        }
        // Two tokens swapped between lines.
        1 => {
            let tokens: Vec<&str> = text.split_whitespace().collect();
            let (a, b) = (
                tokens[pick(rng, tokens.len())],
                tokens[pick(rng, tokens.len())],
            );
            text.replacen(a, "\u{1}", 1)
                .replacen(b, a, 1)
                .replacen('\u{1}', b, 1)
        }
        // A number replaced by an extreme one.
        2 => {
            let numeric: Vec<usize> = lines
                .iter()
                .enumerate()
                .filter(|(_, l)| {
                    l.split_once('=').is_some_and(|(_, v)| {
                        v.trim()
                            .starts_with(|c: char| c.is_ascii_digit() || c == '-')
                    })
                })
                .map(|(i, _)| i)
                .collect();
            let Some(&i) = numeric.get(pick(rng, numeric.len())) else {
                return text.to_string();
            };
            let (key, _) = lines[i].split_once('=').unwrap_or((lines[i], ""));
            let mut out: Vec<String> = lines.iter().map(|l| (*l).to_string()).collect();
            out[i] = format!("{key}= {}", EXTREMES[pick(rng, EXTREMES.len())]);
            out.join("\n")
        }
        // A line deleted.
        _ => {
            let i = pick(rng, lines.len());
            lines
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != i)
                .map(|(_, l)| *l)
                .collect::<Vec<_>>()
                .join("\n")
        }
    }
}

fn all_finite(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
        serde_json::Value::Array(a) => a.iter().all(all_finite),
        serde_json::Value::Object(m) => m.values().all(all_finite),
        _ => true,
    }
}

/// Runs one accepted mutation as `flexarm run` does (with the load stage's designs): whether
/// it finished (else it ended in a clean error); a panic or a non-finite JSON number fails
/// the test.
fn run_one(name: &Path, mutated: &str, loaded: &LoadedScene) -> bool {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        run_scene(
            &loaded.plan,
            &RunOptions {
                backend: Some(Backend::Linear),
                threads: 1,
                designs: &loaded.designs,
                ..RunOptions::default()
            },
        )
    }));
    let Ok(outcome) = outcome else {
        panic!("the run panicked on {}:\n{mutated}", name.display());
    };
    match outcome {
        Ok(report) => {
            for d in &report.designs {
                assert!(
                    all_finite(&design_json(d)),
                    "{}: non-finite JSON",
                    name.display()
                );
            }
            for r in &report.runs {
                assert!(
                    all_finite(&run_json(r)),
                    "{}: non-finite JSON",
                    name.display()
                );
            }
            true
        }
        Err(_) => false,
    }
}

/// The normal tier: every [`SAMPLE_STRIDE`]-th case of the campaign.
#[test]
fn a_fixed_sample_of_mutated_scenes_never_panics_and_accepted_ones_run() {
    campaign(SAMPLE_STRIDE);
}

/// The long tier: every case.
#[test]
#[ignore = "long tier: 4,500 mutated scenes (cargo test -- --ignored)"]
fn mutated_scenes_never_panic_and_accepted_ones_run() {
    campaign(1);
}

/// What one mutated scene did.
enum Outcome {
    /// Refused with a located error.
    Refused,
    /// Accepted; its runs finished.
    Ran,
    /// Accepted; its run ended in a clean error.
    RunError,
}

/// Plans `mutated` (never a panic; a located refusal or a plan inside the budget) and runs
/// an accepted plan on the linear backend. Panics naming the case on any violation.
fn check_one(name: &Path, mutated: &str) -> Outcome {
    let planned = catch_unwind(AssertUnwindSafe(|| {
        LoadedScene::from_text(mutated.to_owned(), name)
    }));
    let Ok(planned) = planned else {
        panic!("planning panicked on {}:\n{mutated}", name.display());
    };
    let loaded = match planned {
        Ok(l) => l,
        Err(SceneError::Invalid { line, column, .. }) => {
            assert!(
                line >= 1 && column >= 1,
                "{}: unlocated error",
                name.display()
            );
            return Outcome::Refused;
        }
        Err(e) => panic!("{}: not a located error: {e}", name.display()),
    };
    // The budget holds for every accepted plan.
    let plan = &loaded.plan;
    assert!(
        plan.total_samples() <= plan.sim.max_samples,
        "{}",
        name.display()
    );
    assert!(plan.sim.substeps <= budget::MAX_SUBSTEPS as usize);
    assert!(plan.plant.arm.segments.len() <= budget::MAX_SEGMENTS);
    if run_one(name, mutated, &loaded) {
        Outcome::Ran
    } else {
        Outcome::RunError
    }
}

/// The campaign's seed unless `FLEXARM_MUTATION_SEED` gives another.
const DEFAULT_SEED: u64 = 20261215;

/// The seed of this run: `FLEXARM_MUTATION_SEED` (a decimal `u64`) or [`DEFAULT_SEED`].
fn seed() -> u64 {
    match std::env::var("FLEXARM_MUTATION_SEED") {
        Ok(text) => text
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("FLEXARM_MUTATION_SEED={text:?}: not a decimal u64")),
        Err(_) => DEFAULT_SEED,
    }
}

/// Draws mutation `n` of each shipped scene in order from one seeded stream (every `n`, so
/// a sample is a subset of the whole campaign's cases), and for every `n % stride == 0`
/// plans it and runs the accepted ones ([`check_one`]), on one worker per core.
fn campaign(stride: usize) {
    let seed = seed();
    let mut rng = SplitMix64::new(seed);
    let mut cases = Vec::new();
    for (path, text) in shipped() {
        for n in 0..PER_SCENE {
            let mutated = mutate(&text, &mut rng);
            if n % stride == 0 {
                cases.push((PathBuf::from(format!("{}#{n}", path.display())), mutated));
            }
        }
    }
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get().clamp(1, 8));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Outcome> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some((name, mutated)) = cases.get(i) else {
                            break;
                        };
                        out.push(check_one(name, mutated));
                    }
                    out
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| {
                h.join()
                    .unwrap_or_else(|_| panic!("a mutated scene failed (its message is above)"))
            })
            .collect()
    });
    let count = |f: fn(&Outcome) -> bool| results.iter().filter(|o| f(o)).count();
    let refused = count(|o| matches!(o, Outcome::Refused));
    let ran = count(|o| matches!(o, Outcome::Ran));
    let run_errors = count(|o| matches!(o, Outcome::RunError));
    let accepted = ran + run_errors;
    println!(
        "seed {seed}: {} mutations: {refused} refused with a location, {accepted} accepted; \
         {ran} of their runs finished, {run_errors} ended in a clean error",
        refused + accepted
    );
    assert_eq!(refused + accepted, cases.len());
    assert!(refused + accepted >= 2000 / stride);
    assert!(refused > 0 && accepted > 0);
}
