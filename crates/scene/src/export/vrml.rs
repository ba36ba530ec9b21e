//! Writes a [`Scene`] as a normalised VRML97 file: one `Transform` per group object, one
//! `Shape` with an `IndexedFaceSet` per shape object, materials DEF-named once and USEd
//! after, lights and viewpoints as their VRML nodes, and a `WorldInfo` carrying the
//! photometric scales (DESIGN §4) so that reading the file back gives the same exitances,
//! fluxes and illuminances. A component instance's keys ([`Component`]) are written back as
//! a `WorldInfo` among its `Transform`'s children, and so is a moving part's joint
//! ([`Joint`]). The nesting of the objects is the nesting of the `Transform`s.
//!
//! Scales are chosen so that every authored value stays in VRML's ranges (colours and
//! intensities ≤ 1): MGF emitters of 1000 lm/m² or more get a larger emission scale.

use std::fmt::Write;

use crate::model::*;

/// The scene as VRML97 text.
pub fn to_vrml(scene: &Scene) -> String {
    let max_exitance = scene
        .materials
        .iter()
        .flat_map(|m| m.exitance)
        .fold(0.0f32, f32::max);
    let emission_scale = scene.units.emission_scale.max(max_exitance);
    let mut max_flux = 0.0f32;
    let mut max_lux = 0.0f32;
    for (_, o) in scene.objects() {
        if let ObjectKind::Light(l) = &o.kind {
            max_flux = max_flux.max(l.luminous_flux);
            max_lux = max_lux.max(l.illuminance);
        }
    }
    let units = Units {
        emission_scale,
        light_flux_scale: scene.units.light_flux_scale.max(max_flux),
        directional_illuminance: scene.units.directional_illuminance.max(max_lux),
    };
    let mut w = Writer {
        out: String::with_capacity(1 << 16),
        scene,
        units,
        material_written: vec![false; scene.materials.len()],
        material_names: unique_material_names(scene),
    };
    w.out.push_str("#VRML V2.0 utf8\n# Written by Provis\n");
    let _ = writeln!(
        w.out,
        "WorldInfo {{\n  info [ \"provis:emission-scale={}\" \"provis:light-flux-scale={}\" \"provis:directional-illuminance={}\" ]\n}}",
        num(units.emission_scale),
        num(units.light_flux_scale),
        num(units.directional_illuminance)
    );
    if let Some(root) = scene.get(scene.root) {
        for &c in &root.children {
            w.object(c, 0);
        }
    }
    w.out
}

struct Writer<'a> {
    out: String,
    scene: &'a Scene,
    units: Units,
    material_written: Vec<bool>,
    material_names: Vec<String>,
}

