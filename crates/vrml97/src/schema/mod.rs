//! The VRML97 node schema: every built-in node type with its fields and events
//! (`nodes.rs`, clause 6) and the node-class rules that say which nodes may go in which
//! SFNode/MFNode field (§4.6.5 "grouping and children nodes", §5.8, and each node's
//! synopsis: `geometry` takes geometry nodes, `coord` a Coordinate, …).

mod extensions;
mod nodes;

pub use extensions::{is_extension_field, x3d_alias, x3d_name_of};

use std::collections::HashMap;
use std::sync::OnceLock;

use crate::ast::{Access, FieldType};
use crate::graph::XValue;
use crate::values::Cursor;

/// What role a node type plays, which decides where it may appear.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NodeClass {
    /// Children nodes (§4.6.5): may be a child of a grouping node or a root node.
    Children,
    /// Geometry nodes, for `Shape.geometry`.
    Geometry,
    /// `Appearance`, for `Shape.appearance`.
    Appearance,
    /// `Material`.
    Material,
    /// Texture nodes (ImageTexture, MovieTexture, PixelTexture).
    Texture,
    /// `TextureTransform`.
    TextureTransform,
    /// `Coordinate`.
    Coordinate,
    /// `Color`.
    Color,
    /// `Normal`.
    Normal,
    /// `TextureCoordinate`.
    TextureCoordinate,
    /// `FontStyle`.
    FontStyle,
    /// Sound sources (AudioClip, MovieTexture), for `Sound.source`.
    Source,
}

impl NodeClass {
    /// How the class is named in messages.
    pub fn describe(self) -> &'static str {
        match self {
            NodeClass::Children => "a children node (grouping, shape, light, sensor, …)",
            NodeClass::Geometry => "a geometry node",
            NodeClass::Appearance => "an Appearance node",
            NodeClass::Material => "a Material node",
            NodeClass::Texture => "a texture node",
            NodeClass::TextureTransform => "a TextureTransform node",
            NodeClass::Coordinate => "a Coordinate node",
            NodeClass::Color => "a Color node",
            NodeClass::Normal => "a Normal node",
            NodeClass::TextureCoordinate => "a TextureCoordinate node",
            NodeClass::FontStyle => "a FontStyle node",
            NodeClass::Source => "an AudioClip or MovieTexture node",
        }
    }
}

/// One field or event of a built-in node type.
#[derive(Debug)]
pub struct FieldDef {
    /// Its name.
    pub name: &'static str,
    /// field, exposedField, eventIn or eventOut.
    pub access: Access,
    /// Its type.
    pub field_type: FieldType,
    /// The default (fields and exposedFields; `None` for events).
    pub default: Option<XValue>,
}

/// One built-in node type.
#[derive(Debug)]
pub struct NodeSchema {
    /// The type name, e.g. `Transform`.
    pub name: &'static str,
    /// The clause of ISO/IEC 14772-1 that defines it, e.g. `6.52`.
    pub clause: &'static str,
    /// Its primary class.
    pub class: NodeClass,
    /// Fields and events in synopsis order.
    pub fields: Vec<FieldDef>,
}

impl NodeSchema {
    /// The field or event named exactly `name`.
    pub fn field(&self, name: &str) -> Option<&FieldDef> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// Resolves `name` as written in a node body or ROUTE: a declared field or event, or
    /// the implicit `set_x` eventIn / `x_changed` eventOut of exposedField `x` (§4.7).
    pub fn member(&self, name: &str) -> Option<(Access, FieldType)> {
        member_of(
            self.fields.iter().map(|f| (f.access, f.field_type, f.name)),
            name,
        )
    }

    /// True when a node of this type may be used where `class` is required.
    pub fn fits(&self, class: NodeClass) -> bool {
        self.class == class || (self.name == "MovieTexture" && class == NodeClass::Source)
    }
}

/// Resolves a member name in a list of declarations, with the `set_`/`_changed` aliases
/// of exposedFields (§4.7).
pub fn member_of<'a>(
    decls: impl Iterator<Item = (Access, FieldType, &'a str)> + Clone,
    name: &str,
) -> Option<(Access, FieldType)> {
    if let Some((a, t, _)) = decls.clone().find(|(_, _, n)| *n == name) {
        return Some((a, t));
    }
    if let Some(base) = name.strip_prefix("set_") {
        if let Some((_, t, _)) = decls
            .clone()
            .find(|(a, _, n)| *n == base && *a == Access::ExposedField)
        {
            return Some((Access::EventIn, t));
        }
    }
    if let Some(base) = name.strip_suffix("_changed") {
        if let Some((_, t, _)) = decls
            .clone()
            .find(|(a, _, n)| *n == base && *a == Access::ExposedField)
        {
            return Some((Access::EventOut, t));
        }
    }
    None
}

/// True when `name` can receive events: an eventIn, an exposedField or its `set_` alias.
pub fn is_event_in(access: Access) -> bool {
    matches!(access, Access::EventIn | Access::ExposedField)
}

/// True when `name` can send events: an eventOut, an exposedField or its `_changed` alias.
pub fn is_event_out(access: Access) -> bool {
    matches!(access, Access::EventOut | Access::ExposedField)
}

