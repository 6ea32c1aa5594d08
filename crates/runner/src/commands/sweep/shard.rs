//! Shards of a study: `--shard I/N`, or `--shard auto` from the environment of the array-job
//! engine that started the process.
//!
//! ```text
//! Slurm job array    SLURM_ARRAY_TASK_ID, _MIN, _COUNT (_STEP, default 1)
//!                    I = (ID − MIN)/STEP + 1, N = COUNT          (--shards N must agree)
//! Kubernetes Indexed JOB_COMPLETION_INDEX (0-based), N = --shards N or FLEXARM_SHARDS
//! Job                I = JOB_COMPLETION_INDEX + 1
//! ```
//!
//! Both engines present, neither present, or values that do not give `1 ≤ I ≤ N` are errors
//! naming the variables.

use anyhow::{Result, anyhow, bail};

/// The environment variable of the shard count of a Kubernetes Indexed Job (its
/// `completions`), read when `--shards N` is not given.
pub const SHARDS_ENV: &str = "FLEXARM_SHARDS";

/// A shard `I/N` (1-based `index` ≤ `count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` with 1 ≤ I ≤ N.
    ///
    /// # Errors
    /// Anything else, with the allowed form in the message.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: &str| anyhow!("--shard `{spec}`: {why}; expected I/N with 1 ≤ I ≤ N");
        let (i, n) = spec.split_once('/').ok_or_else(|| bad("no `/`"))?;
        let i: usize = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a whole number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if n == 0 {
            return Err(bad("N is 0"));
        }
        if i == 0 || i > n {
            return Err(bad("I is out of range"));
        }
        Ok(Self { index: i, count: n })
    }

    /// Whether point `index` belongs to this shard.
    #[must_use]
    pub fn contains(&self, index: usize) -> bool {
        index % self.count == self.index - 1
    }
}

/// Which engine `--shard auto` found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// A Slurm job array.
    Slurm,
    /// A Kubernetes Indexed Job.
    Kubernetes,
}

impl Engine {
    /// A short name for messages.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Slurm => "Slurm job array",
            Self::Kubernetes => "Kubernetes Indexed Job",
        }
    }
}

