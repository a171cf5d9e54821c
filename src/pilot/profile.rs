//! Skill profiles of simulated pilots: the paper's 15 human subjects (Table 2) become
//! planners that differ the way people do: what they see (view cone, range, misjudged
//! distances), their strategy (side of the river, aggressiveness), their reaction time,
//! noise and smoothing, when they judge the agent unsafe, and how they tire over DAgger's
//! iterations.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::sight::Sight;
use super::takeover::{HandbackRule, TakeoverRule};

/// Expertise level (the paper's Table 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// A new pilot.
    Beginner,
    /// An experienced pilot.
    Expert,
}

/// A simulated pilot's skills.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PilotProfile {
    /// Name (`expert`, `beginner`, `pilot7`, …).
    pub name: String,
    /// Level.
    pub level: Level,
    /// Delay between seeing and acting, s (expert: 0.2; beginner: 0.4).
    pub reaction_delay_s: f32,
    /// Standard deviation of the noise on each command, deg/s (expert: 1.5; beginner: 4.0).
    pub command_noise_dps: f32,
    /// Share of a new command taken each step, 0–1 (1 = no smoothing) (expert: 0.6; beginner: 0.45).
    pub responsiveness: f32,
    /// When it takes control from the agent.
    pub takeover: TakeoverRule,
    /// When it gives control back.
    pub handback: HandbackRule,
    /// What it sees (default: everything, exactly).
    #[serde(default)]
    pub sight: Sight,
    /// How it flies.
    #[serde(default)]
    pub strategy: Strategy,
    /// Share added to its reaction delay and command noise per DAgger iteration, as it
    /// tires (expert: 0.04; beginner: 0.12).
    #[serde(default)]
    pub fatigue_per_iteration: f32,
    /// Seed of its command noise.
    pub seed: u64,
}

/// How a pilot likes to fly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Strategy {
    /// Where in the corridor it keeps: offset from the middle, m (+ left).
    pub side_offset_m: f32,
    /// 0 (cautious: wide margins, smooth turns) to 1 (aggressive: tight margins, sharp turns).
    pub aggressiveness: f32,
}

impl Default for Strategy {
    fn default() -> Self {
        Self {
            side_offset_m: 0.0,
            aggressiveness: 0.5,
        }
    }
}

/// The paper's Table 2: the levels of pilots 1–15 (groups of five: ridge, ResNet-8, VAE).
pub const TABLE2_LEVELS: [Level; 15] = {
    use Level::{Beginner as B, Expert as E};
    [B, B, E, B, E, B, E, E, B, B, E, B, B, B, E]
};

/// A pilot name that is neither a profile nor a Table 2 number.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "unknown pilot '{0}': use expert, beginner, or a Table 2 pilot number 1–15 (e.g. 11 or pilot11)"
)]
pub struct UnknownPilot(pub String);

impl PilotProfile {
    /// The reference expert: quick, precise, judges early.
    pub fn expert() -> Self {
        Self {
            name: "expert".into(),
            level: Level::Expert,
            reaction_delay_s: 0.2,
            command_noise_dps: 1.5,
            responsiveness: 0.6,
            takeover: TakeoverRule {
                lookahead_s: 3.0,
                margin_m: 0.5,
            },
            handback: HandbackRule {
                min_hold_s: 1.5,
                safe_time_s: 1.0,
                lookahead_s: 3.0,
                margin_m: 0.6,
            },
            sight: Sight {
                range_m: 8.0,
                half_fov_deg: 55.0,
                distance_noise_m: 0.05,
            },
            strategy: Strategy::default(),
            fatigue_per_iteration: 0.04,
            seed: 0,
        }
    }

    /// The reference beginner: slow, noisy, judges late and holds control long.
    pub fn beginner() -> Self {
        Self {
            name: "beginner".into(),
            level: Level::Beginner,
            reaction_delay_s: 0.4,
            command_noise_dps: 4.0,
            responsiveness: 0.45,
            takeover: TakeoverRule {
                lookahead_s: 2.0,
                margin_m: 0.3,
            },
            handback: HandbackRule {
                min_hold_s: 3.0,
                safe_time_s: 1.5,
                lookahead_s: 2.0,
                margin_m: 0.4,
            },
            sight: Sight {
                range_m: 5.0,
                half_fov_deg: 40.0,
                distance_noise_m: 0.2,
            },
            strategy: Strategy::default(),
            fatigue_per_iteration: 0.12,
            seed: 1,
        }
    }

    /// Pilot `n` (1–15) of Table 2: its level's profile with individual variation (±20 %
    /// on skills and sight; a side of the river, more marked in beginners; an aggressiveness
    /// of its own) drawn from a fixed seed, so each pilot is a different but repeatable person.
    pub fn table2(n: u32) -> Option<Self> {
        Self::table2_drawn(n, 0)
    }

