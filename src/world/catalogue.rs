//! The named maps: six training maps (the paper's Table 1: two easy, two medium, two hard)
//! and novel test maps whose river shape, theme and light differ from all training maps.

use super::spec::{Difficulty, Light, MapSpec, SpecError, Theme};

/// One catalogue entry.
#[derive(Debug, Clone)]
pub struct CatalogueEntry {
    /// Name used on the command line.
    pub name: &'static str,
    /// What it is for.
    pub role: &'static str,
    /// Its spec.
    pub spec: MapSpec,
}

fn entry(
    name: &'static str,
    role: &'static str,
    d: Difficulty,
    theme: Theme,
    light: Light,
    length_m: f32,
    seed: u64,
) -> CatalogueEntry {
    CatalogueEntry {
        name,
        role,
        spec: MapSpec {
            difficulty: d,
            theme,
            light,
            length_m,
            seed,
        },
    }
}

/// All catalogue maps: `map1`…`map6` (training), `novel1`, `novel2` (test).
/// Lengths span the paper's 225–263 m.
pub fn catalogue() -> Vec<CatalogueEntry> {
    use Difficulty::*;
    vec![
        entry(
            "map1",
            "training",
            Easy,
            Theme::Summer,
            Light::Normal,
            250.0,
            101,
        ),
        entry(
            "map2",
            "training",
            Easy,
            Theme::Summer,
            Light::Normal,
            240.0,
            102,
        ),
        entry(
            "map3",
            "training",
            Medium,
            Theme::Summer,
            Light::Normal,
            263.0,
            103,
        ),
        entry(
            "map4",
            "training",
            Medium,
            Theme::Summer,
            Light::Normal,
            245.0,
            104,
        ),
        entry(
            "map5",
            "training",
            Hard,
            Theme::Summer,
            Light::Normal,
            255.0,
            105,
        ),
        entry(
            "map6",
            "training",
            Hard,
            Theme::Summer,
            Light::Normal,
            235.0,
            106,
        ),
        entry(
            "novel1",
            "test",
            Medium,
            Theme::Autumn,
            Light::Bright,
            225.0,
            // The layout that seed 901 gave novel1 while the light also seeded it.
            17_428_512_612_931_827_394,
        ),
        entry(
            "novel2",
            "test",
            Hard,
            Theme::Rocky,
            Light::Dark,
            240.0,
            // The layout that seed 902 gave novel2 while the light also seeded it.
            17_428_512_612_931_827_395,
        ),
    ]
}

/// The training maps' names, in order.
pub const TRAINING_MAPS: [&str; 6] = ["map1", "map2", "map3", "map4", "map5", "map6"];

/// Resolves a catalogue name, a catalogue map under another light (`novel1:dark`: the same
/// river) or a spec string (`DIFFICULTY[:THEME][:LIGHT][:seed=N]`).
pub fn resolve(name_or_spec: &str) -> Result<MapSpec, SpecError> {
    let key = name_or_spec.trim().to_lowercase();
    let (name, light) = key.split_once(':').unwrap_or((&key, ""));
    if let Some(e) = catalogue().into_iter().find(|e| e.name == name) {
        if light.is_empty() {
            return Ok(e.spec);
        }
        return match Light::named(light) {
            Some(light) => Ok(MapSpec { light, ..e.spec }),
            None => Err(SpecError {
                spec: name_or_spec.to_string(),
                problem: format!(
                    "'{light}' is not a light (dark, normal or bright), the one thing a catalogue map can be given"
                ),
            }),
        };
    }
    if key.starts_with("map") || key.starts_with("novel") {
        return Err(SpecError {
            spec: name_or_spec.to_string(),
            problem: "no catalogue map has that name".into(),
        });
    }
    key.parse()
}
