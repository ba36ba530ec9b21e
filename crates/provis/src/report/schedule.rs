//! The luminaire schedule: which luminaires light the scene, how many of each, their
//! power, flux and efficacy, and the installation's power density.
//!
//! A **luminaire** is a component instance (`provis:component`, `provis:power-w`, …,
//! [`scene::Component::is_instance`]) whose subtree emits light — a measured distribution
//! (`provis:photometry`), a `PointLight` or `SpotLight` switched on, or an emitting surface —
//! or such an emitter outside every instance, on its own. The sun (`DirectionalLight`) and
//! the sky are daylight, not luminaires.
//!
//! Its rated flux Φ is the component's `provis:flux-lm` when it declares one, else the
//! measured luminaire's (`∮ I dω`, [`photometry::Luminaire::flux_lm`]), else the sum of its
//! lights' flux and its surfaces' `M · A` (the Rec. 709 luminance of the exitance M times the
//! area). Its power is `provis:power-w`, else the photometric file's input watts. Types are
//! the component id, else the photometric file, else the kind of emitter with its flux.
//!
//! The **power density** is the installed power over the working planes' area (the task
//! areas laid over a floor, `height_m > 0`, border included), W/m², and the **normalised
//! power density** that per 100 lx of their maintained illuminance, W/m²/100 lx (EN 15193's
//! and lighting reports' figure of merit, the area-weighted Ē_m of those planes).

use std::collections::BTreeMap;

use scene::{ObjectId, ObjectKind, Scene};
use serde::Serialize;

use crate::export::tone::luminance;

/// One type of luminaire in the schedule.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LuminaireType {
    /// The type: component id, photometric file, or kind of emitter.
    pub name: String,
    /// How many.
    pub count: usize,
    /// The instances' names.
    pub objects: Vec<String>,
    /// Power of one, W (`None` when unknown).
    pub power_w: Option<f64>,
    /// Rated luminous flux of one, lm.
    pub flux_lm: f64,
    /// Luminous efficacy Φ / P, lm/W (`None` without a power).
    pub efficacy_lm_per_w: Option<f64>,
    /// The maintenance factor one declares (`provis:maintenance-factor`).
    pub maintenance_factor: Option<f64>,
    /// The photometric file, as the scene names it.
    pub photometry: Option<String>,
    /// The file's luminaire name.
    pub catalogue: Option<String>,
    /// Correlated colour temperature, K, when the photometry names one.
    pub cct_k: Option<f64>,
}

/// The schedule and the installation's totals.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Schedule {
    /// The luminaire types, by name.
    pub types: Vec<LuminaireType>,
    /// All luminaires.
    pub count: usize,
    /// Installed power, W (of the luminaires whose power is known).
    pub power_w: f64,
    /// Luminaires without a known power.
    pub unknown_power: usize,
    /// Installed rated flux, lm.
    pub flux_lm: f64,
    /// The working planes' area the density is taken over, m² (`None`: no working plane).
    pub area_m2: Option<f64>,
    /// Installed power over that area, W/m².
    pub power_density_w_m2: Option<f64>,
    /// Power density per 100 lx of the planes' maintained illuminance, W/m²/100 lx.
    pub normalised_w_m2_100lx: Option<f64>,
}

/// One luminaire as found in the scene, before grouping.
struct Found {
    object: ObjectId,
    flux_lm: f64,
}

/// The schedule of `scene`'s luminaires. `planes`: each working plane's area (m²) and
/// maintained illuminance (lx), for the density.
pub fn schedule(scene: &Scene, planes: &[(f64, f64)]) -> Schedule {
    let mut found: BTreeMap<ObjectId, Found> = BTreeMap::new();
    let mut add = |scene: &Scene, at: ObjectId, flux: f64| {
        let unit = luminaire_of(scene, at);
        found
            .entry(unit)
            .or_insert(Found {
                object: unit,
                flux_lm: 0.0,
            })
            .flux_lm += flux;
    };
    for (id, o) in scene.objects() {
        if !scene.is_active(id) {
            continue;
        }
        if let Some(l) = &o.luminaire {
            add(scene, id, l.flux_lm);
        }
        if let ObjectKind::Light(l) = &o.kind {
            let daylight = matches!(l.kind, scene::LightKind::Directional { .. });
            if l.on && l.intensity > 0.0 && !daylight && !scene.in_measured_luminaire(id) {
                add(scene, id, f64::from(l.luminous_flux));
            }
        }
    }
    for p in scene.world_polygons() {
        let m = scene.material(p.material);
        if m.is_emitter() && !scene.in_measured_luminaire(p.object) {
            add(scene, p.object, f64::from(luminance(m.exitance) * p.area));
        }
    }
    let mut types: BTreeMap<String, LuminaireType> = BTreeMap::new();
    for f in found.values() {
        let o = scene.get(f.object).expect("a found object exists");
        let c = o.component.as_ref().filter(|c| c.is_instance());
        let measured = measured_in(scene, f.object);
        let flux = c.and_then(|c| c.flux_lm).map_or(f.flux_lm, f64::from);
        let power = c.and_then(|c| c.power_w).map(f64::from).or_else(|| {
            measured
                .as_ref()
                .and_then(|(_, l)| (l.watts > 0.0).then_some(l.watts))
        });
        let photometry = measured.as_ref().map(|(file, _)| file.clone());
        let name = c
            .and_then(|c| c.id.clone())
            .or_else(|| photometry.clone())
            .unwrap_or_else(|| format!("{} {:.0} lm", emitter_kind(scene, f.object), flux));
        let t = types.entry(name.clone()).or_insert_with(|| LuminaireType {
            name,
            count: 0,
            objects: Vec::new(),
            power_w: power,
            flux_lm: flux,
            efficacy_lm_per_w: power.filter(|&w| w > 0.0).map(|w| flux / w),
            maintenance_factor: c.and_then(|c| c.maintenance_factor).map(f64::from),
            photometry,
            catalogue: measured
                .as_ref()
                .map(|(_, l)| l.name.clone())
                .filter(|n| !n.is_empty()),
            cct_k: measured.as_ref().and_then(|(_, l)| l.cct_k),
        });
        t.count += 1;
        t.objects.push(o.name.clone());
    }
    let types: Vec<LuminaireType> = types.into_values().collect();
    let count = types.iter().map(|t| t.count).sum();
    let power_w: f64 = types
        .iter()
        .filter_map(|t| t.power_w.map(|w| w * t.count as f64))
        .sum();
    let unknown_power = types
        .iter()
        .filter(|t| t.power_w.is_none())
        .map(|t| t.count)
        .sum();
    let flux_lm = types.iter().map(|t| t.flux_lm * t.count as f64).sum();
    let area: f64 = planes.iter().map(|p| p.0).sum();
    let area_m2 = (area > 0.0).then_some(area);
    let power_density_w_m2 = area_m2.map(|a| power_w / a);
    let em = planes.iter().map(|p| p.0 * p.1).sum::<f64>() / area;
    let normalised_w_m2_100lx = power_density_w_m2
        .filter(|_| em > 0.0)
        .map(|d| d / (em / 100.0));
    Schedule {
        types,
        count,
        power_w,
        unknown_power,
        flux_lm,
        area_m2,
        power_density_w_m2,
        normalised_w_m2_100lx,
    }
}

