//! Skipping what is not read: the bodies of unknown node types, and the values of unknown
//! fields (extension fields, and any unknown field in an `#X3D` file), whose type is not
//! known. DEF names inside are remembered as skipped.

use super::scope::DefKind;
use super::Parser;
use crate::lexer::Tok;
use crate::values::PResult;

impl Parser<'_, '_> {
    /// Skips the `{ … }` body of an unknown node (or a `[ … ]` list of an unknown field).
    /// DEF names inside it are recorded as skipped, so that a later USE of one is skipped
    /// too rather than reported undefined.
    pub(super) fn skip_unknown_body(&mut self) -> PResult<()> {
        let closing = if self.c.tok.kind == Tok::LBracket {
            "a closing bracket"
        } else {
            "'}' closing the unknown node"
        };
        let mut depth = 0usize;
        loop {
            match self.c.tok.kind {
                Tok::LBrace | Tok::LBracket => depth += 1,
                Tok::RBrace | Tok::RBracket => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        self.c.bump();
                        return Ok(());
                    }
                }
                Tok::Ident if self.c.cur() == "DEF" => {
                    self.c.bump();
                    if self.c.tok.kind == Tok::Ident {
                        let name = self.c.cur().to_string();
                        if let Some(scope) = self.defs.last_mut() {
                            scope.insert(name, DefKind::Skipped);
                        }
                    }
                    continue;
                }
                Tok::Eof => return Err(self.c.expected(closing)),
                Tok::Error => return Err(self.c.expected("a token")),
                _ if depth == 0 => return Err(self.c.expected("'{'")),
                _ => {}
            }
            self.c.bump();
        }
    }

    /// A value for an unknown field in an X3D file (or an extension field), skipped without
    /// knowing its type. DEF names in it are recorded as skipped, lists included.
    pub(super) fn skip_unknown_value(&mut self) -> PResult<()> {
        match self.c.tok.kind {
            Tok::LBracket => self.skip_unknown_body(),
            Tok::Str => {
                self.c.bump();
                Ok(())
            }
            Tok::Int | Tok::Float => {
                while matches!(self.c.tok.kind, Tok::Int | Tok::Float) {
                    self.c.bump();
                }
                Ok(())
            }
            Tok::Ident => {
                match self.c.cur() {
                    "TRUE" | "FALSE" | "NULL" => {
                        self.c.bump();
                    }
                    "USE" => {
                        self.c.bump();
                        self.c.ident("a name")?;
                    }
                    "DEF" => {
                        self.c.bump();
                        let (name, _) = self.c.ident("a name")?;
                        if let Some(scope) = self.defs.last_mut() {
                            scope.insert(name.to_string(), DefKind::Skipped);
                        }
                        self.c.ident("a node type")?;
                        self.skip_unknown_body()?;
                    }
                    _ => {
                        self.c.bump();
                        self.skip_unknown_body()?;
                    }
                }
                Ok(())
            }
            _ => Err(self.c.expected("a field value")),
        }
    }
}