impl Writer<'_> {
    fn indent(&mut self, depth: usize) {
        for _ in 0..depth {
            self.out.push_str("  ");
        }
    }

    fn object(&mut self, id: ObjectId, depth: usize) {
        if self.scene.inactive.contains(&id) {
            // Kept but out of lighting (a coarser LOD level, an unchosen Switch child):
            // an empty Switch choice keeps it so when the file is read back.
            self.indent(depth);
            self.out.push_str("Switch {\n");
            self.indent(depth + 1);
            self.out.push_str("whichChoice -1\n");
            self.indent(depth + 1);
            self.out.push_str("choice [\n");
            self.object_node(id, depth + 2);
            self.indent(depth + 1);
            self.out.push_str("]\n");
            self.indent(depth);
            self.out.push_str("}\n");
        } else {
            self.object_node(id, depth);
        }
    }

    fn object_node(&mut self, id: ObjectId, depth: usize) {
        let Some(o) = self.scene.get(id) else { return };
        let name = ident(&o.name);
        let t = &o.transform;
        let wrap = !matches!(o.kind, ObjectKind::Group) && !t.is_identity();
        // Non-group objects that carry a transform are wrapped in a Transform named after
        // them; the inner node gets a derived name so names stay unique.
        let (outer_name, inner_name) = if wrap {
            (name.clone(), format!("{name}_node"))
        } else {
            (name.clone(), name.clone())
        };
        if matches!(o.kind, ObjectKind::Group) || wrap {
            self.indent(depth);
            let _ = writeln!(self.out, "DEF {outer_name} Transform {{");
            self.transform_fields(t, depth + 1);
            self.indent(depth + 1);
            self.out.push_str("children [\n");
            if let Some(c) = o.component.as_ref().filter(|c| !c.is_empty()) {
                // The component keys, read back by the importer (docs/components.md).
                let info: Vec<String> = c.info_strings().iter().map(|i| string(i)).collect();
                self.indent(depth + 2);
                let _ = writeln!(self.out, "WorldInfo {{ info [ {} ] }}", info.join(" "));
            }
            if let Some(j) = o.joint.as_ref().filter(|_| o.kind == ObjectKind::Group) {
                // The joint keys, read back by the importer (docs/components.md).
                let info: Vec<String> = j.info_strings().iter().map(|i| string(i)).collect();
                self.indent(depth + 2);
                let _ = writeln!(self.out, "WorldInfo {{ info [ {} ] }}", info.join(" "));
            }
        }
        let inner_depth = if matches!(o.kind, ObjectKind::Group) || wrap {
            depth + 2
        } else {
            depth
        };
        match &o.kind {
            ObjectKind::Group => {
                for &c in &o.children {
                    self.object(c, inner_depth);
                }
            }
            ObjectKind::Shape(s) => self.shape(&inner_name, s, inner_depth),
            ObjectKind::Light(l) => self.light(&inner_name, l, inner_depth),
            ObjectKind::Viewpoint(v) => self.viewpoint(&inner_name, v, inner_depth),
        }
        if !matches!(o.kind, ObjectKind::Group) {
            for &c in &o.children {
                self.object(c, inner_depth);
            }
        }
        if matches!(o.kind, ObjectKind::Group) || wrap {
            self.indent(depth + 1);
            self.out.push_str("]\n");
            self.indent(depth);
            self.out.push_str("}\n");
        }
    }

    fn transform_fields(&mut self, t: &Transform, depth: usize) {
        let field = |w: &mut Self, text: String| {
            w.indent(depth);
            w.out.push_str(&text);
            w.out.push('\n');
        };
        if t.translation != glam::Vec3::ZERO {
            field(
                self,
                format!("translation {}", vec3(t.translation.to_array())),
            );
        }
        if t.rotation != glam::Quat::IDENTITY {
            field(self, format!("rotation {}", rotation(t.rotation)));
        }
        if t.scale != glam::Vec3::ONE {
            field(self, format!("scale {}", vec3(t.scale.to_array())));
        }
        if t.scale_orientation != glam::Quat::IDENTITY {
            field(
                self,
                format!("scaleOrientation {}", rotation(t.scale_orientation)),
            );
        }
        if t.center != glam::Vec3::ZERO {
            field(self, format!("center {}", vec3(t.center.to_array())));
        }
    }

    fn shape(&mut self, name: &str, s: &Shape, depth: usize) {
        let d = depth;
        self.indent(d);
        let _ = writeln!(self.out, "DEF {name} Shape {{");
        self.indent(d + 1);
        self.out.push_str("appearance Appearance {\n");
        self.indent(d + 2);
        let mi = s.material.0 as usize;
        let mname = self.material_names.get(mi).cloned().unwrap_or_default();
        if self.material_written.get(mi).copied().unwrap_or(true) {
            let _ = writeln!(self.out, "material USE {mname}");
        } else {
            self.material_written[mi] = true;
            let m = self.scene.material(s.material);
            let emissive = m.exitance.map(|e| e / self.units.emission_scale);
            let transparency = (m.transmittance.iter().sum::<f32>() / 3.0).clamp(0.0, 1.0);
            let _ = writeln!(
                self.out,
                "material DEF {mname} Material {{ diffuseColor {} specularColor {} emissiveColor {} shininess {} transparency {} }}",
                vec3(m.reflectance),
                vec3(m.specular),
                vec3(emissive),
                num(m.shininess),
                num(transparency)
            );
        }
        self.indent(d + 1);
        self.out.push_str("}\n");
        self.indent(d + 1);
        self.out.push_str("geometry IndexedFaceSet {\n");
        self.indent(d + 2);
        let _ = writeln!(
            self.out,
            "solid {} convex TRUE",
            if s.two_sided { "FALSE" } else { "TRUE" }
        );
        self.indent(d + 2);
        self.out.push_str("coord Coordinate { point [\n");
        for p in &s.mesh.positions {
            self.indent(d + 3);
            self.out.push_str(&vec3(p.to_array()));
            self.out.push_str(",\n");
        }
        self.indent(d + 2);
        self.out.push_str("] }\n");
        self.indent(d + 2);
        self.out.push_str("coordIndex [\n");
        for p in &s.mesh.polygons {
            self.indent(d + 3);
            for i in p.vertices() {
                let _ = write!(self.out, "{i} ");
            }
            self.out.push_str("-1\n");
        }
        self.indent(d + 2);
        self.out.push_str("]\n");
        self.indent(d + 1);
        self.out.push_str("}\n");
        self.indent(d);
        self.out.push_str("}\n");
    }

    fn light(&mut self, name: &str, l: &Light, depth: usize) {
        self.indent(depth);
        let on = if l.on { "TRUE" } else { "FALSE" };
        let color = vec3(l.color);
        match l.kind {
            LightKind::Point { location } => {
                let intensity = l.luminous_flux / self.units.light_flux_scale;
                let _ = writeln!(
                    self.out,
                    "DEF {name} PointLight {{ on {on} color {color} intensity {} location {} }}",
                    num(intensity),
                    vec3(location.to_array())
                );
            }
            LightKind::Spot {
                location,
                direction,
                beam_width,
                cut_off_angle,
            } => {
                let intensity = l.luminous_flux / self.units.light_flux_scale;
                let _ = writeln!(
                    self.out,
                    "DEF {name} SpotLight {{ on {on} color {color} intensity {} location {} direction {} beamWidth {} cutOffAngle {} }}",
                    num(intensity),
                    vec3(location.to_array()),
                    vec3(direction.to_array()),
                    num(beam_width),
                    num(cut_off_angle)
                );
            }
            LightKind::Directional { direction } => {
                let intensity = l.illuminance / self.units.directional_illuminance;
                let _ = writeln!(
                    self.out,
                    "DEF {name} DirectionalLight {{ on {on} color {color} intensity {} direction {} }}",
                    num(intensity),
                    vec3(direction.to_array())
                );
            }
        }
    }

    fn viewpoint(&mut self, name: &str, v: &Viewpoint, depth: usize) {
        self.indent(depth);
        let _ = writeln!(
            self.out,
            "DEF {name} Viewpoint {{ position {} orientation {} fieldOfView {} description {} }}",
            vec3(v.position.to_array()),
            rotation(v.orientation),
            num(v.field_of_view),
            string(&v.description)
        );
    }
}

