//! `scene.wrl`: VRML97 (ISO/IEC 14772-1) with one `Shape` per object, `DEF` = the object's
//! name made a valid identifier ([`names::vrml_identifiers`]), an `IndexedFaceSet` of its
//! faces (world coordinates; back sides of two-sided polygons as faces of their own), and
//! an `ImageTexture { url "textures/<name>.png" }` with a `TextureCoordinate` per vertex
//! (VRML's `t` runs up the image: `t = 1 − v`). There is no `Material`, so VRML97 browsers
//! show the texture unlit (§4.14 "Lighting model": an unlit textured shape shows the
//! texture colour), which is what baked radiosity needs.
//!
//! [`names::vrml_identifiers`]: crate::export::names::vrml_identifiers

use std::fmt::Write;

use crate::export::names::vrml_identifiers;
use crate::export::tone::TONE_MAPPING;
use crate::export::Export;

fn num(x: f32) -> String {
    if x == 0.0 {
        "0".into() // also for −0
    } else {
        format!("{x}")
    }
}

/// A VRML string literal (the reader's own writer escapes the same way).
fn string(s: &str) -> String {
    vrml97::fmt_string(s)
}

/// The VRML97 text of `export`.
pub fn build(export: &Export<'_>) -> String {
    let mut s = String::new();
    let ids = vrml_identifiers(export.objects.iter().map(|o| o.name.as_str()));
    // Writing into a String cannot fail.
    let _ = writeln!(s, "#VRML V2.0 utf8");
    let _ = writeln!(
        s,
        "# Provis radiosity solution: radiosity (lm/m2) baked into textures/*.png, exposure {}.",
        export.exposure
    );
    let _ = writeln!(s, "# {TONE_MAPPING}; linear values in textures/*.exr.");
    let _ = writeln!(s, "WorldInfo {{ title \"Provis radiosity solution\" }}");
    for (o, id) in export.objects.iter().zip(&ids) {
        let faces = export.faces(o);
        if faces.is_empty() {
            continue;
        }
        if id != &o.name {
            let _ = writeln!(s, "# object {}", string(&o.name));
        }
        let _ = writeln!(s, "DEF {id} Shape {{");
        let _ = writeln!(s, "  appearance Appearance {{");
        let _ = writeln!(
            s,
            "    texture ImageTexture {{ url {} repeatS FALSE repeatT FALSE }}",
            string(&format!("textures/{}.png", o.stem))
        );
        let _ = writeln!(s, "  }}");
        let _ = writeln!(s, "  geometry IndexedFaceSet {{");
        let _ = writeln!(s, "    solid TRUE ccw TRUE convex TRUE");
        let _ = writeln!(s, "    coord Coordinate {{ point [");
        for f in &faces {
            for p in &f.positions[..f.len] {
                let _ = writeln!(s, "      {} {} {},", num(p.x), num(p.y), num(p.z));
            }
        }
        let _ = writeln!(s, "    ] }}");
        let _ = writeln!(s, "    texCoord TextureCoordinate {{ point [");
        for f in &faces {
            for uv in &f.uv[..f.len] {
                let _ = writeln!(s, "      {} {},", num(uv[0]), num(1.0 - uv[1]));
            }
        }
        let _ = writeln!(s, "    ] }}");
        let _ = write!(s, "    coordIndex [");
        let mut k = 0;
        for f in &faces {
            s.push_str("\n     ");
            for _ in 0..f.len {
                let _ = write!(s, " {k}");
                k += 1;
            }
            s.push_str(" -1,");
        }
        let _ = writeln!(s, "\n    ]");
        let _ = writeln!(s, "  }}");
        let _ = writeln!(s, "}}");
    }
    s
}
