//! The one adapter from the shared scene model to the engine's [`Input`].

use std::collections::HashMap;

use glam::Vec3;

use crate::input::{DistantLight, Input, InputPatch, Measured, PointLight, SkyPatch, Spot};

/// Builds the engine input from a scene: every world polygon with its material's
/// reflectance and exitance (DESIGN §4); every measured luminaire (a component whose
/// photometry was read, [`scene::Object::luminaire`]) as a point source at its origin — or
/// points spread over its luminous opening — with its distribution turned as the component
/// is, flux `Φ × MF × colour`; and every point
/// and spot light that is on and not inside a measured luminaire (which overrides them),
/// with flux `luminous_flux × color × MF` per channel. MF is the maintenance factor of the
/// nearest enclosing component that declares one (`provis:maintenance-factor`), else 1.
/// Directional lights are distant lights of illuminance `intensity × D × color`, and the
/// sun of a scene placed on Earth ([`scene::Daylight`]) one more, white.
pub fn from_scene(scene: &scene::Scene) -> Input {
    let polygons = scene.world_polygons();
    let patches: Vec<InputPatch> = polygons
        .iter()
        .map(|p| {
            let m = scene.material(p.material);
            InputPatch {
                vertices: p.vertices,
                len: p.len,
                reflectance: m.reflectance,
                exitance: m.exitance,
                two_sided: p.two_sided,
                object: p.object.0,
            }
        })
        .collect();
    let luminaires: Vec<scene::ObjectId> = scene
        .objects()
        .filter(|(id, o)| o.luminaire.is_some() && scene.is_active(*id))
        .map(|(id, _)| id)
        .collect();
    let mut point_lights = Vec::new();
    let mut distant_lights = Vec::new();
    if !luminaires.is_empty() {
        let spans = object_spans(&polygons);
        point_lights.extend(
            luminaires
                .iter()
                .flat_map(|&id| measured_light(scene, id, &spans)),
        );
    }
    for (id, o) in scene.objects() {
        let scene::ObjectKind::Light(l) = &o.kind else {
            continue;
        };
        if !l.on
            || !scene.is_active(id)
            || (!luminaires.is_empty() && scene.in_measured_luminaire(id))
        {
            continue;
        }
        let world = scene.world_transform(id);
        let mf = maintenance_factor(scene, id);
        let flux = [
            l.luminous_flux * l.color[0] * mf,
            l.luminous_flux * l.color[1] * mf,
            l.luminous_flux * l.color[2] * mf,
        ];
        match l.kind {
            scene::LightKind::Point { location } => point_lights.push(PointLight::isotropic(
                world.transform_point3(location),
                flux,
            )),
            scene::LightKind::Spot {
                location,
                direction,
                beam_width,
                cut_off_angle,
            } => point_lights.push(PointLight {
                position: world.transform_point3(location),
                flux,
                spot: Some(Spot {
                    direction: world.transform_vector3(direction).normalize_or(Vec3::NEG_Z),
                    beam_width,
                    cut_off_angle,
                }),
                measured: None,
            }),
            scene::LightKind::Directional { direction } => distant_lights.push(DistantLight {
                direction: world.transform_vector3(direction).normalize_or(Vec3::NEG_Y),
                illuminance: l.color.map(|c| l.illuminance * c * mf),
                sky: None,
            }),
        }
    }
    if let Some(sun) = scene.daylight.as_ref().and_then(|d| d.sun) {
        distant_lights.push(DistantLight {
            direction: sun.direction,
            illuminance: [sun.illuminance_lux; 3],
            sky: None,
        });
    }
    if let Some(sky) = scene.sky.as_ref().and_then(|s| s.sky().ok()) {
        distant_lights.extend(sky_patches(&sky));
    }
    Input {
        patches,
        point_lights,
        distant_lights,
    }
}

/// The maintenance factor of the nearest component at or above `id` that declares one
/// (`provis:maintenance-factor`); 1 (a new installation) when none does.
fn maintenance_factor(scene: &scene::Scene, id: scene::ObjectId) -> f32 {
    (scene.ancestors(id))
        .find_map(|i| scene.get(i)?.component.as_ref()?.maintenance_factor)
        .unwrap_or(1.0)
}

/// Per object, the first and last index of its polygons in `world_polygons` and their
/// number.
fn object_spans(polygons: &[scene::WorldPolygon]) -> HashMap<u32, (u32, u32, u32)> {
    let mut spans: HashMap<u32, (u32, u32, u32)> = HashMap::new();
    for (k, p) in polygons.iter().enumerate() {
        let k = k as u32;
        let s = spans.entry(p.object.0).or_insert((k, k, 0));
        s.1 = k;
        s.2 += 1;
    }
    spans
}

/// The largest spacing, metres, of the points standing for a luminous opening: each is
/// then a point source from 5 × this on (the photometric "five-times rule"), 0.75 m.
pub const OPENING_SPACING_M: f64 = 0.15;

/// The most points along one side of a luminous opening (at most 4 × 4 per luminaire).
pub const OPENING_MAX_PER_SIDE: usize = 4;

