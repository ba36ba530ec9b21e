//! [`Spanless`] equality for the AST: the same tree, wherever it was written.

use crate::ast::*;
use crate::expand::map_plain;

fn all<T: Spanless>(a: &[T], b: &[T]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.spanless_eq(y))
}

impl<T: Spanless> Spanless for Option<T> {
    fn spanless_eq(&self, other: &Self) -> bool {
        match (self, other) {
            (None, None) => true,
            (Some(a), Some(b)) => a.spanless_eq(b),
            _ => false,
        }
    }
}

impl<T: Spanless> Spanless for Vec<T> {
    fn spanless_eq(&self, other: &Self) -> bool {
        all(self, other)
    }
}

impl<T: Spanless> Spanless for Box<T> {
    fn spanless_eq(&self, other: &Self) -> bool {
        (**self).spanless_eq(other)
    }
}

impl Spanless for Ident {
    fn spanless_eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl Spanless for Document {
    fn spanless_eq(&self, other: &Self) -> bool {
        self.header == other.header && all(&self.statements, &other.statements)
    }
}

impl Spanless for Statement {
    fn spanless_eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Statement::Node(a), Statement::Node(b)) => a.spanless_eq(b),
            (Statement::Proto(a), Statement::Proto(b)) => a.spanless_eq(b),
            (Statement::ExternProto(a), Statement::ExternProto(b)) => a.spanless_eq(b),
            (Statement::Route(a), Statement::Route(b)) => a.spanless_eq(b),
            _ => false,
        }
    }
}

impl Spanless for NodeStatement {
    fn spanless_eq(&self, other: &Self) -> bool {
        match (self, other) {
            (NodeStatement::Node(a), NodeStatement::Node(b)) => a.spanless_eq(b),
            (NodeStatement::Use(a), NodeStatement::Use(b)) => a.spanless_eq(b),
            _ => false,
        }
    }
}

impl Spanless for Node {
    fn spanless_eq(&self, other: &Self) -> bool {
        self.def.spanless_eq(&other.def)
            && self.type_name.spanless_eq(&other.type_name)
            && all(&self.fields, &other.fields)
            && all(&self.script_interface, &other.script_interface)
            && all(&self.routes, &other.routes)
            && all(&self.protos, &other.protos)
    }
}

impl Spanless for FieldAssign {
    fn spanless_eq(&self, other: &Self) -> bool {
        self.name.spanless_eq(&other.name) && self.value.spanless_eq(&other.value)
    }
}

impl Spanless for FieldRhs {
    fn spanless_eq(&self, other: &Self) -> bool {
        match (self, other) {
            (FieldRhs::Value(a), FieldRhs::Value(b)) => a.spanless_eq(b),
            (FieldRhs::Is(a), FieldRhs::Is(b)) => a.spanless_eq(b),
            _ => false,
        }
    }
}

impl Spanless for FieldValue<NodeStatement> {
    fn spanless_eq(&self, other: &Self) -> bool {
        match (self, other) {
            (FieldValue::SFNode(a), FieldValue::SFNode(b)) => a.spanless_eq(b),
            (FieldValue::MFNode(a), FieldValue::MFNode(b)) => all(a, b),
            (FieldValue::SFNode(_) | FieldValue::MFNode(_), _) => false,
            (a, b) => map_plain::<_, ()>(a) == map_plain::<_, ()>(b),
        }
    }
}

impl Spanless for Route {
    fn spanless_eq(&self, other: &Self) -> bool {
        self.from_node.spanless_eq(&other.from_node)
            && self.from_event.spanless_eq(&other.from_event)
            && self.to_node.spanless_eq(&other.to_node)
            && self.to_event.spanless_eq(&other.to_event)
    }
}

impl Spanless for ProtoDecl {
    fn spanless_eq(&self, other: &Self) -> bool {
        self.name.spanless_eq(&other.name)
            && all(&self.interface, &other.interface)
            && all(&self.body, &other.body)
    }
}

impl Spanless for ExternProtoDecl {
    fn spanless_eq(&self, other: &Self) -> bool {
        self.name.spanless_eq(&other.name)
            && all(&self.interface, &other.interface)
            && self.urls == other.urls
    }
}

impl Spanless for InterfaceDecl {
    fn spanless_eq(&self, other: &Self) -> bool {
        self.access == other.access
            && self.field_type == other.field_type
            && self.name.spanless_eq(&other.name)
            && self.value.spanless_eq(&other.value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{parse_str, LoadOptions};

    fn doc(s: &str) -> Document {
        parse_str("t.wrl", s, &LoadOptions::default()).unwrap().1
    }

    #[test]
    fn ignores_spans_and_layout_only() {
        let a = doc("#VRML V2.0 utf8\nDEF A Transform { translation 1 2 3 }");
        let b = doc("#VRML V2.0 utf8\n\n\n  DEF A Transform {\n translation 1.0,2,3e0 }  # c");
        assert!(a.spanless_eq(&b));
        let c = doc("#VRML V2.0 utf8\nDEF A Transform { translation 1 2 4 }");
        assert!(!a.spanless_eq(&c));
        let d = doc("#VRML V2.0 utf8\nDEF B Transform { translation 1 2 3 }");
        assert!(!a.spanless_eq(&d));
        let e = doc("#VRML V2.0 utf8 other comment\nDEF A Transform { translation 1 2 3 }");
        assert!(!a.spanless_eq(&e));
    }
}
