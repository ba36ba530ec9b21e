//! What of a report a user may see: objects a `see` rule hides from them
//! ([`crate::session::Hidden`]) must not leak through the Expert.

use super::ExpertReport;
use crate::session::Hidden;

/// What stands for a hidden object's name in a finding's message.
pub const HIDDEN_NAME: &str = "a hidden object";

/// `report` as a viewer from whom `hidden` is hidden may see it: a finding naming only
/// hidden objects is left out; the others lose the hidden names from `objects`, and their
/// messages name them [`HIDDEN_NAME`]. A rule whose every finding was left out is listed
/// neither as passed nor as failed. Values (a total power) are kept as computed.
pub fn for_viewer(report: &ExpertReport, hidden: &Hidden) -> ExpertReport {
    if hidden.is_empty() {
        return report.clone();
    }
    let findings = report
        .report
        .findings
        .iter()
        .filter_map(|f| {
            let (seen, unseen): (Vec<&String>, Vec<&String>) =
                f.objects.iter().partition(|o| !hidden.contains(o));
            if seen.is_empty() && !f.objects.is_empty() {
                return None;
            }
            let mut f = f.clone();
            f.objects = seen.into_iter().cloned().collect();
            let mut unseen: Vec<&str> = unseen.into_iter().map(String::as_str).collect();
            // Longest first: `Desk10` before `Desk1`.
            unseen.sort_by_key(|n| std::cmp::Reverse(n.len()));
            for name in unseen {
                f.message = redact(&f.message, name);
            }
            Some(f)
        })
        .collect();
    ExpertReport {
        scene_revision: report.scene_revision,
        report: expert::Report {
            findings,
            passed: report.report.passed.clone(),
            skipped: report.report.skipped.clone(),
        },
    }
}

/// Can `c` be part of an object's name (so that an occurrence next to it is a longer name)?
fn in_name(c: char) -> bool {
    c.is_alphanumeric() || matches!(c, '_' | '-' | '/' | '.' | '+')
}

/// `text` with every whole-name occurrence of `name` replaced by [`HIDDEN_NAME`].
fn redact(text: &str, name: &str) -> String {
    if name.is_empty() {
        return text.to_string();
    }
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let mut before: Option<char> = None;
    while let Some(at) = rest.find(name) {
        let prev = rest[..at].chars().next_back().or(before);
        let after = rest[at + name.len()..].chars().next();
        // A name ends a sentence with a dot: a dot followed by nothing or a space is no
        // part of it.
        let after_in_name = after.is_some_and(|c| {
            in_name(c)
                && !(c == '.'
                    && rest[at + name.len() + 1..]
                        .chars()
                        .next()
                        .is_none_or(char::is_whitespace))
        });
        let whole = !prev.is_some_and(in_name) && !after_in_name;
        let end = at + name.len();
        out.push_str(&rest[..at]);
        out.push_str(if whole { HIDDEN_NAME } else { &rest[at..end] });
        before = rest[..end].chars().next_back();
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_names_only_are_redacted() {
        assert_eq!(
            redact("Desk1 and Desk10 interpenetrate", "Desk1"),
            "a hidden object and Desk10 interpenetrate"
        );
        assert_eq!(redact("near Lamp.", "Lamp"), "near a hidden object.");
        assert_eq!(redact("Lamp.Shade is here", "Lamp"), "Lamp.Shade is here");
        assert_eq!(
            redact("Lamp 300 W, Lamp2 60 W", "Lamp"),
            "a hidden object 300 W, Lamp2 60 W"
        );
        assert_eq!(redact("(Safe)", "Safe"), "(a hidden object)");
    }
}
