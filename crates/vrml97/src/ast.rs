//! The abstract syntax tree of a VRML97 file (ISO/IEC 14772-1:1997, clause 5 and annex A).
//!
//! The tree is what the file says, typed by the node schema (field values are parsed into
//! their declared types) but not expanded: PROTO instances, USE references and ROUTEs are as
//! written. Every node, field, declaration and route carries the byte [`Span`] it came from.
//! Expansion (in [`crate::load_path`]) turns a [`Document`] into a tree of built-in nodes
//! ([`crate::graph`]).
//!
//! The writer ([`crate::write`]) prints a tree so that parsing its output gives an equal tree
//! (spans aside: equality here ignores spans, see [`Spanless`]).

use crate::source::Span;

/// A name as written (node type, DEF name, field name, PROTO name), with its span.
#[derive(Clone, Debug)]
pub struct Ident {
    /// The name.
    pub name: String,
    /// Where it was written.
    pub span: Span,
}

/// The `#VRML V2.0 utf8` first line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Header {
    /// `V2.0`.
    pub version: String,
    /// `utf8`.
    pub encoding: String,
    /// Anything after the encoding on the header line.
    pub comment: String,
}

/// A whole file.
#[derive(Clone, Debug)]
pub struct Document {
    /// The header line.
    pub header: Header,
    /// Top-level statements in file order.
    pub statements: Vec<Statement>,
}

/// A top-level statement, or one inside a PROTO body.
#[derive(Clone, Debug)]
pub enum Statement {
    /// A node or a USE.
    Node(NodeStatement),
    /// A PROTO declaration.
    Proto(ProtoDecl),
    /// An EXTERNPROTO declaration.
    ExternProto(ExternProtoDecl),
    /// A ROUTE.
    Route(Route),
}

/// A node as it appears where a node is expected: a node (possibly DEF-named) or a USE.
#[derive(Clone, Debug)]
pub enum NodeStatement {
    /// `[DEF name] Type { ... }`.
    Node(Box<Node>),
    /// `USE name`.
    Use(Ident),
}

/// `[DEF name] Type { body }`.
#[derive(Clone, Debug)]
pub struct Node {
    /// The DEF name, if any.
    pub def: Option<Ident>,
    /// The node type: a built-in type or a PROTO/EXTERNPROTO name in scope.
    pub type_name: Ident,
    /// Field and event assignments in file order (values or `IS` bindings).
    pub fields: Vec<FieldAssign>,
    /// For `Script` nodes only: the interface declarations of its body, in file order.
    pub script_interface: Vec<InterfaceDecl>,
    /// ROUTEs written inside the node body (legal in VRML97), or inside the node lists of
    /// its fields (read with a `route-in-list` warning), in file order.
    pub routes: Vec<Route>,
    /// PROTO and EXTERNPROTO declarations written inside the node body, in file order.
    pub protos: Vec<Statement>,
    /// From the DEF keyword (or type name) to the closing brace.
    pub span: Span,
}

/// `field value` or `field IS protoField` inside a node body.
#[derive(Clone, Debug)]
pub struct FieldAssign {
    /// The field or event name.
    pub name: Ident,
    /// What it is given.
    pub value: FieldRhs,
    /// From the field name to the end of the value.
    pub span: Span,
}

/// The right-hand side of a field assignment.
#[derive(Clone, Debug)]
pub enum FieldRhs {
    /// A typed value.
    Value(FieldValue<NodeStatement>),
    /// `IS name`: bound to a field or event of the enclosing PROTO's interface.
    Is(Ident),
}

/// A ROUTE statement.
#[derive(Clone, Debug)]
pub struct Route {
    /// Source node DEF name.
    pub from_node: Ident,
    /// Source eventOut (or exposedField).
    pub from_event: Ident,
    /// Target node DEF name.
    pub to_node: Ident,
    /// Target eventIn (or exposedField).
    pub to_event: Ident,
    /// The whole statement.
    pub span: Span,
}

/// `PROTO Name [ interface ] { body }`.
#[derive(Clone, Debug)]
pub struct ProtoDecl {
    /// The new node type's name.
    pub name: Ident,
    /// Interface declarations, with defaults for fields and exposedFields.
    pub interface: Vec<InterfaceDecl>,
    /// The body: its first node is the instance's node; others are kept but not rendered.
    pub body: Vec<Statement>,
    /// The whole declaration.
    pub span: Span,
}

/// `EXTERNPROTO Name [ interface without defaults ] urls`.
#[derive(Clone, Debug)]
pub struct ExternProtoDecl {
    /// The new node type's name.
    pub name: Ident,
    /// Interface declarations; `value` is always `None` here.
    pub interface: Vec<InterfaceDecl>,
    /// The URL list (MFString), tried in order; `file.wrl#Name` selects a PROTO by name.
    pub urls: Vec<String>,
    /// The whole declaration.
    pub span: Span,
}

