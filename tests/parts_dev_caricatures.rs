//! The eyes and mouth parts on the ten dev caricatures, fitted as `fit`
//! does: seen from the fitted camera, the inside of each drawn eye shows its
//! eyeball and just outside it the skin; an open drawn mouth shows mouth
//! parts, and no teeth or gums show outside the lips; the eyeball's texel at
//! the drawn eye's centre has the image's colour there.
mod common;

use std::time::Instant;

use caricature3d::face_model::FACE_AREA_VERTICES;
use caricature3d::fitting::{FitPrecomputation, FitSettings, fit};
use caricature3d::io::image_file::load_image;
use caricature3d::landmarks::Landmarks;
use caricature3d::parts::mouth_texture::polygon_area;
use caricature3d::parts::{
    CameraRays, EYE_LANDMARKS, INNER_LIP_LANDMARKS, OUTER_LIP_LANDMARKS, PartKind, PartsModel,
    RayHit,
};
use caricature3d::pipeline::{AssembledHead, assemble_head};
use glam::DVec2;

const DEV: [u32; 10] = common::DEV_IDS;

fn inside(polygon: &[DVec2], q: DVec2) -> bool {
    caricature3d::parts::eye_texture::inside_polygon(polygon, q)
}

/// `polygon` scaled by `factor` about its centroid.
fn scaled(polygon: &[DVec2], factor: f64) -> Vec<DVec2> {
    caricature3d::geometry::polygon::scaled_about_centre(polygon, factor)
}

