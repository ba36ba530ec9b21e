//! From file bytes to text (ISO/IEC 14772-1 §5.2.1: files are UTF-8; §4.1 allows gzip
//! compression). Gzip is recognised by its magic bytes `1f 8b` (RFC 1952 §2.3.1), not by
//! the file name. A UTF-8 byte-order mark is removed. Invalid UTF-8 is rejected with the
//! offset (and, through [`DecodeError::Utf8`], the line) of the first bad byte: silently
//! replacing characters would change names and strings without telling anyone. Only
//! inside comments, whose bytes carry no meaning, does the loader accept it, replaced by
//! U+FFFD with a warning (`decode_lenient`).

use std::borrow::Cow;
use std::io::Read;

use crate::Limits;

/// Why bytes could not be turned into text.
#[derive(Debug)]
pub enum DecodeError {
    /// The gzip stream is damaged or truncated.
    Gzip(String),
    /// The (decompressed) text is larger than [`Limits::max_bytes`].
    TooLarge(usize),
    /// Not UTF-8: the byte offset of the first bad byte, and the text decoded lossily (so a
    /// location can be shown).
    Utf8 {
        /// Offset of the first invalid byte (after BOM removal and decompression).
        offset: usize,
        /// The text with invalid sequences replaced by U+FFFD.
        lossy: String,
    },
}

impl DecodeError {
    /// A stable code for diagnostics.
    pub fn code(&self) -> &'static str {
        match self {
            DecodeError::Gzip(_) => "corrupt-gzip",
            DecodeError::TooLarge(_) => "too-large",
            DecodeError::Utf8 { .. } => "invalid-utf8",
        }
    }
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DecodeError::Gzip(e) => write!(f, "corrupt gzip data: {e}"),
            DecodeError::TooLarge(n) => {
                write!(f, "input is larger than the limit of {n} bytes")
            }
            DecodeError::Utf8 { offset, .. } => write!(
                f,
                "invalid UTF-8 at byte {offset}: the header says utf8 but the file is in another encoding"
            ),
        }
    }
}

/// Decodes bytes: gunzip (by magic), size limit, BOM strip, UTF-8 validation.
pub fn decode_bytes(bytes: &[u8], limits: &Limits) -> Result<String, DecodeError> {
    let raw = unpack(bytes, limits)?;
    match std::str::from_utf8(&raw) {
        Ok(s) => Ok(s.to_string()),
        Err(e) => Err(DecodeError::Utf8 {
            offset: e.valid_up_to(),
            lossy: String::from_utf8_lossy(&raw).into_owned(),
        }),
    }
}

/// The bytes of the text: gunzipped when they start with the gzip magic, within the size
/// limit, without a UTF-8 byte-order mark.
fn unpack<'b>(bytes: &'b [u8], limits: &Limits) -> Result<Cow<'b, [u8]>, DecodeError> {
    let raw: Cow<[u8]> = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        let mut dec = flate2::read::MultiGzDecoder::new(bytes).take(limits.max_bytes as u64 + 1);
        dec.read_to_end(&mut out)
            .map_err(|e| DecodeError::Gzip(e.to_string()))?;
        Cow::Owned(out)
    } else {
        Cow::Borrowed(bytes)
    };
    if raw.len() > limits.max_bytes {
        return Err(DecodeError::TooLarge(limits.max_bytes));
    }
    Ok(match raw {
        Cow::Borrowed(b) => Cow::Borrowed(b.strip_prefix(&[0xef, 0xbb, 0xbf]).unwrap_or(b)),
        Cow::Owned(mut v) => {
            if v.starts_with(&[0xef, 0xbb, 0xbf]) {
                v.drain(..3);
            }
            Cow::Owned(v)
        }
    })
}

/// Text decoded by [`decode_lenient`].
#[derive(Debug)]
pub(crate) struct Decoded {
    /// The text; each invalid UTF-8 sequence is replaced by U+FFFD.
    pub text: String,
    /// Offsets in `text` of the U+FFFD that replace invalid UTF-8 inside comments.
    pub in_comments: Vec<usize>,
    /// How many comments hold invalid UTF-8.
    pub comments: usize,
    /// The first invalid UTF-8 outside comments: its byte offset in the input (after
    /// decompression and BOM removal) and in `text`. The text is then rejected.
    pub invalid: Option<(usize, usize)>,
}

impl From<String> for Decoded {
    fn from(text: String) -> Decoded {
        Decoded {
            text,
            in_comments: Vec::new(),
            comments: 0,
            invalid: None,
        }
    }
}

