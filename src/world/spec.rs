//! `MapSpec`: everything a world is generated from, and its command-line spelling.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// How hard a river is to fly (the paper's Table 1: easy, medium, hard).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Difficulty {
    /// Wide and nearly straight.
    Easy,
    /// Narrower, with bends.
    Medium,
    /// Narrow, with sharp bends and dense overhanging vegetation.
    Hard,
}

/// The landscape's look: vegetation species mix, ground and water colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Theme {
    /// Green broadleaf forest (the training maps' look).
    Summer,
    /// Orange and red foliage, brown ground.
    Autumn,
    /// Sparse conifers on grey rock banks.
    Rocky,
}

/// Lighting preset (the paper's Fig. 15: dark, normal, bright).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Light {
    /// Dusk: low sun, dim sky.
    Dark,
    /// Daylight.
    Normal,
    /// Midday glare.
    Bright,
}

/// A map's generation recipe. The same spec gives the same world bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapSpec {
    /// River difficulty.
    pub difficulty: Difficulty,
    /// Landscape theme.
    pub theme: Theme,
    /// Lighting preset.
    pub light: Light,
    /// River length along the centerline, in metres (default: 250; allowed 100–400).
    pub length_m: f32,
    /// Generation seed.
    pub seed: u64,
}

/// A map spec string that could not be parsed.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "bad map spec '{spec}': {problem}; expected a catalogue name (map1…map6, novel1, novel2), one with a light (novel1:dark) or DIFFICULTY[:THEME][:LIGHT][:seed=N][:len=M] with difficulty easy|medium|hard, theme summer|autumn|rocky, light dark|normal|bright, length 100–400 m"
)]
pub struct SpecError {
    /// The text given.
    pub spec: String,
    /// What is wrong with it.
    pub problem: String,
}

impl MapSpec {
    /// Smallest allowed river length, in metres.
    pub const MIN_LENGTH_M: f32 = 100.0;
    /// Largest allowed river length, in metres.
    pub const MAX_LENGTH_M: f32 = 400.0;

    /// A spec with the default theme (summer), light (normal) and length (250 m).
    pub fn new(difficulty: Difficulty, seed: u64) -> Self {
        Self {
            difficulty,
            theme: Theme::Summer,
            light: Light::Normal,
            length_m: 250.0,
            seed,
        }
    }
}

impl Difficulty {
    /// All difficulties, easiest first.
    pub const ALL: [Difficulty; 3] = [Difficulty::Easy, Difficulty::Medium, Difficulty::Hard];
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Difficulty::Easy => "easy",
            Difficulty::Medium => "medium",
            Difficulty::Hard => "hard",
        }
    }
}

impl Theme {
    /// All themes.
    pub const ALL: [Theme; 3] = [Theme::Summer, Theme::Autumn, Theme::Rocky];
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Theme::Summer => "summer",
            Theme::Autumn => "autumn",
            Theme::Rocky => "rocky",
        }
    }
}

impl Light {
    /// All lighting presets, darkest first.
    pub const ALL: [Light; 3] = [Light::Dark, Light::Normal, Light::Bright];
    /// The preset of a lower-case name (`dark`, `normal`, `bright`).
    pub fn named(name: &str) -> Option<Light> {
        parse_named(&Light::ALL, Light::name, name)
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Light::Dark => "dark",
            Light::Normal => "normal",
            Light::Bright => "bright",
        }
    }
}

fn parse_named<T: Copy>(all: &[T], name: fn(T) -> &'static str, s: &str) -> Option<T> {
    all.iter().copied().find(|v| name(*v) == s)
}

impl fmt::Display for MapSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}:seed={}",
            self.difficulty.name(),
            self.theme.name(),
            self.light.name(),
            self.seed
        )?;
        if self.length_m != 250.0 {
            write!(f, ":len={}", self.length_m)?;
        }
        Ok(())
    }
}

impl FromStr for MapSpec {
    type Err = SpecError;

    /// Parses `DIFFICULTY[:THEME][:LIGHT][:seed=N][:len=M]` (not catalogue names).
    fn from_str(text: &str) -> Result<Self, SpecError> {
        let err = |problem: String| SpecError {
            spec: text.to_string(),
            problem,
        };
        let mut parts = text.split(':');
        let first = parts.next().unwrap_or_default().trim().to_lowercase();
        let difficulty = parse_named(&Difficulty::ALL, Difficulty::name, &first)
            .ok_or_else(|| err(format!("unknown difficulty '{first}'")))?;
        let mut spec = MapSpec::new(difficulty, 0);
        let mut given: Vec<&str> = Vec::new();
        for part in parts {
            let part = part.trim().to_lowercase();
            // Which of the spec's parts this one sets; each may be given once.
            let kind = if part.starts_with("seed=") {
                "seed"
            } else if part.starts_with("len=") {
                "length"
            } else if parse_named(&Theme::ALL, Theme::name, &part).is_some() {
                "theme"
            } else if parse_named(&Light::ALL, Light::name, &part).is_some() {
                "light"
            } else {
                ""
            };
            if !kind.is_empty() {
                if given.contains(&kind) {
                    return Err(err(format!("the {kind} is given twice ('{part}' again)")));
                }
                given.push(kind);
            }
            if let Some(v) = part.strip_prefix("seed=") {
                spec.seed = v
                    .parse()
                    .map_err(|_| err(format!("seed '{v}' is not a non-negative integer")))?;
            } else if let Some(v) = part.strip_prefix("len=") {
                let len: f32 = v
                    .parse()
                    .map_err(|_| err(format!("length '{v}' is not a number")))?;
                if !(Self::MIN_LENGTH_M..=Self::MAX_LENGTH_M).contains(&len) {
                    return Err(err(format!("length {len} m is out of range")));
                }
                spec.length_m = len;
            } else if let Some(t) = parse_named(&Theme::ALL, Theme::name, &part) {
                spec.theme = t;
            } else if let Some(l) = parse_named(&Light::ALL, Light::name, &part) {
                spec.light = l;
            } else {
                return Err(err(format!("unknown part '{part}'")));
            }
        }
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_its_string() {
        let spec: MapSpec = "hard:autumn:dark:seed=91".parse().unwrap();
        assert_eq!(spec.difficulty, Difficulty::Hard);
        assert_eq!(spec.theme, Theme::Autumn);
        assert_eq!(spec.light, Light::Dark);
        assert_eq!(spec.seed, 91);
        assert_eq!(spec.to_string().parse::<MapSpec>().unwrap(), spec);
    }

    #[test]
    fn rejects_unknown_parts() {
        assert!("steep".parse::<MapSpec>().is_err());
        assert!("easy:purple".parse::<MapSpec>().is_err());
        assert!("easy:seed=x".parse::<MapSpec>().is_err());
        assert!("easy:len=5".parse::<MapSpec>().is_err());
    }

    #[test]
    fn refuses_a_part_given_twice_and_names_it() {
        for (spec, what) in [
            ("hard:dark:bright", "light"),
            ("easy:autumn:summer", "theme"),
            ("medium:seed=1:seed=2", "seed"),
            ("easy:len=100:len=200", "length"),
        ] {
            let e = spec.parse::<MapSpec>().expect_err(spec).to_string();
            assert!(e.contains(what) && e.contains("twice"), "{spec}: {e}");
        }
        assert!("hard:autumn:dark:seed=3:len=120".parse::<MapSpec>().is_ok());
    }
}