/// Material names as unique VRML identifiers, distinct from object names.
fn unique_material_names(scene: &Scene) -> Vec<String> {
    let mut used: std::collections::BTreeSet<String> =
        scene.objects().map(|(_, o)| ident(&o.name)).collect();
    scene
        .materials
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let base = if m.name.is_empty() {
                format!("material{i}")
            } else {
                ident(&m.name)
            };
            let mut name = base.clone();
            let mut k = 2;
            while !used.insert(name.clone()) {
                name = format!("{base}_{k}");
                k += 1;
            }
            name
        })
        .collect()
}

/// A valid VRML97 identifier (§5.2: IdFirstChar, IdRestChars) made from `name`: forbidden
/// characters become `_`, a leading digit or sign gets a `_` prefix.
pub fn ident(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| match c {
            '\0'..=' ' | '"' | '#' | '\'' | ',' | '.' | '[' | '\\' | ']' | '{' | '}' | '\x7f' => {
                '_'
            }
            c => c,
        })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit() || c == '+' || c == '-') {
        s.insert(0, '_');
    }
    if matches!(
        s.as_str(),
        "DEF"
            | "EXTERNPROTO"
            | "FALSE"
            | "IS"
            | "NULL"
            | "PROTO"
            | "ROUTE"
            | "TO"
            | "TRUE"
            | "USE"
            | "eventIn"
            | "eventOut"
            | "exposedField"
            | "field"
    ) {
        s.insert(0, '_');
    }
    s
}

fn num(x: f32) -> String {
    if x == x.trunc() && x.abs() < 1e7 {
        format!("{}", x as i64)
    } else {
        format!("{x}")
    }
}

fn vec3(v: [f32; 3]) -> String {
    format!("{} {} {}", num(v[0]), num(v[1]), num(v[2]))
}

fn rotation(q: glam::Quat) -> String {
    let (axis, angle) = q.normalize().to_axis_angle();
    let axis = if axis.is_finite() && axis.length() > 0.0 {
        axis
    } else {
        glam::Vec3::Z
    };
    format!("{} {}", vec3(axis.to_array()), num(angle))
}

/// A VRML string literal (the reader's own writer escapes the same way).
fn string(s: &str) -> String {
    vrml97::fmt_string(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_are_made_valid() {
        assert_eq!(ident("Desk"), "Desk");
        assert_eq!(ident("3rd floor"), "_3rd_floor");
        assert_eq!(ident("a#2.b"), "a_2_b");
        assert_eq!(ident("USE"), "_USE");
        assert_eq!(ident("Chair/Leg"), "Chair/Leg");
    }

    #[test]
    fn inactive_subtrees_stay_inactive_when_read_back() {
        let text = "#VRML V2.0 utf8\nDEF L LOD { level [ DEF Fine Shape { geometry Box {} } DEF Coarse Shape { geometry Box {} } ] }";
        let world = vrml97::load_str("lod.wrl", text, &Default::default()).unwrap();
        let s = crate::vrml::from_world(&world, None, &Default::default()).unwrap();
        assert_eq!(s.stats().polygons, 6);
        let out = to_vrml(&s);
        let world = vrml97::load_str("out.wrl", &out, &Default::default()).unwrap();
        let back = crate::vrml::from_world(&world, None, &Default::default()).unwrap();
        assert_eq!(back.stats().polygons, 6, "{out}");
        assert!(back.find("Coarse").is_some() && back.find("Fine").is_some());
    }

    #[test]
    fn emitters_above_the_default_scale_raise_it() {
        let mut s = Scene::new("world");
        s.add_material(Material {
            name: "light".into(),
            exitance: [5000.0, 2500.0, 0.0],
            ..Material::default()
        });
        let text = to_vrml(&s);
        assert!(text.contains("provis:emission-scale=5000"), "{text}");
    }
}
