//! Names on the NATS server: subjects, the directory bucket and its keys. Everything a
//! project puts on the server starts with `provis.<project>.` (subjects) or
//! `provis_<project>_` (JetStream buckets), so projects never see each other's traffic and
//! later parts (workers, leases, the object store) have their own room under the prefix.

use crate::envelope::EntityId;
use crate::stimulus::StimulusKind;

/// The longest project name accepted.
pub const MAX_PROJECT_LEN: usize = 64;

/// True when `project` can name a project on the server: 1 to [`MAX_PROJECT_LEN`] ASCII
/// letters, digits, `_` or `-` (one subject token, and part of a bucket name).
pub fn is_valid_project(project: &str) -> bool {
    !project.is_empty()
        && project.len() <= MAX_PROJECT_LEN
        && project
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

/// The subject of a project's broadcasts of one kind: `provis.<project>.b.<kind>`.
pub fn broadcast(project: &str, kind: StimulusKind) -> String {
    format!("provis.{project}.b.{}", kind.as_str())
}

/// The subject of the envelopes addressed to one entity: `provis.<project>.e.<id>`.
pub fn entity(project: &str, id: EntityId) -> String {
    format!("provis.{project}.e.{}", id.0)
}

/// Every subject of a project: `provis.<project>.>` (for monitoring and debugging, e.g.
/// `nats sub 'provis.office3.>'`).
pub fn all(project: &str) -> String {
    format!("provis.{project}.>")
}

/// The JetStream key-value bucket of a project's entity directory: `provis_<project>_entities`.
pub fn directory_bucket(project: &str) -> String {
    format!("provis_{project}_entities")
}

/// The directory key of an entity name: `n.` and the name with every byte outside
/// `[A-Za-z0-9_-]` written `=XX` (upper-case hex), so any UTF-8 name is a valid key and
/// distinct names have distinct keys. The empty name is `n.=`.
pub fn name_key(name: &str) -> String {
    let mut key = String::with_capacity(2 + name.len());
    key.push_str("n.");
    if name.is_empty() {
        key.push('=');
    }
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b == b'_' || b == b'-' {
            key.push(char::from(b));
        } else {
            key.push_str(&format!("={b:02X}"));
        }
    }
    key
}

/// The name of a directory key written by [`name_key`]; `None` for any other key.
pub fn key_name(key: &str) -> Option<String> {
    let escaped = key.strip_prefix("n.")?;
    if escaped == "=" {
        return Some(String::new());
    }
    let bytes = escaped.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'=' => {
                let hex = escaped.get(i + 1..i + 3)?;
                out.push(u8::from_str_radix(hex, 16).ok()?);
                i += 3;
            }
            b if b.is_ascii_alphanumeric() || b == b'_' || b == b'-' => {
                out.push(b);
                i += 1;
            }
            _ => return None,
        }
    }
    String::from_utf8(out).ok()
}
