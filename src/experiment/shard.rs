//! Slicing a study across a batch scheduler's array jobs: `--shard i/n` runs the units
//! whose index is `i` modulo `n`; `--shard auto` reads the index and count from Slurm
//! (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`) or a Kubernetes Indexed Job
//! (`JOB_COMPLETION_INDEX`, with the count in `JOB_COMPLETIONS`, which the manifest in
//! `deploy/` sets to the Job's `completions`).

use serde::{Deserialize, Serialize};

/// One slice of a study's units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This slice, from 0.
    pub index: u32,
    /// Slices in all.
    pub count: u32,
}

/// A shard that cannot be worked out.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ShardError {
    /// `--shard` is not `i/n` or `auto`.
    #[error("--shard '{0}' is not i/n (e.g. 0/4, with i < n) or auto")]
    Syntax(String),
    /// No scheduler variables.
    #[error(
        "--shard auto found no scheduler: set SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT \
         (Slurm array jobs) or JOB_COMPLETION_INDEX and JOB_COMPLETIONS (Kubernetes Indexed Jobs)"
    )]
    NoScheduler,
    /// A variable is set but unusable.
    #[error("--shard auto: {name}='{value}' is {why}")]
    Variable {
        /// The variable.
        name: String,
        /// Its value.
        value: String,
        /// What is wrong.
        why: String,
    },
}

impl Shard {
    /// Whether unit `i` belongs to this slice.
    pub fn owns(self, i: usize) -> bool {
        i % self.count as usize == self.index as usize
    }

    /// Parses `i/n` or `auto` (reading `env` for the scheduler's variables).
    pub fn parse(text: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        if text == "auto" {
            return shard_from_env(env);
        }
        let syntax = || ShardError::Syntax(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(syntax)?;
        let (index, count) = (
            i.trim().parse().map_err(|_| syntax())?,
            n.trim().parse().map_err(|_| syntax())?,
        );
        if count == 0 || index >= count {
            return Err(syntax());
        }
        Ok(Shard { index, count })
    }
}

/// The shard of this array task, from Slurm's or Kubernetes' variables.
pub fn shard_from_env(env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
    let number = |name: &str| -> Result<Option<u32>, ShardError> {
        let Some(value) = env(name) else {
            return Ok(None);
        };
        value
            .trim()
            .parse()
            .map(Some)
            .map_err(|_| ShardError::Variable {
                name: name.into(),
                value: value.clone(),
                why: "not a whole number".into(),
            })
    };
    let pairs = [
        ("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"),
        ("JOB_COMPLETION_INDEX", "JOB_COMPLETIONS"),
    ];
    for (index_name, count_name) in pairs {
        let Some(index) = number(index_name)? else {
            continue;
        };
        let count = number(count_name)?.ok_or_else(|| ShardError::Variable {
            name: count_name.into(),
            value: String::new(),
            why: format!("missing (needed with {index_name})"),
        })?;
        if count == 0 || index >= count {
            return Err(ShardError::Variable {
                name: index_name.into(),
                value: index.to_string(),
                why: format!("not below {count_name}={count}"),
            });
        }
        return Ok(Shard { index, count });
    }
    Err(ShardError::NoScheduler)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn explicit_shards_parse_and_split_units() {
        let s = Shard::parse("1/3", &env(&[])).unwrap();
        assert_eq!(s, Shard { index: 1, count: 3 });
        assert_eq!((0..8).filter(|&i| s.owns(i)).collect::<Vec<_>>(), [1, 4, 7]);
        for bad in ["3/3", "1/0", "a/b", "2", "-1/3"] {
            assert!(
                matches!(Shard::parse(bad, &env(&[])), Err(ShardError::Syntax(_))),
                "{bad}"
            );
        }
    }

    #[test]
    fn auto_reads_slurm_and_kubernetes() {
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(
            Shard::parse("auto", &slurm).unwrap(),
            Shard { index: 2, count: 4 }
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "0"), ("JOB_COMPLETIONS", "3")]);
        assert_eq!(
            Shard::parse("auto", &k8s).unwrap(),
            Shard { index: 0, count: 3 }
        );
        assert_eq!(
            Shard::parse("auto", &env(&[])),
            Err(ShardError::NoScheduler)
        );
        let bad = env(&[
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        let e = Shard::parse("auto", &bad).unwrap_err().to_string();
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID='x'") && e.contains("whole number"),
            "{e}"
        );
        let no_count = env(&[("JOB_COMPLETION_INDEX", "1")]);
        let e = Shard::parse("auto", &no_count).unwrap_err().to_string();
        assert!(
            e.contains("JOB_COMPLETIONS") && e.contains("missing"),
            "{e}"
        );
        let over = env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(
            Shard::parse("auto", &over)
                .unwrap_err()
                .to_string()
                .contains("not below")
        );
    }
}