    /// Pilot `n` of Table 2 as draw `draw` of its variation: another person of the same
    /// level (draw 0 is `table2(n)`), for repeating a study with independent pilots.
    pub fn table2_drawn(n: u32, draw: u64) -> Option<Self> {
        let level = *TABLE2_LEVELS.get((n as usize).checked_sub(1)?)?;
        let base = match level {
            Level::Expert => Self::expert(),
            Level::Beginner => Self::beginner(),
        };
        let seed = 1000 + n as u64 + 1000 * draw;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut vary = |v: f32| v * rng.random_range(0.8..1.2);
        let (reaction_delay_s, command_noise_dps, responsiveness) = (
            vary(base.reaction_delay_s),
            vary(base.command_noise_dps),
            vary(base.responsiveness).min(1.0),
        );
        let takeover = TakeoverRule {
            lookahead_s: vary(base.takeover.lookahead_s),
            margin_m: vary(base.takeover.margin_m),
        };
        let min_hold_s = vary(base.handback.min_hold_s);
        let sight = Sight {
            range_m: vary(base.sight.range_m),
            half_fov_deg: vary(base.sight.half_fov_deg),
            distance_noise_m: vary(base.sight.distance_noise_m),
        };
        let fatigue_per_iteration = vary(base.fatigue_per_iteration);
        let side_m = match level {
            Level::Expert => 0.3,
            Level::Beginner => 0.8,
        };
        let strategy = Strategy {
            side_offset_m: rng.random_range(-side_m..side_m),
            aggressiveness: rng.random_range(0.2..0.8),
        };
        Some(Self {
            name: format!("pilot{n}"),
            level,
            reaction_delay_s,
            command_noise_dps,
            responsiveness,
            takeover,
            handback: HandbackRule {
                min_hold_s,
                ..base.handback
            },
            sight,
            strategy,
            fatigue_per_iteration,
            seed,
        })
    }

    /// The pilot as it flies in DAgger iteration `k` (0: its demonstrations): slower and
    /// noisier by its fatigue, the paper's reason for stopping after three iterations.
    pub fn at_iteration(&self, k: u32) -> Self {
        let tired = 1.0 + self.fatigue_per_iteration * k as f32;
        Self {
            reaction_delay_s: self.reaction_delay_s * tired,
            command_noise_dps: self.command_noise_dps * tired,
            ..self.clone()
        }
    }

    /// Resolves `expert`, `beginner`, `N` or `pilotN`.
    pub fn named(name: &str) -> Result<Self, UnknownPilot> {
        let key = name.trim().to_lowercase();
        match key.as_str() {
            "expert" => return Ok(Self::expert()),
            "beginner" => return Ok(Self::beginner()),
            _ => {}
        }
        key.strip_prefix("pilot")
            .unwrap_or(&key)
            .parse::<u32>()
            .ok()
            .and_then(Self::table2)
            .ok_or_else(|| UnknownPilot(name.to_string()))
    }

    /// The Table 2 group (1–3) of a pilot number, with the controller that group trained.
    pub fn group_of(n: u32) -> Option<u32> {
        (1..=15).contains(&n).then(|| (n - 1) / 5 + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table2_has_fifteen_pilots_in_three_balanced_groups() {
        for n in 1..=15 {
            let p = PilotProfile::table2(n).unwrap();
            assert_eq!(p.level, TABLE2_LEVELS[n as usize - 1]);
        }
        assert!(PilotProfile::table2(0).is_none() && PilotProfile::table2(16).is_none());
        for g in 0..3 {
            let experts = TABLE2_LEVELS[g * 5..g * 5 + 5]
                .iter()
                .filter(|l| **l == Level::Expert)
                .count();
            assert_eq!(experts, 2);
        }
        assert_eq!(PilotProfile::named("pilot11").unwrap().level, Level::Expert);
        assert!(PilotProfile::named("pilot99").is_err());
    }

    #[test]
    fn pilots_tire_over_iterations_and_beginners_more() {
        let (e, b) = (PilotProfile::expert(), PilotProfile::beginner());
        assert_eq!(e.at_iteration(0), e);
        let grow = |p: &PilotProfile| p.at_iteration(3).command_noise_dps / p.command_noise_dps;
        assert!(grow(&e) > 1.0 && grow(&b) > grow(&e));
        assert!(b.at_iteration(2).reaction_delay_s > b.reaction_delay_s);
    }

    #[test]
    fn table2_pilots_have_their_own_strategies_and_beginners_see_less() {
        let all: Vec<PilotProfile> = (1..=15).filter_map(PilotProfile::table2).collect();
        let sides: Vec<f32> = all.iter().map(|p| p.strategy.side_offset_m).collect();
        assert!(sides.iter().any(|s| *s > 0.05) && sides.iter().any(|s| *s < -0.05));
        let mean_range = |level| {
            let v: Vec<f32> = all
                .iter()
                .filter(|p| p.level == level)
                .map(|p| p.sight.range_m)
                .collect();
            v.iter().sum::<f32>() / v.len() as f32
        };
        assert!(mean_range(Level::Expert) > mean_range(Level::Beginner));
    }
}