/// The measured luminaire of component `id`: at its origin, its photometric frame turned
/// with it (the world transform's rotation; scale does not change a distribution), its
/// body the input patches of its subtree. A luminaire whose file gives a luminous opening
/// ([`photometry::Opening`]) is that many point sources spread over it
/// ([`OPENING_SPACING_M`] apart at most), each with the distribution and an equal share
/// of the flux: `I(γ, C) dA / A` from every part of the opening. None when it is switched
/// off: its subtree has light nodes and none is on.
fn measured_light(
    scene: &scene::Scene,
    id: scene::ObjectId,
    spans: &HashMap<u32, (u32, u32, u32)>,
) -> Vec<PointLight> {
    let Some(o) = scene.get(id) else {
        return Vec::new();
    };
    let Some(l) = o.luminaire.as_ref() else {
        return Vec::new();
    };
    let subtree = scene.subtree(id);
    let lights: Vec<bool> = (subtree.iter())
        .filter_map(|&i| match scene.get(i).map(|o| &o.kind) {
            Some(scene::ObjectKind::Light(l)) => Some(l.on),
            _ => None,
        })
        .collect();
    if !lights.is_empty() && !lights.iter().any(|&on| on) {
        return Vec::new();
    }
    let world = scene.world_transform(id);
    let (_, rotation, _) = world.to_scale_rotation_translation();
    let mf = maintenance_factor(scene, id);
    let colour = l.cct_k.map_or([1.0; 3], photometry::cct_to_rgb);
    let flux = colour.map(|c| (l.flux_lm * mf as f64 * c) as f32);
    // The subtree's polygons: contiguous in `world_polygons` (a depth-first walk).
    let (mut first, mut last, mut count) = (u32::MAX, 0u32, 0u32);
    for s in subtree.iter().filter_map(|i| spans.get(&i.0)) {
        (first, last, count) = (first.min(s.0), last.max(s.1), count + s.2);
    }
    let body = if count > 0 && last - first + 1 == count {
        (first, last + 1)
    } else {
        (0, 0)
    };
    let points = l
        .opening
        .sample_points(OPENING_SPACING_M, OPENING_MAX_PER_SIDE);
    let share = 1.0 / points.len() as f32;
    points
        .iter()
        .map(|&[x, z]| PointLight {
            position: world.transform_point3(Vec3::new(x as f32, 0.0, z as f32)),
            flux: flux.map(|f| f * share),
            spot: None,
            measured: Some(Measured {
                world_to_local: rotation.inverse().normalize(),
                distribution: l.distribution.clone(),
                distribution_flux: l.flux_lm,
                body,
            }),
        })
        .collect()
}

/// The rings of sky patches, zenith first: 15° of zenith angle each, with this many
/// patches around (the top ring's are triangles meeting at the zenith). The same count
/// in every ring: neighbours then share their corners, and the patches' edges (great
/// circles between the corners, as a point sees a polygon) tile the sky without gaps.
const SKY_RINGS: [usize; 6] = [24; 6];

/// The sky as patches ([`crate::SkyPatch`]), each of the sky's mean luminance over it (a
/// 4 × 4 midpoint rule in zenith angle and azimuth), and as a distant light from its
/// centre of illuminance `L Ω` (Ω = Δφ (cos θ₀ − cos θ₁)) for the elements.
fn sky_patches(sky: &sky::Sky) -> Vec<DistantLight> {
    let ring = 15f64.to_radians();
    let dir = |theta: f64, phi: f64| {
        [
            theta.sin() * phi.cos(),
            theta.cos(),
            theta.sin() * phi.sin(),
        ]
    };
    let v = |d: [f64; 3]| Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32);
    let mut out = Vec::new();
    for (r, &count) in SKY_RINGS.iter().enumerate() {
        let (t0, t1) = (r as f64 * ring, (r + 1) as f64 * ring);
        let dphi = std::f64::consts::TAU / count as f64;
        for k in 0..count {
            let (p0, p1) = (k as f64 * dphi, (k + 1) as f64 * dphi);
            let mut l = 0.0;
            for i in 0..4 {
                for j in 0..4 {
                    let t = t0 + (i as f64 + 0.5) / 4.0 * (t1 - t0);
                    let p = p0 + (j as f64 + 0.5) / 4.0 * (p1 - p0);
                    l += sky.luminance(dir(t, p)) / 16.0;
                }
            }
            let omega = dphi * (t0.cos() - t1.cos());
            let (corners, len) = if r == 0 {
                (
                    [v(dir(0.0, 0.0)), v(dir(t1, p0)), v(dir(t1, p1)), Vec3::ZERO],
                    3,
                )
            } else {
                (
                    [
                        v(dir(t0, p0)),
                        v(dir(t1, p0)),
                        v(dir(t1, p1)),
                        v(dir(t0, p1)),
                    ],
                    4,
                )
            };
            let centre = v(dir(0.5 * (t0 + t1), 0.5 * (p0 + p1)));
            out.push(DistantLight {
                direction: -centre,
                illuminance: [(l * omega) as f32; 3],
                sky: Some(SkyPatch {
                    corners,
                    len,
                    luminance: [l as f32; 3],
                }),
            });
        }
    }
    out
}
