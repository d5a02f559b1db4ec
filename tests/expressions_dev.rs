//! The fitted caricature's own expressions on dev caricatures:
//! jawOpen opens the mouth, eyeBlinkLeft/Right close that eye, the smiles
//! lift that mouth corner, and jawOpen adds no crossing triangles away from
//! the lips. `expressions_table` (ignored) prints docs/expressions.md's comparison of
//! the deformation-space and the naive transfer.

mod common;

use caricature3d::expressions::{
    ExpressionNames, ExpressionTargets, Transfer, expression_basis, expression_targets,
};
use caricature3d::fitting::{FitPrecomputation, FitResult, FitSettings, fit};
use caricature3d::landmarks::Landmarks;
use caricature3d::mesh::{count_crossing_triangle_pairs, lip_triangles};
use caricature3d::parts::PartsModel;
use glam::DVec3;

fn fit_dev(n: u32) -> FitResult {
    let space = common::space();
    static PRE: std::sync::OnceLock<FitPrecomputation> = std::sync::OnceLock::new();
    let pre = PRE.get_or_init(|| FitPrecomputation::new(space));
    let (image, txt) = common::dev_caricature(n);
    let landmarks = Landmarks::read(&txt).expect("landmarks");
    let (w, h) = image::image_dimensions(image).expect("image size");
    fit(
        space,
        pre,
        &landmarks,
        [w, h],
        &FitSettings::default(),
        None,
        &|| false,
    )
    .expect("fit")
}

fn targets(r: &FitResult, transfer: Transfer) -> ExpressionTargets {
    let space = common::space();
    let basis = expression_basis(space, common::face_model(), transfer == Transfer::Projected)
        .expect("expression basis");
    expression_targets(
        space,
        None,
        r,
        &r.positions,
        1.0,
        &basis,
        transfer,
        ExpressionNames::Arkit,
    )
    .expect("targets")
}

/// The default (composed) targets of `r` with the parts, named by `naming`,
/// and the parts model they were placed with.
fn targets_with_parts(r: &FitResult, naming: ExpressionNames) -> (ExpressionTargets, PartsModel) {
    let space = common::space();
    let basis = expression_basis(space, common::face_model(), false).expect("basis");
    let parts = PartsModel::new(common::face_model()).expect("parts");
    let t = expression_targets(
        space,
        Some(&parts),
        r,
        &r.positions,
        1.0,
        &basis,
        Transfer::Composed,
        naming,
    )
    .expect("targets");
    (t, parts)
}

fn lm(k: usize) -> usize {
    common::space().landmark_sets().landmarks[k] as usize
}

fn gap(p: &[DVec3], a: usize, b: usize) -> f64 {
    p[lm(a)].distance(p[lm(b)])
}

/// Mean lid gap of the eye with landmarks 36-41 (`first = 36`) or 42-47.
fn lid_gap(p: &[DVec3], first: usize) -> f64 {
    0.5 * (gap(p, first + 1, first + 5) + gap(p, first + 2, first + 4))
}

/// Crossing pairs away from the lips (of the head and the reference).
fn crossings(p: &[DVec3]) -> usize {
    let space = common::space();
    let tris = &space.reference().triangles;
    let l = space.landmark_sets().landmarks;
    let lips: Vec<u32> = l[48..68].to_vec();
    let near = lip_triangles(p, tris, &lips, [l[48], l[54]], 0.25);
    let near_ref = lip_triangles(
        &space.reference().positions,
        tris,
        &lips,
        [l[48], l[54]],
        0.25,
    );
    count_crossing_triangle_pairs(p, tris, &|t| near[t] || near_ref[t])
}

struct Figures {
    mouth_gain: f64,
    blink_left: f64,
    blink_right: f64,
    smile_left_up: f64,
    smile_right_up: f64,
    jaw_crossings: usize,
    all_crossings: usize,
}