/// Grid points (about 12 across) inside `polygon`.
fn points_inside(polygon: &[DVec2]) -> Vec<DVec2> {
    let (lo, hi) = polygon.iter().fold(
        (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let step = ((hi - lo).max_element() / 12.0).max(0.5);
    let mut out = Vec::new();
    let mut y = lo.y + 0.5 * step;
    while y < hi.y {
        let mut x = lo.x + 0.5 * step;
        while x < hi.x {
            let q = DVec2::new(x, y);
            if inside(polygon, q) {
                out.push(q);
            }
            x += step;
        }
        y += step;
    }
    out.push(polygon.iter().copied().sum::<DVec2>() / polygon.len() as f64);
    out
}

/// The polygon's corners and edge midpoints.
fn outline_points(polygon: &[DVec2]) -> Vec<DVec2> {
    (0..polygon.len())
        .flat_map(|i| {
            let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
            [a, 0.5 * (a + b)]
        })
        .collect()
}

struct Fitted {
    n: u32,
    image: image::RgbaImage,
    landmarks: Vec<DVec2>,
    camera: caricature3d::fitting::Camera,
    landmark_vertices: [u32; 68],
    /// The fitted head (shape 11248, cm), before its lips go behind the
    /// teeth.
    positions: Vec<glam::DVec3>,
    head: AssembledHead,
    assemble_ms: f64,
}

/// The ten fits, made once for all the tests of this file.
fn fit_all() -> &'static [Fitted] {
    static FITTED: std::sync::OnceLock<Vec<Fitted>> = std::sync::OnceLock::new();
    FITTED.get_or_init(fit_each)
}

fn fit_each() -> Vec<Fitted> {
    let space = common::space();
    let pre = FitPrecomputation::new(space);
    let parts = PartsModel::new(common::face_model()).unwrap();
    DEV.iter()
        .map(|&n| {
            let (img, lmk) = common::dev_caricature(n);
            let image = load_image(&img).unwrap();
            let landmarks = Landmarks::read(&lmk).unwrap();
            let size = [image.width(), image.height()];
            let result = fit(
                space,
                &pre,
                &landmarks,
                size,
                &FitSettings::default(),
                None,
                &|| false,
            )
            .unwrap();
            let t = Instant::now();
            let head = assemble_head(space, Some(&parts), &result, &image, 1.0).unwrap();
            let assemble_ms = t.elapsed().as_secs_f64() * 1e3;
            Fitted {
                n,
                image,
                landmarks: landmarks.points.iter().map(|p| DVec2::from(*p)).collect(),
                camera: result.camera,
                landmark_vertices: result.landmark_vertices,
                positions: result.positions,
                head,
                assemble_ms,
            }
        })
        .collect()
}

/// The texel (sRGB) of `object`'s texture at `hit` (a hit on one of its
/// triangles).
fn texel_at(object: &caricature3d::pipeline::NamedObject, hit: &RayHit) -> [u8; 3] {
    let seamed = object.uv.as_ref().unwrap();
    let (t, uv) = (seamed.triangles[hit.triangle], &seamed.uv);
    let (mut u, mut v) = (0.0, 0.0);
    for k in 0..3 {
        u += hit.barycentric[k] * uv[t[k] as usize][0] as f64;
        v += hit.barycentric[k] * uv[t[k] as usize][1] as f64;
    }
    let tex = object.material.texture.as_ref().unwrap();
    let p = tex
        .get_pixel(
            ((u * tex.width() as f64) as u32).min(tex.width() - 1),
            (((1.0 - v) * tex.height() as f64) as u32).min(tex.height() - 1),
        )
        .0;
    [p[0], p[1], p[2]]
}

/// Whether `colour` lies within 20 of the range of the image's colours in
/// the 5x5 pixels around `q` (image pixels).
fn near_image_colour(image: &image::RgbaImage, q: DVec2, colour: [u8; 3]) -> bool {
    let (mut lo, mut hi) = ([255u8; 3], [0u8; 3]);
    for dy in -2i64..=2 {
        for dx in -2i64..=2 {
            let x = (q.x as i64 + dx).clamp(0, image.width() as i64 - 1) as u32;
            let y = (q.y as i64 + dy).clamp(0, image.height() as i64 - 1) as u32;
            let p = image.get_pixel(x, y).0;
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    (0..3).all(|k| colour[k] as i32 >= lo[k] as i32 - 20 && colour[k] as i32 <= hi[k] as i32 + 20)
}

/// The rays of `camera` (the fitted one, or it turned) against every
/// object of `f`'s head, and the objects' names.
fn rays_of<'a>(
    f: &'a Fitted,
    camera: &caricature3d::fitting::Camera,
) -> (CameraRays, Vec<&'a str>) {
    let objects: Vec<(&[glam::DVec3], &[[u32; 3]])> = f
        .head
        .objects
        .iter()
        .map(|o| (&o.positions[..], &o.triangles[..]))
        .collect();
    let names = f.head.objects.iter().map(|o| o.name.as_str()).collect();
    (CameraRays::new(camera, &objects), names)
}

#[test]
fn the_parts_show_through_the_drawn_openings_and_nowhere_else() {
    let fitted = fit_all();
    let (mut eye_in, mut eye_in_ok, mut eye_out, mut eye_out_ok) = (0, 0, 0, 0);
    let (mut mouth_in, mut mouth_in_ok, mut open_mouths) = (0, 0, 0);
    let mut in_opening = 0;
    let mut teeth_outside = Vec::new();
    let mut through: Vec<(u32, DVec2)> = Vec::new();
    let mut texel_failures = Vec::new();
    for f in fitted {
        let (rays, names) = rays_of(f, &f.camera);
        let hit_name = |q: DVec2| rays.first_hit(q.to_array()).map(|h| names[h.object]);
        let eyes: Vec<Vec<DVec2>> = EYE_LANDMARKS
            .iter()
            .map(|r| r.clone().map(|k| f.landmarks[k]).collect())
            .collect();
        let brows: Vec<DVec2> = (17..27).map(|k| f.landmarks[k]).collect();
        let brow_low = brows.iter().map(|p| p.y).fold(f64::MIN, f64::max);
        for (side, eye) in eyes.iter().enumerate() {
            let eyeball = [PartKind::EyeLeft, PartKind::EyeRight][side].name();
            let (mut ok, mut total) = (0, 0);
            for q in points_inside(&scaled(eye, 0.7)) {
                total += 1;
                if hit_name(q) == Some(eyeball) {
                    ok += 1;
                }
            }
            eprintln!("{}: {eyeball} inside {ok}/{total}", f.n);
            eye_in += total;
            eye_in_ok += ok;
            let other = scaled(&eyes[1 - side], 1.3);
            let (mut ok, mut total) = (0, 0);
            for q in outline_points(&scaled(eye, 1.3)) {
                // Skip points in the other eye or at the brows' height.
                if inside(&other, q) || q.y < brow_low {
                    continue;
                }
                let h = hit_name(q);
                if h == Some("head") {
                    total += 1;
                    ok += 1;
                    continue;
                }
                // Where the head alone shows only the back of the head (2 cm
                // or more behind the hit), the point lies in the head's own
                // eye opening (it reaches past the drawn corners): the
                // eyeball rightly fills it. Elsewhere the hit came through
                // the lids.
                let head = &f.head.objects[0];
                let alone =
                    CameraRays::new(&f.camera, &[(&head.positions[..], &head.triangles[..])]);
                let behind = alone.first_hit(q.to_array()).map(|h| h.depth_cm);
                let front = rays.first_hit(q.to_array()).map(|h| h.depth_cm);
                if let (Some(b), Some(f)) = (behind, front)
                    && b < f - 2.0
                {
                    in_opening += 1;
                    continue;
                }
                total += 1;
                eprintln!(
                    "{}: {eyeball} outside at {q:?} hit {h:?} at depth {front:?}, head alone {behind:?}",
                    f.n
                );
            }
            eye_out += total;
            eye_out_ok += ok;
            // The eyeball's texel at the drawn eye's centre has the image's colour.
            let c = eye.iter().copied().sum::<DVec2>() / 6.0;
            let hit = rays.first_hit(c.to_array()).unwrap();
            let object = &f.head.objects[hit.object];
            if object.name == eyeball {
                let texel = texel_at(object, &hit);
                let within = near_image_colour(&f.image, c, texel);
                eprintln!("{}: {eyeball} centre texel {:?}", f.n, &texel[..3]);
                if !within {
                    texel_failures.push((f.n, eyeball));
                }
            } else {
                texel_failures.push((f.n, eyeball));
            }
        }
        // The mouth.
        let inner: Vec<DVec2> = INNER_LIP_LANDMARKS.map(|k| f.landmarks[k]).collect();
        let outer: Vec<DVec2> = OUTER_LIP_LANDMARKS.map(|k| f.landmarks[k]).collect();
        let open = polygon_area(&inner) / polygon_area(&outer);
        if open > 0.15 {
            open_mouths += 1;
            let (mut ok, mut total) = (0, 0);
            let mut lips = 0;
            for q in points_inside(&scaled(&inner, 0.7)) {
                total += 1;
                match rays.first_hit(q.to_array()) {
                    Some(h)
                        if matches!(names[h.object], "mouth_socket" | "gums_tongue" | "teeth") =>
                    {
                        ok += 1
                    }
                    // The head's own lips, where a thick lip's inner surface
                    // rolls into the opening (ICT's face area, 0-9408).
                    Some(h)
                        if names[h.object] == "head"
                            && common::space().reference().triangles[h.triangle]
                                .iter()
                                .all(|&v| (v as usize) < FACE_AREA_VERTICES) =>
                    {
                        lips += 1
                    }
                    _ => through.push((f.n, q)),
                }
            }
            eprintln!(
                "{}: open mouth ({open:.2}) inside {ok}/{total} mouth parts, {lips} the lips' inner surface",
                f.n
            );
            mouth_in += total;
            mouth_in_ok += ok;
        }
        for q in outline_points(&scaled(&outer, 1.15)) {
            if let Some(h @ ("teeth" | "gums_tongue")) = hit_name(q) {
                teeth_outside.push((f.n, h, q));
            }
        }
        eprintln!(
            "{}: assembled in {:.0} ms ({:?})",
            f.n, f.assemble_ms, f.head.timing_ms
        );
    }
    let rate = |ok: usize, total: usize| ok as f64 / total.max(1) as f64;
    eprintln!(
        "eyes inside {eye_in_ok}/{eye_in} ({:.3}), outside {eye_out_ok}/{eye_out} ({:.3}) \
         and {in_opening} in the head's own opening; \
         open mouths {open_mouths}, inside {mouth_in_ok}/{mouth_in} ({:.3}); \
         teeth outside the lips {}",
        rate(eye_in_ok, eye_in),
        rate(eye_out_ok, eye_out),
        rate(mouth_in_ok, mouth_in),
        teeth_outside.len()
    );
    assert!(rate(eye_in_ok, eye_in) >= 0.97, "eyeball inside the eyes");
    assert!(
        rate(eye_out_ok, eye_out) >= 0.97,
        "skin just outside the eyes"
    );
    assert!(open_mouths >= 1, "no open mouth among the dev caricatures");
    assert!(
        through.is_empty(),
        "rays inside open mouths that reach the back of the head or nothing: {through:?}"
    );
    assert!(
        rate(mouth_in_ok, mouth_in) >= 0.85,
        "mouth parts in open mouths"
    );
    assert!(
        teeth_outside.is_empty(),
        "teeth or gums outside the lips: {teeth_outside:?}"
    );
    assert!(
        texel_failures.is_empty(),
        "eye centre texels: {texel_failures:?}"
    );
}

/// An open drawn mouth shows what is drawn there: where a ray through the
/// drawn opening meets a mouth part, that part's texel is the image's
/// colour at the ray (within 20 of the 5x5 pixels around it) for at least
/// 95% of the rays. A mouth drawn open without teeth (dev 44, a baby) shows
/// no white teeth from any side: before the mouth parts took the drawing's
/// colours, ICT's teeth (luminance 230) filled its front and side views. A
/// mouth drawn closed keeps its parts' plain colours (ICT's teeth, for an
/// expression that opens the jaw).
#[test]
fn open_mouths_show_the_drawing_on_the_mouth_parts() {
    let (mut total, mut ok, mut closed) = (0, 0, 0);
    for f in fit_all() {
        let inner: Vec<DVec2> = INNER_LIP_LANDMARKS.map(|k| f.landmarks[k]).collect();
        let outer: Vec<DVec2> = OUTER_LIP_LANDMARKS.map(|k| f.landmarks[k]).collect();
        if polygon_area(&inner) / polygon_area(&outer) <= 0.15 {
            let teeth = f.head.object("teeth").unwrap();
            assert!(teeth.material.texture.is_none(), "dev {}: closed", f.n);
            assert_eq!(
                teeth.material.base_colour_srgb,
                caricature3d::pipeline::part_colour(PartKind::Teeth)
            );
            closed += 1;
            continue;
        }
        let (rays, names) = rays_of(f, &f.camera);
        let (mut t, mut k) = (0, 0);
        for q in points_inside(&scaled(&inner, 0.7)) {
            let Some(hit) = rays.first_hit(q.to_array()) else {
                continue;
            };
            if !matches!(names[hit.object], "mouth_socket" | "gums_tongue" | "teeth") {
                continue;
            }
            t += 1;
            if near_image_colour(&f.image, q, texel_at(&f.head.objects[hit.object], &hit)) {
                k += 1;
            }
        }
        eprintln!("{}: mouth texels like the drawing {k}/{t}", f.n);
        total += t;
        ok += k;
        if f.n == 44 {
            // ICT's teeth colour, within 20 on each channel.
            let ict = caricature3d::pipeline::part_colour(PartKind::Teeth);
            let like_ict = |p: [u8; 3]| (0..3).all(|k| (p[k] as i32 - ict[k] as i32).abs() <= 20);
            let teeth = f.head.object("teeth").unwrap();
            let tex = teeth.material.texture.as_ref().unwrap();
            let white = tex
                .pixels()
                .filter(|p| like_ict([p[0], p[1], p[2]]))
                .count();
            let share = white as f64 / (tex.width() * tex.height()) as f64;
            eprintln!(
                "44: teeth texels like ICT's teeth {share:.4}, plain colour {:?}",
                teeth.material.base_colour_srgb
            );
            assert!(share < 0.01, "dev 44 shows white teeth: {share:.4}");
            assert!(!like_ict(teeth.material.base_colour_srgb));
        }
    }
    assert!(closed >= 1, "no closed mouth among the dev caricatures");
    assert!(total > 100, "too few rays met the mouth parts: {total}");
    assert!(
        ok as f64 >= 0.95 * total as f64,
        "mouth texels like the drawing: {ok}/{total}"
    );
}

/// The gums, tongue and mouth socket stay under the skin of the cheeks and
/// chin: none of their triangles crosses a head triangle away from the
/// mouth opening (all its vertices away from it). Before the parts were
/// kept under the skin, dev 13's wide grin carried its gums out through
/// the far cheek (57 crossing pairs, a pink spot in the three-quarter
/// view).
#[test]
fn the_mouth_parts_stay_under_the_cheeks() {
    let parts = PartsModel::new(common::face_model()).unwrap();
    // Away from the opening: farther than 0.35 of the rim's width from the
    // mouth rim, on the reference (however far from the mouth).
    let reference = &parts.head_reference;
    let rim: Vec<glam::DVec3> = parts
        .mouth_rim
        .iter()
        .map(|&v| reference[v as usize])
        .collect();
    let width = rim.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max)
        - rim.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
    let skin: std::collections::HashSet<u32> = (0..reference.len() as u32)
        .filter(|&v| {
            rim.iter()
                .all(|r| r.distance(reference[v as usize]) > 0.35 * width)
        })
        .collect();
    let mut crossing = Vec::new();
    for f in fit_all() {
        let head = &f.head.objects[0];
        for o in f.head.objects.iter().filter(|o| {
            o.name == PartKind::GumsTongue.name() || o.name == PartKind::MouthSocket.name()
        }) {
            let mut positions = head.positions.clone();
            let base = positions.len() as u32;
            positions.extend_from_slice(&o.positions);
            let head_triangles = head.triangles.len();
            let mut triangles = head.triangles.clone();
            triangles.extend(o.triangles.iter().map(|t| t.map(|v| v + base)));
            let skip = |t: usize| {
                t < head_triangles && !head.triangles[t].iter().all(|v| skin.contains(v))
            };
            let pairs = caricature3d::mesh::crossing_triangle_pairs(&positions, &triangles, &skip);
            let through = pairs
                .iter()
                .filter(|(a, b)| (*a < head_triangles) != (*b < head_triangles))
                .count();
            crossing.push((f.n, o.name.clone(), through));
        }
    }
    let total: usize = crossing.iter().map(|c| c.2).sum();
    assert_eq!(total, 0, "mouth parts through the skin: {crossing:?}");
}

/// The two rows of teeth never close into each other: on every dev
/// caricature the triangles of the upper and lower rows cross in at most as
/// many pairs as in ICT's own neutral occlusion (where the rows already
/// touch), and the lower row's front teeth grow no wider than the upper's
/// across the fitted image (each row's teeth within 1 cm of its front in
/// ICT's placement on the same head, their extent there against ICT's;
/// along the image and in depth each row goes to its own drawn line and
/// lip by design). Each row used to follow its own
/// least-squares similarity of the skin around it: the lower row closed
/// into the upper one by 1,096-1,508 crossing pairs on the closed mouths of
/// dev 1, 3 and 30, and on dev 44's open mouth its incisors stood above the
/// upper ones (244 pairs, a ragged bite in the three-quarter view).
#[test]
fn the_rows_of_teeth_do_not_close_into_each_other() {
    let parts = PartsModel::new(common::face_model()).unwrap();
    let teeth = parts.part(PartKind::Teeth).unwrap();
    let upper_len = caricature3d::parts::UPPER_TEETH.len();
    let triangles = &teeth.geometry.triangles;
    let upper = |t: usize| triangles[t].iter().all(|&v| (v as usize) < upper_len);
    let between_rows = |positions: &[glam::DVec3]| {
        caricature3d::mesh::crossing_triangle_pairs(positions, triangles, &|_| false)
            .iter()
            .filter(|(a, b)| upper(*a) != upper(*b))
            .count()
    };
    let occlusion = between_rows(&teeth.geometry.positions);
    assert!(occlusion > 0, "ICT's rows should touch in its neutral");
    let mut failures = Vec::new();
    for f in fit_all() {
        let placed = f.head.object(PartKind::Teeth.name()).unwrap();
        let crossing = between_rows(&placed.positions);
        let icts = caricature3d::parts::place_parts(&parts, &f.positions).unwrap();
        let icts = &icts
            .iter()
            .find(|p| p.kind == PartKind::Teeth)
            .unwrap()
            .positions;
        // The front teeth's extent across the fitted image over ICT's.
        let (right, towards) = (f.camera.rotation.row(0), f.camera.towards_viewer());
        let size = |rows: &[glam::DVec3], before: &[glam::DVec3]| {
            let front = before
                .iter()
                .map(|p| p.dot(towards))
                .fold(f64::MIN, f64::max);
            let shown: Vec<usize> = (0..before.len())
                .filter(|&k| before[k].dot(towards) >= front - 1.0)
                .collect();
            let extent = |points: &[glam::DVec3]| {
                let across = shown.iter().map(|&k| points[k].dot(right));
                across.clone().fold(f64::MIN, f64::max) - across.fold(f64::MAX, f64::min)
            };
            extent(rows) / extent(before)
        };
        let (icts_upper, icts_lower) = icts.split_at(upper_len);
        let (up, low) = placed.positions.split_at(upper_len);
        let (s_up, s_low) = (size(up, icts_upper), size(low, icts_lower));
        // Within 0.1%: a drawn grin's teeth move the front teeth more than
        // the back ones, row by row alike.
        if crossing > occlusion || s_low > s_up * (1.0 + 1e-3) {
            failures.push((f.n, crossing, s_up, s_low));
        }
    }
    assert!(
        failures.is_empty(),
        "rows closed into each other (ICT's occlusion: {occlusion} pairs), \
         or a lower row larger than the upper (dev, pairs, sizes): {failures:?}"
    );
}

/// On ICT's own jawOpen head the lower teeth, placed as a jaw from the
/// head alone (the lips' turn about the hinge), land where ICT's jawOpen
/// puts its lower teeth: 0.9 mm RMS here against the 3.1 cm they move.
#[test]
fn on_icts_own_jaw_open_the_lower_teeth_move_as_icts() {
    let model = common::face_model();
    let parts = PartsModel::new(model).unwrap();
    let all = model.load_all_positions("jawOpen").unwrap();
    let head = &all[..caricature3d::face_model::KEPT_VERTICES];
    let placed = caricature3d::parts::place_parts(&parts, head).unwrap();
    let teeth = placed.iter().find(|p| p.kind == PartKind::Teeth).unwrap();
    let range = PartKind::Teeth.ict_vertices();
    let ict = &all[range.start as usize..range.end as usize];
    let upper_len = caricature3d::parts::UPPER_TEETH.len();
    let rms = |a: &[glam::DVec3], b: &[glam::DVec3]| {
        (a.iter()
            .zip(b)
            .map(|(x, y)| x.distance_squared(*y))
            .sum::<f64>()
            / a.len() as f64)
            .sqrt()
    };
    let neutral = &parts.part(PartKind::Teeth).unwrap().geometry.positions;
    let moved = rms(&neutral[upper_len..], &ict[upper_len..]);
    let off = rms(&teeth.positions[upper_len..], &ict[upper_len..]);
    assert!(
        moved > 2.0,
        "ICT's jawOpen moves the lower teeth {moved} cm"
    );
    assert!(
        off < 0.2,
        "lower teeth {off} cm RMS from ICT's jawOpen (they move {moved} cm)"
    );
}

/// `camera` turned by `turn` (in the camera's own frame: about its vertical
/// axis for left and right, its horizontal axis for down) about `pivot`
/// (cm), which keeps its image point.
fn turned(
    camera: &caricature3d::fitting::Camera,
    turn: glam::DMat3,
    pivot: glam::DVec3,
) -> caricature3d::fitting::Camera {
    let mut c = *camera;
    c.rotation = turn * camera.rotation;
    c.translation_up += camera.project_up(pivot) - c.project_up(pivot);
    c
}

/// On the dev caricatures whose drawn mouth shows teeth (a grin's: 10,
/// 13, 21 and 23), rays through the drawn opening where the drawing is
/// teeth-light (luminance at least 150, nearly white: CIE a* at most 15,
/// chroma at most 32, not the tongue) meet the teeth object, not the
/// lips' skin or the socket behind: from the fitted camera, and from it
/// turned 20 degrees left, right and down about the opening, at least 80% (from above 78%)
/// of the rays in each view. Each ray passes through the point the fitted
/// camera's ray meets at the opening's depth (the inner lips' mean).
/// With ICT's small, set-back teeth about half the fitted camera's rays met
/// the head's inner lips, where the drawn teeth were baked
/// ([`MIN_RAYS_ON_TEETH`], [`MIN_RAYS_ON_TEETH_FROM_ABOVE`]).
#[test]
fn a_drawn_grins_teeth_are_on_the_teeth_from_four_views() {
    let turns = [
        ("fitted", glam::DMat3::IDENTITY),
        ("left", glam::DMat3::from_rotation_y(20f64.to_radians())),
        ("right", glam::DMat3::from_rotation_y(-20f64.to_radians())),
        ("down", glam::DMat3::from_rotation_x(20f64.to_radians())),
    ];
    let mut hits = [(0usize, 0usize); 4];
    let mut grins = Vec::new();
    for f in fit_all() {
        let inner: Vec<DVec2> = INNER_LIP_LANDMARKS.map(|k| f.landmarks[k]).collect();
        let grid = points_inside(&scaled(&inner, 0.9));
        let light: Vec<DVec2> = grid
            .iter()
            .copied()
            .filter(|q| {
                let c = caricature3d::io::image_file::sample_bilinear(&f.image, q.to_array());
                let lab = caricature3d::fitting::skin::srgb_to_lab([c[0], c[1], c[2]]);
                0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2] >= 150.0
                    && lab[1] <= 15.0
                    && lab[1].hypot(lab[2]) <= 32.0
            })
            .collect();
        if light.len() < 10 || (light.len() as f64) < 0.1 * grid.len() as f64 {
            continue;
        }
        grins.push(f.n);
        let head = &f.head.objects[0];
        let cam = &f.camera;
        let towards = cam.towards_viewer();
        let rim: Vec<glam::DVec3> = INNER_LIP_LANDMARKS
            .map(|k| head.positions[f.landmark_vertices[k] as usize])
            .collect();
        let depth = rim.iter().map(|p| p.dot(towards)).sum::<f64>() / rim.len() as f64;
        let pivot = rim.iter().copied().sum::<glam::DVec3>() / rim.len() as f64;
        // The point at the opening's depth whose image point is q.
        let at_opening = |q: DVec2| {
            let in_camera = glam::DVec3::new(
                (q.x - cam.translation_up.x) / cam.scale,
                (-q.y - cam.translation_up.y) / cam.scale,
                depth,
            );
            cam.rotation.transpose() * in_camera
        };
        for (k, (name, turn)) in turns.iter().enumerate() {
            let view = turned(cam, *turn, pivot);
            let (rays, names) = rays_of(f, &view);
            let hit: Vec<Option<&str>> = light
                .iter()
                .map(|q| {
                    rays.first_hit(view.project(at_opening(*q)))
                        .map(|h| names[h.object])
                })
                .collect();
            let ok = hit.iter().filter(|h| **h == Some("teeth")).count();
            let mut missed: Vec<&str> = hit
                .iter()
                .flatten()
                .copied()
                .filter(|n| *n != "teeth")
                .collect();
            missed.sort_unstable();
            missed.dedup();
            eprintln!(
                "dev {}: {name}: {ok}/{} rays on the teeth (others on {missed:?}; teeth scaled {:?})",
                f.n,
                light.len(),
                f.head.teeth_fit.map(|t| t.scale)
            );
            hits[k].0 += ok;
            hits[k].1 += light.len();
        }
    }
    assert!(
        grins.len() >= 3,
        "grins among the dev caricatures: {grins:?}"
    );
    let rates: Vec<(&str, f64)> = turns
        .iter()
        .zip(hits)
        .map(|((name, _), (ok, total))| (*name, ok as f64 / total.max(1) as f64))
        .collect();
    eprintln!("rays on the teeth by view: {rates:?}");
    assert!(
        rates.iter().all(|(name, rate)| *rate
            >= if *name == "down" {
                MIN_RAYS_ON_TEETH_FROM_ABOVE
            } else {
                MIN_RAYS_ON_TEETH
            }),
        "rays on the teeth by view: {rates:?}"
    );
}

