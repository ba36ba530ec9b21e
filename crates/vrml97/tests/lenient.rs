//! What VRML97 files from real exporters write outside the standard, read with a warning at
//! its line and column: X3D / Castle Game Engine extension fields on `Material` and
//! `Appearance`, X3D fields on sensors, invalid UTF-8 inside comments, ROUTEs inside node
//! lists. Each fixture is compared with the same scene written the standard way: apart from
//! the warnings, the parse is the same.

use std::path::PathBuf;

use vrml97::ast::Spanless;
use vrml97::{load_path, load_str, LoadOptions, World};

/// `(code, line, column)` of every warning.
fn warnings(w: &World) -> Vec<(&'static str, usize, usize)> {
    w.warnings
        .iter()
        .map(|d| {
            let loc = w.sources.locate(d.origin.expect("a located warning"));
            (d.code, loc.line, loc.column)
        })
        .collect()
}

fn load(text: &str) -> World {
    load_str("t.wrl", text, &LoadOptions::default()).unwrap_or_else(|e| panic!("{}", e.render()))
}

/// Loads `lenient` and `standard`: the documents must be equal (spans aside), and the
/// standard one must load without warnings.
fn same_as(lenient: &World, standard: &str) {
    let standard = load(standard);
    assert!(standard.warnings.is_empty(), "{:?}", warnings(&standard));
    assert!(lenient.document.spanless_eq(&standard.document));
    assert_eq!(lenient.roots.len(), standard.roots.len());
    assert_eq!(lenient.routes.len(), standard.routes.len());
}