/// The landmark eye that ICT's subject-left eye is (36 or 42), and the
/// subject-left mouth corner (48 or 54), found on ICT's own meshes.
fn sides() -> (usize, usize) {
    let model = common::face_model();
    let neutral = &model.reference.positions;
    let blink = model.load_positions("eyeBlink_L").expect("eyeBlink_L");
    let left_eye = if lid_gap(&blink, 42) < lid_gap(&blink, 36) {
        42
    } else {
        36
    };
    let smile = model.load_positions("mouthSmile_L").expect("mouthSmile_L");
    let rise = |k: usize| smile[lm(k)].y - neutral[lm(k)].y;
    let left_corner = if rise(54) > rise(48) { 54 } else { 48 };
    (left_eye, left_corner)
}

fn figures(r: &FitResult, t: &ExpressionTargets) -> Figures {
    let p = &r.positions;
    let all_crossings = t
        .names
        .iter()
        .map(|n| crossings(&t.head_at(p, n, 1.0).expect(n)))
        .sum::<usize>();
    Figures {
        all_crossings,
        ..figures_without_all(r, t)
    }
}

/// [`figures`] without the sum over all targets (`all_crossings` 0).
fn figures_without_all(r: &FitResult, t: &ExpressionTargets) -> Figures {
    let (left_eye, left_corner) = sides();
    let right_eye = 78 - left_eye; // 36 <-> 42
    let right_corner = 102 - left_corner; // 48 <-> 54
    let p = &r.positions;
    let at = |name: &str| t.head_at(p, name, 1.0).expect(name);
    let eyes = gap(p, 36, 45);
    let jaw = at("jawOpen");
    let mouth_gain = (gap(&jaw, 66, 62) - gap(p, 66, 62)) / eyes;
    let blink_left = lid_gap(&at("eyeBlinkLeft"), left_eye) / lid_gap(p, left_eye);
    let blink_right = lid_gap(&at("eyeBlinkRight"), right_eye) / lid_gap(p, right_eye);
    let up =
        |q: &[DVec3], k: usize| r.camera.project_up(q[lm(k)]).y - r.camera.project_up(p[lm(k)]).y;
    let smile_left_up = up(&at("mouthSmileLeft"), left_corner);
    let smile_right_up = up(&at("mouthSmileRight"), right_corner);
    Figures {
        mouth_gain,
        blink_left,
        blink_right,
        smile_left_up,
        smile_right_up,
        jaw_crossings: crossings(&jaw),
        all_crossings: 0,
    }
}

#[test]
fn arkit_names_cover_ict() {
    let names: Vec<String> = targets(&fit_dev(1), Transfer::DeformationSpace).names;
    assert_eq!(names.len(), 51, "{names:?}");
    for n in [
        "eyeBlinkLeft",
        "jawOpen",
        "mouthSmileRight",
        "browInnerUp",
        "cheekPuff",
    ] {
        assert!(names.iter().any(|m| m == n), "{n} missing");
    }
    assert!(!names.iter().any(|m| m == "tongueOut"));
}

/// Crossing pairs away from the lips of each named target at weight 1.
fn target_crossings(r: &FitResult, t: &ExpressionTargets, names: &[&str]) -> Vec<usize> {
    names
        .iter()
        .map(|n| crossings(&t.head_at(&r.positions, n, 1.0).expect(n)))
        .collect()
}

/// Targets that must add no crossing triangle pairs away from the lips.
const CLEAN_TARGETS: [&str; 5] = [
    "jawOpen",
    "mouthSmileLeft",
    "mouthSmileRight",
    "browInnerUp",
    "mouthPucker",
];

