//! Doc comments as the people who read our generated references see them: the field docs that
//! reach a JSON Schema (scenario reference, the metrics' `meta` block, an FMU's model
//! description) on one line, with rustdoc's link brackets dropped (`[`Foo`]` → `` `Foo` ``).

/// `doc` on one line (runs of whitespace, newlines included, as one space), rustdoc links as
/// plain code spans.
pub fn plain(doc: &str) -> String {
    doc.split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace("[`", "`")
        .replace("`]", "`")
}

/// The first paragraph of `doc` (up to its first blank line), [`plain`].
pub fn first_paragraph(doc: &str) -> String {
    plain(doc.split("\n\n").next().unwrap_or(doc))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn docs_become_one_plain_line() {
        assert_eq!(
            plain("Interface Jacobian (asked by [`flags::JACOBIAN`]),\n  N/m."),
            "Interface Jacobian (asked by `flags::JACOBIAN`), N/m."
        );
        assert_eq!(first_paragraph("One\ntwo.\n\nThree."), "One two.");
        assert_eq!(first_paragraph(""), "");
    }
}
