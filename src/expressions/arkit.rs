//! ARKit's blendshape names and how ICT's expressions make them.
//!
//! ICT's `_L`/`_R` suffix is the subject's left/right, as ARKit's
//! `Left`/`Right`: `eyeBlink_L` is `eyeBlinkLeft`. ICT splits
//! `browInnerUp` and `cheekPuff` into `_L` and `_R`; ARKit's single target
//! is their sum. ARKit's `tongueOut` has no ICT mesh and is left out; ICT's
//! `cheekRaiser_L/_R` and `PupilDilate_L/_R` (where present) have no ARKit
//! name and are left out of the ARKit set.

/// ARKit's 52 blendshape names (`ARFaceAnchor.BlendShapeLocation`), in
/// Apple's documented order.
pub const ARKIT_NAMES: [&str; 52] = [
    "browDownLeft",
    "browDownRight",
    "browInnerUp",
    "browOuterUpLeft",
    "browOuterUpRight",
    "cheekPuff",
    "cheekSquintLeft",
    "cheekSquintRight",
    "eyeBlinkLeft",
    "eyeBlinkRight",
    "eyeLookDownLeft",
    "eyeLookDownRight",
    "eyeLookInLeft",
    "eyeLookInRight",
    "eyeLookOutLeft",
    "eyeLookOutRight",
    "eyeLookUpLeft",
    "eyeLookUpRight",
    "eyeSquintLeft",
    "eyeSquintRight",
    "eyeWideLeft",
    "eyeWideRight",
    "jawForward",
    "jawLeft",
    "jawOpen",
    "jawRight",
    "mouthClose",
    "mouthDimpleLeft",
    "mouthDimpleRight",
    "mouthFrownLeft",
    "mouthFrownRight",
    "mouthFunnel",
    "mouthLeft",
    "mouthLowerDownLeft",
    "mouthLowerDownRight",
    "mouthPressLeft",
    "mouthPressRight",
    "mouthPucker",
    "mouthRight",
    "mouthRollLower",
    "mouthRollUpper",
    "mouthShrugLower",
    "mouthShrugUpper",
    "mouthSmileLeft",
    "mouthSmileRight",
    "mouthStretchLeft",
    "mouthStretchRight",
    "mouthUpperUpLeft",
    "mouthUpperUpRight",
    "noseSneerLeft",
    "noseSneerRight",
    "tongueOut",
];

/// Which names the written targets carry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExpressionNames {
    /// ARKit's names (51 targets from ICT's 53 expressions; no `tongueOut`).
    #[default]
    Arkit,
    /// ICT's own names, one target per ICT expression.
    Ict,
}

/// One target: its name and the ICT expressions (indices into the face
/// model's `expression_names`) whose deltas it sums.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TargetRecipe {
    pub name: String,
    pub ict: Vec<usize>,
}

/// The targets for `ict_names` (the face model's expression names) under
/// `naming`. ARKit names with no ICT mesh are skipped.
pub fn target_recipes(ict_names: &[String], naming: ExpressionNames) -> Vec<TargetRecipe> {
    let find = |name: &str| ict_names.iter().position(|n| n == name);
    match naming {
        ExpressionNames::Ict => ict_names
            .iter()
            .enumerate()
            .map(|(k, n)| TargetRecipe {
                name: n.clone(),
                ict: vec![k],
            })
            .collect(),
        ExpressionNames::Arkit => ARKIT_NAMES
            .iter()
            .filter_map(|&arkit| {
                let ict = if let Some(k) = find(arkit) {
                    vec![k]
                } else if let Some(base) = arkit.strip_suffix("Left") {
                    find(&format!("{base}_L")).into_iter().collect()
                } else if let Some(base) = arkit.strip_suffix("Right") {
                    find(&format!("{base}_R")).into_iter().collect()
                } else {
                    [format!("{arkit}_L"), format!("{arkit}_R")]
                        .iter()
                        .filter_map(|n| find(n))
                        .collect()
                };
                (!Vec::is_empty(&ict)).then(|| TargetRecipe {
                    name: arkit.to_string(),
                    ict,
                })
            })
            .collect(),
    }
}