#[test]
fn castle_material_and_appearance_fields() {
    let w = load(
        r#"#VRML V2.0 utf8
Shape {
  appearance Appearance {
    material Material {
      diffuseColor 1 0 0
      normalTexture DEF NT ImageTexture { url "n.png" }
      emissiveTexture ImageTexture { url [ "e.png" ] repeatS FALSE }
      normalScale 2
      occlusionTextureMapping "uv"
      shininess 0.5
    }
    backMaterial Material { diffuseColor 0 1 0 }
    alphaCutoff 0.5
    shaders [ DEF S ComposedShader { parts [ ShaderPart { url "s.glsl" } ] } ]
    texture ImageTexture { url "t.png" }
  }
  geometry Box {}
}
"#,
    );
    assert_eq!(
        warnings(&w),
        [
            ("extension-field", 6, 7),
            ("extension-field", 7, 7),
            ("extension-field", 8, 7),
            ("extension-field", 9, 7),
            ("extension-field", 12, 5),
            ("extension-field", 13, 5),
            ("extension-field", 14, 5),
        ]
    );
    same_as(
        &w,
        r#"#VRML V2.0 utf8
Shape {
  appearance Appearance {
    material Material { diffuseColor 1 0 0 shininess 0.5 }
    texture ImageTexture { url "t.png" }
  }
  geometry Box {}
}
"#,
    );
    let appearance = w.roots[0].sfnode("appearance").unwrap();
    let material = appearance.sfnode("material").unwrap();
    assert_eq!(material.sfvec3f("diffuseColor", [0.0; 3]), [1.0, 0.0, 0.0]);
    assert_eq!(material.sffloat("shininess", 0.0), 0.5);
    assert!(appearance.sfnode("texture").is_some());
    // DEF names inside a skipped value, lists included, are skipped: a later USE of one
    // is dropped, not reported undefined.
    let w = load(
        "#VRML V2.0 utf8\nAppearance { shaders [ DEF S ComposedShader {} ] }\nGroup { children [ USE S Shape {} ] }",
    );
    assert_eq!(warnings(&w), [("extension-field", 2, 14)]);
    assert_eq!(w.roots[1].mfnode("children").len(), 1);
    // A misspelt VRML97 field is still an error.
    let e = load_str(
        "t.wrl",
        "#VRML V2.0 utf8\nMaterial { difuseColor 1 0 0 }",
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert_eq!(e.first().code, "unknown-field");
}

#[test]
fn x3d_fields_on_sensors() {
    let w = load(
        r#"#VRML V2.0 utf8
Transform {
  children [
    DEF TS TouchSensor { description "press me" enabled TRUE }
    DEF PS PlaneSensor { axisRotation 0 0 1 0 description "drag" }
    ProximitySensor { description "near" size 2 2 2 }
    Shape { geometry Sphere {} }
  ]
}
"#,
    );
    assert_eq!(
        warnings(&w),
        [
            ("extension-field", 4, 26),
            ("extension-field", 5, 26),
            ("extension-field", 5, 47),
            ("extension-field", 6, 23),
        ]
    );
    same_as(
        &w,
        r#"#VRML V2.0 utf8
Transform {
  children [
    DEF TS TouchSensor { enabled TRUE }
    DEF PS PlaneSensor { }
    ProximitySensor { size 2 2 2 }
    Shape { geometry Sphere {} }
  ]
}
"#,
    );
}

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vrml97-lenient-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn invalid_utf8_in_comments() {
    // Latin-1 comments: on the header line, on a line of its own, after a statement.
    let path = temp_file(
        "latin1.wrl",
        b"#VRML V2.0 utf8 \xe9t\xe9\n# caf\xe9 cr\xe8me\nWorldInfo { title \"ok # \" } # \xff\nShape { geometry Box {} }\n",
    );
    let w = load_path(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(warnings(&w), [("invalid-utf8-comment", 1, 17)]);
    assert!(w.warnings[0].message.contains("3 comments"));
    // `parse_bytes` (what `provis convert --format ast` reads with) decodes alike.
    let bytes = std::fs::read(&path).unwrap();
    let (_, doc, diags) = vrml97::parse_bytes(&path, &bytes, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(diags.len(), 1);
    assert_eq!(diags[0].code, "invalid-utf8-comment");
    assert!(!doc.statements.is_empty());
    same_as(
        &w,
        "#VRML V2.0 utf8 \u{fffd}t\u{fffd}\nWorldInfo { title \"ok # \" }\nShape { geometry Box {} }\n",
    );
    // In strings and names it stays an error, even after a `#` inside a string.
    for (bytes, line, column) in [
        (
            &b"#VRML V2.0 utf8\n# \xe9\nWorldInfo { title \"# \xe9\" }\n"[..],
            3,
            22,
        ),
        (&b"#VRML V2.0 utf8\n# \xe9\nDEF B\xe9 Group {}\n"[..], 3, 6),
        (&b"#VRML V2.0 utf\xe98\n"[..], 1, 15),
    ] {
        let path = temp_file("bad.wrl", bytes);
        let e = load_path(&path, &LoadOptions::default()).unwrap_err();
        assert_eq!(e.first().code, "invalid-utf8");
        let loc = e.location().unwrap();
        assert_eq!((loc.line, loc.column), (line, column));
    }
}

#[test]
fn routes_inside_node_lists() {
    let w = load(
        r#"#VRML V2.0 utf8
DEF L PointLight { on FALSE }
DEF G Group {
  children [
    DEF TS TouchSensor {}
    ROUTE TS.isActive TO L.set_on
    Shape { geometry Box {} }
  ]
}
"#,
    );
    assert_eq!(warnings(&w), [("route-in-list", 6, 5)]);
    same_as(
        &w,
        r#"#VRML V2.0 utf8
DEF L PointLight { on FALSE }
DEF G Group {
  children [
    DEF TS TouchSensor {}
    Shape { geometry Box {} }
  ]
  ROUTE TS.isActive TO L.set_on
}
"#,
    );
    assert_eq!(w.routes.len(), 1);
    assert_eq!(w.routes[0].to_event.name, "set_on");
    assert_eq!(w.roots[1].mfnode("children").len(), 2);

    // Checked like any ROUTE.
    let e = load_str(
        "t.wrl",
        "#VRML V2.0 utf8\nDEF T Transform { children [ DEF S TimeSensor {} ROUTE S.time TO T.set_translation ] }",
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert_eq!(e.first().code, "route-type");

    // Inside a PROTO body it belongs to the node too; in a PROTO field default no node
    // has the list, so it is dropped.
    let w = load(
        r#"#VRML V2.0 utf8
PROTO P [ field MFNode kids [ DEF A TimeSensor {} ROUTE A.cycleTime TO A.set_startTime ] ] {
  Group { children [ DEF B TimeSensor {} ROUTE B.cycleTime TO B.set_startTime ] }
}
P {}
"#,
    );
    assert_eq!(
        warnings(&w),
        [("route-in-list", 2, 51), ("route-in-list", 3, 42)]
    );
}