#[test]
fn expressions_move_the_dev_caricatures_as_named() {
    let model = common::face_model();
    let ict_blinks: Vec<usize> = ["eyeBlink_L", "eyeBlink_R"]
        .iter()
        .map(|n| crossings(&model.load_positions(n).expect(n)))
        .collect();
    for n in common::DEV_IDS {
        let r = fit_dev(n);
        let t = targets(&r, Transfer::Composed);
        let f = figures_without_all(&r, &t);
        let clean = target_crossings(&r, &t, &CLEAN_TARGETS);
        let blink = target_crossings(&r, &t, &["eyeBlinkLeft", "eyeBlinkRight"]);
        eprintln!(
            "dev {n}: mouth +{:.2} eye dist, blink L {:.2} R {:.2}, smile up L {:.1} R {:.1} px, crossings {clean:?}, blinks {blink:?}",
            f.mouth_gain, f.blink_left, f.blink_right, f.smile_left_up, f.smile_right_up,
        );
        assert!(
            f.mouth_gain >= 0.25,
            "dev {n}: jawOpen opens by {}",
            f.mouth_gain
        );
        assert!(
            f.blink_left <= 0.25,
            "dev {n}: eyeBlinkLeft gap {}",
            f.blink_left
        );
        assert!(
            f.blink_right <= 0.25,
            "dev {n}: eyeBlinkRight gap {}",
            f.blink_right
        );
        assert!(f.smile_left_up > 0.0, "dev {n}: mouthSmileLeft");
        assert!(f.smile_right_up > 0.0, "dev {n}: mouthSmileRight");
        assert_eq!(crossings(&r.positions), 0, "dev {n}: the fit");
        for (name, c) in CLEAN_TARGETS.iter().zip(&clean) {
            assert_eq!(*c, 0, "dev {n}: {name} crosses {c} pairs");
        }
        // Closed lids touch, and ICT's own blinks cross (38 and 36 pairs):
        // each of the caricature's blinks crosses no more than ICT's.
        for (side, name) in ["eyeBlinkLeft", "eyeBlinkRight"].iter().enumerate() {
            assert!(
                blink[side] <= ict_blinks[side],
                "dev {n}: {name} crosses {} pairs against ICT's {}",
                blink[side],
                ict_blinks[side]
            );
        }
    }
}

#[test]
fn weight_zero_is_the_exported_head_and_parts_follow() {
    let r = fit_dev(3);
    let (t, _) = targets_with_parts(&r, ExpressionNames::Ict);
    assert_eq!(t.names, common::face_model().expression_names);
    // At weight 0 the target is the head: the deltas are what moves.
    let neutral = t.head_at(&r.positions, "jawOpen", 0.0).unwrap();
    assert_eq!(neutral, r.positions);
    // The teeth and the mouth socket follow jawOpen; the eyes follow the blink
    // (their sockets); no eye part moves with jawOpen alone.
    let jaw = t.names.iter().position(|n| n == "jawOpen").unwrap();
    let moved: Vec<_> = t
        .parts
        .iter()
        .filter(|p| p.targets.contains(&jaw))
        .map(|p| p.kind.name())
        .collect();
    assert!(moved.iter().any(|n| n.contains("teeth")), "{moved:?}");
    assert!(moved.iter().any(|n| n.contains("mouth")), "{moved:?}");
}

/// Camera rays 0.3 mm apart over `eye` (positions, cm) that see the
/// eyeball first outside the eye opening's rim `rim` (head vertices, in
/// loop order): the eyeball poking out through the lids. `view` turns head
/// and eyeball about the head's bounding-box centre before the fitted
/// camera looks.
fn eyeball_seen_through_the_lids(
    r: &FitResult,
    head: &[DVec3],
    eye: &[DVec3],
    eye_triangles: &[[u32; 3]],
    rim: &[u32],
    view: glam::DMat3,
) -> usize {
    use caricature3d::parts::CameraRays;
    use caricature3d::parts::eye_texture::inside_polygon;
    use glam::DVec2;
    let pivot = caricature3d::mesh::bounding_box_centre(head);
    let turn = |p: &DVec3| pivot + view * (*p - pivot);
    let head: Vec<DVec3> = head.iter().map(turn).collect();
    let eye: Vec<DVec3> = eye.iter().map(turn).collect();
    let tris = &common::space().reference().triangles;
    let rays = CameraRays::new(&r.camera, &[(&head[..], tris), (&eye[..], eye_triangles)]);
    let to_image = |p: DVec3| DVec2::from(r.camera.project(p));
    let rim: Vec<DVec2> = rim.iter().map(|&v| to_image(head[v as usize])).collect();
    let (mut lo, mut hi) = (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN));
    for p in &eye {
        lo = lo.min(to_image(*p));
        hi = hi.max(to_image(*p));
    }
    let step = 0.03 * r.camera.scale;
    let mut seen = 0;
    let mut y = lo.y;
    while y <= hi.y {
        let mut x = lo.x;
        while x <= hi.x {
            let on_eye = rays.first_hit([x, y]).is_some_and(|h| h.object == 1);
            if on_eye && !inside_polygon(&rim, DVec2::new(x, y)) {
                seen += 1;
            }
            x += step;
        }
        y += step;
    }
    seen
}