/// One declaration of a PROTO, EXTERNPROTO or Script interface.
#[derive(Clone, Debug)]
pub struct InterfaceDecl {
    /// field, exposedField, eventIn or eventOut.
    pub access: Access,
    /// The declared type.
    pub field_type: FieldType,
    /// The declared name.
    pub name: Ident,
    /// The default value (fields and exposedFields of PROTO and Script), or an `IS`
    /// binding (Script interface declarations inside a PROTO body). `None` for events and
    /// in EXTERNPROTO interfaces.
    pub value: Option<FieldRhs>,
    /// The whole declaration.
    pub span: Span,
}

/// Access type of a field or event (ISO/IEC 14772-1 §4.7, "field semantics").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Access {
    /// `field`: initialised in the file, not changed by events.
    Field,
    /// `exposedField`: a field plus `set_x` eventIn and `x_changed` eventOut.
    ExposedField,
    /// `eventIn`: receives events only.
    EventIn,
    /// `eventOut`: sends events only.
    EventOut,
}

impl Access {
    /// The keyword as written in a file.
    pub fn keyword(self) -> &'static str {
        match self {
            Access::Field => "field",
            Access::ExposedField => "exposedField",
            Access::EventIn => "eventIn",
            Access::EventOut => "eventOut",
        }
    }
}

/// The twenty VRML97 field types (ISO/IEC 14772-1 clause 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum FieldType {
    SFBool,
    SFColor,
    SFFloat,
    SFImage,
    SFInt32,
    SFNode,
    SFRotation,
    SFString,
    SFTime,
    SFVec2f,
    SFVec3f,
    MFColor,
    MFFloat,
    MFInt32,
    MFNode,
    MFRotation,
    MFString,
    MFTime,
    MFVec2f,
    MFVec3f,
}

/// An `SFImage`: width, height, components (0–4) and one packed integer per pixel.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Components per pixel (1 = intensity, 2 = intensity+alpha, 3 = RGB, 4 = RGBA).
    pub components: u32,
    /// `width × height` packed pixels, row by row from the bottom.
    pub pixels: Vec<u32>,
}

/// A typed field value. `N` is the node representation: [`NodeStatement`] in the AST,
/// [`crate::NodeRef`] after expansion.
#[derive(Clone, Debug, PartialEq)]
#[allow(missing_docs)]
pub enum FieldValue<N> {
    SFBool(bool),
    SFColor([f32; 3]),
    SFFloat(f32),
    SFImage(Image),
    SFInt32(i32),
    /// `NULL` is `None`.
    SFNode(Option<N>),
    /// Axis x, y, z and angle in radians.
    SFRotation([f32; 4]),
    SFString(String),
    SFTime(f64),
    SFVec2f([f32; 2]),
    SFVec3f([f32; 3]),
    MFColor(Vec<[f32; 3]>),
    MFFloat(Vec<f32>),
    MFInt32(Vec<i32>),
    MFNode(Vec<N>),
    MFRotation(Vec<[f32; 4]>),
    MFString(Vec<String>),
    MFTime(Vec<f64>),
    MFVec2f(Vec<[f32; 2]>),
    MFVec3f(Vec<[f32; 3]>),
}

impl<N> FieldValue<N> {
    /// The value's type.
    pub fn field_type(&self) -> FieldType {
        match self {
            FieldValue::SFBool(_) => FieldType::SFBool,
            FieldValue::SFColor(_) => FieldType::SFColor,
            FieldValue::SFFloat(_) => FieldType::SFFloat,
            FieldValue::SFImage(_) => FieldType::SFImage,
            FieldValue::SFInt32(_) => FieldType::SFInt32,
            FieldValue::SFNode(_) => FieldType::SFNode,
            FieldValue::SFRotation(_) => FieldType::SFRotation,
            FieldValue::SFString(_) => FieldType::SFString,
            FieldValue::SFTime(_) => FieldType::SFTime,
            FieldValue::SFVec2f(_) => FieldType::SFVec2f,
            FieldValue::SFVec3f(_) => FieldType::SFVec3f,
            FieldValue::MFColor(_) => FieldType::MFColor,
            FieldValue::MFFloat(_) => FieldType::MFFloat,
            FieldValue::MFInt32(_) => FieldType::MFInt32,
            FieldValue::MFNode(_) => FieldType::MFNode,
            FieldValue::MFRotation(_) => FieldType::MFRotation,
            FieldValue::MFString(_) => FieldType::MFString,
            FieldValue::MFTime(_) => FieldType::MFTime,
            FieldValue::MFVec2f(_) => FieldType::MFVec2f,
            FieldValue::MFVec3f(_) => FieldType::MFVec3f,
        }
    }
}

/// Structural equality that ignores spans, for round-trip tests (parse → write → parse).
pub trait Spanless {
    /// True when both trees say the same thing.
    fn spanless_eq(&self, other: &Self) -> bool;
}