/// The luminaire an emitter at `id` belongs to: its nearest component instance, else
/// itself.
fn luminaire_of(scene: &Scene, id: ObjectId) -> ObjectId {
    scene
        .ancestors(id)
        .find(|&i| {
            scene
                .get(i)
                .and_then(|o| o.component.as_ref())
                .is_some_and(|c| c.is_instance())
        })
        .unwrap_or(id)
}

/// The first measured luminaire in `id`'s subtree, with its file.
fn measured_in(
    scene: &Scene,
    id: ObjectId,
) -> Option<(String, std::sync::Arc<photometry::Luminaire>)> {
    scene.subtree(id).into_iter().find_map(|i| {
        let o = scene.get(i)?;
        let l = o.luminaire.clone()?;
        let file = o.component.as_ref()?.photometry.clone()?;
        Some((file, l))
    })
}

/// What kind of emitter `id` is, for a type without a name.
fn emitter_kind(scene: &Scene, id: ObjectId) -> &'static str {
    let kinds = scene
        .subtree(id)
        .into_iter()
        .find_map(|i| match &scene.get(i)?.kind {
            ObjectKind::Light(l) => Some(match l.kind {
                scene::LightKind::Spot { .. } => "SpotLight",
                _ => "PointLight",
            }),
            _ => None,
        });
    kinds.unwrap_or("emitting surface")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_of(text: &str) -> Scene {
        let world = vrml97::load_str("t.wrl", text, &Default::default()).unwrap();
        scene::vrml::from_world(&world, None, &Default::default()).unwrap()
    }

    #[test]
    fn instances_are_grouped_and_the_density_follows() {
        let s = scene_of(
            "#VRML V2.0 utf8\n\
             PROTO Lamp [ field SFVec3f at 0 0 0 ] { Transform { translation IS at children [\n\
               WorldInfo { info [ \"provis:component=downlight-20w\" \"provis:power-w=20\" \"provis:flux-lm=2400\" ] }\n\
               PointLight { intensity 0.5 } ] } }\n\
             DEF L1 Lamp { at 1 2.8 1 }\n\
             DEF L2 Lamp { at 3 2.8 1 }\n\
             DEF Bare PointLight { location 0 2 0 intensity 1 }\n\
             DEF Sun DirectionalLight { direction 0 -1 0 }\n\
             DEF Panel Shape { appearance Appearance { material Material { emissiveColor 1 1 1 } }\n\
               geometry IndexedFaceSet { coord Coordinate { point [ 0 3 0, 1 3 0, 1 3 1, 0 3 1 ] } coordIndex [ 0 1 2 3 -1 ] } }\n",
        );
        let sch = schedule(&s, &[(20.0, 400.0)]);
        let names: Vec<&str> = sch.types.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(sch.types.len(), 3, "{names:?}");
        let down = sch
            .types
            .iter()
            .find(|t| t.name == "downlight-20w")
            .unwrap();
        assert_eq!(down.count, 2);
        assert_eq!(down.power_w, Some(20.0));
        assert_eq!(down.flux_lm, 2400.0);
        assert_eq!(down.efficacy_lm_per_w, Some(120.0));
        let bare = sch
            .types
            .iter()
            .find(|t| t.name.starts_with("PointLight"))
            .unwrap();
        assert_eq!(bare.power_w, None);
        assert!(bare.flux_lm > 0.0);
        assert!(sch
            .types
            .iter()
            .any(|t| t.name.starts_with("emitting surface")));
        assert_eq!(sch.count, 4);
        assert_eq!(sch.power_w, 40.0);
        assert_eq!(sch.unknown_power, 2);
        // 40 W over 20 m² = 2 W/m²; at 400 lx, 0.5 W/m²/100 lx.
        assert_eq!(sch.power_density_w_m2, Some(2.0));
        assert_eq!(sch.normalised_w_m2_100lx, Some(0.5));
        // No working plane: no density.
        assert_eq!(schedule(&s, &[]).power_density_w_m2, None);
    }
}