/// The shard of `--shard auto`, from environment variables read through `var` (the process
/// environment in the binary, a map in tests); `shards` is `--shards N`.
///
/// # Errors
/// Neither or both engines' variables present, a variable that is not a whole number, a
/// Slurm task outside its array, a Kubernetes index without a count, or `--shards` that
/// disagrees with `SLURM_ARRAY_TASK_COUNT`.
pub fn from_env(
    var: impl Fn(&str) -> Option<String>,
    shards: Option<usize>,
) -> Result<(Shard, Engine)> {
    let whole = |name: &str| -> Result<Option<usize>> {
        match var(name) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse::<usize>()
                .map(Some)
                .map_err(|_| anyhow!("--shard auto: {name} = `{v}` is not a whole number ≥ 0")),
        }
    };
    let slurm = whole("SLURM_ARRAY_TASK_ID")?;
    let k8s = whole("JOB_COMPLETION_INDEX")?;
    if shards == Some(0) {
        bail!("--shards is 0; must be ≥ 1");
    }
    match (slurm, k8s) {
        (Some(_), Some(_)) => bail!(
            "--shard auto: both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set; give --shard I/N"
        ),
        (None, None) => bail!(
            "--shard auto: no array-job environment: neither SLURM_ARRAY_TASK_ID (a Slurm job array) \
             nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set; give --shard I/N"
        ),
        (Some(id), None) => {
            let need = |name: &str| -> Result<usize> {
                whole(name)?.ok_or_else(|| {
                    anyhow!("--shard auto: SLURM_ARRAY_TASK_ID is set but {name} is not (is this a job array?)")
                })
            };
            let min = need("SLURM_ARRAY_TASK_MIN")?;
            let count = need("SLURM_ARRAY_TASK_COUNT")?;
            let step = whole("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            if count == 0 || step == 0 {
                bail!("--shard auto: SLURM_ARRAY_TASK_COUNT and SLURM_ARRAY_TASK_STEP must be ≥ 1");
            }
            let offset = id
                .checked_sub(min)
                .filter(|o| o % step == 0)
                .ok_or_else(|| {
                    anyhow!(
                        "--shard auto: SLURM_ARRAY_TASK_ID {id} is not MIN {min} + k·STEP {step}; \
                     use a range array (--array=0-{}), not a list",
                        count - 1
                    )
                })?;
            let index = offset / step;
            if index >= count {
                bail!(
                    "--shard auto: SLURM_ARRAY_TASK_ID {id} is task {} of an array of \
                     SLURM_ARRAY_TASK_COUNT {count}; use a range array (--array=0-{})",
                    index + 1,
                    count - 1
                );
            }
            if let Some(n) = shards
                && n != count
            {
                bail!("--shards {n} disagrees with SLURM_ARRAY_TASK_COUNT {count}");
            }
            Ok((
                Shard {
                    index: index + 1,
                    count,
                },
                Engine::Slurm,
            ))
        }
        (None, Some(index)) => {
            let count = match shards {
                Some(n) => n,
                None => whole(SHARDS_ENV)?.ok_or_else(|| {
                    anyhow!(
                        "--shard auto: JOB_COMPLETION_INDEX is set but not the number of shards: \
                         give --shards N or set {SHARDS_ENV} (the Job's `completions`)"
                    )
                })?,
            };
            if count == 0 {
                bail!("--shard auto: {SHARDS_ENV} is 0; must be ≥ 1");
            }
            if index >= count {
                bail!(
                    "--shard auto: JOB_COMPLETION_INDEX {index} is not below the shard count {count}"
                );
            }
            Ok((
                Shard {
                    index: index + 1,
                    count,
                },
                Engine::Kubernetes,
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses_and_partitions() {
        let s = Shard::parse("2/3").expect("shard");
        assert!(s.contains(1) && s.contains(4) && !s.contains(0));
        for bad in ["0/3", "4/3", "1/0", "1", "a/b"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: std::collections::HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| ((*k).to_string(), (*v).to_string()))
            .collect();
        move |k: &str| map.get(k).cloned()
    }

    #[test]
    fn slurm_array_gives_the_one_based_task_of_the_range() {
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        let (s, engine) = from_env(&e, None).expect("slurm");
        assert_eq!((s.index, s.count, engine), (3, 4, Engine::Slurm));
        assert!(from_env(&e, Some(4)).is_ok());
        let err = from_env(&e, Some(5)).expect_err("disagrees");
        assert!(err.to_string().contains("disagrees"), "{err}");
        let stepped = env(&[
            ("SLURM_ARRAY_TASK_ID", "20"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "6"),
            ("SLURM_ARRAY_TASK_STEP", "10"),
        ]);
        assert_eq!(
            from_env(&stepped, None).expect("step").0,
            Shard { index: 3, count: 6 }
        );
        for bad in [
            env(&[("SLURM_ARRAY_TASK_ID", "3")]),
            env(&[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_MIN", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
            ]),
            env(&[
                ("SLURM_ARRAY_TASK_ID", "9"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
            ]),
            env(&[
                ("SLURM_ARRAY_TASK_ID", "x"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
            ]),
        ] {
            assert!(from_env(&bad, None).is_err());
        }
    }

    #[test]
    fn kubernetes_index_needs_a_count_from_the_flag_or_the_variable() {
        let e = env(&[("JOB_COMPLETION_INDEX", "0")]);
        let err = from_env(&e, None).expect_err("no count");
        assert!(err.to_string().contains(SHARDS_ENV), "{err}");
        assert_eq!(
            from_env(&e, Some(3)).expect("flag").0,
            Shard { index: 1, count: 3 }
        );
        let e = env(&[("JOB_COMPLETION_INDEX", "2"), (SHARDS_ENV, "3")]);
        let (s, engine) = from_env(&e, None).expect("env");
        assert_eq!(
            (s, engine),
            (Shard { index: 3, count: 3 }, Engine::Kubernetes)
        );
        assert!(
            from_env(
                env(&[("JOB_COMPLETION_INDEX", "3"), (SHARDS_ENV, "3")]),
                None
            )
            .is_err()
        );
    }

    #[test]
    fn neither_or_both_engines_is_an_error() {
        let err = from_env(env(&[]), None).expect_err("none");
        assert!(
            err.to_string().contains("no array-job environment"),
            "{err}"
        );
        let both = env(&[
            ("JOB_COMPLETION_INDEX", "0"),
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "1"),
        ]);
        assert!(
            from_env(both, Some(1))
                .expect_err("both")
                .to_string()
                .contains("both")
        );
    }
}
