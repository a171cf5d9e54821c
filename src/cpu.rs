//! The CPU a figure or a result came from: its model and the vector extensions that
//! decide which matrix kernels run (and so the last bits of the networks' floats), and
//! how loaded the machine was while a figure was taken (`CpuTimes`, `Load`).

use serde::{Deserialize, Serialize};

/// A CPU: its model and the vector extensions the kernels can use.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Cpu {
    /// The model name (`/proc/cpuinfo`), or the architecture where unknown.
    pub model: String,
    /// Vector extensions found, of `avx2`, `fma`, `avx512f`.
    pub extensions: Vec<String>,
    /// Logical cores.
    pub cores: usize,
}

impl Cpu {
    /// This machine's CPU.
    pub fn here() -> Self {
        let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let field = |name: &str| {
            info.lines()
                .find(|l| l.starts_with(name))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        };
        let flags = field("flags").unwrap_or_default();
        let flags: Vec<&str> = flags.split_whitespace().collect();
        Self {
            model: field("model name").unwrap_or_else(|| std::env::consts::ARCH.to_string()),
            extensions: ["avx2", "fma", "avx512f"]
                .into_iter()
                .filter(|x| flags.contains(x))
                .map(String::from)
                .collect(),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// The machine's CPU time so far, in clock ticks summed over its cores (the first line of
/// Linux's `/proc/stat`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CpuTimes {
    busy: u64,
    idle: u64,
    steal: u64,
}

/// How the machine's CPU time was spent over a stretch of wall time, as shares of it all:
/// running anything (this process or others), idle, or taken by the host for other
/// machines (steal). A figure taken with a share stolen is that much slower.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Load {
    /// Share of the CPU time spent running.
    pub busy: f64,
    /// Share left idle (or waiting for I/O).
    pub idle: f64,
    /// Share the hypervisor gave to other machines.
    pub stolen: f64,
}

impl CpuTimes {
    /// Now; `None` where `/proc/stat` cannot be read or parsed (not Linux).
    pub fn now() -> Option<Self> {
        Self::parse(&std::fs::read_to_string("/proc/stat").ok()?)
    }

    /// From `/proc/stat`'s text: `cpu user nice system idle iowait irq softirq steal …`.
    fn parse(stat: &str) -> Option<Self> {
        let line = stat.lines().find(|l| l.starts_with("cpu "))?;
        let v: Vec<u64> = line
            .split_whitespace()
            .skip(1)
            .map(str::parse)
            .collect::<Result<_, _>>()
            .ok()?;
        let at = |i: usize| v.get(i).copied().unwrap_or(0);
        Some(Self {
            busy: at(0) + at(1) + at(2) + at(5) + at(6),
            idle: at(3) + at(4),
            steal: at(7),
        })
    }

    /// The load from `self` until `later`; `None` when no tick passed between them.
    pub fn until(&self, later: &CpuTimes) -> Option<Load> {
        let d = |a: u64, b: u64| b.saturating_sub(a) as f64;
        let (busy, idle, steal) = (
            d(self.busy, later.busy),
            d(self.idle, later.idle),
            d(self.steal, later.steal),
        );
        let all = busy + idle + steal;
        (all > 0.0).then(|| Load {
            busy: busy / all,
            idle: idle / all,
            stolen: steal / all,
        })
    }
}

impl std::fmt::Display for Cpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}, {} cores, {}",
            self.model,
            self.cores,
            if self.extensions.is_empty() {
                "no AVX".to_string()
            } else {
                self.extensions.join(" ")
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_are_shares_of_the_ticks_between_two_readings() {
        let at = |user, idle, steal| {
            CpuTimes::parse(&format!(
                "cpu  {user} 5 10 {idle} 3 0 2 {steal} 0 0\ncpu0 1 2 3 4 5 6 7 8 9 10\n"
            ))
            .unwrap()
        };
        let load = at(100, 200, 50).until(&at(150, 230, 70)).unwrap();
        assert_eq!((load.busy, load.idle, load.stolen), (0.5, 0.3, 0.2));
        assert_eq!(at(1, 1, 1).until(&at(1, 1, 1)), None);
        assert_eq!(CpuTimes::parse("intr 5\n"), None);
        assert_eq!(CpuTimes::parse("cpu  1 x 3\n"), None);
    }
}