/// The share of a drawn grin's teeth-light rays that meet the teeth from
/// the fitted camera and from it turned left and right: 0.88, 0.85 and
/// 0.83 on the dev caricatures (0.24 to 0.28 with ICT's placement, 0.44 to
/// 0.67 with the teeth moved to one depth, the lips' inner skin left in
/// front of them). The rays that miss meet the gums and the socket beside
/// and above the teeth.
const MIN_RAYS_ON_TEETH: f64 = 0.8;
/// The same from the camera turned down (looking from above): 0.79. There
/// the upper lip's outer skin covers the top of the upper teeth on dev
/// 21's small mouth, as a lip does.
const MIN_RAYS_ON_TEETH_FROM_ABOVE: f64 = 0.78;

/// Winks and squints keep the eyeball behind the lids: on the ten dev
/// caricatures, and on each with its right eye (landmarks 36-41) drawn
/// squinting (squashed to a quarter of its height about its middle), no
/// ray from the fitted camera just outside a drawn eye hits its eyeball.
/// Just outside: the drawn eye's outline (the smooth curve through its six
/// landmarks, 48 points) moved out from its centre by 1.5 px or 5% of the
/// eye's width, whichever is more. Before the lids were closed to the
/// drawn eye, the head's own opening reached past it: every squint showed
/// its eyeball there (1 to 14 of the 48 rays), and one drawn eye (dev
/// 21's right, 1 ray).
#[test]
fn squints_and_winks_keep_the_eyeball_behind_the_lids() {
    let space = common::space();
    let pre = FitPrecomputation::new(space);
    let parts = PartsModel::new(common::face_model()).unwrap();
    let mut failures = Vec::new();
    let mut rays_cast = 0;
    for &n in &DEV {
        let (img, lmk) = common::dev_caricature(n);
        let image = load_image(&img).unwrap();
        let drawn = Landmarks::read(&lmk).unwrap();
        for squint in [false, true] {
            let mut landmarks = drawn.clone();
            if squint {
                let middle = (36..42).map(|k| landmarks.points[k][1]).sum::<f64>() / 6.0;
                for k in 36..42 {
                    landmarks.points[k][1] = middle + 0.25 * (landmarks.points[k][1] - middle);
                }
            }
            let size = [image.width(), image.height()];
            let settings = FitSettings::default();
            let result = fit(space, &pre, &landmarks, size, &settings, None, &|| false).unwrap();
            let head = assemble_head(space, Some(&parts), &result, &image, 1.0).unwrap();
            let objects: Vec<(&[glam::DVec3], &[[u32; 3]])> = head
                .objects
                .iter()
                .map(|o| (&o.positions[..], &o.triangles[..]))
                .collect();
            let rays = CameraRays::new(&result.camera, &objects);
            for (side, range) in EYE_LANDMARKS.iter().enumerate() {
                let eye: Vec<DVec2> = range
                    .clone()
                    .map(|k| DVec2::from(landmarks.points[k]))
                    .collect();
                let outline = caricature3d::parts::drawn_eye_outline(&eye);
                let centre = eye.iter().copied().sum::<DVec2>() / 6.0;
                let out_px = (0.05 * eye[0].distance(eye[3])).max(1.5);
                let eyeball = [PartKind::EyeLeft, PartKind::EyeRight][side].name();
                let on_eyeball = outline
                    .iter()
                    .map(|q| *q + (*q - centre).normalize_or_zero() * out_px)
                    .filter(|q| {
                        rays.first_hit(q.to_array())
                            .is_some_and(|h| head.objects[h.object].name == eyeball)
                    })
                    .count();
                rays_cast += outline.len();
                if on_eyeball > 0 {
                    failures.push((n, squint, eyeball, on_eyeball));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "rays just outside a drawn eye on its eyeball (dev, squint, eye, rays of 48): \
         {failures:?} ({rays_cast} rays cast)"
    );
}
