//! Names of exported files and nodes: a file-safe, stable and unique stem per object, and
//! VRML97 identifiers.

use std::collections::BTreeSet;

/// Longest file stem (characters) before the uniqueness suffix.
const MAX_STEM: usize = 64;

/// A file-safe stem for each name, in order: ASCII letters, digits, `-` and `_` are kept,
/// every other character becomes `_`, at most 64 characters, never empty, never starting
/// with `.` or `-`. Stems are unique ignoring case (for case-insensitive file systems):
/// a repeat gets `-2`, `-3`, … in input order, so the result is stable for a given list.
pub fn file_stems<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut used = BTreeSet::new();
    names
        .into_iter()
        .map(|name| {
            let mut base: String = name
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                        c
                    } else {
                        '_'
                    }
                })
                .take(MAX_STEM)
                .collect();
            if base.is_empty() || base.starts_with('-') {
                base.insert(0, '_');
            }
            let mut stem = base.clone();
            let mut k = 2;
            while !used.insert(stem.to_ascii_lowercase()) {
                stem = format!("{base}-{k}");
                k += 1;
            }
            stem
        })
        .collect()
}

/// Unique VRML97 identifiers for the names, in order: a name that already is a valid
/// identifier is kept as is, others are made valid by [`scene::export::vrml::ident`];
/// a repeat gets `_2`, `_3`, ….
pub fn vrml_identifiers<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut used = BTreeSet::new();
    names
        .into_iter()
        .map(|name| {
            let base = scene::export::vrml::ident(name);
            let mut id = base.clone();
            let mut k = 2;
            while !used.insert(id.clone()) {
                id = format!("{base}_{k}");
                k += 1;
            }
            id
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stems_are_safe_unique_and_stable() {
        let names = [
            "Desk 1",
            "desk_1",
            "Desk_1",
            "../etc/passwd",
            "",
            "-x",
            "lampe-été",
        ];
        let s = file_stems(names);
        assert_eq!(
            s,
            [
                "Desk_1",
                "desk_1-2",
                "Desk_1-3",
                "___etc_passwd",
                "_",
                "_-x",
                "lampe-_t_"
            ]
        );
        assert_eq!(s, file_stems(names), "stable");
        let long = "a".repeat(200);
        assert_eq!(file_stems([long.as_str()])[0].len(), 64);
    }

    #[test]
    fn vrml_identifiers_are_valid_and_unique() {
        let ids = vrml_identifiers(["Desk", "2nd desk", "Desk", "TRUE", "a.b"]);
        assert_eq!(ids, ["Desk", "_2nd_desk", "Desk_2", "_TRUE", "a_b"]);
    }
}