/// The eyeLook targets turn their eyeball about its centre by the stated
/// angle (30 degrees in/out, 25 up/down at weight 1), the gaze going up,
/// down, towards the nose (in) or away from it (out); the other eyeball
/// stays in place; the lids are kept off the turned eyeball: seen from the
/// fitted camera and from 20 degrees above, no eyeball shows outside the
/// eye opening (before the lids were kept off it, dev 3's left eye looking
/// down showed 33 and 106 such rays). docs/expressions.md, "Lids over a
/// turned eyeball", gives the figures on all ten.
#[test]
fn eye_look_targets_turn_the_eyeballs() {
    use caricature3d::expressions::{EYE_LOOK_HORIZONTAL_DEG, EYE_LOOK_VERTICAL_DEG};
    use caricature3d::parts::{PartKind, SCLERA_LEFT, eyeball_centre, place_parts};
    let r = fit_dev(3);
    let space = common::space();
    let (t, parts) = targets_with_parts(&r, ExpressionNames::Arkit);
    let placed = place_parts(&parts, &r.positions).expect("placed");
    let eyeball = |kind: PartKind| placed.iter().find(|p| p.kind == kind).unwrap();
    let eyeball_tris =
        |kind: PartKind| -> Vec<[u32; 3]> { parts.part(kind).unwrap().geometry.triangles.clone() };
    let centre_of = |kind: PartKind, p: &[DVec3]| eyeball_centre(p, &eyeball_tris(kind));
    let gaze = |kind: PartKind, p: &[DVec3]| {
        let iris = &p[SCLERA_LEFT.len()..];
        (iris.iter().copied().sum::<DVec3>() / iris.len() as f64 - centre_of(kind, p)).normalize()
    };
    for (side, kind, other) in [
        ("Left", PartKind::EyeLeft, PartKind::EyeRight),
        ("Right", PartKind::EyeRight, PartKind::EyeLeft),
    ] {
        let neutral = &eyeball(kind).positions;
        let centre = centre_of(kind, neutral);
        let outward = centre - centre_of(other, &eyeball(other).positions);
        let g0 = gaze(kind, neutral);
        // Crossing pairs between the head and this eyeball (the pairs of
        // the two together less each one's own: ICT's iris crosses its
        // sclera).
        let eye_tris = eyeball_tris(kind);
        let between = |head: &[DVec3], eye: &[DVec3]| -> usize {
            let count = caricature3d::mesh::count_crossing_triangle_pairs;
            let mut p = head.to_vec();
            p.extend_from_slice(eye);
            let mut tris = space.reference().triangles.clone();
            let n = head.len() as u32;
            tris.extend(eye_tris.iter().map(|t| t.map(|v| v + n)));
            count(&p, &tris, &|_| false)
                - count(head, &space.reference().triangles, &|_| false)
                - count(eye, &eye_tris, &|_| false)
        };
        let crossings_neutral = between(&r.positions, neutral);
        let mut worst = 0;
        for dir in ["Up", "Down", "In", "Out"] {
            let name = format!("eyeLook{dir}{side}");
            let k = t.names.iter().position(|n| *n == name).expect(&name);
            let part = t.part(kind).expect("eyeball targets");
            let j = part
                .targets
                .iter()
                .position(|&x| x == k)
                .unwrap_or_else(|| panic!("{name} does not move {kind:?}"));
            let turned: Vec<DVec3> = neutral
                .iter()
                .zip(&part.deltas[j])
                .map(|(p, d)| *p + *d)
                .collect();
            assert!(
                centre_of(kind, &turned).distance(centre) < 0.02,
                "{name}: the centre moved {} cm",
                centre_of(kind, &turned).distance(centre)
            );
            let g = gaze(kind, &turned);
            let angle = g0.angle_between(g).to_degrees();
            let expected = if dir == "Up" || dir == "Down" {
                EYE_LOOK_VERTICAL_DEG
            } else {
                EYE_LOOK_HORIZONTAL_DEG
            };
            // The stated angle is the reference eyeball's; a stretched
            // eyeball turns its iris by somewhat more or less.
            assert!(
                (angle - expected).abs() < 0.35 * expected,
                "{name}: turned {angle:.1} degrees"
            );
            let moved = g - g0;
            match dir {
                "Up" => assert!(moved.y > 0.0, "{name}: {moved}"),
                "Down" => assert!(moved.y < 0.0, "{name}: {moved}"),
                "Out" => assert!(moved.dot(outward) > 0.0, "{name}: {moved}"),
                _ => assert!(moved.dot(outward) < 0.0, "{name}: {moved}"),
            }
            // The other eyeball does not turn.
            if let Some(o) = t.part(other)
                && let Some(i) = o.targets.iter().position(|&x| x == k)
            {
                let most = o.deltas[i].iter().map(|d| d.length()).fold(0.0, f64::max);
                assert!(most < 0.05, "{name} moves the other eyeball {most} cm");
            }
            let head = t.head_at(&r.positions, &name, 1.0).unwrap();
            let crossings = between(&head, &turned);
            let unturned = between(&head, neutral);
            println!(
                "{name}: {angle:.1} degrees, head-eyeball crossings {crossings} (unturned {unturned}, neutral {crossings_neutral})"
            );
            worst = worst.max(crossings);
            let rim = &parts.eye_rims[if kind == PartKind::EyeLeft { 0 } else { 1 }];
            for (view, turn) in [
                ("front", glam::DMat3::IDENTITY),
                ("above", glam::DMat3::from_rotation_x(20f64.to_radians())),
            ] {
                let seen = eyeball_seen_through_the_lids(&r, &head, &turned, &eye_tris, rim, turn);
                assert_eq!(
                    seen, 0,
                    "{name}, from the {view}: the eyeball shows through the lids"
                );
            }
        }
        println!("{side}: worst {worst}, neutral {crossings_neutral}");
    }
}

/// The table of docs/expressions.md, "Measured": `cargo test --test expressions_dev -- --ignored --nocapture`.
#[test]
#[ignore]
fn expressions_table() {
    println!(
        "| dev | transfer | jawOpen mouth gain (eye dist) | blink L gap | blink R gap | smile L up (px) | smile R up (px) | jawOpen crossings | crossings, all 51 |"
    );
    let dev: Vec<u32> = std::env::var("DEV")
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or(common::DEV_IDS.to_vec());
    for n in dev {
        let r = fit_dev(n);
        for (name, tr) in [
            ("space", Transfer::DeformationSpace),
            ("composed", Transfer::Composed),
            ("projected", Transfer::Projected),
            ("naive", Transfer::Naive),
        ] {
            let f = figures(&r, &targets(&r, tr));
            println!(
                "| {n} | {name} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} | {} | {} |",
                f.mouth_gain,
                f.blink_left,
                f.blink_right,
                f.smile_left_up,
                f.smile_right_up,
                f.jaw_crossings,
                f.all_crossings
            );
        }
    }
}
