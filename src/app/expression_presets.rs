//! The Expressions panel's slider groups and presets (ARKit target
//! names; [`super::expressions_panel`] draws them).

/// The groups of the sliders: a target belongs to the first group one of
/// whose prefixes its name starts with (ARKit's and ICT's names alike).
pub const GROUPS: [(&str, &[&str]); 6] = [
    ("Brows", &["brow"]),
    ("Eyes", &["eye"]),
    ("Cheeks", &["cheek"]),
    ("Nose", &["nose"]),
    ("Mouth", &["mouth", "tongue"]),
    ("Jaw", &["jaw"]),
];

/// Targets in no group.
pub const OTHER_GROUP: &str = "Other";

/// The group of target `name`.
pub fn group_of(name: &str) -> &'static str {
    GROUPS
        .iter()
        .find(|(_, prefixes)| prefixes.iter().any(|p| name.starts_with(p)))
        .map_or(OTHER_GROUP, |(group, _)| group)
}

/// A preset: the weights of some ARKit targets (all others 0).
#[derive(Clone, Copy, Debug)]
pub struct Preset {
    pub name: &'static str,
    pub weights: &'static [(&'static str, f32)],
}

/// The presets: three emotions and the five vowels (the mouth shapes of
/// "ah", "eh", "ee", "oh", "oo").
pub const PRESETS: [Preset; 8] = [
    Preset {
        name: "Smile",
        weights: &[
            ("mouthSmileLeft", 0.8),
            ("mouthSmileRight", 0.8),
            ("cheekSquintLeft", 0.4),
            ("cheekSquintRight", 0.4),
            ("eyeSquintLeft", 0.2),
            ("eyeSquintRight", 0.2),
        ],
    },
    Preset {
        name: "Surprise",
        weights: &[
            ("browInnerUp", 0.8),
            ("browOuterUpLeft", 0.8),
            ("browOuterUpRight", 0.8),
            ("eyeWideLeft", 0.7),
            ("eyeWideRight", 0.7),
            ("jawOpen", 0.35),
        ],
    },
    Preset {
        name: "Anger",
        weights: &[
            ("browDownLeft", 0.9),
            ("browDownRight", 0.9),
            ("eyeSquintLeft", 0.4),
            ("eyeSquintRight", 0.4),
            ("noseSneerLeft", 0.5),
            ("noseSneerRight", 0.5),
            ("mouthFrownLeft", 0.5),
            ("mouthFrownRight", 0.5),
            ("mouthPressLeft", 0.4),
            ("mouthPressRight", 0.4),
        ],
    },
    Preset {
        name: "A",
        weights: &[
            ("jawOpen", 0.55),
            ("mouthLowerDownLeft", 0.3),
            ("mouthLowerDownRight", 0.3),
            ("mouthUpperUpLeft", 0.1),
            ("mouthUpperUpRight", 0.1),
        ],
    },
    Preset {
        name: "E",
        weights: &[
            ("jawOpen", 0.3),
            ("mouthStretchLeft", 0.5),
            ("mouthStretchRight", 0.5),
            ("mouthSmileLeft", 0.2),
            ("mouthSmileRight", 0.2),
        ],
    },
    Preset {
        name: "I",
        weights: &[
            ("jawOpen", 0.15),
            ("mouthStretchLeft", 0.6),
            ("mouthStretchRight", 0.6),
            ("mouthSmileLeft", 0.35),
            ("mouthSmileRight", 0.35),
        ],
    },
    Preset {
        name: "O",
        weights: &[("jawOpen", 0.4), ("mouthFunnel", 0.6), ("mouthPucker", 0.3)],
    },
    Preset {
        name: "U",
        weights: &[
            ("jawOpen", 0.15),
            ("mouthPucker", 0.8),
            ("mouthFunnel", 0.4),
        ],
    },
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expressions::ARKIT_NAMES;

    #[test]
    fn every_arkit_name_has_a_group_and_every_preset_names_arkit_targets() {
        for name in ARKIT_NAMES {
            assert_ne!(group_of(name), OTHER_GROUP, "{name}");
        }
        assert_eq!(group_of("jawOpen"), "Jaw");
        assert_eq!(group_of("eyeBlinkLeft"), "Eyes");
        assert_eq!(group_of("mouthSmile_L"), "Mouth");
        for preset in PRESETS {
            for (name, w) in preset.weights {
                assert!(ARKIT_NAMES.contains(name), "{}: {name}", preset.name);
                assert!((0.0..=1.0).contains(w));
            }
        }
    }
}