/// The class of node required in field `field` of built-in node type `node`, if the field
/// holds nodes and constrains them.
pub fn field_class(node: &str, field: &str) -> Option<NodeClass> {
    Some(match field {
        "children" | "addChildren" | "removeChildren" | "level" | "choice" | "proxy" => {
            NodeClass::Children
        }
        "geometry" => NodeClass::Geometry,
        "appearance" => NodeClass::Appearance,
        "material" => NodeClass::Material,
        "texture" => NodeClass::Texture,
        "textureTransform" => NodeClass::TextureTransform,
        "coord" => NodeClass::Coordinate,
        "color" if node != "Fog" && !node.ends_with("Light") => NodeClass::Color,
        "normal" => NodeClass::Normal,
        "texCoord" => NodeClass::TextureCoordinate,
        "fontStyle" => NodeClass::FontStyle,
        "source" => NodeClass::Source,
        _ => return None,
    })
}

fn build() -> HashMap<&'static str, NodeSchema> {
    let mut map = HashMap::new();
    for row in nodes::NODES {
        let mut fields = Vec::new();
        let mut c = Cursor::new(row.body, 0);
        while c.tok.kind != crate::lexer::Tok::Eof {
            let (Some(access), Some(field_type)) = (
                Access::from_keyword(c.cur()),
                FieldType::from_name(c.slice(c.clone().skip_one())),
            ) else {
                panic!("schema row {} is malformed near {:?}", row.name, c.cur());
            };
            c.bump();
            c.bump();
            let name_tok = c.bump();
            let name: &'static str = c.slice(name_tok);
            let default = match access {
                Access::EventIn | Access::EventOut => None,
                _ => Some(match field_type {
                    FieldType::SFNode => {
                        c.bump(); // NULL
                        XValue::SFNode(None)
                    }
                    FieldType::MFNode => {
                        c.bump();
                        c.bump(); // [ ]
                        XValue::MFNode(Vec::new())
                    }
                    t => c
                        .plain_value(t, usize::MAX)
                        .unwrap_or_else(|e| panic!("schema default {}.{name}: {e:?}", row.name)),
                }),
            };
            fields.push(FieldDef {
                name,
                access,
                field_type,
                default,
            });
        }
        map.insert(
            row.name,
            NodeSchema {
                name: row.name,
                clause: row.clause,
                class: row.class,
                fields,
            },
        );
    }
    map
}

impl Cursor<'_> {
    fn skip_one(mut self) -> crate::lexer::Token {
        self.bump();
        self.tok
    }
}

fn table() -> &'static HashMap<&'static str, NodeSchema> {
    static TABLE: OnceLock<HashMap<&'static str, NodeSchema>> = OnceLock::new();
    TABLE.get_or_init(build)
}

/// The built-in node type named `name`.
pub fn node(name: &str) -> Option<&'static NodeSchema> {
    table().get(name)
}

/// All built-in node types, alphabetically.
pub fn all_nodes() -> Vec<&'static NodeSchema> {
    let mut v: Vec<_> = table().values().collect();
    v.sort_by_key(|n| n.name);
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ast::FieldValue;

    #[test]
    fn all_54_nodes() {
        let all = all_nodes();
        assert_eq!(all.len(), 54);
        assert_eq!(all[0].name, "Anchor");
        assert_eq!(all[53].name, "WorldInfo");
        let total: usize = all.iter().map(|n| n.fields.len()).sum();
        assert!(total > 300, "{total}");
    }

    #[test]
    fn defaults() {
        let t = node("Transform").unwrap();
        assert_eq!(t.clause, "6.52");
        assert_eq!(
            t.field("rotation").unwrap().default,
            Some(FieldValue::SFRotation([0., 0., 1., 0.]))
        );
        let e = node("Extrusion").unwrap();
        match &e.field("crossSection").unwrap().default {
            Some(FieldValue::MFVec2f(v)) => assert_eq!(v.len(), 5),
            other => panic!("{other:?}"),
        }
        let n = node("NavigationInfo").unwrap();
        assert_eq!(
            n.field("type").unwrap().default,
            Some(FieldValue::MFString(vec!["WALK".into(), "ANY".into()]))
        );
        assert_eq!(
            node("PixelTexture")
                .unwrap()
                .field("image")
                .unwrap()
                .default,
            Some(FieldValue::SFImage(Default::default()))
        );
    }

    #[test]
    fn members_and_classes() {
        let t = node("Transform").unwrap();
        assert_eq!(
            t.member("set_translation"),
            Some((Access::EventIn, FieldType::SFVec3f))
        );
        assert_eq!(
            t.member("translation_changed"),
            Some((Access::EventOut, FieldType::SFVec3f))
        );
        assert_eq!(t.member("set_bboxSize"), None);
        assert_eq!(field_class("Shape", "geometry"), Some(NodeClass::Geometry));
        assert_eq!(field_class("Fog", "color"), None);
        assert!(node("MovieTexture").unwrap().fits(NodeClass::Source));
        assert!(!node("Coordinate").unwrap().fits(NodeClass::Children));
    }
}
