//! Skill profiles of simulated pilots: the paper's 15 human subjects (Table 2) become
//! planners with a reaction delay, command noise and smoothing, and their own judgement of
//! when the agent is unsafe.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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
    /// Seed of its command noise.
    pub seed: u64,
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
            seed: 1,
        }
    }

    /// Pilot `n` (1–15) of Table 2: its level's profile with individual variation (±20 %)
    /// drawn from a fixed seed, so each pilot is a different but repeatable person.
    pub fn table2(n: u32) -> Option<Self> {
        let level = *TABLE2_LEVELS.get((n as usize).checked_sub(1)?)?;
        let base = match level {
            Level::Expert => Self::expert(),
            Level::Beginner => Self::beginner(),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + n as u64);
        let mut vary = |v: f32| v * rng.random_range(0.8..1.2);
        Some(Self {
            name: format!("pilot{n}"),
            level,
            reaction_delay_s: vary(base.reaction_delay_s),
            command_noise_dps: vary(base.command_noise_dps),
            responsiveness: vary(base.responsiveness).min(1.0),
            takeover: TakeoverRule {
                lookahead_s: vary(base.takeover.lookahead_s),
                margin_m: vary(base.takeover.margin_m),
            },
            handback: HandbackRule {
                min_hold_s: vary(base.handback.min_hold_s),
                ..base.handback
            },
            seed: 1000 + n as u64,
        })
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
}
