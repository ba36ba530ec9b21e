//! Splitting MGF text into entities (MGF 2.0 §2.1 "Entities and Contexts").
//!
//! An entity is one non-blank line: a keyword followed by white-space separated arguments.
//! A backslash immediately before the end of a line continues the entity on the next line
//! (§2.1, "an entity may continue over multiple lines by escaping the newline with a
//! backslash"). A line whose first word starts with `#` is a comment (§3, entity `#`).

/// One word of an entity with its position (1-based line and column, in characters).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Word {
    /// The text.
    pub text: Box<str>,
    /// 1-based physical line.
    pub line: u32,
    /// 1-based column (characters).
    pub column: u32,
}

/// One entity: its keyword is `words[0]`; never empty.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Entity {
    /// Keyword and arguments.
    pub words: Vec<Word>,
}

impl Entity {
    /// The keyword.
    pub fn keyword(&self) -> &str {
        &self.words[0].text
    }
}

/// Parses an MGF number (finite only).
pub(crate) fn parse_f64(s: &str) -> Option<f64> {
    let ok = s
        .bytes()
        .all(|b| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E'));
    if !ok {
        return None;
    }
    s.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Splits `text` into entities, dropping comments and blank lines.
pub(crate) fn entities(text: &str) -> Vec<Entity> {
    let mut out = Vec::new();
    let mut words: Vec<Word> = Vec::new();
    for (index, raw) in text.split('\n').enumerate() {
        let line_no = u32::try_from(index + 1).unwrap_or(u32::MAX);
        let raw = raw.strip_suffix('\r').unwrap_or(raw);
        let (body, continued) = match raw.strip_suffix('\\') {
            Some(b) => (b, true),
            None => (raw, false),
        };
        let mut column = 0u32;
        let mut current: Option<(String, u32)> = None;
        for ch in body.chars() {
            column = column.saturating_add(1);
            if ch.is_whitespace() {
                if let Some((w, c)) = current.take() {
                    words.push(Word {
                        text: w.into_boxed_str(),
                        line: line_no,
                        column: c,
                    });
                }
            } else {
                match &mut current {
                    Some((w, _)) => w.push(ch),
                    None => current = Some((ch.to_string(), column)),
                }
            }
        }
        if let Some((w, c)) = current.take() {
            words.push(Word {
                text: w.into_boxed_str(),
                line: line_no,
                column: c,
            });
        }
        if continued {
            continue;
        }
        flush(&mut words, &mut out);
    }
    flush(&mut words, &mut out);
    out
}

fn flush(words: &mut Vec<Word>, out: &mut Vec<Entity>) {
    if words.is_empty() {
        return;
    }
    let w = std::mem::take(words);
    if w[0].text.starts_with('#') {
        return;
    }
    out.push(Entity { words: w });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_positions_comments_and_continuation() {
        let e = entities("# comment\n  v a =\n\tp 1 2 \\\n   3\n\n#x y\nf a b c");
        assert_eq!(e.len(), 3);
        assert_eq!(e[0].keyword(), "v");
        assert_eq!((e[0].words[0].line, e[0].words[0].column), (2, 3));
        let p: Vec<&str> = e[1].words.iter().map(|w| &*w.text).collect();
        assert_eq!(p, ["p", "1", "2", "3"]);
        assert_eq!((e[1].words[3].line, e[1].words[3].column), (4, 4));
        assert_eq!(e[2].words.len(), 4);
    }

    #[test]
    fn crlf_and_trailing_backslash_at_eof() {
        let e = entities("o a\r\nf x y z \\");
        assert_eq!(e.len(), 2);
        assert_eq!(&*e[0].words[1].text, "a");
        assert_eq!(e[1].words.len(), 4);
    }
}
