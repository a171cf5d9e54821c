//! The CPU a figure or a result came from: its model and the vector extensions that
//! decide which matrix kernels run (and so the last bits of the networks' floats).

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