/// Decodes bytes as [`decode_bytes`] does, except that invalid UTF-8 inside comments (from
/// `#` outside a string to the end of the line, and the rest of the header line after
/// `#VRML V2.0 utf8`) is replaced by U+FFFD and reported in [`Decoded::in_comments`]:
/// files written in Latin-1 often carry accented comments, and comment bytes mean nothing.
/// Invalid UTF-8 anywhere else (strings, names) is reported in [`Decoded::invalid`].
pub(crate) fn decode_lenient(bytes: &[u8], limits: &Limits) -> Result<Decoded, DecodeError> {
    let raw = unpack(bytes, limits)?;
    if let Ok(s) = std::str::from_utf8(&raw) {
        return Ok(Decoded::from(s.to_string()));
    }
    let comments = comment_ranges(&raw);
    let mut out = Decoded::from(String::with_capacity(raw.len() + 16));
    let (mut pos, mut k, mut last_comment) = (0usize, 0usize, None);
    for chunk in raw.utf8_chunks() {
        out.text.push_str(chunk.valid());
        pos += chunk.valid().len();
        if chunk.invalid().is_empty() {
            continue;
        }
        while k < comments.len() && comments[k].1 <= pos {
            k += 1;
        }
        if comments.get(k).is_some_and(|c| c.0 <= pos) {
            out.in_comments.push(out.text.len());
            if last_comment != Some(k) {
                out.comments += 1;
                last_comment = Some(k);
            }
        } else if out.invalid.is_none() {
            out.invalid = Some((pos, out.text.len()));
        }
        out.text.push(char::REPLACEMENT_CHARACTER);
        pos += chunk.invalid().len();
    }
    Ok(out)
}

/// The byte ranges of the comments in `raw`, in order, as the lexer sees them: from a `#`
/// outside a string to the end of the line. On a header line (the first line, when it
/// starts with `#`), only what follows its three words is comment.
fn comment_ranges(raw: &[u8]) -> Vec<(usize, usize)> {
    let line_end = |from: usize| {
        raw[from..]
            .iter()
            .position(|&b| b == b'\n' || b == b'\r')
            .map_or(raw.len(), |n| from + n)
    };
    let mut out = Vec::new();
    let mut i = 0;
    if raw.first() == Some(&b'#') {
        let end = raw.iter().position(|&b| b == b'\n').unwrap_or(raw.len());
        let mut words = 0;
        let mut j = 0;
        while j < end && words < 3 {
            while j < end && matches!(raw[j], b' ' | b'\t') {
                j += 1;
            }
            if j < end {
                words += 1;
            }
            while j < end && !matches!(raw[j], b' ' | b'\t') {
                j += 1;
            }
        }
        if words == 3 {
            out.push((j, end));
        }
        i = end;
    }
    while i < raw.len() {
        match raw[i] {
            b'#' => {
                let end = line_end(i);
                out.push((i, end));
                i = end;
            }
            b'"' => {
                i += 1;
                while i < raw.len() && raw[i] != b'"' {
                    i += if raw[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
            }
            _ => i += 1,
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn gz(data: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(data).unwrap();
        e.finish().unwrap()
    }

    #[test]
    fn plain_bom_gzip() {
        let l = Limits::default();
        assert_eq!(decode_bytes(b"abc", &l).unwrap(), "abc");
        assert_eq!(decode_bytes(b"\xef\xbb\xbfabc", &l).unwrap(), "abc");
        assert_eq!(decode_bytes(&gz(b"#VRML"), &l).unwrap(), "#VRML");
    }

    #[test]
    fn errors() {
        let l = Limits::default();
        let mut g = gz(b"#VRML V2.0 utf8\nGroup {}\n");
        let n = g.len();
        g[n - 6] ^= 0xff; // damage the CRC
        assert_eq!(decode_bytes(&g, &l).unwrap_err().code(), "corrupt-gzip");
        assert_eq!(
            decode_bytes(&g[..10], &l).unwrap_err().code(),
            "corrupt-gzip"
        );
        match decode_bytes(b"ab\x82\xa0c", &l).unwrap_err() {
            DecodeError::Utf8 { offset, .. } => assert_eq!(offset, 2),
            e => panic!("{e}"),
        }
        let small = Limits {
            max_bytes: 4,
            ..Limits::default()
        };
        assert_eq!(
            decode_bytes(b"12345", &small).unwrap_err().code(),
            "too-large"
        );
        assert_eq!(
            decode_bytes(&gz(b"12345"), &small).unwrap_err().code(),
            "too-large"
        );
    }

    #[test]
    fn invalid_utf8_in_comments() {
        let l = Limits::default();
        let d = decode_lenient(
            b"#VRML V2.0 utf8 \xe9\nA { b \"#\xe9\" } # \xe9\xe8\n# \xff",
            &l,
        )
        .unwrap();
        assert_eq!(
            d.text,
            "#VRML V2.0 utf8 \u{fffd}\nA { b \"#\u{fffd}\" } # \u{fffd}\u{fffd}\n# \u{fffd}"
        );
        assert_eq!(d.in_comments, [16, 37, 40, 46]);
        assert_eq!(d.comments, 3);
        assert_eq!(d.invalid, Some((26, 28)));
        let d = decode_lenient(&gz(b"\xef\xbb\xbf#VRML V2.0 utf8\n# \xe9\nB {}"), &l).unwrap();
        assert_eq!((&d.text[16..], d.invalid), ("# \u{fffd}\nB {}", None));
        // On the header line, only what follows the three words is comment.
        let d = decode_lenient(b"# \xe9\nB {}", &l).unwrap();
        assert_eq!(d.invalid, Some((2, 2)));
        assert_eq!(comment_ranges(b"#VRML V2.0"), []);
        assert_eq!(comment_ranges(b"\"\\\"#\" #a\r#b"), [(6, 8), (9, 11)]);
    }
}
